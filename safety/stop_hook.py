"""The virtual stop button, pressable from any process of the same user on this machine.

The controller runs a :class:`StopServer` on a Unix domain socket (no network
exposure; socket 0600 in a 0700 directory). One connection per press: the
client sends ``STOP <reason>\\n`` (UTF-8), the server calls ``on_stop(reason)``
and answers ``ACK\\n``, or ``ERR\\n`` if on_stop raised or the line is not a
press. From a shell::

    python -m safety "reason"      # exit 0 if acknowledged, 1 if none answered, 2 if refused

What the server guarantees:

- No client can hold the button: one thread serves every connection at once
  (a selector, no blocking read), so a press is answered as soon as its line
  arrives, however many idle or slow clients are connected.
- Each connection has CLIENT_DEADLINE seconds from its accept to send one line
  of at most MAX_MESSAGE bytes; trickling bytes does not extend it. Then it is
  dropped unanswered.
- At most MAX_CLIENTS connections are held; a new one evicts the oldest, so a
  press gets through even when the table is full.
- on_stop runs on the server's thread: it must return quickly (SafetyGate.stop
  only records the request).
- Peers of another user are refused (SO_PEERCRED, Linux).

What both ends check before trusting the socket (:class:`StopHookUnsafe`, a
ValueError with one line, otherwise): its folder is no symlink and belongs to
this user with no group or other permission; the socket is no symlink and
belongs to this user; and, once connected, the process listening runs as this
user (SO_PEERCRED, Linux; the check that holds even if the path is swapped
between the other checks and the connect).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import os
import selectors
import socket
import stat
import struct
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

from .runtime_dir import user_runtime_folder

logger = logging.getLogger(__name__)

MAX_MESSAGE = 1024
CLIENT_DEADLINE = 1.0  # s from accept to a complete line; press_stop sends its line at once
MAX_CLIENTS = 128
MAX_PRESS_TIMEOUT = 60.0  # s a press waits for its acknowledgement at most: a stop that waits longer is no stop
TIMEOUTS = f"a number of seconds in (0, {MAX_PRESS_TIMEOUT:g}]"
POLL = 0.05  # s between looks at close()


def default_stop_path() -> Path:
    """$XDG_RUNTIME_DIR/lwr-safety/stop.sock, else <tmp>/lwr-safety-<uid>/stop.sock."""
    return user_runtime_folder("lwr-safety") / "stop.sock"


def stop_paths() -> list[Path]:
    """Where a controller of this user may listen, whatever this shell's environment: the default
    path first, then $XDG_RUNTIME_DIR's, /run/user/<uid>'s and <tmp>'s (a shell from cron, sudo or an
    old tmux may lack the controller's XDG_RUNTIME_DIR, or have another)."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    candidates = [default_stop_path(), *([Path(runtime) / "lwr-safety" / "stop.sock"] if runtime else []),
                  Path(f"/run/user/{os.getuid()}") / "lwr-safety" / "stop.sock",
                  Path(tempfile.gettempdir()) / f"lwr-safety-{os.getuid()}" / "stop.sock"]
    return list(dict.fromkeys(candidates))


class StopHookBusy(ValueError):
    """The stop button's socket belongs to another running controller."""


class StopHookUnsafe(ValueError):
    """The stop button's folder, socket or listening process is not this user's own: it is not trusted."""


def _check_directory(directory: Path) -> bool:
    """True if directory is this user's own folder, closed to group and others; False if it does not exist."""
    try:
        info = directory.lstat()
    except (FileNotFoundError, NotADirectoryError):
        return False
    if not stat.S_ISDIR(info.st_mode):
        kind = "a symlink" if stat.S_ISLNK(info.st_mode) else "not a folder"
        raise StopHookUnsafe(f"stop hook: {directory} is {kind}; refused")
    if info.st_uid != os.getuid() or info.st_mode & 0o077:
        raise StopHookUnsafe(f"stop hook: {directory} must belong to this user (uid {os.getuid()}) with mode 0700, "
                             f"it has uid {info.st_uid} and mode {stat.S_IMODE(info.st_mode):04o}; refused")
    return True


def _check_socket(path: Path) -> bool:
    """True if path is a socket of this user's; False if nothing is there."""
    try:
        info = path.lstat()
    except FileNotFoundError:
        return False
    if not stat.S_ISSOCK(info.st_mode):
        kind = "a symlink" if stat.S_ISLNK(info.st_mode) else "not a socket"
        raise StopHookUnsafe(f"stop hook: {path} is {kind}; refused")
    if info.st_uid != os.getuid():
        raise StopHookUnsafe(f"stop hook: {path} belongs to uid {info.st_uid}, not this user's {os.getuid()}; refused")
    return True


