"""Round-trip latency of the perception server's two requests, against the same work done in-process.

Run: MUJOCO_GL=egl .venv/bin/python bench/bench_remote_perception.py [--frames N] [--ticks N] [--json]

Starts `lwr perception-server` (the shipped cnn) in its own process, once on an ipc:// endpoint and
once on tcp://127.0.0.1, and times from the client (`RemoteForcing`): a forcing request (clock in,
3 forcing terms out; every 2 ms tick) and a frame request (a 640x480 RGB frame out, the percept
back; every camera frame). The local cnn's `forcing` and `perceive` on the same frame are timed in
the same run, so the difference is what the process boundary costs. Median and p99 of each.
"""

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("MUJOCO_GL", "egl")

from lwr_control.config import SweepConfig  # noqa: E402
from lwr_control.episode import DEFAULT_WEIGHTS, Stack  # noqa: E402
from lwr_control.policies import Observation  # noqa: E402
from lwr_control.policies.remote import RemoteForcing  # noqa: E402
from lwr_control.policies.cnn import CNNForcing  # noqa: E402


def stats(ns: list[int], scale: float) -> dict:
    a = np.asarray(ns, dtype=float) / scale
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)), "n": len(a)}


def time_policy(policy, image: np.ndarray, frames: int, ticks: int) -> dict:
    """Per-call wall times of perceive (ms) and forcing (us), each call timed on its own."""
    clock = time.perf_counter_ns
    for _ in range(5):  # warm-up: the first calls pay allocations and caches
        policy.perceive(image)
    perceive, forcing = [], []
    for _ in range(frames):
        t0 = clock()
        if policy.perceive(image) is None:
            raise RuntimeError(f"{policy.name}: a frame request went unanswered")
        perceive.append(clock() - t0)
    for k in range(ticks):
        obs = Observation(0.002 * k, float(np.exp(-0.002 * k)), image, np.zeros(2))
        t0 = clock()
        policy.forcing(obs)
        forcing.append(clock() - t0)
    return {"frame_ms": stats(perceive, 1e6), "forcing_us": stats(forcing, 1e3)}


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def time_server(endpoint: str, image: np.ndarray, frames: int, ticks: int) -> dict:
    proc = subprocess.Popen([sys.executable, "-m", "lwr_control.cli", "perception-server", "--endpoint", endpoint,
                             "--report-every", str(10 ** 9)], stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        if "listening on" not in line:
            raise RuntimeError(f"perception server did not start: {line!r}")
        remote = RemoteForcing(endpoint, "cnn", timeout=5.0)  # a benchmark waits; it does not time out
        try:
            return time_policy(remote, image, frames, ticks)
        finally:
            if remote.timeouts:
                raise RuntimeError(f"{remote.timeouts} requests timed out")
            remote.close()
    finally:
        proc.terminate()
        proc.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300, help="frame requests per endpoint (default 300)")
    parser.add_argument("--ticks", type=int, default=5000, help="forcing requests per endpoint (default 5000)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()

    stack = Stack(SweepConfig(video=False))
    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    image = world.render()
    stack.close()
    result = {"frame_shape": list(image.shape), "local": time_policy(CNNForcing(DEFAULT_WEIGHTS), image,
                                                                      args.frames, args.ticks)}
    with tempfile.TemporaryDirectory() as tmp:
        result["ipc"] = time_server(f"ipc://{tmp}/perception", image, args.frames, args.ticks)
    result["tcp"] = time_server(f"tcp://127.0.0.1:{free_tcp_port()}", image, args.frames, args.ticks)
    if args.json:
        print(json.dumps(result))
        return
    for where in ("local", "ipc", "tcp"):
        f, p = result[where]["forcing_us"], result[where]["frame_ms"]
        print(f"{where:>5}: forcing median {f['median']:7.1f} us, p99 {f['p99']:7.1f} us (n={f['n']}); "
              f"frame median {p['median']:6.2f} ms, p99 {p['p99']:6.2f} ms (n={p['n']})")


if __name__ == "__main__":
    main()
