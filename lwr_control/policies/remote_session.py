"""The credentials of a perception session (policies/remote.py): the endpoint it may use, the
secret file a server writes and a controller reads, the proofs of a hello, the session key and the
tags of every later message, and the lock that keeps one server per endpoint.

Threat model: the secret keeps out other users' processes (they cannot read the file) and clients
without it (a stray program, a tool pointed at the wrong port). Any process of the same user can
read the file, as it can press `lwr stop` or replace the weights; it still cannot take a running
session over, only one whose controller has gone silent. The secret itself never travels: each side
of a hello proves it holds it with an HMAC over a fresh nonce (`proof`), so a server planted on the
endpoint after the real one died (its secret file left behind) is refused by the controller and
learns nothing. Percepts and forcing terms travel unencrypted, over the loopback or an ipc socket,
which only root can watch. So the endpoint stays loopback-only: ZeroMQ's CURVE (which this pyzmq
has) would encrypt them for the thesis' two computers, at the price of key files on both and an
authenticator thread; not done here.
"""
from __future__ import annotations

import errno
import fcntl
import hashlib
import hmac
import ipaddress
import os
import secrets
import stat
import struct
from pathlib import Path
from urllib.parse import urlsplit

from safety.runtime_dir import user_runtime_folder

DEFAULT_ENDPOINT = "tcp://127.0.0.1:5557"
SECRET_BYTES = 32       # random bytes of a session secret, stored as hex
_LENGTH = struct.Struct("<Q")


class RemotePerceptionError(ValueError):
    """The perception server is missing, or answered with an error."""


def check_endpoint(endpoint: str) -> str:
    """The endpoint, if it stays on this machine: ipc://PATH (as its absolute path, links resolved) or
    tcp://127.x.x.x:PORT (localhost allowed)."""
    if not isinstance(endpoint, str):
        raise ValueError(f"perception endpoint must be a string, got {endpoint!r}")
    example = f"e.g. {DEFAULT_ENDPOINT} or ipc:///tmp/lwr-perception"
    if endpoint.startswith("ipc://@"):   # Linux's abstract sockets have no file, so no permissions
        raise ValueError(f"perception endpoint {endpoint!r}: an abstract socket is open to every user of this "
                         f"machine; give a path ({example})")
    if endpoint.startswith("ipc://") and len(endpoint) > len("ipc://"):
        # one spelling per socket file, so that its secret file and lock (secret_path) are one too
        return "ipc://" + os.path.realpath(endpoint[len("ipc://"):])
    if not endpoint.startswith("tcp://"):
        raise ValueError(f"perception endpoint {endpoint!r}: use tcp:// on the loopback or ipc:// ({example})")
    parts = urlsplit(endpoint)
    host = parts.hostname
    try:
        port = parts.port
    except ValueError:
        port = None
    if port is None or not 1 <= port <= 65535 or parts.path or host is None:
        raise ValueError(f"perception endpoint {endpoint!r}: expected tcp://HOST:PORT ({example})")
    if host == "localhost":
        host = "127.0.0.1"  # zmq binds to addresses, not names
    try:
        loopback = ipaddress.ip_address(host).version == 4 and ipaddress.ip_address(host).is_loopback
    except ValueError:
        loopback = False
    if not loopback:
        raise ValueError(f"perception endpoint {endpoint!r}: host {parts.hostname!r} is not an IPv4 loopback "
                         f"address; perception is served on this machine only ({example})")
    return f"tcp://{host}:{port}"


def check_free(endpoint: str) -> None:
    """Refuse an ipc path that holds anything but a socket: ZeroMQ's bind replaces whatever lies there
    (a stale socket of a server that was killed may be replaced; the lock keeps a live one's)."""
    if endpoint.startswith("ipc://"):
        path = endpoint[len("ipc://"):]
        if os.path.lexists(path) and not stat.S_ISSOCK(os.lstat(path).st_mode):
            raise ValueError(f"perception server cannot listen on {endpoint}: {path} exists and is no socket "
                             "(binding would replace it); give another path")


