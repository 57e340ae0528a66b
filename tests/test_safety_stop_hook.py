"""The stop hook over a real Unix domain socket in a temporary directory."""

import contextlib
import json
import os
import socket
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from safety import STOPPING, SafetyGate, StopServer, lwr4plus_limits, press_stop
from safety import stop_hook
from safety.stop_hook import CLIENT_DEADLINE, MAX_CLIENTS, StopHookUnsafe, main


@pytest.fixture
def sock_path(tmp_path):
    directory = tmp_path / "hook"
    return directory / "stop.sock"


def test_press_reaches_a_running_controller(sock_path):
    received = []
    with StopServer(on_stop=received.append, path=sock_path):
        assert stat.S_IMODE(os.stat(sock_path).st_mode) == 0o600
        assert stat.S_IMODE(os.stat(sock_path.parent).st_mode) == 0o700
        assert press_stop("operator at the table", path=sock_path) is True
        assert press_stop("second\nline", path=sock_path) is True
    assert received == ["operator at the table", "second line"]
    assert not sock_path.exists(), "the socket is removed on close"


def test_no_controller_answers_false_quickly(sock_path, tmp_path):
    start = time.monotonic()
    assert press_stop("nobody", path=sock_path) is False
    assert press_stop("nobody", path=tmp_path / "missing" / "stop.sock") is False
    assert time.monotonic() - start < 0.5


def test_a_stale_socket_is_replaced_and_a_live_one_is_not(sock_path):
    sock_path.parent.mkdir(mode=0o700)
    stale = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    stale.bind(str(sock_path))
    stale.close()  # a crashed controller leaves its socket file behind
    assert press_stop("stale", path=sock_path) is False
    with StopServer(on_stop=lambda reason: None, path=sock_path):
        with pytest.raises(ValueError, match="another controller"):
            StopServer(on_stop=lambda reason: None, path=sock_path).start()
        assert press_stop("live", path=sock_path) is True


def test_a_failing_on_stop_is_not_acknowledged(sock_path):
    def broken(reason):
        raise RuntimeError("controller is gone")

    with StopServer(on_stop=broken, path=sock_path):
        assert press_stop("x", path=sock_path) is False




def test_the_button_stops_a_running_gate(sock_path):
    limits = lwr4plus_limits()
    q0 = np.zeros(7)
    gate = SafetyGate(limits, 0.002, q0, max_target_step=None)
    done = threading.Event()
    statuses = []

    def loop():
        while not done.is_set():
            statuses.append(gate.step(q0 + 1.0).status)
            time.sleep(0.0005)

    with StopServer(on_stop=gate.stop, path=sock_path):
        worker = threading.Thread(target=loop)
        worker.start()
        time.sleep(0.05)
        assert main(["pressed from a shell", "--path", str(sock_path)]) == 0
        deadline = time.monotonic() + 5.0
        while not gate.standstill and time.monotonic() < deadline:
            time.sleep(0.01)
        done.set()
        worker.join()
    assert gate.standstill and STOPPING in statuses
    assert gate.last_stop.reason == "pressed from a shell"
    assert main(["again", "--path", str(sock_path)]) == 1


class Tricklers:
    """n clients of path that send one byte every period s, never a whole line, and reconnect when dropped."""

    def __init__(self, path, n, period=0.02):
        self.path, self.period = path, period
        self.clients = [self._connect() for _ in range(n)]
        self.reconnects = 0
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._trickle)

    def _connect(self):
        client = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        client.settimeout(0.5)
        try:
            client.connect(str(self.path))
        except OSError:
            pass  # the server is gone: the next send fails and tries again
        return client

    def _trickle(self):
        while not self._done.wait(self.period):
            for i, client in enumerate(self.clients):
                try:
                    client.send(b"S")
                except OSError:
                    client.close()
                    self.clients[i] = self._connect()
                    self.reconnects += 1

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._done.set()
        self._thread.join()
        for client in self.clients:
            client.close()


def timed_press(path, what):
    start = time.perf_counter()
    assert press_stop(what, path=path) is True
    latency = time.perf_counter() - start
    print(f"stop press acknowledged in {latency * 1e3:.2f} ms with {what} connected")
    return latency


@pytest.mark.parametrize("n", [10, 64])
def test_a_press_is_acknowledged_at_once_with_slow_clients_connected(sock_path, n):
    received = []
    with StopServer(on_stop=received.append, path=sock_path), Tricklers(sock_path, n, period=0.05):
        time.sleep(0.2)  # every slow client is accepted and has sent some bytes
        assert timed_press(sock_path, f"{n} slow clients") < 0.1
    assert received == [f"{n} slow clients"]


def test_a_press_is_acknowledged_at_once_with_64_idle_clients_connected(sock_path):
    received = []
    with StopServer(on_stop=received.append, path=sock_path):
        idle = [socket.socket(socket.AF_UNIX) for _ in range(64)]
        for client in idle:
            client.connect(str(sock_path))
        time.sleep(0.1)
        assert timed_press(sock_path, "64 idle clients") < 0.1
        for client in idle:
            client.close()
    assert received == ["64 idle clients"]


