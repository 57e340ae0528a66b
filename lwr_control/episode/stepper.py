"""The episode as a stepper: clock -> forcing -> DMP -> tool pose -> IK -> safety -> sim, one tick a step.

As in dm_control's composer, a task owns what the episode means (its start, when it ends, what
its summary says: task.py), the `Episode` runs one control tick per `step()`, and
everything else attaches as a hook (hooks.py): faults, pushes, the recorder, timers, the teacher
comparison. Per tick (500 Hz):

    (30 Hz) frame = camera.shoot(); perception -> the trash position and the frame's time
    kappa  = phase_stop.update(perception older than a fresh frame's is, dt)
    s      = the DMP's phase
    F      = policy.forcing(observation)             (3,) forcing terms of x, y, yaw
    x      = dmp.step(F, kappa dt)                   Cartesian target (x, y, yaw)
    q_ik   = ik.step(tool_pose(x), q_ik, dt)         differential IK on the commanded state
                                                     (neither while kappa is 0: the target holds still)
    cmd    = gate.step(q_ik, dq_ik, ages, measured)  the only way a command reaches the arm
    world.step(cmd.q, cmd.v)
"""
from __future__ import annotations

import abc
import math
import time
from dataclasses import dataclass

import numpy as np

from dmp import DMP, PhaseStop
from safety import Command, audit_commands
from safety.checks import SLOWDOWN_S

from ..config import SweepConfig
from ..events import FaultKind, PerceptionCrash
from ..ik import IK, tool_pose
from ..policies import Observation, Percept, Policy
from ..world import SweepWorld
from ..world.camera import Crop
from .frame_pipeline import Frame, FramePipeline


# The DMP's clock slows once the perception is half a frame older than a fresh frame's ever is and
# comes to rest within the watchdog's slow-down window past its limit, where the gate holds the arm
# (safety/checks/watchdog.py); it restarts over RESTART_S, slowly enough for the gate to follow
HOLD_AFTER_FRAMES = 0.5  # camera frames past config.max_frame_age
STOP_SHARE = 0.8         # of the time from then to the window's end
RESTART_S = 0.3
RUN_ON_S = 5.0           # s an episode may run past its end for a stop to reach standstill (one takes < 1 s)


def make_dmp(config: SweepConfig) -> DMP:
    return DMP(n_dims=3, K=config.dmp_K, tau=config.dmp_tau, alpha=config.dmp_alpha,
               angular=[False, False, True])


@dataclass
class Tick:
    """What happened in one control tick, for the hooks' after_step."""

    k: int
    t: float
    s: float                    # the DMP's phase at the tick's start
    trash: np.ndarray           # the trash's true position (world xyz) at the tick's start
    obs: Observation | None     # what the policy saw (None once a stop is latched)
    F: np.ndarray               # the forcing terms it gave
    cmd: Command
    camera: bool                # a camera tick
    control_ns: int = 0         # policy, DMP, IK and gate
    physics_ns: int = 0
    render_ns: int | None = None       # camera ticks that rendered
    perception_ns: int | None = None   # camera ticks whose frame the policy perceived
    F_reference: tuple = (math.nan,) * 3   # filled by the teacher comparison, if attached


@dataclass(slots=True)
class Sensed:  # slots, not frozen: one is made every control tick, and a frozen init costs more
    """What the first part of a tick (Episode.sense) found, for the rest of it (Episode.act)."""

    trash: np.ndarray               # the trash's true position (world xyz) at the tick's start
    camera: bool                    # a camera tick
    render_ns: int | None = None
    perception_ns: int | None = None


