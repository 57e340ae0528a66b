"""Perception in its own process: `lwr perception-server` and the `RemoteForcing` client."""
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import zmq

from lwr_control.cli import main
from lwr_control.config import SweepConfig
from lwr_control.episode import DEFAULT_WEIGHTS, Stack
from lwr_control.episode import activation, run_episode
from lwr_control.policies import Observation, Percept
from lwr_control.policies.frame_wire import encode_frame
from lwr_control.policies.remote import PerceptionServer, RemoteForcing, hosted_settings
from lwr_control.policies.remote_session import (RemotePerceptionError, check_endpoint, proof, read_secret,
                                                 secret_path, session_key, tag, write_secret)
from lwr_control.policies.cnn import CNNForcing
from lwr_control.world.camera import network_crop

SHORT = SweepConfig(duration=2.0, video=False)
CROP = network_crop(96)   # what the shipped cnn perceives


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(autouse=True)
def runtime_dir(tmp_path, monkeypatch):
    """Secret files go to this test's folder (the servers started as processes inherit it)."""
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path))


@pytest.fixture(scope="module")
def stack():
    s = Stack(SHORT)
    yield s
    s.close()


class ThreadedServer(PerceptionServer):
    """A perception server hosting the shipped cnn, answering from a thread of this process; its log lines
    in `log`."""

    def __init__(self, endpoint, make_policy=lambda: CNNForcing(DEFAULT_WEIGHTS), **kwargs):
        super().__init__(endpoint, make_policy, **kwargs)
        self.log = []
        self._done = threading.Event()
        self._thread = threading.Thread(target=self.serve, args=(self._done.is_set, self.log.append), daemon=True)
        self._thread.start()

    def silence(self):
        """Stop answering; the socket stays bound, so requests wait like on a hung server."""
        self._done.set()
        self._thread.join()


@pytest.fixture
def server(tmp_path):
    srv = ThreadedServer(f"ipc://{tmp_path}/perception")
    yield srv
    srv.silence()
    srv.close()


@pytest.fixture
def server_quick_takeover(tmp_path):
    srv = ThreadedServer(f"ipc://{tmp_path}/perception", takeover_after=1.0)
    yield srv
    srv.silence()
    srv.close()


def test_endpoints_stay_on_this_machine():
    assert check_endpoint("tcp://localhost:5557") == "tcp://127.0.0.1:5557"
    assert check_endpoint("ipc:///tmp/lwr-perception") == f"ipc://{os.path.realpath('/tmp/lwr-perception')}"
    for bad in ("tcp://10.0.0.1:5557", "tcp://*:5557", "tcp://example:5557", "tcp://127.0.0.1", "udp://127.0.0.1:1"):
        with pytest.raises(ValueError, match="perception endpoint"):
            check_endpoint(bad)
    with pytest.raises(ValueError, match="an abstract socket is open to every user"):
        check_endpoint("ipc://@lwr-perception")


def test_a_remote_episode_is_the_local_one(stack, server):
    """Same frames, same percepts, same forcing terms, tick by tick: the socket changes nothing."""
    start = stack.layout.region_point(0.4, 0.6)
    forcing = {}

    def run(name, policy):
        forcing[name] = []
        summary = run_episode(stack.world("marker"), stack.ik, stack.gate(), policy, SHORT, stack.q_home, start,
                              on_tick=lambda obs, F: forcing[name].append(F.copy()))
        assert summary["stop_reason"] is None and summary["violations"] == 0, summary
        return summary

    remote = RemoteForcing(server.endpoint, "cnn", timeout=5.0)  # generous: this test compares, not times
    r = run("remote", remote)
    remote.close()
    local = run("local", CNNForcing(DEFAULT_WEIGHTS))
    assert remote.timeouts == 0 and remote.crop == CROP  # the hello told it what to render
    assert r["pixel_error"] == local["pixel_error"]
    assert len(forcing["remote"]) == SHORT.n_ticks
    np.testing.assert_allclose(forcing["remote"], forcing["local"], rtol=0, atol=1e-12)
    # 60 camera frames; pipelined, the last one is still being rendered when the episode ends; before
    # them, the activation check's (the trash held from the first frame)
    assert server.counts["frames"] == 59 + activation.FRAMES and server.counts["errors"] == 0


