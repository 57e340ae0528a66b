"""The virtual stop button, pressable from any process of the same user on this machine.

The controller runs a :class:`StopServer` on a Unix domain socket (no network
exposure; socket 0600 in a 0700 directory; peers of another user are refused
where the OS reports them). One connection per press: the client sends
``STOP <reason>\\n`` (UTF-8), the server calls ``on_stop(reason)`` and answers
``ACK\\n``, or ``ERR\\n`` if on_stop raised. From a shell::

    python -m safety "reason"      # exit status 0 if acknowledged
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import socket
import socketserver
import stat
import struct
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path

logger = logging.getLogger(__name__)

MAX_MESSAGE = 1024


def default_stop_path() -> Path:
    """$XDG_RUNTIME_DIR/lwr-safety/stop.sock, else <tmp>/lwr-safety-<uid>/stop.sock."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime and os.path.isdir(runtime) and os.access(runtime, os.W_OK):
        return Path(runtime) / "lwr-safety" / "stop.sock"
    return Path(tempfile.gettempdir()) / f"lwr-safety-{os.getuid()}" / "stop.sock"


class StopHookBusy(ValueError):
    """The stop button's socket belongs to another running controller."""


class _Handler(socketserver.StreamRequestHandler):
    timeout = 1.0

    def handle(self) -> None:
        if hasattr(socket, "SO_PEERCRED"):
            _, uid, _ = struct.unpack("3i", self.request.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, 12))
            if uid != os.getuid():
                logger.warning("stop hook: refused a peer of uid %d", uid)
                return
        line = self.rfile.readline(MAX_MESSAGE)
        if not line.startswith(b"STOP"):
            with contextlib.suppress(OSError):  # the peer did not wait for the answer
                self.wfile.write(b"ERR\n")
            return
        reason = line[4:].strip().decode("utf-8", "replace") or "stop hook"
        try:
            self.server.on_stop(reason)
        except Exception:
            logger.exception("stop hook: on_stop failed for %r", reason)
            self.wfile.write(b"ERR\n")
            return
        self.wfile.write(b"ACK\n")


class _Server(socketserver.UnixStreamServer):
    def __init__(self, path: str, on_stop: Callable[[str], object]):
        self.on_stop = on_stop
        super().__init__(path, _Handler)


class StopServer:
    """Serves stop presses on a background thread while the controller runs.

    ``with StopServer(on_stop=gate.stop): run_loop()``. Starting fails with
    RuntimeError if another live server holds the path; a socket left by a
    crashed one is replaced.
    """

    def __init__(self, on_stop: Callable[[str], object], path: str | os.PathLike | None = None):
        self.on_stop = on_stop
        self.path = Path(path) if path is not None else default_stop_path()
        self._server: _Server | None = None
        self._thread: threading.Thread | None = None

    def start(self) -> StopServer:
        directory = self.path.parent
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = directory.stat()
        if info.st_uid != os.getuid() or info.st_mode & 0o077:
            raise RuntimeError(f"stop hook: {directory} must belong to this user with mode 0700")
        if self.path.exists() or self.path.is_symlink():
            if not stat.S_ISSOCK(self.path.lstat().st_mode):
                raise RuntimeError(f"stop hook: {self.path} exists and is not a socket")
            if _listening(self.path):
                raise StopHookBusy(f"stop hook: another controller is listening on {self.path} (another 'lwr run' "
                                   "on this machine? 'lwr stop' presses its button)")
            self.path.unlink()
        self._server = _Server(str(self.path), self.on_stop)
        os.chmod(self.path, 0o600)
        self._thread = threading.Thread(
            target=self._server.serve_forever, kwargs={"poll_interval": 0.05}, name="stop-hook", daemon=True
        )
        self._thread.start()
        logger.info("stop hook: listening on %s", self.path)
        return self

    def close(self) -> None:
        if self._server is None:
            return
        self._server.shutdown()
        self._server.server_close()
        self._thread.join()
        self._server = None
        self.path.unlink(missing_ok=True)
        logger.info("stop hook: closed %s", self.path)

    def __enter__(self) -> StopServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()


def _listening(path: Path) -> bool:
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as probe:
        probe.settimeout(0.5)
        try:
            probe.connect(str(path))
        except OSError:
            return False
    return True


def press_stop(reason: str = "stop button", path: str | os.PathLike | None = None, timeout: float = 1.0) -> bool:
    """Press the stop button of the controller listening on path.

    Returns True once that controller acknowledged it; False, without raising,
    when none is listening or none answered within timeout seconds.
    """
    path = Path(path) if path is not None else default_stop_path()
    message = b"STOP " + " ".join(str(reason).split()).encode("utf-8")[: MAX_MESSAGE - 8] + b"\n"
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as client:
            client.settimeout(timeout)
            client.connect(str(path))
            client.sendall(message)
            reply = client.recv(16)
    except OSError as error:
        logger.info("stop hook: no controller acknowledged the stop on %s (%s)", path, error)
        return False
    return reply.strip() == b"ACK"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Press the controller's virtual stop button.")
    parser.add_argument("reason", nargs="?", default="stop button pressed from a shell")
    parser.add_argument("--path", default=None, help=f"socket (default {default_stop_path()})")
    parser.add_argument("--timeout", type=float, default=1.0, help="seconds to wait for the acknowledgement")
    args = parser.parse_args(argv)
    received = press_stop(args.reason, args.path, args.timeout)
    print("stop acknowledged" if received else "no controller acknowledged the stop")
    return 0 if received else 1