def secret_path(endpoint: str) -> Path:
    """The file holding the secret of the server at `endpoint`: in $XDG_RUNTIME_DIR/lwr-perception,
    else <tmp>/lwr-perception-<uid> (as the stop button's socket folder), one file per endpoint."""
    name = hashlib.sha256(check_endpoint(endpoint).encode()).hexdigest()[:16]
    return user_runtime_folder("lwr-perception") / f"{name}.secret"


def _check_folder(folder: Path) -> None:
    info = folder.lstat()
    if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o077:
        raise ValueError(f"perception secret folder {folder} must be a directory of this user with mode 0700 "
                         "(not a link)")


def write_secret(path: Path) -> bytes:
    """A fresh secret, written to `path` (0600) in its 0700 folder; a file left there is replaced."""
    try:
        path.parent.mkdir(mode=0o700, exist_ok=True)
        _check_folder(path.parent)
        secret = secrets.token_hex(SECRET_BYTES).encode()
        path.unlink(missing_ok=True)  # left by a server that was killed: this one holds the endpoint now
        with os.fdopen(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600), "wb") as f:
            f.write(secret)
    except OSError as exc:
        raise ValueError(f"perception secret {path}: cannot write it ({exc.strerror})") from None
    return secret


def proof(secret: bytes, role: bytes, nonce: bytes) -> bytes:
    """That the sender holds the secret, for this nonce and role, without sending the secret: each
    side of a hello proves it to the other (a planted server or client learns nothing). The server's
    `nonce` is the hello's followed by ":" and its reply's JSON, which the proof so covers."""
    return hmac.new(secret, role + b":" + nonce, hashlib.sha256).hexdigest().encode()


def session_key(secret: bytes, nonce: bytes) -> bytes:
    """The key of the session a hello with `nonce` starts: only the two holders of the secret have it."""
    return hmac.new(secret, b"session:" + nonce, hashlib.sha256).digest()


def tag(key: bytes, role: bytes, number: bytes, parts) -> bytes:
    """HMAC under the session's `key` of a request's or reply's (`role`) number and parts, each
    prefixed by its length (so no two messages share a tag)."""
    mac = hmac.new(key, role, hashlib.sha256)
    for part in (number, *parts):   # bytes, or a frame's pixels as any buffer
        view = memoryview(part).cast("B")
        mac.update(_LENGTH.pack(view.nbytes))
        mac.update(view)
    return mac.digest()


def lock_endpoint(path: Path) -> int:
    """A lock on the endpoint of secret file `path`, held by its server while it runs: a second server
    of this user on the same endpoint (ZeroMQ lets two bind one ipc path) is refused, not let take
    it over and have its secret removed by the first one's stop."""
    try:
        path.parent.mkdir(mode=0o700, exist_ok=True)
        _check_folder(path.parent)
        fd = os.open(path.with_suffix(".lock"), os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o600)
    except OSError as exc:
        raise ValueError(f"perception secret folder {path.parent}: cannot lock the endpoint ({exc.strerror})") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise ValueError("another perception server of this user serves this endpoint") from None
    return fd


def read_secret(endpoint: str) -> bytes:
    """The secret of the server at `endpoint`, from a file of this user's that no one else can read."""
    path = secret_path(endpoint)
    try:
        _check_folder(path.parent)
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except FileNotFoundError:
        raise RemotePerceptionError(f"no perception server runs at {endpoint} for this user ({path} is missing); "
                                    f"start one with 'lwr perception-server --endpoint {endpoint}'") from None
    except OSError as exc:
        why = "it is a symbolic link" if exc.errno == errno.ELOOP else exc.strerror
        raise ValueError(f"perception secret {path}: cannot read it ({why})") from None
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(f.fileno())
        if not stat.S_ISREG(info.st_mode) or info.st_uid != os.getuid() or info.st_mode & 0o077:
            raise ValueError(f"perception secret {path} must be a file of this user with mode 0600, "
                             f"not {stat.filemode(info.st_mode)}")
        secret = f.read(2 * SECRET_BYTES + 1)
    if len(secret) != 2 * SECRET_BYTES:
        raise ValueError(f"perception secret {path}: {len(secret)} bytes, not the {2 * SECRET_BYTES} a server writes")
    return secret
