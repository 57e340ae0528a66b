"""Stops when the data the target is made from grows too old, unless the target comes to rest.

The control loop reports, on any tick, the age (s) of each source's latest
result: ``gate.step(q, ages={"perception": now - frame_stamp})``. Between
reports a source ages with the gate's clock, so a loop that stops reporting
trips the watchdog as surely as one that reports stale data. Every source
starts fresh when the gate is made.

A source older than its limit latches a stop, as it always did, when the
target moves on. A target on old data may instead come to rest: within
SLOWDOWN_S past the limit, never faster than on the first tick past it (its
velocity, or none: approached to rest), then standing exactly where it came
to rest. The arm is held there (a monitored standstill: any move of the
target latches the stop) until ``max_hold`` seconds past the limit, and
follows again once every source is fresh. ``max_hold`` 0 latches at the
limit whatever the target.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from safety.bounds import bounded
from safety.checks.base import TargetCheck
from safety.records import Target


SLOWDOWN_S = 0.1
"""s past the limit a target on old data may take to come to rest: less than the gate's own brake
takes from sweeping speed (0.14 s seen), so it moves blind no longer than a stop would."""


class Watchdog(TargetCheck):
    name = "watchdog"

    def __init__(self, max_age: Mapping[str, float], max_hold: float = 0.0):
        self.max_age = {source: bounded("max_age", limit, f"max_age[{source!r}]") for source, limit in max_age.items()}
        self.max_hold = bounded("max_hold", max_hold)
        self._stamp = {source: 0.0 for source in self.max_age}
        self._fresh()

    def _fresh(self) -> None:
        self._ceiling: float | None = None   # the target's speed on the first tick past a limit
        self._rest_q: np.ndarray | None = None  # where it came to rest on old data

    def rearm(self, q: np.ndarray) -> None:
        self._fresh()

    def fault(self, target: Target, t: float) -> str | None:
        for source, age in target.ages.items():
            if source in self._stamp:
                # a negative age (a stamp from the future) is as unreadable as a NaN: stale
                self._stamp[source] = t - age if math.isfinite(age) and age >= 0.0 else -math.inf
        stale = [(source, t - self._stamp[source], limit) for source, limit in self.max_age.items()
                 if t - self._stamp[source] > limit]
        if not stale:
            self._fresh()
            return None
        source, age, limit = max(stale, key=lambda item: item[1] - item[2])  # the farthest past its limit
        over = age - limit
        if not self._comes_to_rest(target, over):
            return f"{source} is {age:.3f} s old (limit {limit:.3f} s)"
        if over > self.max_hold:
            return f"{source} is {age:.3f} s old (limit {limit:.3f} s, then held still {self.max_hold:.3f} s)"
        return None

    def _comes_to_rest(self, target: Target, over: float) -> bool:
        """The target on old data, `over` s past the limit, slows to rest in time or stands at rest."""
        if self.max_hold == 0.0 or not np.all(np.isfinite(target.q)):
            return False
        speed = 0.0 if target.v is None else float(np.max(np.abs(target.v)))
        if not math.isfinite(speed):
            return False
        self._ceiling = speed if self._ceiling is None else self._ceiling
        if speed > 0.0:
            return self._rest_q is None and speed <= self._ceiling and over <= SLOWDOWN_S
        if self._rest_q is None:
            self._rest_q = target.q.copy()
        return target.q.shape == self._rest_q.shape and bool(np.array_equal(target.q, self._rest_q))