def _peer_uid(connection: socket.socket) -> int | None:
    """The uid of the process at the other end of a connected Unix socket; None where the OS does not tell."""
    if not hasattr(socket, "SO_PEERCRED"):
        return None
    _, uid, _ = struct.unpack("3i", connection.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, 12))
    return uid


def _check_listener(connection: socket.socket, path: Path) -> None:
    uid = _peer_uid(connection)
    if uid is not None and uid != os.getuid():
        raise StopHookUnsafe(f"stop hook: the process listening on {path} runs as uid {uid}, not this user's "
                             f"{os.getuid()}; refused")


class StopServer:
    """Serves stop presses on a background thread while the controller runs.

    ``with StopServer(on_stop=gate.stop): run_loop()``. Starting fails with
    StopHookBusy if another live server holds the path, with StopHookUnsafe if
    the folder or a socket there is not this user's own; a socket left by a
    crashed server is replaced.
    """

    def __init__(self, on_stop: Callable[[str], object], path: str | os.PathLike | None = None):
        self.on_stop = on_stop
        self.path = Path(path) if path is not None else default_stop_path()
        self._listener: socket.socket | None = None
        self._selector: selectors.BaseSelector | None = None
        self._clients: dict[socket.socket, tuple[float, bytearray]] = {}  # in accept order, so by deadline
        self._closing = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> StopServer:
        directory = self.path.parent
        if not _check_directory(directory):
            directory.mkdir(mode=0o700, parents=True)
        if _check_socket(self.path):
            if _listening(self.path):
                raise StopHookBusy(f"stop hook: another controller is listening on {self.path} (another 'lwr run' "
                                   "on this machine? 'lwr stop' presses its button)")
            self.path.unlink()
        self._listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._listener.bind(str(self.path))
        os.chmod(self.path, 0o600)
        self._listener.listen(MAX_CLIENTS)
        self._listener.setblocking(False)
        self._selector = selectors.DefaultSelector()
        self._selector.register(self._listener, selectors.EVENT_READ)
        self._closing.clear()
        self._thread = threading.Thread(target=self._serve, name="stop-hook", daemon=True)
        self._thread.start()
        logger.info("stop hook: listening on %s", self.path)
        return self

    def _serve(self) -> None:
        while not self._closing.is_set():
            wait = POLL
            if self._clients:
                wait = min(wait, max(0.0, next(iter(self._clients.values()))[0] - time.monotonic()))
            for key, _ in self._selector.select(wait):
                if key.fileobj is self._listener:
                    self._accept()
                elif key.fileobj in self._clients:  # not evicted by an accept in this round
                    self._read(key.fileobj)
            now = time.monotonic()
            while self._clients and next(iter(self._clients.values()))[0] <= now:
                logger.info("stop hook: dropped a client that sent no line within %.1f s", CLIENT_DEADLINE)
                self._drop(next(iter(self._clients)))

    def _accept(self) -> None:
        try:
            connection, _ = self._listener.accept()
        except OSError as error:  # the client gave up before its turn
            logger.info("stop hook: accept failed (%s)", error)
            return
        uid = _peer_uid(connection)
        if uid is not None and uid != os.getuid():
            logger.warning("stop hook: refused a peer of uid %d", uid)
            connection.close()
            return
        if len(self._clients) >= MAX_CLIENTS:
            logger.warning("stop hook: %d clients connected, the oldest is dropped", len(self._clients))
            self._drop(next(iter(self._clients)))
        connection.setblocking(False)
        self._clients[connection] = (time.monotonic() + CLIENT_DEADLINE, bytearray())
        self._selector.register(connection, selectors.EVENT_READ)

    def _read(self, connection: socket.socket) -> None:
        buffer = self._clients[connection][1]
        try:
            chunk = connection.recv(MAX_MESSAGE - len(buffer))
        except BlockingIOError:
            return
        except OSError:
            self._drop(connection)
            return
        buffer += chunk
        if chunk and b"\n" not in chunk and len(buffer) < MAX_MESSAGE:
            return  # the line is not complete yet
        reply = self._answer(bytes(buffer).split(b"\n", 1)[0])
        with contextlib.suppress(OSError):  # the peer did not wait for the answer
            connection.send(reply)
        self._drop(connection)

    def _answer(self, line: bytes) -> bytes:
        if not line.startswith(b"STOP"):
            return b"ERR\n"
        # control characters would forge lines of the log the reason goes to
        reason = "".join(c if c.isprintable() else "?" for c in line[4:].strip().decode("utf-8", "replace"))
        reason = reason or "stop hook"
        try:
            self.on_stop(reason)
        except Exception:
            logger.exception("stop hook: on_stop failed for %r", reason)
            return b"ERR\n"
        return b"ACK\n"

    def _drop(self, connection: socket.socket) -> None:
        self._selector.unregister(connection)
        connection.close()
        del self._clients[connection]

    def close(self) -> None:
        if self._thread is None:
            return
        self._closing.set()
        self._thread.join()
        self._thread = None
        for connection in list(self._clients):
            self._drop(connection)
        self._selector.close()
        self._listener.close()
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
        _check_listener(probe, path)
    return True


