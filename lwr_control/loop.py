"""The control loop of one episode: clock -> forcing -> DMP -> tool pose -> IK -> safety -> sim.

Every arrow is a plain call with plain data; the loop owns no global state. Per tick (500 Hz):

    (30 Hz) frame = camera.shoot(); perception -> the trash position and the frame's time
    s      = the DMP's phase
    F      = policy.forcing(observation)             (3,) forcing terms of x, y, yaw
    x      = dmp.step(F, dt)                         Cartesian target (x, y, yaw)
    q_ik   = ik.step(tool_pose(x), q_ik, dt)         differential IK on the commanded state
    cmd    = gate.step(q_ik, dq_ik, ages)            the only way a command reaches the arm
    world.step(cmd.q, cmd.v)
"""
from __future__ import annotations

import math
import time

import numpy as np

from dmp import DMP
from safety import audit_commands

from perception import from_normalized, to_normalized
from perception.coords import PIXELS_200_PER_UNIT

from .config import EpisodeConfig
from .frame_pipeline import FramePipeline
from .events import BLOCKED_JOINT, TARGET_JUMP, Disturbance, Fault, PerceptionCrash
from .ik import IK, planar_pose, tool_pose
from .policies import Observation
from .recorder import EpisodeRecorder
from .world import SweepWorld

NO_REFERENCE = (math.nan,) * 3  # the teacher's columns of the log when no teacher is compared
EXTRA_COLUMNS = (["t", "x_ref", "y_ref", "yaw_ref", "tool_yaw"] + [f"q{i}_cmd" for i in range(1, 8)]
                 + ["status", "F1_teacher", "F2_teacher", "F3_teacher"])


def make_dmp(config: EpisodeConfig) -> DMP:
    return DMP(n_dims=3, K=config.dmp_K, tau=config.dmp_tau, alpha=config.dmp_alpha,
               angular=[False, False, True])


def _tick(t: float, dt: float) -> int:
    """The control tick at or after time t."""
    return int(np.ceil(t / dt - 1e-9))


