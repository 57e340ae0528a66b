"""`lwr bench`: latency of the control tick's parts, of perception, and the real-time factor (measure
and print; never a timed test). Figures that compare are measured in the same run.

What runs:
- IK.step alone, and its floor: bare Ruckig (one update) plus one Pinocchio Jacobian and SE(3) error;
- the control tick without perception (DMP, IK, gate): one episode (after a warm-up one) of the
  `straight` policy, no camera;
- one episode (after a warm-up one) of the `cnn` policy with the shipped weights, the camera at 30 Hz and perception on
  every frame, as `lwr eval` runs it (no video): its control tick (policy head, DMP, IK, gate; the camera's work between
  ticks slows the ticks that follow it), the physics step, the render, the perception per frame, the real-time factor
  (simulated s per wall s) and the episodes per core-hour (per CPU-second of all the process's threads); and the same
  episode with the network's crop cut from the whole 640x480 frame (`crop_render = false`), the two alternated twice
  and the faster of each kept;
- the agreement of the network's positions on the crop rendered on its own and on the full frame taken with it, at
  every camera tick of three episodes;
- perception per frame again on rendered frames, against a plain matrix product with as many
  multiply-adds as the CNN's conv layers at its input size (im2col: (H W, C_in k^2) @ (C_in k^2, C_out)
  per layer), on the same number of threads;
- `predict` (preprocessing, conv layers, soft-argmax, filters, head) of a ThesisCNN at 200x200 input on both cores,
  the thesis' resolution (issue #5's figure; the weights do not change the cost).
"""
from __future__ import annotations

import itertools
import logging
import os
import time
from dataclasses import replace

import numpy as np
import pinocchio as pin
import ruckig

from safety import lwr4plus_limits

from ..config import SweepConfig
from ..episode import Stack
from ..episode.hooks import latency_stats
from ..episode.stepper import Hook
from ..ik import tool_pose

POLICY = "cnn"
TARGETS = {  # issue #6 (tick, real-time factor), issue #5 (perception at 200x200), issue #16 (the crop render)
    "tick_median_us": 100.0, "tick_p99_us": 200.0, "realtime_factor": 2.0, "perception_200_median_ms": 5.0,
    "realtime_factor_over_full_render": 2.0, "vision_tick_p99_over_median": 3.0, "render_agreement_px": 0.2,
}
AGREEMENT_STARTS = ((0.5, 0.5), (0.15, 0.85), (0.85, 0.15))   # relative to the start region
# where an episode's wall time goes (its timing keys): the rest is the loop's bookkeeping, the hooks
# and the time the renderer's threads take from the loop
EPISODE_PARTS = {"render": "render", "perception": "perception", "control": "tick", "physics": "physics"}


def _timed(fn, n: int, warmup: int) -> list[int]:
    """Durations (ns) of n calls of fn() after warmup untimed ones."""
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(n):
        t0 = time.perf_counter_ns()
        fn()
        samples.append(time.perf_counter_ns() - t0)
    return samples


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
    return latency_stats(samples)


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
    return latency_stats(samples)


def conv_multiply_adds(model, size: int) -> int:
    """Multiply-adds of the conv layers on a size x size input (stride 1, SAME): H W C_out C_in k^2 each."""
    import torch

    return sum(size * size * m.out_channels * m.in_channels * m.kernel_size[0] * m.kernel_size[1]
               for m in model.modules() if isinstance(m, torch.nn.Conv2d))


def bench_matmul(model, size: int, n: int = 100) -> dict:
    """The conv layers' multiply-adds as plain matrix products (their im2col form), in torch on the
    thread count perception runs with: the compute the convolutions cannot undercut."""
    import torch

    g = torch.Generator().manual_seed(0)
    pairs = [(torch.randn(size * size, m.in_channels * m.kernel_size[0] * m.kernel_size[1], generator=g),
              torch.randn(m.in_channels * m.kernel_size[0] * m.kernel_size[1], m.out_channels, generator=g))
             for m in model.modules() if isinstance(m, torch.nn.Conv2d)]

    def products():
        for a, b in pairs:
            torch.mm(a, b)

    result = latency_stats(_timed(products, n, warmup=10), 1e6)
    result["multiply_adds"] = sum(a.shape[0] * a.shape[1] * b.shape[1] for a, b in pairs)
    result["threads"] = torch.get_num_threads()
    return result