def test_idle_and_trickling_clients_are_dropped_at_their_deadline(sock_path):
    with StopServer(on_stop=print, path=sock_path), socket.socket(socket.AF_UNIX) as idle:
        idle.connect(str(sock_path))
        start = time.monotonic()
        with Tricklers(sock_path, 1, period=0.02) as trickler:
            idle.settimeout(CLIENT_DEADLINE + 1.0)
            assert idle.recv(16) == b"", "dropped unanswered"
            idle_dropped = time.monotonic() - start
            while trickler.reconnects == 0 and time.monotonic() - start < CLIENT_DEADLINE + 1.0:
                time.sleep(0.01)
            trickler_dropped = time.monotonic() - start
    assert CLIENT_DEADLINE - 0.05 < idle_dropped < CLIENT_DEADLINE + 0.5
    assert CLIENT_DEADLINE - 0.05 < trickler_dropped < CLIENT_DEADLINE + 0.5, "trickling does not extend the deadline"


def test_a_full_table_drops_its_oldest_client_for_a_press(sock_path):
    with StopServer(on_stop=lambda reason: None, path=sock_path):
        idle = [socket.socket(socket.AF_UNIX) for _ in range(MAX_CLIENTS)]
        for client in idle:
            client.connect(str(sock_path))
        time.sleep(0.1)
        assert timed_press(sock_path, f"{MAX_CLIENTS} idle clients") < 0.1
        idle[0].settimeout(0.1)
        assert idle[0].recv(16) == b"", "the oldest made room"
        for client in idle:
            client.close()


