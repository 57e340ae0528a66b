"""The safety gate: every command sent to the arm passes through ``SafetyGate.step``."""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from safety.bounds import bounded
from safety.braking import BrakeProfile, braking_time_and_distance, coast_velocity
from safety.checks import (
    CommandCheck,
    FiniteCheck,
    FollowingErrorCheck,
    MeasuredWorkspaceCheck,
    MeasurementCheck,
    PositionLimitCheck,
    RateCheck,
    TargetCheck,
    Watchdog,
    WorkspaceCheck,
)
from safety.compiled import kernel
from safety.goal import goal_acceleration, goal_position_and_velocity
from safety.limits import JointLimits
from safety.planner import PlannerError, RuckigPlanner
from safety.tracker import JerkTracker
from safety.records import LIMITED, OK, STOPPED, STOPPING, Command, JointState, StopRecord, Target, fault

logger = logging.getLogger(__name__)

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
        max_hold: seconds past those limits the watchdog holds a target that
            came to rest before it latches (0: at the limits).
        workspace: Cartesian workspace check; None disables it. With a
            measurement, the measured tool is checked against its box too.
        following_error: rad the measured joints may lag the last command
            (see :mod:`safety.checks.following`) for ``following_ticks``
            ticks; None disables it. Measurement checks run on the ticks
            whose ``step`` is given the measured joints.

    Rate bound, watchdog ages and hold and following error are held within
    :data:`safety.bounds.BOUNDS`: a value that would switch the check off is
    refused.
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
        max_hold: float = 0.0,
        workspace: WorkspaceCheck | None = None,
        following_error: float | None = None,
        following_ticks: int = 5,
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
        self._compose_checks(q0, max_target_step, max_age, max_hold, workspace, following_error, following_ticks)
        self._planner = RuckigPlanner(limits, dt)
        self._tracker = JerkTracker(limits, dt)
        self._v_max, self._a_max, self._j_max = (np.array(x, dtype=float) for x in (limits.v_max, limits.a_max,
                                                                                    limits.j_max))
        self._zeros = np.zeros(n)
        self._v_goal_last = self._zeros
        self._state = JointState(q0, self._zeros, self._zeros)
        self._ticks = 0
        # stop requests from any thread or a signal handler: a deque's append and popleft need no
        # lock, and a lock here could deadlock a handler that interrupts the loop inside step
        self._requests: deque[str] = deque()
        self._stop: _Stop | None = None
        self._reasons: tuple[str, ...] = ()
        self.last_stop: StopRecord | None = None
        """Account of the latest stop that reached standstill."""

    def _compose_checks(self, q0, max_target_step, max_age, max_hold, workspace, following_error, following_ticks) -> None:
        """The three kinds of check (safety/checks/base.py) from the constructor's settings, each held
        within its hard bound (safety/bounds.py)."""
        self.target_checks: list[TargetCheck] = [FiniteCheck(q0.size)]
        if max_target_step is not None:
            for step in np.ravel(max_target_step):
                bounded("max_target_step", float(step))
            self.target_checks.append(RateCheck(max_target_step, q0))
        if max_age:
            self.target_checks.append(Watchdog(max_age, max_hold))
        self.command_checks: list[CommandCheck] = [PositionLimitCheck(self.lower, self.upper)]
        self.measurement_checks: list[MeasurementCheck] = []
        if following_error is not None:
            bounded("following_time", following_ticks * self.dt, "following_ticks * dt")
            self.measurement_checks.append(FollowingErrorCheck(bounded("following_error", following_error),
                                                               following_ticks))
        if workspace is not None:
            self.command_checks.append(workspace)
            self.measurement_checks.append(MeasuredWorkspaceCheck(workspace))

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

    @property
    def stopping(self) -> bool:
        """A stop has been requested or is braking: the arm is not at standstill yet."""
        return bool(self._requests) or (self._stop is not None and self._stop.record is None)

    def stop(self, reason: str = "stop button") -> None:
        """Request a controlled stop (IEC 60204-1 category 2), latched until ``reset()``."""
        self._requests.append(str(reason))
        logger.warning("safety gate: stop requested (%s)", reason)

    def reset(self) -> bool:
        """Release a latched stop. Returns False, and changes nothing, unless at standstill.

        Returns True when the gate follows targets again (also when no stop
        was latched). The rate check then measures the next target from the
        standstill position.
        """
        if self.stopping:
            logger.warning("safety gate: reset refused, the arm is not at standstill")
            return False
        if self._stop is None:
            return True
        self._stop = None
        for check in (*self.target_checks, *self.measurement_checks):
            check.rearm(self._state.q)
        logger.info("safety gate: reset, following targets again")
        return True

    def step(self, q_target, v_target=None, ages: Mapping[str, float] | None = None, measured=None) -> Command:
        """The command for the next tick. Never raises.

        Args:
            q_target: joint angles the control loop asks for (n,).
            v_target: their velocity where known (the IK's dq/dt), else None
                (the target is then approached to rest).
            ages: seconds since each watched source's latest result, e.g.
                ``{"perception": 0.012}``; sources left out keep ageing.
            measured: the joint angles measured now, before this command
                (n,), for the measurement checks; None skips them.
        """
        try:
            return self._step(q_target, v_target, ages, measured)
        except Exception:  # the control loop must get a command whatever happened
            logger.exception("safety gate: internal error")
            if self._stop is None:
                self._latch("internal", "internal error in the safety gate", fault("internal"))
            return self._stop_tick()

    def _step(self, q_target, v_target, ages, measured) -> Command:
        request = None
        while self._requests:  # the first request names the stop; later ones find it latched
            reason = self._requests.popleft()
            request = reason if request is None else request
        if self._stop is None and request is not None:
            self._latch("stop", request, None)
        t = self.time + self.dt
        if self._stop is None and measured is not None:
            q_measured = _vector(measured)
            for check in self.measurement_checks:
                message = check.fault(q_measured, self._state)
                if message is not None:
                    self._latch(check.name, message, fault(check.name))
                    break
        if self._stop is not None:
            return self._stop_tick()

        target = _as_target(q_target, v_target, ages)
        for check in self.target_checks:
            message = check.fault(target, t)
            if message is not None:
                self._latch(check.name, message, fault(check.name))
                return self._stop_tick()

        q_goal, v_goal, clipped = self._goal(target)
        reasons = ("target_clipped",) if clipped else ()
        a_goal = goal_acceleration(v_goal, self._v_goal_last, self._a_max, self.dt)
        self._v_goal_last = v_goal
        try:
            if self._tracker.captures(self._state, q_goal, v_goal):
                candidate = self._tracker.step(self._state, q_goal, v_goal, a_goal)
            else:
                candidate = self._planner.step(self._state, q_goal, v_goal, a_goal)
            if not _plausible(candidate.q, candidate.v, candidate.a, self._v_max, self._a_max, self._j_max):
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

    def _goal(self, target: Target) -> tuple[np.ndarray, np.ndarray, bool]:
        """See safety.goal; a target without velocity is approached to rest."""
        v = self._zeros if target.v is None else target.v
        return goal_position_and_velocity(target.q, v, self.lower, self.upper, self._v_max, self._a_max,
                                          self._j_max)

    def _brake_from(self, s: JointState) -> BrakeProfile:
        return BrakeProfile(s.q, s.v, s.a, self._a_max, self._j_max)

    def _brake(self) -> JointState:
        return JointState(*self._brake_from(self._state).at(self.dt))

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


@kernel
def _plausible(q, v, a, v_max, a_max, j_max) -> bool:
    """Finite, within the velocity and acceleration limits (to PLAUSIBLE_RTOL), and meeting the
    brake's precondition: zeroing the acceleration at full jerk stays within v_max."""
    slack = 1.0 + PLAUSIBLE_RTOL
    for i in range(q.size):
        v_bound = v_max[i] * slack
        if not (np.isfinite(q[i]) and abs(v[i]) <= v_bound and abs(a[i]) <= a_max[i] * slack):
            return False
        if abs(coast_velocity(v[i], a[i], j_max[i])) > v_bound:
            return False
    return True


def _vector(value) -> np.ndarray:
    """`value` as a float array; something unreadable as [nan], which every check refuses."""
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        return np.array([np.nan])


def _as_target(q_target, v_target, ages) -> Target:
    def age(value) -> float:
        try:
            return float(value)
        except (TypeError, ValueError, OverflowError):
            return math.nan  # the watchdog treats an unreadable age as stale

    return Target(
        _vector(q_target),
        None if v_target is None else _vector(v_target),
        {} if ages is None else {str(k): age(v) for k, v in ages.items()},
    )