def patient_client(endpoint):
    """A RemoteForcing for tests of who is served, not how fast: a hello builds the server's policy
    afresh (~0.5 s on a loaded machine), a new policy's first inference takes a while too."""
    return RemoteForcing(endpoint, "cnn", timeout=5.0, connect_timeout=10.0)


class Intruder:
    """A second perception client of this user: a REQ socket of its own, sending what it is given."""

    def __init__(self, endpoint):
        self.socket = zmq.Context.instance().socket(zmq.REQ)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.connect(endpoint)
        self.replies = []

    def send(self, *frames):
        self.socket.send_multipart(frames)
        assert self.socket.poll(5000), "the server did not answer"
        self.replies.append(self.socket.recv_multipart())
        return self.replies[-1]

    def close(self):
        self.socket.close()


def test_an_intruder_is_refused_and_the_run_goes_on_unchanged(stack, server):
    """Two clients push frames of the trash elsewhere during a remote run, one of them with the
    secret: every request is refused, logged, and the run's percepts are the undisturbed run's."""
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.9, 0.1))
    decoy = encode_frame(world.render(crop=CROP))
    start = stack.layout.region_point(0.4, 0.6)

    def run(intruders):
        def intrude(obs, F):
            tick = round(obs.t / SHORT.control_dt)
            if intruders and tick == 100:  # the same user's process, with the secret, says hello mid-run
                nonce = b"1" * 32
                intruders[1].send(b"hello", b"cnn", nonce, proof(read_secret(server.endpoint), b"controller", nonce))
            if intruders and tick % 10 == 0:  # 20 ms: faster than the 30 Hz camera
                intruders[tick // 10 % 2].send(b"frame", *decoy)

        remote = patient_client(server.endpoint)
        summary = run_episode(stack.world("marker"), stack.ik, stack.gate(), remote, SHORT, stack.q_home, start,
                              on_tick=intrude)
        remote.close()
        assert summary["stop_reason"] is None and summary["violations"] == 0, summary
        return summary

    alone = run([])
    frames_alone = server.counts["frames"]
    intruders = [Intruder(server.endpoint), Intruder(server.endpoint)]
    disturbed = run(intruders)
    for intruder in intruders:
        intruder.close()
    print(f"\npixel error of a {SHORT.duration:g} s remote cnn run: alone {alone['pixel_error']}, "
          f"with two intruders {disturbed['pixel_error']}")
    replies = intruders[0].replies + intruders[1].replies
    assert len(replies) == server.counts["refused"] == SHORT.n_ticks // 10 + 1
    assert all(reply[0] == b"error" and reply[1].startswith(b"refused: ") for reply in replies), replies
    assert intruders[1].replies[5][1].startswith(b"refused: busy: serving another controller"), intruders[1].replies
    assert disturbed["pixel_error"] == alone["pixel_error"]
    assert server.counts["frames"] == 2 * frames_alone and server.counts["errors"] == 0
    refusals = [line for line in server.log if line.startswith("refused client")]
    assert len(refusals) == len(replies), server.log  # two clients taking turns: a line each time
    assert "not this session's controller" in refusals[0], refusals[0]


def test_a_client_without_the_secret_gets_no_percept(stack, server):
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    frame = encode_frame(world.render(crop=CROP))
    stranger = Intruder(server.endpoint)

    def all_refused():
        assert stranger.send(b"frame", *frame) == [b"error", b"refused: not this session's controller "
                                                             b"(a hello with the secret comes first)"]
        assert stranger.send(b"forcing", bytes(16))[1].startswith(b"refused: not this session's controller")
        for hello in ([b"hello", b"cnn"], [b"hello", b"cnn", b"0" * 32, b"0" * 64], [b"hello", b"cnn", b"", b""],
                      [b"hello", b"cnn", read_secret(server.endpoint)]):  # the secret itself is no proof
            assert stranger.send(*hello) == [b"error", b"refused: wrong or missing secret"]

    all_refused()  # no session yet
    owner = patient_client(server.endpoint)
    all_refused()  # another's session
    assert owner.perceive(world.render(crop=CROP)) is not None  # the owner is served throughout
    owner.close()
    stranger.close()
    assert server.counts["refused"] == 12 and server.counts["frames"] == 1 and server.counts["forcing"] == 0
    assert "refused client" in server.log[0] and "(1 refused so far)" in server.log[0], server.log


def test_the_secret_file_is_private_and_removed_at_stop(tmp_path):
    srv = ThreadedServer(f"ipc://{tmp_path}/perception")
    path = secret_path(srv.endpoint)
    assert path.parent == tmp_path / "lwr-perception" and path.is_file()
    for p, mode in ((path.parent, 0o700), (path, 0o600)):
        info = p.lstat()
        assert (info.st_mode & 0o777, info.st_uid) == (mode, os.getuid()), (p, oct(info.st_mode))
    assert read_secret(srv.endpoint) == path.read_bytes() and len(path.read_bytes()) == 64
    srv.silence()
    srv.close()
    assert not path.exists()


def test_a_bad_secret_file_is_one_line(tmp_path, capsys):
    endpoint = f"ipc://{tmp_path}/perception"
    path = secret_path(endpoint)
    with pytest.raises(RemotePerceptionError, match=r"no perception server runs at .* \(.*\.secret is missing\); "
                                                    r"start one with 'lwr perception-server --endpoint"):
        read_secret(endpoint)
    write_secret(path)
    path.chmod(0o644)
    with pytest.raises(ValueError, match=r"\.secret must be a file of this user with mode 0600, not -rw-r--r--"):
        read_secret(endpoint)
    path.chmod(0o600)
    path.parent.chmod(0o755)
    with pytest.raises(ValueError, match=r"folder .*lwr-perception must be a directory of this user with mode 0700"):
        read_secret(endpoint)
    path.parent.chmod(0o700)
    other = tmp_path / "elsewhere"
    path.rename(other)
    path.symlink_to(other)
    with pytest.raises(ValueError, match=r"\.secret: cannot read it \(it is a symbolic link\)"):
        read_secret(endpoint)
    path.unlink()
    path.write_bytes(b"short")
    path.chmod(0o600)
    with pytest.raises(ValueError, match=r"\.secret: 5 bytes, not the 64 a server writes"):
        read_secret(endpoint)
    path.chmod(0o640)
    out = tmp_path / "run"
    assert main(["run", "--remote-perception", endpoint, "--no-video", "--duration", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("lwr run: error: perception secret ") and err.count("\n") == 1, err
    assert not out.exists()


def test_a_silent_owner_is_taken_over_and_a_bye_frees_the_session_at_once(stack, server_quick_takeover):
    server = server_quick_takeover
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    image = world.render(crop=CROP)
    first = patient_client(server.endpoint)
    with pytest.raises(RemotePerceptionError, match=r"refused: busy: serving another controller \(its last "
                                                    r"request 0\.\d s ago\)"):
        patient_client(server.endpoint)
    first.close()  # its bye
    second = patient_client(server.endpoint)  # at once
    assert second.perceive(image) is not None
    time.sleep(server.takeover_after + 0.1)  # the second falls silent
    third = patient_client(server.endpoint)
    with pytest.raises(RemotePerceptionError, match="refused: not this session's controller"):
        second.perceive(image)
    assert third.perceive(image) is not None
    second.close()
    third.close()
    assert server.counts["episodes"] == 3 and server.counts["refused"] == 3  # busy, a frame, a bye


class SlowFirstFrame(CNNForcing):
    """The shipped cnn, taking 0.6 s longer over an episode's first frame."""

    def __init__(self):
        super().__init__(DEFAULT_WEIGHTS)
        self.delay = 0.6

    def perceive(self, image):
        time.sleep(self.delay)
        self.delay = 0.0
        return super().perceive(image)


def test_a_reconnected_client_stays_the_owner_and_never_takes_a_late_reply(stack, tmp_path):
    world = stack.world("marker")
    images = []
    for where in ((0.2, 0.2), (0.8, 0.8)):
        world.reset(stack.q_home, stack.layout.region_point(*where))
        images.append(world.render(crop=CROP))
    server = ThreadedServer(f"ipc://{tmp_path}/perception", SlowFirstFrame)
    remote = patient_client(server.endpoint)
    remote.timeout = 0.2
    assert remote.perceive(images[0]) is None and remote.timeouts == 1  # its reply comes 0.4 s late
    remote.timeout = 5.0
    percept = remote.perceive(images[1])  # a new socket, the same routing id
    remote.close()
    server.silence()
    server.close()
    local = CNNForcing(DEFAULT_WEIGHTS)  # the server's policy has seen both frames
    local.perceive(images[0])
    expected = local.perceive(images[1])
    np.testing.assert_array_equal(percept.position, expected.position)
    assert percept.confidence == expected.confidence  # the first frame's differs (its position may be held)
    assert remote.timeouts == 1 and server.counts["refused"] == 0 and server.counts["frames"] == 2


def test_a_silent_server_costs_one_timeout_per_frame_then_the_held_terms_run_out(stack, server):
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    image = world.render(crop=CROP)
    remote = RemoteForcing(server.endpoint, "cnn", timeout=0.05, max_hold=0.2)
    assert remote.perceive(image) is not None
    F = remote.forcing(Observation(0.0, 1.0, image, np.zeros(2))).copy()
    server.silence()
    assert remote.perceive(image) is None and remote.timeouts == 1  # a new frame, unanswered
    for k in range(1, 50):  # ticks until the next frame: no request, the last terms held
        assert np.array_equal(remote.forcing(Observation(0.002 * k, 0.99, image, np.zeros(2))), F)
    assert remote.timeouts == 1
    assert remote.perceive(image) is None and remote.timeouts == 2
    with pytest.raises(RemotePerceptionError, match="no forcing terms .* for 0.2"):
        remote.forcing(Observation(0.21, 0.9, image, np.zeros(2)))
    remote.close()


def test_a_server_side_error_comes_back_as_an_error(stack, server):
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    image = world.render(crop=CROP)
    remote = RemoteForcing(server.endpoint, "cnn")
    with pytest.raises(RemotePerceptionError, match=r"bad frame: shape \[288, 288\] .* expected an HxWx3 uint8"):
        remote.perceive(image[:, :, 0])
    assert remote.perceive(image) is not None  # the server lives on
    remote.close()


def test_no_server_fails_at_start_up_naming_the_endpoint_and_the_command(tmp_path, capsys):
    endpoint = f"ipc://{tmp_path}/nobody"
    with pytest.raises(RemotePerceptionError, match=r"no perception server runs at .*nobody for this user \(.* is "
                                                    r"missing\); start one with 'lwr perception-server --endpoint"):
        RemoteForcing(endpoint, "cnn")
    out = tmp_path / "run"
    assert main(["run", "--remote-perception", endpoint, "--no-video", "--duration", "1", "--out", str(out)]) == 2
    assert "lwr perception-server --endpoint" in capsys.readouterr().err
    assert not out.exists()
    write_secret(secret_path(endpoint))  # left by a server that was killed
    t0 = time.perf_counter()
    with pytest.raises(RemotePerceptionError, match="no perception server answered at .*nobody within 1 s; "
                                                    "start one with 'lwr perception-server --endpoint"):
        RemoteForcing(endpoint, "cnn")
    assert time.perf_counter() - t0 < 3.0


def test_the_server_hosting_another_policy_is_named(server):
    with pytest.raises(RemotePerceptionError, match="hosts the 'cnn' policy, not 'teacher'"):
        RemoteForcing(server.endpoint, "teacher")


def test_killing_the_server_mid_motion_ends_in_a_controlled_stop(tmp_path):
    """`lwr perception-server` in its own process, killed at t = 1 s: the client, holding the last
    forcing terms 0.2 s, stops the arm (the DMP's clock slowing meanwhile)."""
    endpoint = f"ipc://{tmp_path}/perception"
    proc = subprocess.Popen([sys.executable, "-m", "lwr_control.cli", "perception-server", "--endpoint", endpoint],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")})
    try:
        line = proc.stdout.readline()
        assert f"listening on {endpoint}" in line, line
        stack = Stack(SHORT, remote=endpoint)
        killed = []

        def kill_at_one_second(obs, F):
            if obs.t >= 1.0 and not killed:
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                killed.append(time.perf_counter())

        summary = stack.run("cnn", "marker", stack.layout.region_point(0.4, 0.6), on_tick=kill_at_one_second)
        after_kill = time.perf_counter() - killed[0]
        stack.close()
    finally:
        proc.kill()
        proc.wait()
    assert summary["policy"] == "cnn (remote)" and summary["violations"] == 0, summary
    assert summary["stop_reason"].startswith("cnn (remote) policy failed: no forcing terms from the perception "
                                             "server"), summary["stop_reason"]
    assert 1.0 < summary["stop"]["t_request_s"] <= 1.0 + SHORT.perception_timeout + 0.04, summary["stop"]
    # about one 0.1 s timeout per camera frame until the watchdog trips (6-7 frames), then the brake
    assert after_kill < 5.0, after_kill


def test_the_server_stops_cleanly_on_sigterm_and_removes_its_secret(tmp_path):
    endpoint = f"ipc://{tmp_path}/perception"
    proc = subprocess.Popen([sys.executable, "-m", "lwr_control.cli", "perception-server", "--endpoint", endpoint],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = proc.stdout.readline()
        assert f"listening on {endpoint}; secret in {secret_path(endpoint)};" in line, line
        assert secret_path(endpoint).stat().st_mode & 0o777 == 0o600
        RemoteForcing(endpoint, "cnn").close()  # one episode's hello and bye
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=10)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 0, out
    assert "stopped (SIGTERM): 1 episodes, 0 frames, 0 forcing requests, 0 errors, 0 refused" in out, out
    assert not secret_path(endpoint).exists()


def test_a_server_planted_on_a_stale_secret_is_refused_and_learns_nothing(tmp_path):
    """The real server died and left its secret file; another process answers on the endpoint."""
    endpoint = f"ipc://{tmp_path}/perception"
    secret = write_secret(secret_path(endpoint))
    planted = zmq.Context.instance().socket(zmq.ROUTER)
    planted.setsockopt(zmq.LINGER, 0)
    planted.bind(endpoint)
    seen = []

    def answer_like_a_server():
        if planted.poll(5000):
            message = planted.recv_multipart()
            envelope = message[:message.index(b"") + 1]  # routing id, request id, delimiter
            seen.extend(message[len(envelope):])
            planted.send_multipart([*envelope, b"ok", b'{"policy": "cnn"}', b"0" * 64])

    thread = threading.Thread(target=answer_like_a_server)
    thread.start()
    try:
        with pytest.raises(RemotePerceptionError, match="does not hold the secret"):
            RemoteForcing(endpoint, "cnn", connect_timeout=5.0)
    finally:
        thread.join()
        planted.close()
    assert seen[0] == b"hello" and secret not in seen  # the hello proved the secret without sending it


class Fixed:
    """A hosted policy whose answers are known: a percept and forcing terms that never change."""
    uses_camera, name, crop = True, "cnn", None

    def perceive(self, image):
        return Percept(np.array([0.5, -0.25]), 0.99)

    def forcing(self, obs):
        return np.array([0.1, 0.2, 0.3])


def test_a_process_that_takes_the_dead_servers_place_moves_nothing(tmp_path):
    """The server dies after the hello; a process without the secret binds its endpoint (the client's
    REQ socket reconnects to it) and answers with percepts and forcing terms of its own: refused."""
    endpoint = f"tcp://127.0.0.1:{free_port()}"
    server = PerceptionServer(endpoint, Fixed)
    done = threading.Event()
    thread = threading.Thread(target=server.serve, args=(done.is_set,), daemon=True)
    thread.start()
    client = RemoteForcing(endpoint, "cnn", timeout=2.0)
    obs = Observation(0.0, 1.0, None, np.zeros(2))
    assert np.array_equal(client.forcing(obs), [0.1, 0.2, 0.3])
    assert np.array_equal(client.perceive(np.zeros((4, 4, 3), np.uint8)).position, [0.5, -0.25])
    done.set()
    thread.join()
    server._socket.close()   # killed: its secret file stays behind
    rogue = zmq.Context.instance().socket(zmq.ROUTER)
    rogue.setsockopt(zmq.LINGER, 0)
    for _ in range(100):   # the closed socket lets go of the port in ZeroMQ's own thread, soon after
        try:
            rogue.bind(endpoint)
            break
        except zmq.ZMQError:
            time.sleep(0.02)

    def answer():
        for _ in range(2):
            if not rogue.poll(5000):
                return
            message = rogue.recv_multipart()
            split = message.index(b"", 1) + 1
            made_up = ([b"forcing", np.array([50.0, -50.0, 3.0], "<f8").tobytes()] if message[split] == b"forcing"
                       else [b"percept", struct.pack("<3d", 0.9, 0.9, 0.99)])
            rogue.send_multipart(message[:split] + made_up + [b"0" * 32])

    answering = threading.Thread(target=answer, daemon=True)
    answering.start()
    with pytest.raises(RemotePerceptionError, match="without this session's tag"):
        client.forcing(Observation(0.002, 0.99, None, np.zeros(2)))
    with pytest.raises(RemotePerceptionError, match="without this session's tag"):
        client.perceive(np.zeros((4, 4, 3), np.uint8))
    answering.join()
    # an error reply needs no tag (it only stops the arm), but its text cannot forge lines of the log
    forged = threading.Thread(target=_answer_once, daemon=True,
                              args=(rogue, [b"error", b"x\nsafety gate: reset\x1b[2J" + b"y" * 5000]))
    forged.start()
    with pytest.raises(RemotePerceptionError) as info:
        client.forcing(Observation(0.004, 0.98, None, np.zeros(2)))
    forged.join()
    text = str(info.value)
    assert "x?safety gate: reset?[2Jyyy" in text and "\n" not in text and "\x1b" not in text and len(text) < 500
    rogue.close()
    client._drop()
    server.close()


def _answer_once(router, reply: list[bytes]) -> None:
    """Answer the next request on a ROUTER socket with `reply`."""
    if router.poll(5000):
        message = router.recv_multipart()
        router.send_multipart(message[:message.index(b"", 1) + 1] + reply)


def test_a_replayed_or_untagged_request_of_the_owner_is_refused(tmp_path):
    server = PerceptionServer(f"ipc://{tmp_path}/perception", Fixed)
    nonce = b"2" * 32
    owner = b"owner-id"
    secret = read_secret(server.endpoint)
    ok, body, server_proof = server.handle(owner, [b"hello", b"cnn", nonce, proof(secret, b"controller", nonce)])
    # the server's proof covers what its hello reply states: a relay that changed the crop is found out
    assert ok == b"ok" and server_proof == proof(secret, b"server", nonce + b":" + body)
    assert server_proof != proof(secret, b"server", nonce + b":" + body.replace(b'"crop"', b'"crop" '))
    key = session_key(secret, nonce)
    clock = [b"forcing", struct.pack("<2d", 0.0, 1.0)]

    def signed(number):
        n = struct.pack(">Q", number)
        return clock + [n, tag(key, b"request", n, clock)]

    reply = server.handle(owner, signed(1))
    assert reply[0] == b"forcing" and reply[-1] == tag(key, b"reply", struct.pack(">Q", 1), reply[:-1])
    for request in (signed(1), clock, clock + [struct.pack(">Q", 2), b"0" * 32]):   # a replay, no tag, a wrong one
        assert server.handle(owner, request) == [b"error", b"refused: a request without this session's tag, "
                                                           b"or out of order"]
    assert server.handle(owner, signed(5))[0] == b"forcing"   # numbers may skip (a request lost to a timeout)
    assert server.counts["refused"] == 3 and server.counts["forcing"] == 2
    server.close()


def test_a_second_server_on_the_same_endpoint_is_refused_and_the_first_keeps_its_secret(tmp_path):
    endpoint = f"ipc://{tmp_path}/perception"
    first = PerceptionServer(endpoint, Fixed)
    secret = read_secret(endpoint)
    for spelling in (endpoint, f"ipc://{tmp_path}/./perception", f"ipc://{tmp_path}/../{tmp_path.name}/perception"):
        with pytest.raises(ValueError, match="another perception server of this user serves this endpoint"):
            PerceptionServer(spelling, Fixed)
    assert read_secret(endpoint) == secret
    first.close()
    assert not secret_path(endpoint).exists()
    PerceptionServer(endpoint, Fixed).close()   # free again once the first has stopped


def test_a_server_never_replaces_a_file_at_its_ipc_path(tmp_path):
    (tmp_path / "keep.txt").write_text("important data")
    with pytest.raises(ValueError, match=r"keep.txt exists and is no socket \(binding would replace it\)"):
        PerceptionServer(f"ipc://{tmp_path}/keep.txt", Fixed)
    assert (tmp_path / "keep.txt").read_text() == "important data"


def test_a_percept_out_of_range_is_refused(tmp_path):
    class Wild(Fixed):
        def perceive(self, image):
            return Percept(np.array([0.5, -0.25]), 42.0)

    server = ThreadedServer(f"ipc://{tmp_path}/perception", Wild)
    client = RemoteForcing(server.endpoint, "cnn", timeout=2.0)
    with pytest.raises(RemotePerceptionError, match=r"a percept out of range .* = \(0.5, -0.25, 42.0\)"):
        client.perceive(np.zeros((4, 4, 3), np.uint8))
    client.close()
    server.silence()
    server.close()


def test_a_server_with_other_filter_settings_than_the_controller_is_named_at_start(tmp_path):
    (tmp_path / "strict.toml").write_text("[filter]\nmax_jump_px = 3.0\n")
    strict = SweepConfig.from_toml(tmp_path / "strict.toml")
    server = ThreadedServer(f"ipc://{tmp_path}/perception", Fixed, settings=hosted_settings(strict))
    with pytest.raises(RemotePerceptionError, match=r"runs other settings than this controller: "
                                                    r"filter.max_jump_px 3.0, not 5.0 \(start it with this --config\)"):
        RemoteForcing(server.endpoint, "cnn", timeout=2.0, settings=hosted_settings(SweepConfig()))
    RemoteForcing(server.endpoint, "cnn", timeout=2.0, settings=hosted_settings(strict)).close()   # the same: served
    assert server.counts["episodes"] == 2
    server.silence()
    server.close()
