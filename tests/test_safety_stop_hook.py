"""The stop hook over a real Unix domain socket in a temporary directory."""

import os
import socket
import stat
import threading
import time

import numpy as np
import pytest

from safety import STOPPING, SafetyGate, StopServer, lwr4plus_limits, press_stop
from safety.stop_hook import main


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


def test_an_unsafe_directory_is_refused(tmp_path):
    open_dir = tmp_path / "open"
    open_dir.mkdir()
    open_dir.chmod(0o755)
    with pytest.raises(RuntimeError, match="0700"):
        StopServer(on_stop=print, path=open_dir / "stop.sock").start()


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