def run_episode(world: SweepWorld, ik: IK, gate, policy, config: EpisodeConfig, q_home: np.ndarray, trash_xy, *,
                recorder: EpisodeRecorder | None = None, progress=None, on_tick=None,
                disturbances: tuple[Disturbance, ...] = (), faults: tuple[Fault, ...] = (),
                realtime: bool = False, timing: dict | None = None, reference=None) -> dict:
    """Run one episode from the home configuration; returns its summary (success judged by physics).

    Perception runs at the camera rate: the oracle policies see the trash's true position in the
    frame's instant, a camera-driven policy's `perceive` sees the rendered frame (its error against
    the true image position then is summarised in pixels of a 200x200 frame); with
    `config.pipelined_frames` that frame is the one taken at the previous camera tick
    (frame_pipeline.py). The perception's age feeds
    the gate's watchdog, and a non-finite or failing result, like a failing policy, presses the stop
    button. With a `reference` policy (the teacher) its forcing at the true state (at each camera
    tick: a GMR query every tick cost 7 % of the episode's wall time) is logged beside
    the policy's and the mean absolute difference summarised. After a controlled stop the episode ends at standstill.
    `progress(k, n)` is called after every tick; `on_tick(obs, F)` sees what the policy saw and said;
    `timing`, a dict, receives per-tick durations (ns) of the control tick (policy, DMP, IK, gate),
    the physics step, and per frame the render and the perception.
    """
    layout = world.layout
    world.reset(q_home, trash_xy)
    dmp = make_dmp(config)
    dmp.reset(np.array(layout.home), np.array(layout.goal))
    q_ik = q_home.copy()
    dt, h = config.control_dt, layout.tool_height
    perceives = hasattr(policy, "perceive")
    need_images = getattr(recorder, "wants_frames", False) or perceives
    moves = {}
    for d in disturbances:
        moves.setdefault(_tick(d.t, dt), []).append(d)
    fault_at = {}
    for f in faults:
        fault_at.setdefault(_tick(f.t, dt), []).append(f.kind)
    active: set[str] = set()
    camera = FramePipeline(world, config.pipelined_frames)
    image, frame_t, seen_xy = None, 0.0, np.asarray(trash_xy, dtype=float)
    wall0 = time.perf_counter()
    max_track = 0.0
    commands = []
    statuses: dict[str, int] = {}
    F = np.zeros(3)
    pixel_errors, forcing_errors = [], []
    for k in range(config.n_ticks):
        t = k * dt
        for kind in fault_at.get(k, ()):
            active.add(kind)
            if kind == "stop-button":
                gate.stop("stop button (injected fault)")
            if kind == "arm-blocked":
                world.block_joint(BLOCKED_JOINT)
        for d in moves.get(k, ()):
            world.move_trash(d.dx, d.dy)
        trash = world.trash_position()
        if config.is_camera_tick(k) and "camera-freeze" not in active:
            if realtime:
                time.sleep(max(0.0, t - (time.perf_counter() - wall0)))
            frame, render_ns = None, 0
            try:
                seen_xy = oracle_perception(trash, active)
                if need_images:
                    t_render = time.perf_counter_ns()
                    frame = camera.shoot(t, trash)
                    render_ns = time.perf_counter_ns() - t_render
                    image = image if frame is None else frame.image
                percept = None
                if frame is not None and perceives and not gate.latched:
                    t_perceive = time.perf_counter_ns()
                    percept = policy.perceive(frame.image)
                    _append(timing, "perception", t_perceive)
                if percept is not None:
                    pixel_errors.append(np.abs(percept.position - to_normalized(world.project(frame.trash))))
                if percept is not None or not perceives:  # no answer this frame: the perception ages
                    frame_t = t if frame is None else frame.t
            except Exception as exc:  # whatever perception does, the arm stops under control
                gate.stop(f"perception failed: {exc}")
                percept = None
            if need_images:
                t_render = time.perf_counter_ns()
                camera.take_next()
                if timing is not None:
                    timing.setdefault("render", []).append(render_ns + time.perf_counter_ns() - t_render)
            if recorder is not None and frame is not None:
                recorder.frame(frame.image, [] if percept is None else [from_normalized(percept.position)])
        s = float(dmp.s)
        if recorder is not None:  # the state the frame shows, before this tick's command
            q_meas, T_meas = world.q, world.tool_pose()
        q_prev = q_ik
        t_tick = time.perf_counter_ns()
        if not gate.latched:
            # the forcing is held over the tick, so it is sampled at the tick's middle phase (exact
            # for the DMP's discretisation; start-of-tick sampling would lag by half a tick)
            obs = Observation(t, dmp.mid_tick_phase(dt), image, seen_xy)
            try:
                F = np.asarray(policy.forcing(obs), dtype=float)
                if F.shape != (3,) or not math.isfinite(F @ F):
                    raise ValueError(f"non-finite or malformed forcing {F}")
            except Exception as exc:
                gate.stop(f"{policy.name} policy failed: {exc}")
                F = np.zeros(3)
            if on_tick is not None:
                on_tick(obs, F)
            F_ref = NO_REFERENCE
            # outside the timed tick, at the camera rate: the teacher at the true current state
            if reference is not None and config.is_camera_tick(k):
                t_reference = time.perf_counter_ns()
                F_ref = reference.forcing(Observation(t, obs.s, None, trash[:2]))
                forcing_errors.append(np.abs(F - F_ref))
                t_tick += time.perf_counter_ns() - t_reference  # its time is not the tick's
            ref = dmp.step(F, dt)
            q_ik = ik.step(tool_pose(ref[0], ref[1], ref[2], h), q_ik, dt)
        q_target = q_ik
        if "target-jump" in fault_at.get(k, ()):
            q_target = q_ik + np.eye(len(q_ik))[0] * TARGET_JUMP
        cmd = gate.step(q_target, (q_ik - q_prev) / dt, ages={"perception": t - frame_t}, measured=world.q)
        t_physics = time.perf_counter_ns()
        world.step(cmd.q, cmd.v)
        if timing is not None:
            timing.setdefault("tick", []).append(t_physics - t_tick)
            _append(timing, "physics", t_physics)
        commands.append(cmd.q)
        statuses[cmd.status] = statuses.get(cmd.status, 0) + 1
        if recorder is not None:
            recorder.row([s, *q_meas, T_meas[0, 3], T_meas[1, 3], trash[0], trash[1], *F,
                          t, *dmp.x, planar_pose(T_meas)[2], *cmd.q, cmd.status, *F_ref])
        max_track = max(max_track, float(np.max(np.abs(world.q - cmd.q))))
        if progress is not None:
            progress(k + 1, config.n_ticks)
        if gate.standstill:
            break
    last = camera.flush()
    if recorder is not None and last is not None:
        recorder.frame(last.image, [])
    summary = _summary(world, gate, policy, q_home, trash_xy, commands, statuses, max_track, disturbances, faults,
                       dt, time.perf_counter() - wall0)
    summary["pixel_error"] = _mean_error(pixel_errors, PIXELS_200_PER_UNIT, ("horizontal", "vertical"))
    summary["forcing_error"] = _mean_error(forcing_errors, 1.0, None)
    return summary