class Hook:
    """Attached to an episode; every method is optional. Hooks run in the order given."""

    wants_frames: bool = False
    """True: camera frames are rendered for this hook even when the policy does not look at them."""
    wants_crop: Crop | None = None
    """A crop of the frame (world/camera.py) rendered for this hook (`Frame.crop`) when the policy does
    not perceive one of its own."""

    def initialize_episode(self, episode: "Episode") -> None:
        """After the task has set the episode up, before the first tick."""

    def before_step(self, episode: "Episode", k: int) -> None:
        """At the start of tick k, before the camera and the control."""

    def before_command(self, episode: "Episode", q_target: np.ndarray,
                       v_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The joint target and its velocity about to enter the gate; a hook may return others (a
        fault does, a replay gives the recorded ones)."""
        return q_target, v_target

    def after_frame(self, episode: "Episode", frame: Frame, percept: Percept | None) -> None:
        """After a camera frame was perceived (percept None: no answer this frame)."""

    def after_step(self, episode: "Episode", tick: Tick) -> None:
        """After tick k's command reached the physics."""

    def summary(self, episode: "Episode") -> dict:
        """Keys this hook adds to the episode's summary."""
        return {}


class Task(Hook, abc.ABC):
    """What an episode means: it sets the world up (initialize_episode), says when the episode is
    over and gives the summary its account. The first hook of every episode."""

    trash_start: np.ndarray
    tool_height: float
    commands_joints: bool = False
    """True: the task gives the joint targets itself (before_command); policy, DMP and IK rest."""

    @abc.abstractmethod
    def should_terminate(self, episode: "Episode") -> bool:
        """Whether the episode is over before its time limit."""


class Episode:
    """One episode of the sweeping stack, stepped tick by tick.

    `reset()` lets the task set the world up and the hooks start; `step()` runs one control tick
    and returns its Tick (it is `sense()` then `act()`, which a caller may run apart); `done` is the
    time limit or the task's end (a controlled stop at standstill); `summary()` is the task's
    account, the gate's and the hooks'. `run()` does all.
    """

    def __init__(self, world: SweepWorld, ik: IK, gate, policy: Policy, config: SweepConfig, q_home: np.ndarray,
                 task: Task, hooks=(), realtime: bool = False):
        self.world, self.ik, self.gate, self.policy, self.config = world, ik, gate, policy, config
        self.q_home, self.task, self.realtime = q_home, task, realtime
        self.hooks = (task, *hooks)  # the task first: it sets the world up and starts the summary
        self.perceives = policy.uses_camera
        self.faults: set[FaultKind] = set()   # switched on by the fault hook; each stage fails as it would
        self.commands: list[np.ndarray] = []
        self.statuses: dict[str, int] = {}

    def reset(self) -> None:
        self.k = 0
        self.dmp = make_dmp(self.config)
        self.hold_after = self.config.max_frame_age + HOLD_AFTER_FRAMES / self.config.camera_fps
        self._run_on_ticks = round(RUN_ON_S / self.config.control_dt)
        window = self.config.perception_timeout + SLOWDOWN_S - self.hold_after
        window = max(window, self.config.control_dt)  # a camera so slow leaves no time: the stop latches
        self.phase_stop = PhaseStop(stop=STOP_SHARE * window, restart=RESTART_S)
        self.held_ticks = 0  # ticks the DMP's clock stood still
        self.q_ik = self.q_home.copy()
        wants_frames = any(hook.wants_frames for hook in self.hooks)
        crop = self.policy.crop if self.perceives else next((h.wants_crop for h in self.hooks if h.wants_crop), None)
        self.camera = FramePipeline(self.world, self.config.pipelined_frames,
                                    frame=wants_frames or (self.perceives and crop is None), crop=crop)
        self.renders = self.perceives or wants_frames or crop is not None
        self.image, self.frame_t = None, 0.0
        self.seen_xy = np.asarray(self.task.trash_start, dtype=float)
        self.F = np.zeros(3)
        self.faults.clear()
        self._failed = set()  # the hooks and stages that raised: each stopped the arm once
        self.commands.clear()
        self.statuses.clear()
        self.max_lag = 0.0  # rad, the largest |measured - commanded| after a physics step
        self.wall0 = time.perf_counter()
        self.task.initialize_episode(self)   # the world and the DMP: without them no episode can run
        for hook in self.hooks[1:]:   # one that fails stops the arm before it moves
            self._guarded(hook, hook.initialize_episode, self)

    @property
    def done(self) -> bool:
        """At the time limit or the task's end, unless a stop is still braking: the episode runs on
        to standstill (for at most RUN_ON_S more), so it never ends with the arm stopping."""
        over = self.k >= self.config.n_ticks or self.task.should_terminate(self)
        return over and (not self.gate.stopping or self.k >= self.config.n_ticks + self._run_on_ticks)

    def step(self) -> Tick:
        """One control tick: `sense` (the hooks' before_step, the camera), then `act` (the rest)."""
        return self.act(self.sense())

    def sense(self) -> Sensed:
        """The first part of tick k: the hooks' before_step and, at a camera tick, the camera and the
        perception. A caller that chooses the forcing from what the camera saw (the Gymnasium
        environment, lwr_control/env) acts after it; `act` must follow before the next `sense`."""
        k = self.k
        for hook in self.hooks:
            self._guarded(hook, hook.before_step, self, k)
        trash = self.world.trash_position()
        camera_tick = self.config.is_camera_tick(k)
        render_ns = perception_ns = None
        if camera_tick and FaultKind.CAMERA_FREEZE not in self.faults:
            render_ns, perception_ns = self._camera(k * self.config.control_dt, trash)
        return Sensed(trash, camera_tick, render_ns, perception_ns)

    def act(self, sensed: Sensed) -> Tick:
        """The rest of tick k, after `sense`: policy, DMP, IK, gate, physics and the hooks' after_step."""
        k, dt = self.k, self.config.control_dt
        t = k * dt
        s = math.nan if self.task.commands_joints else float(self.dmp.s)
        q_prev = self.q_ik
        t_control = time.perf_counter_ns()
        obs = None if self.gate.latched or self.task.commands_joints else self._guarded(self, self._control, t)
        q_target, v_target = self.q_ik, (self.q_ik - q_prev) / dt
        for hook in self.hooks:
            target = self._guarded(hook, _before_command, hook, self, q_target, v_target)
            q_target, v_target = target if target is not None else (q_target, v_target)
        cmd = self.gate.step(q_target, v_target, ages={"perception": t - self.frame_t}, measured=self.world.q)
        t_physics = time.perf_counter_ns()
        self.world.step(cmd.q, cmd.v)
        tick = Tick(k, t, s, sensed.trash, obs, self.F, cmd, sensed.camera, t_physics - t_control,
                    time.perf_counter_ns() - t_physics, sensed.render_ns, sensed.perception_ns)
        self.commands.append(cmd.q)
        self.statuses[cmd.status] = self.statuses.get(cmd.status, 0) + 1
        self.max_lag = max(self.max_lag, float(np.max(np.abs(self.world.q - cmd.q))))
        for hook in self.hooks:
            self._guarded(hook, hook.after_step, self, tick)
        self.k = k + 1
        return tick

    def _guarded(self, owner, call, *args):
        """call(*args); if it raises, the arm stops under control (once per failing owner) and the
        episode goes on to standstill: no stage may end an episode in motion."""
        try:
            return call(*args)
        except Exception as exc:
            if owner not in self._failed:
                self._failed.add(owner)
                self.gate.stop(f"{type(owner).__name__} failed: {exc}")
            return None

    def _camera(self, t: float, trash: np.ndarray) -> tuple[int | None, int | None]:
        """A camera tick: take the frame, let the policy perceive it (or the oracle see the truth).
        Returns the ns spent rendering (None: nothing rendered) and perceiving (None: not perceived)."""
        if self.realtime:
            time.sleep(max(0.0, t - (time.perf_counter() - self.wall0)))
        frame, render_ns, percept, perception_ns = None, 0, None, None
        try:
            self.seen_xy = oracle_perception(trash, self.faults)
            if self.renders:
                t_render = time.perf_counter_ns()
                frame = self.camera.shoot(t, trash)
                render_ns = time.perf_counter_ns() - t_render
                self.image = self.image if frame is None else frame.image
            if frame is not None and self.perceives and not self.gate.latched:
                t_perceive = time.perf_counter_ns()
                percept = self.policy.perceive(self.perceived(frame))
                perception_ns = time.perf_counter_ns() - t_perceive
            if percept is not None or not self.perceives:  # no answer this frame: the perception ages
                self.frame_t = t if frame is None else frame.t
        except Exception as exc:  # whatever perception does, the arm stops under control
            self.gate.stop(f"perception failed: {exc}")
            percept = None
        if self.renders:
            t_render = time.perf_counter_ns()
            self.camera.take_next()
            render_ns += time.perf_counter_ns() - t_render
        if frame is not None:
            for hook in self.hooks:
                self._guarded(hook, hook.after_frame, self, frame, percept)
        return (render_ns if self.renders else None), perception_ns

    def perceived(self, frame: Frame) -> np.ndarray:
        """What the policy perceives of a frame: the crop it asked for, or the frame."""
        return frame.image if self.policy.crop is None else frame.crop

    def _control(self, t: float) -> Observation:
        """Policy, DMP and IK for this tick; returns what the policy saw."""
        dt = self.config.control_dt
        # the forcing is held over the tick, so it is sampled at the tick's middle phase (exact
        # for the DMP's discretisation; start-of-tick sampling would lag by half a tick)
        kappa = self._clock_scale(t)
        obs = Observation(t, self.dmp.mid_tick_phase(kappa * dt) if kappa else self.dmp.s, self.image, self.seen_xy)
        try:
            F = np.asarray(self.policy.forcing(obs), dtype=float)
            if F.shape != (3,) or not math.isfinite(F @ F):
                raise ValueError(f"non-finite or malformed forcing {F}")
        except Exception as exc:
            self.gate.stop(f"{self.policy.name} policy failed: {exc}")
            F = np.zeros(3)
        self.F = F
        if kappa:
            ref = self.dmp.step(F, kappa * dt)
            self.q_ik = self.ik.step(tool_pose(ref[0], ref[1], ref[2], self.task.tool_height), self.q_ik, dt)
        else:
            self.held_ticks += 1
        return obs

    def _clock_scale(self, t: float) -> float:
        """kappa (dmp/phase_stop.py): the DMP's clock stops while the perception is old, when the gate
        may hold the arm still on it (config.gate.max_hold > 0)."""
        if self.config.gate.max_hold == 0.0:
            return 1.0
        old = t - self.frame_t > self.hold_after
        return self.phase_stop.update(old, self.config.control_dt)

    def run(self, progress=None) -> dict:
        """Reset, step until done, flush the camera; the summary. `progress(k, n)` after every tick."""
        self.reset()
        while not self.done:
            self.step()
            if progress is not None:
                progress(self.k, self.config.n_ticks)
        self.finish()
        return self.summary()

    def finish(self) -> None:
        """After the last tick: the frame still being rendered goes to the hooks."""
        last = self.camera.flush()
        if last is not None:
            for hook in self.hooks:
                self._guarded(hook, hook.after_frame, self, last, None)

    def summary(self) -> dict:
        """The stop and the audit of every command sent, the task's account and the hooks' keys."""
        dt = self.config.control_dt
        audit = audit_commands(np.vstack([self.q_home, *self.commands]), dt, self.gate.limits)  # rested at q_home
        stop = self.gate.last_stop
        out = {
            "policy": self.policy.name,
            "stop_reason": stop.reason if stop is not None else None,
            "stop": None if stop is None else {"check": stop.check, "t_request_s": stop.t_request,
                                               "duration_s": stop.duration, "max_distance_rad": stop.max_distance,
                                               "predicted_duration_s": stop.predicted_duration,
                                               "predicted_max_distance_rad": stop.predicted_max_distance},
            "max_tracking_error_rad": self.max_lag,
            "following_error": {"max_rad": self.max_lag, "bound_rad": _following_bound(self.gate),
                                "stopped": stop is not None and stop.check == "following-error"},
            "statuses": dict(self.statuses),
            "held_s": self.held_ticks * dt,
            "violations": audit.violations,
        }
        for hook in self.hooks:
            out.update(hook.summary(self))
        out["sim_time_s"] = len(self.commands) * dt
        out["wall_time_s"] = time.perf_counter() - self.wall0
        return out


def _before_command(hook: Hook, episode: Episode, q_target, v_target):
    """The hook's (q, v) for the gate, or None to keep the targets; unpacked here so that a hook
    returning anything else has failed (_guarded) rather than broken the tick."""
    target = hook.before_command(episode, q_target, v_target)
    if target is None:
        return None
    q, v = target
    return q, v


def _following_bound(gate) -> float | None:
    """The gate's following-error bound (rad), None if it has no such check."""
    bounds = [c.bound for c in gate.measurement_checks if c.name == "following-error"]
    return bounds[0] if bounds else None


def oracle_perception(trash_position: np.ndarray, faults: set) -> np.ndarray:
    """The perception stage for the oracle policies: the trash's true (x, y) in the frame's instant,
    as a perfect tracker would give it; injected faults make it fail the ways a real one can."""
    if FaultKind.PERCEPTION_CRASH in faults:
        raise PerceptionCrash("perception crashed (injected fault)")
    xy = np.full(2, np.nan) if FaultKind.PERCEPTION_NAN in faults else trash_position[:2].copy()
    if not math.isfinite(xy @ xy):
        raise ValueError(f"non-finite result {xy}")
    return xy

