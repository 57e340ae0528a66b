"""Perception in its own process: `lwr perception-server` and the `RemoteForcing` client."""
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from lwr_control.cli import main
from lwr_control.config import EpisodeConfig
from lwr_control.episode import DEFAULT_WEIGHTS, Stack
from lwr_control.episode import run_episode
from lwr_control.policies import Observation
from lwr_control.remote_perception import PerceptionServer, RemoteForcing, RemotePerceptionError, check_endpoint
from lwr_control.vision_policy import CNNForcing

SHORT = EpisodeConfig(duration=2.0, video=False)


@pytest.fixture(scope="module")
def stack():
    s = Stack(SHORT)
    yield s
    s.close()


class ThreadedServer(PerceptionServer):
    """A perception server hosting the shipped cnn, answering from a thread of this process."""

    def __init__(self, endpoint):
        super().__init__(endpoint, lambda: CNNForcing(DEFAULT_WEIGHTS))
        self._done = threading.Event()
        self._thread = threading.Thread(target=self.serve, args=(self._done.is_set,), daemon=True)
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


def test_endpoints_stay_on_this_machine():
    assert check_endpoint("tcp://localhost:5557") == "tcp://127.0.0.1:5557"
    assert check_endpoint("ipc:///tmp/lwr-perception") == "ipc:///tmp/lwr-perception"
    for bad in ("tcp://10.0.0.1:5557", "tcp://*:5557", "tcp://example:5557", "tcp://127.0.0.1", "udp://127.0.0.1:1"):
        with pytest.raises(ValueError, match="perception endpoint"):
            check_endpoint(bad)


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
    assert remote.timeouts == 0
    assert r["pixel_error"] == local["pixel_error"]
    assert len(forcing["remote"]) == SHORT.n_ticks
    np.testing.assert_allclose(forcing["remote"], forcing["local"], rtol=0, atol=1e-12)
    # 60 camera frames; pipelined, the last one is still being rendered when the episode ends
    assert server.counts["frames"] == 59 and server.counts["errors"] == 0


def test_a_silent_server_costs_one_timeout_per_frame_then_the_held_terms_run_out(stack, server):
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    image = world.render()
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
    image = world.render()
    remote = RemoteForcing(server.endpoint, "cnn")
    with pytest.raises(RemotePerceptionError, match=r"bad frame: shape \[480, 640\] .* expected an HxWx3 uint8"):
        remote.perceive(image[:, :, 0])
    assert remote.perceive(image) is not None  # the server lives on
    remote.close()


def test_no_server_fails_at_start_up_naming_the_endpoint_and_the_command(tmp_path, capsys):
    endpoint = f"ipc://{tmp_path}/nobody"
    t0 = time.perf_counter()
    with pytest.raises(RemotePerceptionError, match="no perception server answered at .*nobody within 1 s; "
                                                    "start one with 'lwr perception-server --endpoint"):
        RemoteForcing(endpoint, "cnn")
    assert time.perf_counter() - t0 < 3.0
    out = tmp_path / "run"
    assert main(["run", "--remote-perception", endpoint, "--no-video", "--duration", "1", "--out", str(out)]) == 2
    assert "lwr perception-server --endpoint" in capsys.readouterr().err
    assert not out.exists()


def test_the_server_hosting_another_policy_is_named(server):
    with pytest.raises(RemotePerceptionError, match="hosts the 'cnn' policy, not 'teacher'"):
        RemoteForcing(server.endpoint, "teacher")


def test_killing_the_server_mid_motion_ends_in_a_controlled_stop(tmp_path):
    """`lwr perception-server` in its own process, killed at t = 1 s: the watchdog stops the arm."""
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
    assert summary["stop_reason"].startswith("watchdog: perception is"), summary["stop_reason"]
    assert 1.0 < summary["stop"]["t_request_s"] <= 1.0 + SHORT.perception_timeout + 0.04, summary["stop"]
    # about one 0.1 s timeout per camera frame until the watchdog trips (6-7 frames), then the brake
    assert after_kill < 5.0, after_kill


def test_the_server_stops_cleanly_on_sigterm(tmp_path):
    endpoint = f"ipc://{tmp_path}/perception"
    proc = subprocess.Popen([sys.executable, "-m", "lwr_control.cli", "perception-server", "--endpoint", endpoint],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert f"listening on {endpoint}" in proc.stdout.readline()
        RemoteForcing(endpoint, "cnn").close()  # one episode's hello
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=10)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == 0, out
    assert "stopped (SIGTERM): 1 episodes, 0 frames, 0 forcing requests, 0 errors" in out, out