def _timeout_ok(value) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            and 0 < value <= MAX_PRESS_TIMEOUT)


def press_stop(reason: str = "stop button", path: str | os.PathLike | None = None, timeout: float = 1.0) -> bool:
    """Press the stop button of the controller listening on path (None: at every one of `stop_paths`
    where a socket is, so a controller is reached from any shell of its user).

    Returns True once a controller acknowledged it; False, without raising,
    when none is listening or none answered within timeout seconds. Raises
    StopHookUnsafe, before sending anything, if the folder, the socket or the
    process listening is not this user's own. A reason that is not valid text
    (a shell's stray bytes) is sent with those bytes replaced: it never keeps
    the press from being sent.
    """
    if not _timeout_ok(timeout):
        raise ValueError(f"stop hook: timeout must be {TIMEOUTS}, got {timeout!r}")
    text = " ".join(str(reason).split()).encode("utf-8", "replace")[: MAX_MESSAGE - 8]
    message = b"STOP " + text.decode("utf-8", "ignore").encode("utf-8") + b"\n"
    if path is not None:
        return _press(message, Path(path), timeout)
    pressed, unsafe = False, None
    for where in stop_paths():
        try:
            if where != default_stop_path() and not where.exists():
                continue
            pressed = _press(message, where, timeout) or pressed
        except StopHookUnsafe as error:   # nothing sent there; the other places are still tried
            unsafe = unsafe or error
        except OSError as error:   # a folder this user may not search, as another user's runtime directory
            logger.info("stop hook: cannot look at %s (%s)", where, error.strerror or error)
    if unsafe is not None and not pressed:
        raise unsafe
    if unsafe is not None:
        logger.warning("%s", unsafe)
    return pressed


def _press(message: bytes, path: Path, timeout: float) -> bool:
    if not (_check_directory(path.parent) and _check_socket(path)):
        logger.info("stop hook: no controller listens on %s (no socket there)", path)
        return False
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as client:
            client.settimeout(timeout)
            client.connect(str(path))
            _check_listener(client, path)
            client.sendall(message)
            reply = client.recv(16)
    except OSError as error:
        logger.info("stop hook: no controller acknowledged the stop on %s (%s)", path, error)
        return False
    return reply.strip() == b"ACK"


class _Parser(argparse.ArgumentParser):
    """A mistake in the command line told in one line, exit 2."""

    def error(self, message: str):
        self.exit(2, f"python -m safety: error: {message}\n")


def seconds(text: str) -> float:
    """--timeout's type: a ValueError (not a number) is argparse's to name, a number out of range ours."""
    value = float(text)
    if not _timeout_ok(value):
        raise argparse.ArgumentTypeError(f"must be {TIMEOUTS}, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(description="Press the controller's virtual stop button.")
    parser.add_argument("reason", nargs="?", default="stop button pressed from a shell")
    parser.add_argument("--path", default=None, help=f"socket (default {default_stop_path()})")
    parser.add_argument("--timeout", type=seconds, default=1.0,
                        help="seconds to wait for the acknowledgement (default 1.0)")
    args = parser.parse_args(argv)
    try:
        received = press_stop(args.reason, args.path, args.timeout)
    except (StopHookUnsafe, OSError) as error:   # OSError: a path the system refuses (too long, no access)
        print(f"python -m safety: error: {error}", file=sys.stderr)
        return 2
    print("stop acknowledged" if received else "no controller acknowledged the stop")
    return 0 if received else 1
