"""What attaches to an episode (stepper.Hook): faults, pushes, the recorder, timers, comparisons, observers."""
from __future__ import annotations

import time

import numpy as np

from perception import from_normalized, to_normalized
from perception.coords import PIXELS_200_PER_UNIT

from ..events import BLOCKED_JOINT, TARGET_JUMP, Disturbance, Fault, FaultKind
from ..ik import planar_pose
from ..policies import Observation, Policy
from .stepper import Episode, Hook, Tick

EXTRA_COLUMNS = (["t", "x_ref", "y_ref", "yaw_ref", "tool_yaw"] + [f"q{i}_cmd" for i in range(1, 8)]
                 + ["status", "F1_teacher", "F2_teacher", "F3_teacher"])


def tick_of(t: float, dt: float) -> int:
    """The control tick at or after time t (s): an event's, as every hook times it."""
    return int(np.ceil(t / dt - 1e-9))


def at_ticks(events, dt: float) -> dict[int, list]:
    """Events (each with a time `t`, s) by the control tick at or after their time."""
    by_tick: dict[int, list] = {}
    for event in events:
        by_tick.setdefault(tick_of(event.t, dt), []).append(event)
    return by_tick


class Faults(Hook):
    """Injected faults switched on at their time; each fails the stage it names as the real one would."""

    def __init__(self, faults: tuple[Fault, ...], dt: float):
        self.faults = tuple(faults)
        self._at = at_ticks(self.faults, dt)

    def before_step(self, episode: Episode, k: int) -> None:
        for f in self._at.get(k, ()):
            episode.faults.add(f.kind)
            if f.kind is FaultKind.STOP_BUTTON:
                episode.gate.stop("stop button (injected fault)")
            elif f.kind is FaultKind.ARM_BLOCKED:
                episode.world.block_joint(BLOCKED_JOINT)

    def before_command(self, episode: Episode, q_target: np.ndarray, v_target: np.ndarray):
        if any(f.kind is FaultKind.TARGET_JUMP for f in self._at.get(episode.k, ())):
            return q_target + np.eye(len(q_target))[0] * TARGET_JUMP, v_target
        return q_target, v_target

    def summary(self, episode: Episode) -> dict:
        return {"faults": [f"{f.kind}@{f.t:g}" for f in self.faults]}


class Pushes(Hook):
    """A person moving the trash by (dx, dy) at given times, unseen (`--push-style teleport`; the
    hand that pushes in view: hand_pushes.py)."""

    def __init__(self, disturbances: tuple[Disturbance, ...], dt: float):
        self.disturbances = tuple(disturbances)
        self._at = at_ticks(self.disturbances, dt)

    def before_step(self, episode: Episode, k: int) -> None:
        for d in self._at.get(k, ()):
            episode.world.move_trash(d.dx, d.dy)

    def summary(self, episode: Episode) -> dict:
        return {"disturbances": [[d.t, d.dx, d.dy] for d in self.disturbances], "push_style": "teleport",
                "pushes_skipped": 0}


class Recording(Hook):
    """Feeds a recorder (`frame(image, marks)`, `row(values)`, `wants_frames`: recorder.py, tools/datasets.py)
    with every frame, the predicted position circled, and a log row per tick (EXTRA_COLUMNS after the
    thesis' ones). Attach it after the pushes (the row shows the state the frame shows) and after
    the teacher comparison (whose forcing the row carries)."""

    def __init__(self, recorder):
        self.recorder = recorder
        self.wants_frames = recorder.wants_frames

    def before_step(self, episode: Episode, k: int) -> None:
        self._q, self._T = episode.world.q, episode.world.tool_pose()  # before this tick's command

    def after_frame(self, episode: Episode, frame, percept) -> None:
        self.recorder.frame(frame.image, [] if percept is None else [from_normalized(percept.position)])

    def after_step(self, episode: Episode, tick: Tick) -> None:
        T, trash = self._T, tick.trash
        self.recorder.row([tick.s, *self._q, T[0, 3], T[1, 3], trash[0], trash[1], *tick.F, tick.t,
                           *episode.dmp.x, planar_pose(T)[2], *tick.cmd.q, tick.cmd.status, *tick.F_reference])


