"""The safety gate: every command sent to the arm passes through ``SafetyGate.step``."""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from safety.braking import BrakeProfile, braking_time_and_distance, stop_interval
from safety.checks import (
    CommandCheck,
    FiniteCheck,
    PositionLimitCheck,
    RateCheck,
    TargetCheck,
    Watchdog,
    WorkspaceCheck,
)
from safety.limits import JointLimits
from safety.planner import PlannerError, RuckigPlanner
from safety.tracker import JerkTracker
from safety.records import LIMITED, OK, STOPPED, STOPPING, Command, JointState, StopRecord, Target, fault

logger = logging.getLogger(__name__)

GOAL_INSET = 1e-6
"""rad by which clipped goals stay inside [lower, upper]."""

PLAUSIBLE_RTOL = 1e-9
"""Relative slack on Ruckig's velocity and acceleration before its output counts as a failure."""


@dataclass
class _Stop:
    check: str
    reason: str
    t_request: float
    distance: np.ndarray
    first_status: str | None
    predicted: tuple[float, float]
    record: StopRecord | None = None


class SafetyGate:
    """Turns whatever target the control loop produces into a safe joint command.

    Each tick: a latched stop brakes; otherwise the target checks judge the
    target (a failure latches a controlled stop), Ruckig moves one tick
    towards the target clipped into the position bounds, and the command
    checks judge that candidate with the brake that would follow it. A
    candidate that fails is replaced by one tick of the gate's own brake,
    which is also what a stop runs. The commands are samples of one
    continuous motion within the velocity, acceleration and jerk limits, so
    their finite differences are too.

    ``step`` and ``reset`` belong to the control loop's thread; ``stop`` may
    be called from any thread (the stop hook's server does) and takes effect
    at the next ``step``.

    Args:
        limits: joint limits.
        dt: control period (s).
        q0: measured joint angles at start; must lie within the bounds.
        margin: rad kept clear of q_min and q_max (scalar or per joint).
        max_target_step: rate check bound, rad per tick (scalar or per
            joint); None disables the check.
        max_age: watchdog limits, seconds per source name (see
            :mod:`safety.checks.watchdog`); None or empty disables it.
        workspace: Cartesian workspace check; None disables it.
    """

    def __init__(
        self,
        limits: JointLimits,
        dt: float,
        q0,
        *,
        margin=0.02,
        max_target_step=0.2,
        max_age: Mapping[str, float] | None = None,
        workspace: WorkspaceCheck | None = None,
    ):
        if not (np.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt}")
        n = limits.dof
        margin = np.broadcast_to(np.asarray(margin, dtype=float), (n,))
        if not np.all(margin >= 0.0):
            raise ValueError(f"margin must be non-negative, got {margin}")
        self.lower = limits.q_min + margin
        self.upper = limits.q_max - margin
        if not np.all(self.lower < self.upper):
            raise ValueError(f"margin {margin} leaves no room between q_min and q_max")
        q0 = np.array(q0, dtype=float)
        if q0.shape != (n,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 must be {n} finite joint angles, got {q0}")
        outside = np.flatnonzero((q0 < self.lower) | (q0 > self.upper))
        if outside.size:
            raise ValueError(
                f"q0 outside [q_min + margin, q_max - margin] on joints {outside.tolist()}: "
                f"{q0[outside]} not in [{self.lower[outside]}, {self.upper[outside]}]"
            )
        self.limits = limits
        self.dt = float(dt)
        self.target_checks: list[TargetCheck] = [FiniteCheck(n)]
        if max_target_step is not None:
            self.target_checks.append(RateCheck(max_target_step, q0))
        if max_age:
            self.target_checks.append(Watchdog(max_age))
        self.command_checks: list[CommandCheck] = [PositionLimitCheck(self.lower, self.upper, limits)]
        if workspace is not None:
            self.command_checks.append(workspace)
        self._planner = RuckigPlanner(limits, dt)
        self._tracker = JerkTracker(limits, dt)
        self._v_goal_last = [0.0] * limits.dof
        self._a_goal_cap = (0.9 * np.asarray(limits.a_max, dtype=float)).tolist()
        self._lower, self._upper = self.lower.tolist(), self.upper.tolist()
        self._goal_lower, self._goal_upper = self.lower + GOAL_INSET, self.upper - GOAL_INSET
        self._limit_lists = (limits.v_max.tolist(), limits.a_max.tolist(), limits.j_max.tolist())
        # reach_bound's (|a| + 2 a_max) / j_max at a = 0, per joint
        self._reach_terms = [(0.0 + 2.0 * a_max) / j_max for a_max, j_max in zip(*self._limit_lists[1:])]
        slack = 1.0 + PLAUSIBLE_RTOL
        # the plausibility bounds, multiplied out once (the same floats as multiplying every tick)
        self._plausible_limits = [(v_max * slack, a_max * slack, 2.0 * j_max)
                                  for v_max, a_max, j_max in zip(*self._limit_lists)]
        self._zeros = np.zeros(n)
        self._state = JointState(q0, self._zeros, self._zeros)
        self._ticks = 0
        self._lock = threading.Lock()
        self._request: str | None = None
        self._stop: _Stop | None = None
        self._reasons: tuple[str, ...] = ()
        self.last_stop: StopRecord | None = None
        """Account of the latest stop that reached standstill."""

    @property
    def state(self) -> JointState:
        """The last command (the initial rest state before the first step)."""
        return self._state

    @property
    def time(self) -> float:
        """Gate clock: ticks so far times dt (s)."""
        return self._ticks * self.dt

    @property
    def latched(self) -> bool:
        """A controlled stop is in effect (braking or holding) until ``reset()``."""
        return self._stop is not None

    @property
    def standstill(self) -> bool:
        """A controlled stop has brought the arm to rest and holds it there."""
        return self._stop is not None and self._stop.record is not None

    def stop(self, reason: str = "stop button") -> None:
        """Request a controlled stop (IEC 60204-1 category 2), latched until ``reset()``."""
        with self._lock:
            if self._request is None:
                self._request = str(reason)
        logger.warning("safety gate: stop requested (%s)", reason)

    def reset(self) -> bool:
        """Release a latched stop. Returns False, and changes nothing, unless at standstill.

        Returns True when the gate follows targets again (also when no stop
        was latched). The rate check then measures the next target from the
        standstill position.
        """
        with self._lock:
            if self._request is not None or (self._stop is not None and self._stop.record is None):
                logger.warning("safety gate: reset refused, the arm is not at standstill")
                return False
            if self._stop is None:
                return True
            self._stop = None
        for check in self.target_checks:
            check.rearm(self._state.q)
        logger.info("safety gate: reset, following targets again")
        return True

    def step(self, q_target, v_target=None, ages: Mapping[str, float] | None = None) -> Command:
        """The command for the next tick. Never raises.

        Args:
            q_target: joint angles the control loop asks for (n,).
            v_target: their velocity where known (the IK's dq/dt), else None
                (the target is then approached to rest).
            ages: seconds since each watched source's latest result, e.g.
                ``{"perception": 0.012}``; sources left out keep ageing.
        """
        try:
            return self._step(q_target, v_target, ages)
        except Exception:  # the control loop must get a command whatever happened
            logger.exception("safety gate: internal error")
            if self._stop is None:
                self._latch("internal", "internal error in the safety gate", fault("internal"))
            return self._stop_tick()

    def _step(self, q_target, v_target, ages) -> Command:
        with self._lock:
            request, self._request = self._request, None
        if self._stop is None and request is not None:
            self._latch("stop", request, None)
        if self._stop is not None:
            return self._stop_tick()

        target = _as_target(q_target, v_target, ages)
        t = self.time + self.dt
        for check in self.target_checks:
            message = check.fault(target, t)
            if message is not None:
                self._latch(check.name, message, fault(check.name))
                return self._stop_tick()

        q_goal, v_goal, clipped = self._goal(target)
        reasons = ("target_clipped",) if clipped else ()
        a_goal = self._goal_acceleration(v_goal)
        try:
            if self._tracker.captures(self._state, q_goal, v_goal):
                candidate = self._tracker.step(self._state, q_goal, v_goal, a_goal)
            else:
                candidate = self._planner.step(self._state, np.array(q_goal), np.array(v_goal), np.array(a_goal))
            if not self._plausible(candidate):
                raise PlannerError(f"implausible output q={candidate.q} v={candidate.v} a={candidate.a}")
        except Exception as error:  # Ruckig raises on some valid inputs; brake instead
            if "ruckig" not in self._reasons:
                logger.warning("safety gate: Ruckig failed, braking: %.200s", str(error).strip() or repr(error))
                logger.debug("safety gate: Ruckig failure in full: %s", error)
            return self._brake_tick(LIMITED, reasons + ("ruckig",))

        brake = self._brake_from(candidate)
        for check in self.command_checks:
            if not check.admits(candidate, brake):
                if check.latches:
                    self._latch(check.name, "the command or its stop would leave the allowed set", fault(check.name))
                    return self._stop_tick()
                return self._brake_tick(LIMITED, reasons + (check.name,))
        return self._commit(candidate, LIMITED if reasons else OK, reasons)

    def _goal(self, target: Target) -> tuple[list[float], list[float], bool]:
        # goals stop GOAL_INSET inside the bounds: a time-optimal approach to a goal exactly on a bound
        # carries rounding that the brake check sees as crossing it, and the joint would never arrive
        q_goal = np.minimum(np.maximum(target.q, self._goal_lower), self._goal_upper).tolist()
        clipped = q_goal != target.q.tolist()
        if target.v is None:
            return q_goal, self._zeros, clipped
        v_goal = []
        for q, q_asked, v, lower, upper, v_max, a_max, j_max, rest_term in zip(
            q_goal, target.q.tolist(), target.v.tolist(), self._lower, self._upper, *self._limit_lists,
            self._reach_terms
        ):
            if q != q_asked:
                v = 0.0
            elif -v_max > v:  # min(max(v, -v_max), v_max) as comparisons: cheaper, the same floats
                v = -v_max
            elif v_max < v:
                v = v_max
            # A goal velocity whose own brake leaves the bounds cannot be met there.
            if v != 0.0:
                # reach_bound(v, 0.0, a_max, j_max) with its constant term precomputed (the same floats)
                speed = abs(v)
                reach = speed * (rest_term + speed / a_max)
                if not (lower <= q - reach and q + reach <= upper):
                    lowest, highest = stop_interval(q, v, 0.0, a_max, j_max)
                    if lowest < lower or highest > upper:
                        v = 0.0
            v_goal.append(v)
        return q_goal, v_goal, clipped or v_goal != target.v.tolist()

    def _goal_acceleration(self, v_goal: list[float]) -> list[float]:
        """The target's acceleration, estimated from its last two velocities and capped at 90 % of the
        limit; a goal at rest (or held back at a bound) is not accelerating."""
        a = []
        for v, v0, cap in zip(v_goal, self._v_goal_last, self._a_goal_cap):
            if v == 0.0:
                a.append(0.0)
                continue
            estimate = (v - v0) / self.dt
            # min(max(estimate, -cap), cap) as comparisons: the same floats, without two builtin calls
            a.append(-cap if -cap > estimate else (cap if cap < estimate else estimate))
        self._v_goal_last = v_goal
        return a

    def _plausible(self, s: JointState) -> bool:
        for q, v, a, (v_bound, a_bound, two_j_max) in zip(s.q.tolist(), s.v.tolist(), s.a.tolist(),
                                                          self._plausible_limits):
            # the last term is the brake's precondition: zeroing a stays within v_max
            if not (math.isfinite(q) and abs(v) <= v_bound and abs(a) <= a_bound):
                return False
            if abs(v + a * abs(a) / two_j_max) > v_bound:
                return False
        return True

    def _brake_from(self, s: JointState) -> BrakeProfile:
        # BrakeProfile.from_state on the limits' lists made once, not converted every tick
        return BrakeProfile(s.q.tolist(), s.v.tolist(), s.a.tolist(), self._limit_lists[1], self._limit_lists[2])

    def _brake(self) -> JointState:
        q, v, a = self._brake_from(self._state).at(self.dt)
        return JointState(np.array(q), np.array(v), np.array(a))

    def _brake_tick(self, status: str, reasons: tuple[str, ...]) -> Command:
        return self._commit(self._brake(), status, reasons)

    def _latch(self, check: str, message: str, first_status: str | None) -> None:
        reason = message if check == "stop" else f"{check}: {message}"
        t_pred, d_pred = braking_time_and_distance(self._state.v, self._state.a, self.limits)
        self._stop = _Stop(check, reason, self.time, np.zeros(self.limits.dof), first_status,
                           (float(np.max(t_pred)), float(np.max(d_pred))))
        logger.warning("safety gate: controlled stop at t=%.3f s (%s)", self.time, reason)

    def _stop_tick(self) -> Command:
        stop = self._stop
        new = self._brake()
        status = stop.first_status or (STOPPED if stop.record is not None else STOPPING)
        stop.first_status = None
        if stop.record is None:
            stop.distance += np.abs(new.q - self._state.q)
            if new.at_rest:
                stop.record = StopRecord(stop.reason, stop.check, stop.t_request, self.time + self.dt,
                                         stop.distance.copy(), *stop.predicted)
                self.last_stop = stop.record
                logger.warning(
                    "safety gate: standstill after %.3f s, %.4f rad at most (%s)",
                    stop.record.duration,
                    stop.record.max_distance,
                    stop.reason,
                )
                if status == STOPPING:
                    status = STOPPED
        return self._commit(new, status, (stop.check,))

    def _commit(self, state: JointState, status: str, reasons: tuple[str, ...]) -> Command:
        for array in (state.q, state.v, state.a):
            array.setflags(write=False)
        self._state = state
        self._ticks += 1
        if reasons != self._reasons:
            if reasons and self._stop is None:
                logger.info("safety gate: %s at t=%.3f s (%s)", status, self.time, ", ".join(reasons))
            elif not reasons:
                logger.info("safety gate: following the target at t=%.3f s", self.time)
            self._reasons = reasons
        return Command(state.q, state.v, state.a, self.time, status, reasons)


def _as_target(q_target, v_target, ages) -> Target:
    def vector(value):
        try:
            return np.array(value, dtype=float)
        except (TypeError, ValueError):
            return np.array([np.nan])

    def age(value) -> float:
        try:
            return float(value)
        except (TypeError, ValueError):
            return math.nan  # the watchdog treats an unreadable age as stale

    return Target(
        vector(q_target),
        None if v_target is None else vector(v_target),
        {} if ages is None else {str(k): age(v) for k, v in ages.items()},
    )
