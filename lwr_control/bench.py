"""Latency benchmarks of the control tick's parts (measure and print; never a timed test)."""
from __future__ import annotations

import time

import numpy as np

from .ik import IK, tool_pose
from .robot import LWR_URDF
from .task import home_configuration
from .world.layout import Layout


def _stats(samples_ns: list[int]) -> dict:
    us = np.asarray(samples_ns, dtype=float) / 1e3
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
            "max_us": float(us.max()), "n": int(us.size)}


def bench_ik_step(n: int = 20000, dt: float = 0.002) -> dict:
    """`IK.step` along a continuous sweep through the work area, one call per 2 ms tick."""
    layout = Layout()
    ik = IK.from_urdf(LWR_URDF, "tool")
    q = home_configuration(ik, layout)
    hx, hy, yaw = layout.home
    targets = [tool_pose(hx + 0.15 * np.sin(2 * np.pi * k / 2500), hy - 0.4 * (1 - np.cos(2 * np.pi * k / 5000)),
                         yaw + 0.5 * np.sin(2 * np.pi * k / 3000), layout.tool_height) for k in range(n)]
    samples = []
    for T in targets[:500]:  # warm-up
        q = ik.step(T, q, dt)
    for T in targets:
        t0 = time.perf_counter_ns()
        q = ik.step(T, q, dt)
        samples.append(time.perf_counter_ns() - t0)
    return _stats(samples)


def run_benchmarks() -> dict:
    return {"ik_step": bench_ik_step()}
