"""`lwr bench`: latency of the control tick's parts and the real-time factor (measure and print;
never a timed test). Figures that compare are measured in the same run."""
from __future__ import annotations

import logging
import time

import numpy as np
import pinocchio as pin
import ruckig

from safety import lwr4plus_limits

from .config import EpisodeConfig
from .episode import Stack
from .ik import tool_pose


def _stats(samples_ns, scale: float = 1e3) -> dict:
    x = np.asarray(samples_ns, dtype=float) / scale
    return {"median": float(np.median(x)), "p99": float(np.percentile(x, 99)), "n": int(x.size)}


def bench_ik_step(stack: Stack, n: int = 20000, dt: float = 0.002) -> dict:
    """`IK.step` along a continuous sweep through the work area, one call per 2 ms tick."""
    ik, layout = stack.ik, stack.layout
    q = stack.q_home.copy()
    hx, hy, yaw = layout.home
    targets = [tool_pose(hx + 0.15 * np.sin(2 * np.pi * k / 2500), hy - 0.4 * (1 - np.cos(2 * np.pi * k / 5000)),
                         yaw + 0.5 * np.sin(2 * np.pi * k / 3000), layout.tool_height) for k in range(n)]
    for T in targets[:500]:  # warm-up
        q = ik.step(T, q, dt)
    samples = []
    for T in targets:
        t0 = time.perf_counter_ns()
        q = ik.step(T, q, dt)
        samples.append(time.perf_counter_ns() - t0)
    return _stats(samples)


def bench_baseline(stack: Stack, n: int = 20000, dt: float = 0.002) -> dict:
    """Bare Ruckig (one update) plus one Pinocchio Jacobian and SE(3) error: what a tick cannot undercut."""
    limits = lwr4plus_limits()
    otg, inp, out = ruckig.Ruckig(7, dt), ruckig.InputParameter(7), ruckig.OutputParameter(7)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = limits.v_max, limits.a_max, limits.j_max
    inp.current_position = stack.q_home
    model, data, fid = stack.ik.model, stack.ik.model.createData(), stack.ik.frame_id
    target = pin.SE3(tool_pose(*stack.layout.goal, stack.layout.tool_height))
    samples = []
    for k in range(n):
        t0 = time.perf_counter_ns()
        inp.target_position = stack.q_home + 0.1 * np.sin(k * dt)
        otg.update(inp, out)
        out.pass_to_input(inp)
        pin.computeJointJacobians(model, data, stack.q_home)
        pin.updateFramePlacement(model, data, fid)
        pin.log6(data.oMf[fid].actInv(target))
        samples.append(time.perf_counter_ns() - t0)
    return _stats(samples)


def run_benchmarks() -> dict:
    logging.disable(logging.WARNING)
    stack = Stack(EpisodeConfig(video=True))
    result = {"ik_step_us": bench_ik_step(stack), "baseline_ruckig_plus_pinocchio_us": bench_baseline(stack)}
    timing: dict = {}
    # the render runs for the recorder as it would for a camera-driven policy: 30 Hz frames
    recorder = _FrameSink()
    t0 = time.perf_counter()
    summary = stack.run("teacher", "marker", stack.layout.region_point(0.5, 0.5), recorder=recorder, timing=timing)
    wall = time.perf_counter() - t0
    result.update({
        "tick_us": _stats(timing["tick"]),
        "physics_us": _stats(timing["physics"]),
        "render_ms": _stats(timing["render"], 1e6),
        "realtime_factor": summary["sim_time_s"] / wall,
        "episode": {"policy": "teacher", "sim_time_s": summary["sim_time_s"], "wall_time_s": wall,
                    "camera_fps": stack.config.camera_fps, "frames": recorder.frames, "success": summary["success"]},
    })
    stack.close()
    return result


class _FrameSink:
    """A recorder that asks for the camera frames, as a camera-driven policy would, and only counts them."""

    wants_frames = True

    def __init__(self):
        self.frames = self.rows = 0

    def frame(self, image, marks=()) -> None:
        self.frames += 1

    def row(self, values) -> None:
        self.rows += 1