def bench_perception(predictor, frames: list[np.ndarray], n: int = 200) -> dict:
    """`locate` (preprocessing, conv layers, windowed soft-argmax, filters) per frame, on rendered frames."""
    cycle = itertools.cycle(frames)
    samples = _timed(lambda: predictor.locate(next(cycle)), n, warmup=10)
    predictor.reset()
    return latency_stats(samples, 1e6)


def bench_predict_200(frames: list[np.ndarray], n: int = 300, threads: int = 2) -> dict:
    """`predict` of a ThesisCNN(input_size=200): the thesis' input size, seeded weights, on both
    cores (the loop's 96x96 perception keeps to one, beside the renderer), in its steady state: the
    first calls of a new model (TorchScript's profiling runs, oneDNN's kernels) are left out."""
    from perception import Predictor, ThesisCNN

    predictor = Predictor(ThesisCNN(input_size=200, seed=0), threads=threads)
    cycle = itertools.cycle(frames)
    samples = _timed(lambda: predictor.predict(next(cycle), 0.5), n, warmup=50)
    return {**latency_stats(samples, 1e6), "threads": threads}


def targets_met(result: dict) -> dict:
    """Each target of TARGETS with its limit and whether this run's figure met it."""
    vision_tick = result["tick_in_vision_episode_us"]
    figures = {"tick_median_us": (result["tick_us"]["median"], "below"),
               "tick_p99_us": (result["tick_us"]["p99"], "below"),
               "realtime_factor": (result["realtime_factor"], "at least"),
               "perception_200_median_ms": (result["perception_200_ms"]["median"], "below"),
               "realtime_factor_over_full_render": (result["realtime_factor"] / result["realtime_factor_full_render"],
                                                    "at least"),
               "vision_tick_p99_over_median": (vision_tick["p99"] / vision_tick["median"], "at most"),
               "render_agreement_px": (result["render_agreement_px"], "at most")}
    verdicts = {"below": lambda v, limit: v < limit, "at least": lambda v, limit: v >= limit,
                "at most": lambda v, limit: v <= limit}
    return {name: {"limit": TARGETS[name], "value": value, "met": verdicts[rule](value, TARGETS[name])}
            for name, (value, rule) in figures.items()}


def bench_control_tick(stack: Stack) -> dict:
    """The control tick without perception (DMP, IK, gate) over a whole episode of the `straight`
    policy, no camera, after a warm-up episode."""
    start = stack.layout.region_point(0.5, 0.5)
    stack.run("straight", "marker", start)
    timing: dict = {}
    stack.run("straight", "marker", start, timing=timing)
    return latency_stats(timing["tick"])


def run_episode_benchmark(stack: Stack, policy: str = POLICY) -> dict:
    """One whole episode of the policy at the configured camera rate, as `lwr eval` runs it (no
    video); the loop times its parts. The caller runs a warm-up episode first (the first builds the
    renderer and the perception's kernels)."""
    timing: dict = {}
    t0, cpu0 = time.perf_counter(), time.process_time()
    summary = stack.run(policy, "marker", stack.layout.region_point(0.5, 0.5), timing=timing)
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    seconds = {part: sum(timing.get(key, ())) / 1e9 for part, key in EPISODE_PARTS.items()}
    seconds["rest"] = wall - sum(seconds.values())
    return {
        "tick_in_vision_episode_us": latency_stats(timing["tick"]),
        "physics_us": latency_stats(timing["physics"]),
        "render_ms": latency_stats(timing["render"], 1e6),
        "perception_ms": latency_stats(timing["perception"], 1e6) if "perception" in timing else None,
        "realtime_factor": summary["sim_time_s"] / wall,
        # on a shared machine the wall clock also counts the time other processes held the cores; the
        # process's CPU time (all its threads: the software renderer may use both cores) does not
        "realtime_factor_cpu": summary["sim_time_s"] / cpu,
        "episodes_per_core_hour": 3600.0 / cpu,
        "episode_seconds": seconds,
        "episode": {"policy": policy, "sim_time_s": summary["sim_time_s"], "wall_time_s": wall, "cpu_time_s": cpu,
                    "camera_fps": stack.config.camera_fps, "frames": len(timing["render"]),
                    "perceptions": len(timing.get("perception", ())), "success": summary["success"],
                    "stop_reason": summary["stop_reason"]},
    }


