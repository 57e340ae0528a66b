"""The gate's plain records: joint state, the command of one tick, a stop's account."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

OK = "ok"
"""Following the target with Ruckig's time-optimal, jerk-limited motion."""
LIMITED = "limited"
"""Moving, but not as the target asks; ``Command.reasons`` says why."""
STOPPING = "stopping"
"""A controlled stop is braking; targets are ignored."""
STOPPED = "stopped"
"""A controlled stop holds the arm at standstill until ``SafetyGate.reset()``."""
FAULT_PREFIX = "fault:"
"""Prefix of the status of the tick on which a check latched a stop, e.g. ``fault:rate``."""


def fault(check: str) -> str:
    return FAULT_PREFIX + check


@dataclass(frozen=True)
class JointState:
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray

    @property
    def at_rest(self) -> bool:
        return not (any(self.v.tolist()) or any(self.a.tolist()))


@dataclass(frozen=True)
class Target:
    """What the control loop asks for on one tick."""

    q: np.ndarray
    v: np.ndarray | None = None
    ages: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Command:
    """The command of one tick: send q (v, a are its exact derivatives) to the arm."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    t: float
    """Gate clock: ticks since construction times dt (s)."""
    status: str
    reasons: tuple[str, ...] = ()
    """Which parts fired this tick: "target_clipped", "position_limit",
    "ruckig", or the check that latched a stop ("finite", "rate", "watchdog",
    "workspace", "following-error", "measured-workspace", "stop",
    "internal")."""


@dataclass(frozen=True)
class StopRecord:
    """Account of one controlled stop, from the tick its request was taken to standstill."""

    reason: str
    check: str
    """"stop" for ``SafetyGate.stop()``, else the check that latched it."""
    t_request: float
    t_standstill: float
    distance: np.ndarray
    """Path length travelled by each joint (rad)."""
    predicted_duration: float = float("nan")
    """The braking time predicted from the limits and the state the stop was taken in (s)."""
    predicted_max_distance: float = float("nan")
    """The largest joint travel predicted likewise (rad)."""

    @property
    def duration(self) -> float:
        return self.t_standstill - self.t_request

    @property
    def max_distance(self) -> float:
        return float(np.max(self.distance))