def assert_refused(path, match, capsys):
    with pytest.raises(StopHookUnsafe, match=match) as refusal:
        press_stop("planted", path=path)
    assert "\n" not in str(refusal.value)
    with pytest.raises(StopHookUnsafe, match=match):
        StopServer(on_stop=print, path=path).start()
    assert main(["planted", "--path", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("python -m safety: error: stop hook:") and err.count("\n") == 1


def test_an_open_folder_is_refused(tmp_path, capsys):
    open_dir = tmp_path / "open"
    open_dir.mkdir()
    open_dir.chmod(0o755)
    assert_refused(open_dir / "stop.sock", "mode 0700", capsys)


def test_a_folder_of_another_user_is_refused(sock_path, capsys, monkeypatch):
    sock_path.parent.mkdir(mode=0o700)
    uid = os.getuid()
    monkeypatch.setattr(os, "getuid", lambda: uid + 1)
    assert_refused(sock_path, f"belong to this user \\(uid {uid + 1}\\)", capsys)


def test_a_socket_of_another_user_is_refused(sock_path, monkeypatch):
    with StopServer(on_stop=print, path=sock_path):
        uid = os.getuid()
        monkeypatch.setattr(os, "getuid", lambda: uid + 1)
        with pytest.raises(StopHookUnsafe, match=f"belongs to uid {uid},"):
            stop_hook._check_socket(sock_path)


def test_a_symlinked_folder_or_socket_is_refused(tmp_path, capsys):
    received = []
    real = tmp_path / "real" / "stop.sock"
    with StopServer(on_stop=received.append, path=real):
        (tmp_path / "linked").symlink_to(real.parent)
        assert_refused(tmp_path / "linked" / "stop.sock", "is a symlink", capsys)
        planted = tmp_path / "planted"
        planted.mkdir(mode=0o700)
        (planted / "stop.sock").symlink_to(real)
        assert_refused(planted / "stop.sock", "is a symlink", capsys)
        assert press_stop("direct", path=real) is True
    assert received == ["direct"], "no refused press reached the controller"


def test_a_listener_of_another_user_is_refused_and_refuses(sock_path, capsys, monkeypatch):
    received = []
    with StopServer(on_stop=received.append, path=sock_path):
        monkeypatch.setattr(stop_hook, "_peer_uid", lambda connection: os.getuid() + 1)
        assert_refused(sock_path, f"runs as uid {os.getuid() + 1}, not this user's", capsys)
        with socket.socket(socket.AF_UNIX) as client:  # the server sees the same foreign uid in its client
            client.settimeout(1.0)
            client.connect(str(sock_path))
            reply = b""
            with contextlib.suppress(ConnectionError):  # closed unread: a reset, or a plain end
                client.sendall(b"STOP foreign\n")
                reply = client.recv(16)
            assert reply == b""
    assert received == []


@pytest.mark.parametrize("argv, message", [
    (["--timeout", "-1"], "argument --timeout: must be a number of seconds in (0, 60]"),
    (["--timeout", "nan"], "argument --timeout: must be a number of seconds in (0, 60]"),
    (["--timeout", "soon"], "argument --timeout: invalid seconds value"),
])
def test_a_bad_timeout_is_one_line_and_exit_2_with_a_controller_listening(sock_path, argv, message, capsys):
    received = []
    with StopServer(on_stop=received.append, path=sock_path):
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--path", str(sock_path)])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.startswith(f"python -m safety: error: {message}") and err.count("\n") == 1
    with pytest.raises(ValueError, match="timeout must be a number of seconds"):
        press_stop("api", path=sock_path, timeout=float("inf"))
    assert received == []


def test_a_path_the_system_refuses_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["--path", str(tmp_path / ("x" * 300) / "stop.sock")]) == 2   # a name too long for the system
    err = capsys.readouterr().err
    assert err.startswith("python -m safety: error:") and "File name too long" in err and err.count("\n") == 1


def test_lwr_stop_refuses_a_planted_folder_in_one_line(tmp_path):
    (tmp_path / "lwr-safety").mkdir(mode=0o755)
    (tmp_path / "lwr-safety").chmod(0o755)
    r = subprocess.run([sys.executable, "-m", "lwr_control.cli", "stop"], capture_output=True, text=True,
                       timeout=60, env={**os.environ, "XDG_RUNTIME_DIR": str(tmp_path)})
    assert r.returncode == 2 and r.stderr.startswith("lwr stop: error: stop hook:") and r.stderr.count("\n") == 1


def test_one_lwr_stop_stops_a_run_with_10_slow_clients_on_its_socket(tmp_path):
    env = {**os.environ, "XDG_RUNTIME_DIR": str(tmp_path)}
    out = tmp_path / "run"
    run = subprocess.Popen([sys.executable, "-m", "lwr_control.cli", "run", "--policy", "teacher", "--realtime",
                            "--no-video", "--duration", "8", "--out", str(out), "--json"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 60.0
    while not (out / "log.csv.partial").exists():  # the episode runs: its gate takes the press
        assert time.monotonic() < deadline and run.poll() is None, "the run did not start"
        time.sleep(0.1)
    with Tricklers(tmp_path / "lwr-safety" / "stop.sock", 10):
        stop = subprocess.run([sys.executable, "-m", "lwr_control.cli", "stop", "--reason", "operator under load"],
                              capture_output=True, text=True, timeout=60, env=env)
    stdout, stderr = run.communicate(timeout=60)
    assert stop.returncode == 0 and "acknowledged" in stop.stdout, stop.stderr
    assert run.returncode == 0, stderr
    summary = json.loads(stdout)
    assert summary["stop_reason"] == "operator under load" and summary["sim_time_s"] < 7.0


def test_a_reason_that_is_not_valid_text_still_stops(sock_path):
    received = []
    with StopServer(on_stop=received.append, path=sock_path):
        assert press_stop("bad\udcffreason", path=sock_path) is True   # a shell's stray byte, as argv gives it
        assert press_stop("é" * 600, path=sock_path) is True           # cut inside a character
        assert press_stop("a\x1b[2Jb\x00c", path=sock_path) is True      # a terminal's escape, a NUL
    assert received[0] == "bad?reason" and set(received[1]) == {"é"}, received
    assert received[2] == "a?[2Jb?c"   # no control character reaches the log


def test_a_shell_with_another_runtime_dir_reaches_the_controller(tmp_path, monkeypatch):
    """The controller started without XDG_RUNTIME_DIR (its socket under <tmp>); `lwr stop` from a shell
    that has one still finds it."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    monkeypatch.delenv("XDG_RUNTIME_DIR", raising=False)
    received = []
    with StopServer(on_stop=received.append) as server:
        assert server.path.is_relative_to(tmp_path / "tmp")
        (tmp_path / "shell").mkdir()
        monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path / "shell"))
        assert stop_hook.default_stop_path() != server.path and server.path in stop_hook.stop_paths()
        assert press_stop("from another shell") is True
    assert received == ["from another shell"]


def test_a_place_this_user_may_not_search_does_not_keep_the_press_from_the_others(tmp_path, monkeypatch):
    """`su` keeps the first user's XDG_RUNTIME_DIR, whose folder the second may not search: looking
    there raises, and the controller's own place must still be tried."""
    blocked = tmp_path / "theirs" / "lwr-safety" / "stop.sock"
    real_exists = Path.exists

    def exists(self, *args, **kwargs):
        if self == blocked:
            raise PermissionError(13, "Permission denied", str(self))
        return real_exists(self, *args, **kwargs)

    received = []
    with StopServer(on_stop=received.append, path=tmp_path / "mine" / "stop.sock") as server:
        monkeypatch.setattr(stop_hook, "stop_paths", lambda: [tmp_path / "none" / "stop.sock", blocked, server.path])
        monkeypatch.setattr(stop_hook, "default_stop_path", lambda: tmp_path / "none" / "stop.sock")
        monkeypatch.setattr(Path, "exists", exists)
        assert press_stop("past a closed door") is True
    assert received == ["past a closed door"]