def summarise_timing(timing: dict, summary: dict) -> dict:
    """Median and p99 of each timed part (us for the tick and physics, ms per frame for render and
    perception) and the episode's real-time factor (simulated seconds per wall second)."""
    out = {}
    for name, samples in timing.items():
        unit, scale = ("ms", 1e6) if name in ("render", "perception") else ("us", 1e3)
        x = np.asarray(samples, dtype=float) / scale
        out[f"{name}_{unit}"] = {"median": float(np.median(x)), "p99": float(np.percentile(x, 99)), "n": int(x.size)}
    out["realtime_factor"] = summary["sim_time_s"] / max(summary["wall_time_s"], 1e-9)
    return out


def _append(timing: dict | None, name: str, t0_ns: int) -> None:
    if timing is not None:
        timing.setdefault(name, []).append(time.perf_counter_ns() - t0_ns)


def _mean_error(errors: list, scale: float, names):
    """Mean absolute errors per component (None without samples), as a dict by name or a list."""
    if not errors:
        return None
    mean = (np.mean(errors, axis=0) * scale).tolist()
    return dict(zip(names, mean)) if names else mean


def oracle_perception(trash_position: np.ndarray, faults: set[str]) -> np.ndarray:
    """The perception stage for the oracle policies: the trash's true (x, y) in the frame's instant,
    as a perfect tracker would give it; injected faults make it fail the ways a real one can."""
    if "perception-crash" in faults:
        raise PerceptionCrash("perception crashed (injected fault)")
    xy = np.full(2, np.nan) if "perception-nan" in faults else trash_position[:2].copy()
    if not math.isfinite(xy @ xy):
        raise ValueError(f"non-finite result {xy}")
    return xy


def _following_bound(gate) -> float | None:
    """The gate's following-error bound (rad), None if it has no such check."""
    bounds = [c.bound for c in gate.measurement_checks if c.name == "following-error"]
    return bounds[0] if bounds else None


def _summary(world, gate, policy, q_home, trash_xy, commands, statuses, max_track, disturbances, faults, dt,
             wall_time) -> dict:
    """The episode's account: success by physics, the stop, the audit of every command sent."""
    layout = world.layout
    final = world.trash_position()
    tool = world.tool_pose()[:3, 3]
    audit = audit_commands(np.vstack([q_home, *commands]), dt, gate.limits)  # the arm rested at q_home
    stop = gate.last_stop
    return {
        "success": bool(world.trash_in_dustpan()),
        "policy": policy.name,
        "object": world.spec.name,
        "trash_start": [float(v) for v in trash_xy],
        "trash_final": [float(v) for v in final[:2]],
        "tool_final": [float(v) for v in tool],
        "goal_error_m": float(np.hypot(tool[0] - layout.goal[0], tool[1] - layout.goal[1])),
        "max_tracking_error_rad": max_track,
        "following_error": {"max_rad": max_track, "bound_rad": _following_bound(gate),
                            "stopped": stop is not None and stop.check == "following-error"},
        "stop_reason": stop.reason if stop is not None else None,
        "stop": None if stop is None else {"check": stop.check, "t_request_s": stop.t_request,
                                           "duration_s": stop.duration, "max_distance_rad": stop.max_distance,
                                           "predicted_duration_s": stop.predicted_duration,
                                           "predicted_max_distance_rad": stop.predicted_max_distance},
        "statuses": statuses,
        "violations": audit.violations,
        "disturbances": [[d.t, d.dx, d.dy] for d in disturbances],
        "faults": [f"{f.kind}@{f.t:g}" for f in faults],
        "sim_time_s": len(commands) * dt,
        "wall_time_s": wall_time,
    }