class TeacherComparison(Hook):
    """The teacher's forcing at the true state, at each camera tick (a GMR query every tick cost 7 %
    of the episode's wall time), beside the policy's; the mean absolute difference summarised."""

    def __init__(self, reference: Policy):
        self.reference = reference

    def initialize_episode(self, episode: Episode) -> None:
        self.errors = []

    def after_step(self, episode: Episode, tick: Tick) -> None:
        if tick.camera and tick.obs is not None:
            tick.F_reference = tuple(self.reference.forcing(Observation(tick.t, tick.obs.s, None, tick.trash[:2])))
            self.errors.append(np.abs(tick.F - tick.F_reference))

    def summary(self, episode: Episode) -> dict:
        return {"forcing_error": mean_error(self.errors, 1.0, None)}


class PerceptionScore(Hook):
    """The camera-driven policy's error against the true image position, in pixels of a 200x200 frame."""

    def initialize_episode(self, episode: Episode) -> None:
        self.errors = []

    def after_frame(self, episode: Episode, frame, percept) -> None:
        if percept is not None:
            self.errors.append(np.abs(percept.position - to_normalized(episode.world.project(frame.trash))))

    def summary(self, episode: Episode) -> dict:
        return {"pixel_error": mean_error(self.errors, PIXELS_200_PER_UNIT, ("horizontal", "vertical"))}


class Timer(Hook):
    """Per-tick durations (ns) of the control tick (policy, DMP, IK, gate) and the physics step, and
    per camera frame of the render and the perception; summarised as median and p99."""

    def __init__(self, timing: dict | None = None):
        self.timing = {} if timing is None else timing

    def after_step(self, episode: Episode, tick: Tick) -> None:
        for name, ns in (("perception", tick.perception_ns), ("render", tick.render_ns), ("tick", tick.control_ns),
                         ("physics", tick.physics_ns)):
            if ns is not None:
                self.timing.setdefault(name, []).append(ns)

    def summary(self, episode: Episode) -> dict:
        sim_time = len(episode.commands) * episode.config.control_dt
        return {"timing": summarise_timing(self.timing, sim_time, time.perf_counter() - episode.wall0)}


class TickObserver(Hook):
    """Calls `on_tick(obs, F)` with what the policy saw and said, every tick it was asked."""

    def __init__(self, on_tick):
        self.on_tick = on_tick

    def after_step(self, episode: Episode, tick: Tick) -> None:
        if tick.obs is not None:
            self.on_tick(tick.obs, tick.F)


def summarise_timing(timing: dict, sim_time: float, wall_time: float) -> dict:
    """Median and p99 of each timed part (us for the tick and physics, ms per frame for render and
    perception) and the episode's real-time factor (simulated seconds per wall second)."""
    out = {}
    for name, samples in timing.items():
        unit, scale = ("ms", 1e6) if name in ("render", "perception") else ("us", 1e3)
        out[f"{name}_{unit}"] = latency_stats(samples, scale)
    out["realtime_factor"] = sim_time / max(wall_time, 1e-9)
    return out


def latency_stats(samples_ns, scale: float = 1e3) -> dict:
    """Median and 99th percentile of durations in ns, divided by scale (1e3: us, 1e6: ms)."""
    x = np.asarray(samples_ns, dtype=float) / scale
    return {"median": float(np.median(x)), "p99": float(np.percentile(x, 99)), "n": int(x.size)}


def mean_error(errors: list, scale: float, names):
    """Mean absolute errors per component (None without samples), as a dict by name or a list."""
    if not errors:
        return None
    mean = (np.mean(errors, axis=0) * scale).tolist()
    return dict(zip(names, mean)) if names else mean