def crop_and_full_render(stack: Stack, rounds: int = 2) -> tuple[dict, dict]:
    """The cnn episode as the stack renders it (the crop) and with the crop cut from the full frame,
    alternated `rounds` times after a warm-up of each (a shared machine's load drifts); the faster of each."""
    full = Stack(replace(stack.config, crop_render=False))
    stacks = (stack, full)
    try:
        for which in stacks:
            which.run(POLICY, "marker", stack.layout.region_point(0.5, 0.5))
        runs = [[run_episode_benchmark(which) for which in stacks] for _ in range(rounds)]
    finally:
        full.close()
    crop, whole = (max(column, key=lambda e: e["realtime_factor"]) for column in zip(*runs))
    return crop, whole


class _RenderAgreement(Hook):
    """At every camera tick, the network's raw position on the crop the policy perceives and on the
    full frame taken at the same instant (a frame is wanted, so both are rendered): their distance."""

    wants_frames = True

    def __init__(self):
        self.distances_px: list[float] = []

    def after_frame(self, episode, frame, percept) -> None:
        from perception.inference import to_px200
        from perception.preprocess import crop_view

        predictor = episode.policy.predictor
        on_full, _ = predictor.raw(frame.image)
        on_crop, _ = predictor.raw_view(crop_view(frame.crop, predictor.input_size, predictor.cover))
        self.distances_px.append(float(np.hypot(*(to_px200(on_crop) - to_px200(on_full)))))


def bench_render_agreement(stack: Stack) -> dict:
    """Pixels of a 200x200 frame between the positions on the crop and on the full frame (see above)."""
    hook = _RenderAgreement()
    for a, b in AGREEMENT_STARTS:
        stack.run(POLICY, "marker", stack.layout.region_point(a, b), hooks=[hook])
    d = np.array(hook.distances_px)
    crop = stack.policy(POLICY, stack.layout.region_point(0.5, 0.5)).crop.resolution
    return {"mean_px": float(d.mean()), "p95_px": float(np.percentile(d, 95)), "max_px": float(d.max()),
            "frames": int(d.size), "crop_resolution": crop}


def run_benchmarks() -> dict:
    logging.disable(logging.WARNING)
    load_start = os.getloadavg()
    stack = Stack(SweepConfig(video=False))
    result = {"ik_step_us": bench_ik_step(stack), "baseline_ruckig_plus_pinocchio_us": bench_baseline(stack),
              "tick_us": bench_control_tick(stack)}
    crop, full = crop_and_full_render(stack)
    result.update(crop)
    result["realtime_factor_full_render"] = full["realtime_factor"]
    result["full_render"] = {k: v for k, v in full.items() if k != "episode"}
    agreement = bench_render_agreement(stack)
    result["render_agreement_px"] = agreement["mean_px"]
    result["render_agreement"] = agreement
    baseline = result["baseline_ruckig_plus_pinocchio_us"]["median"]
    result["tick_over_baseline_median"] = result["tick_us"]["median"] / baseline

    world = stack.world("marker")
    world.reset(stack.q_home, stack.layout.region_point(0.5, 0.5))
    frames = [world.render()]
    for _ in range(3):  # a few distinct frames: the trash moved a little between them
        world.move_trash(0.01, 0.0)
        frames.append(world.render())
    policy = stack.policy(POLICY, stack.layout.region_point(0.5, 0.5))
    predictor = policy.predictor
    size = predictor.input_size
    perception = bench_perception(predictor, frames)
    matmul = bench_matmul(predictor.model, size)
    result["perception_vs_matmul"] = {
        "input_size": size, "conv_multiply_adds": conv_multiply_adds(predictor.model, size),
        "perception_ms": perception, "matmul_ms": matmul, "ratio_median": perception["median"] / matmul["median"],
    }
    result["perception_200_ms"] = bench_predict_200(frames)
    stack.close()

    result["targets"] = targets_met(result)
    result["load_average"] = {"start": list(load_start), "end": list(os.getloadavg()), "cpus": os.cpu_count()}
    return result
