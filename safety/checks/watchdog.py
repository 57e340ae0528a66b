"""Stops when the data the target is made from grows too old, unless the target holds still.

The control loop reports, on any tick, the age (s) of each source's latest
result: ``gate.step(q, ages={"perception": now - frame_stamp})``. Between
reports a source ages with the gate's clock, so a loop that stops reporting
trips the watchdog as surely as one that reports stale data. Every source
starts fresh when the gate is made.

A source older than its limit latches a stop, as it always did, when the
target moves. A target that stands exactly where it stood on the last tick
with every source fresh, at zero velocity, is not made from the old data: the
arm is held there (a monitored standstill: any move of the target latches the
stop) for at most ``max_hold`` seconds past the limit, and follows again once
every source is fresh. ``max_hold`` 0 latches at the limit whatever the target.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from safety.bounds import bounded
from safety.checks.base import TargetCheck
from safety.records import Target


class Watchdog(TargetCheck):
    name = "watchdog"

    def __init__(self, max_age: Mapping[str, float], max_hold: float = 0.0):
        self.max_age = {source: bounded("max_age", limit, f"max_age[{source!r}]") for source, limit in max_age.items()}
        self.max_hold = bounded("max_hold", max_hold)
        self._stamp = {source: 0.0 for source in self.max_age}
        self._fresh_q: np.ndarray | None = None  # the target of the last tick with every source fresh

    def rearm(self, q: np.ndarray) -> None:
        self._fresh_q = np.array(q, dtype=float)

    def fault(self, target: Target, t: float) -> str | None:
        for source, age in target.ages.items():
            if source in self._stamp:
                # a negative age (a stamp from the future) is as unreadable as a NaN: stale
                self._stamp[source] = t - age if math.isfinite(age) and age >= 0.0 else -math.inf
        stale = [(source, t - self._stamp[source], limit) for source, limit in self.max_age.items()
                 if t - self._stamp[source] > limit]
        if not stale:
            self._fresh_q = target.q.copy()
            return None
        still = self._holds_still(target)
        for source, age, limit in stale:
            if not still:
                return f"{source} is {age:.3f} s old (limit {limit:.3f} s)"
            if age > limit + self.max_hold:
                return f"{source} is {age:.3f} s old (limit {limit:.3f} s, then held still {self.max_hold:.3f} s)"
        return None

    def _holds_still(self, target: Target) -> bool:
        if self.max_hold == 0.0 or self._fresh_q is None or target.q.shape != self._fresh_q.shape:
            return False
        return bool(np.array_equal(target.q, self._fresh_q) and (target.v is None or not np.any(target.v)))
