"""`--backend ray`: the episodes on Ray actors, on a local Ray instance or on a cluster.

Each actor is one worker process holding one Stack, built once (the model loaded once, one
renderer), that runs one job at a time; as in tools/parallel.py every job is a fresh episode, so
its result does not depend on the actor that ran it, and the local and ray backends give the same
records for the same seeds. An actor that dies (killed, a native crash, its node lost) costs its
job one retry on a fresh actor; a second death gives a WorkerLost.

Without an address a local Ray instance of `workers` CPUs starts and stops with the run; with one
(host:port of a head started with `ray start --head`, docs/scaling.md) the driver joins that
cluster, whose nodes must have this package installed. An address where no Ray head answers is one
line (ValueError) within about CONNECT_TIMEOUT_S: refused at once, silent, or not speaking
gRPC (check_reachable); a gRPC server that is no Ray head after Ray's tries, one a second for that long.
"""
from __future__ import annotations

import logging
import os
import socket
from contextlib import contextmanager
from pathlib import Path

from .parallel import RETRIES, WorkerDied, WorkerLost

CONNECT_TIMEOUT_S = 10.0
QUIET = {"logging_level": logging.ERROR, "log_to_driver": False, "include_dashboard": False}
LOCAL_OBJECT_STORE_BYTES = 256 * 2**20   # results are small dicts: no need for Ray's default 30 % of memory


class StackActor:
    """One worker: a Stack from `config` and `paths`, running func(stack, job) per call."""

    def __init__(self, config, paths: dict, func):
        os.environ["OMP_NUM_THREADS"] = "1"   # one core per worker, as tools/parallel.py says why
        from ..episode import Stack

        self.stack, self.func = Stack(config, **paths), func

    def run(self, job):
        return self.func(self.stack, job)


def require_ray():
    """The ray module, its usage reports off (a run here phones no one), or a ValueError saying how to get it."""
    try:
        import ray
    except ImportError:
        raise ValueError("--backend ray needs Ray: pip install 'lwr-control[ray]'") from None
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    return ray


# HTTP/2's client preface and an empty SETTINGS frame: a Ray head's GCS is a gRPC server, which
# answers them with a SETTINGS frame of its own (RFC 9113, sections 3.4 and 6.5)
HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])
SETTINGS_FRAME = 4


def check_reachable(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """ValueError naming `address` unless a TCP connection to its host:port opens and answers as
    a gRPC server does within `timeout` (Ray's own join waits without end on a port that accepts
    and says nothing)."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"--address {address}: give the Ray head as HOST:PORT (e.g. 10.0.0.5:6379)")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout) as connection:
            connection.sendall(HTTP2_PREFACE)
            reply = _read(connection, 9)
    except OSError as exc:
        raise ValueError(f"--address {address}: no Ray head answers there ({exc.strerror or exc})") from None
    if len(reply) < 9 or reply[3] != SETTINGS_FRAME:
        raise ValueError(f"--address {address}: something answers there, but not as a Ray head (gRPC) does")


def _read(connection: socket.socket, n: int) -> bytes:
    """Up to `n` bytes, fewer where the peer closes first."""
    data = b""
    while len(data) < n:
        chunk = connection.recv(n - len(data))
        if not chunk:
            break
        data += chunk
    return data


def connect(ray, address: str | None, workers: int) -> None:
    """Join the cluster at `address`, or start a local instance of `workers` CPUs (a new one, even
    where `ray start` left one running); nothing when this process has joined already."""
    if ray.is_initialized():   # the command joined the cluster before it wrote anything (cli/scale_options.py)
        return
    if address is None:
        # the local workers import this package as the driver does, from a checkout too
        root = str(Path(__file__).resolve().parents[2])
        path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
        ray.init(address="local", num_cpus=workers, object_store_memory=LOCAL_OBJECT_STORE_BYTES,
                 runtime_env={"env_vars": {"PYTHONPATH": path}}, **QUIET)
        return
    join(ray, address)


def join(ray, address: str) -> None:
    """Join the cluster at `address`: ValueError naming it where no Ray head answers (check_reachable)
    or Ray cannot join it."""
    check_reachable(address)
    # Ray tries a port that answers but is no Ray head once a second, 20 times by default
    os.environ.setdefault("RAY_gcs_server_port_wait_time_s", str(int(CONNECT_TIMEOUT_S)))
    try:
        with _stderr_silenced():   # its native client logs each failed try there
            ray.init(address=address, **QUIET)
    except (ConnectionError, RuntimeError) as exc:
        raise ValueError(f"--address {address}: Ray could not join a cluster there ({exc})") from None


@contextmanager
def _stderr_silenced():
    """File descriptor 2 to /dev/null meanwhile (native code writes there, past sys.stderr)."""
    saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 2)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def stream_on_ray(func, jobs: list, config, workers: int, teacher_path, weights_path, address: str | None = None):
    """(position in `jobs`, func(stack, job)) for every job, as they finish, on `workers` Ray actors;
    a job whose actors died twice is given as a WorkerLost."""
    ray = require_ray()
    connect(ray, address, workers)
    try:
        yield from _stream(ray, func, jobs, config, {"teacher_path": teacher_path, "weights_path": weights_path},
                           workers)
    finally:
        ray.shutdown()


def _stream(ray, func, jobs: list, config, paths: dict, workers: int):
    actor_class = ray.remote(num_cpus=1, max_restarts=0)(StackActor)
    waiting = list(range(len(jobs)))[::-1]   # positions, the next one last
    deaths, running = {}, {}

    def submit(actor) -> None:
        if waiting:
            position = waiting.pop()
            running[actor.run.remote(jobs[position])] = (actor, position)
        else:
            ray.kill(actor)

    for _ in range(min(workers, len(jobs))):
        submit(actor_class.remote(config, paths, func))
    while running:
        ready, _ = ray.wait(list(running), num_returns=1)
        actor, position = running.pop(ready[0])
        try:
            result = ray.get(ready[0])
        except ray.exceptions.RayActorError as exc:
            if exc.actor_init_failed:   # no worker can be made (a missing package, a bad file): not a death
                raise WorkerDied(f"a Ray actor could not start: {str(exc).strip().splitlines()[-1]}") from None
            actor, deaths[position] = actor_class.remote(config, paths, func), deaths.get(position, 0) + 1
            if deaths[position] <= RETRIES:
                waiting.append(position)
                submit(actor)
                continue
            result = WorkerLost(f"its Ray actor died {deaths[position]} times ({type(exc).__name__})")
        submit(actor)
        yield position, result
