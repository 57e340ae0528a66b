"""Stops when the data the target is made from grows too old, unless the target comes to rest.

The control loop reports, on any tick, the age (s) of each source's latest
result: ``gate.step(q, ages={"perception": now - frame_stamp})``. Between
reports a source ages with the gate's clock, so a loop that stops reporting
trips the watchdog as surely as one that reports stale data. Every source
starts fresh when the gate is made.

A source older than its limit latches a stop, as it always did, when the
target moves on. A target on old data may instead come to rest: slowing down
at least linearly from its speed on the last tick with every source fresh to 0
at SLOWDOWN_S past the limit (its speed: the larger of its velocity, or 0
without one, and how fast its position moved since the last tick), then
standing exactly where it came to rest. The arm is held there (a monitored standstill: any move
of the target latches the stop) until ``max_hold`` seconds past the limit, and
follows again once every source is fresh. After a reset on old data the
target must stand where the arm stands. ``max_hold`` 0 latches at the limit
whatever the target.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from safety.bounds import bounded
from safety.checks.base import TargetCheck
from safety.records import Target


SLOWDOWN_S = 0.1
"""s past the limit by which a target on old data must be at rest: it moves blind less far than the
gate's own brake from the speed it has at the limit (0.14 s seen from sweeping speed, on a linear
slope at best: half the way of the same time at full speed)."""
SPEED_TOL = 1e-3  # rad/s above the linear slope, for the rounding of a target's finite differences


class Watchdog(TargetCheck):
    name = "watchdog"

    def __init__(self, max_age: Mapping[str, float], max_hold: float = 0.0):
        self.max_age = {source: bounded("max_age", limit, f"max_age[{source!r}]") for source, limit in max_age.items()}
        self.max_hold = bounded("max_hold", max_hold)
        self._stamp = {source: 0.0 for source in self.max_age}
        # (time, target) of the last tick, and of the last fresh tick and the one before it: their
        # speed is worked out only once a source is past its limit, not on every fresh tick
        self._last: tuple[float, Target] | None = None
        self._fresh_ticks: tuple = (None, None)
        self._fresh_speed: float | None = 0.0  # the target's speed on the last fresh tick (None: not yet known)
        self._rest_q: np.ndarray | None = None  # where it came to rest on old data

    def rearm(self, q: np.ndarray) -> None:
        """After a reset the arm stands at q: on old data the target must stand there too."""
        self._fresh_speed, self._rest_q, self._last = 0.0, np.array(q, dtype=float), None

    def fault(self, target: Target, t: float) -> str | None:
        for source, age in target.ages.items():
            if source in self._stamp:
                # a negative age (a stamp from the future) is as unreadable as a NaN: stale
                self._stamp[source] = t - age if math.isfinite(age) and age >= 0.0 else -math.inf
        last, self._last = self._last, (t, target)
        stale = [(source, t - self._stamp[source], limit) for source, limit in self.max_age.items()
                 if t - self._stamp[source] > limit]
        if not stale:
            self._fresh_ticks, self._fresh_speed, self._rest_q = (last, self._last), None, None
            return None
        if self._fresh_speed is None:  # the first tick past a limit
            self._fresh_speed = _speed(*self._fresh_ticks)
        source, age, limit = max(stale, key=lambda item: item[1] - item[2])  # the farthest past its limit
        over = age - limit
        if not self._comes_to_rest(target, _speed(last, self._last), over):
            return f"{source} is {age:.3f} s old (limit {limit:.3f} s)"
        if over > self.max_hold:
            return f"{source} is {age:.3f} s old (limit {limit:.3f} s, then held still {self.max_hold:.3f} s)"
        return None

    def _comes_to_rest(self, target: Target, speed: float, over: float) -> bool:
        """The target on old data, `over` s past the limit, slows to rest in time or stands at rest."""
        if self.max_hold == 0.0 or not math.isfinite(speed):
            return False
        if speed > 0.0:
            slope = self._fresh_speed * max(0.0, 1.0 - over / SLOWDOWN_S)
            return self._rest_q is None and over <= SLOWDOWN_S and speed <= slope + SPEED_TOL
        if self._rest_q is None:
            self._rest_q = target.q.copy()
        return target.q.shape == self._rest_q.shape and bool(np.array_equal(target.q, self._rest_q))


def _speed(before, now) -> float:
    """The larger of |v| and |q - q_before| / (t - t_before) over the joints of the target of `now`,
    a (time, target) after `before` (None: |v| alone); inf: unreadable."""
    t, target = now
    speed = 0.0 if target.v is None else float(np.max(np.abs(target.v)))
    if before is not None:
        t0, earlier = before
        if earlier.q.shape != target.q.shape or not t > t0:
            return math.inf
        speed = max(speed, float(np.max(np.abs(target.q - earlier.q))) / (t - t0))
    return speed if math.isfinite(speed) else math.inf
