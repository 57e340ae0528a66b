"""Stops when the data the target is made from grows too old.

The control loop reports, on any tick, the age (s) of each source's latest
result: ``gate.step(q, ages={"perception": now - frame_stamp})``. Between
reports a source ages with the gate's clock, so a loop that stops reporting
trips the watchdog as surely as one that reports stale data. Every source
starts fresh when the gate is made.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from safety.bounds import bounded
from safety.checks.base import TargetCheck
from safety.records import Target


class Watchdog(TargetCheck):
    name = "watchdog"

    def __init__(self, max_age: Mapping[str, float]):
        self.max_age = {source: bounded("max_age", limit, f"max_age[{source!r}]") for source, limit in max_age.items()}
        self._stamp = {source: 0.0 for source in self.max_age}

    def fault(self, target: Target, t: float) -> str | None:
        for source, age in target.ages.items():
            if source in self._stamp:
                # a negative age (a stamp from the future) is as unreadable as a NaN: stale
                self._stamp[source] = t - age if math.isfinite(age) and age >= 0.0 else -math.inf
        for source, limit in self.max_age.items():
            age = t - self._stamp[source]
            if age > limit:
                return f"{source} is {age:.3f} s old (limit {limit:.3f} s)"
        return None
