"""The gate's own jerk-limited brake: per joint, time-optimal, to rest.

Each joint brings its acceleration to the braking side at full jerk, holds
full deceleration if it needs it, and releases it at full jerk so that velocity
and acceleration reach zero together. The profile never fails and is its own
continuation (Bellman): braking for one tick and braking again from the new
state follows the same curve, which is what makes "the state is safe if its
brake stays inside the limits" an invariant the gate can keep.

The profile assumes the state came from a jerk-limited motion within the same
limits (|a| <= a_max, and v + a|a|/(2 j_max) within the velocity limit), as
Ruckig's and this brake's states are.

Per-joint float arithmetic, not numpy: for 7 joints it is several times
faster than numpy's per-call overhead, and this runs on every tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from safety.limits import JointLimits


def _phases(v: float, a: float, a_max: float, j_max: float) -> tuple[float, float, float, float]:
    """(sign, t1, t2, t3): jerk -sign*j_max for t1, 0 for t2, +sign*j_max for t3."""
    # In the frame where the velocity left after zeroing the acceleration is
    # non-negative, braking means negative jerk first.
    # Conditional expressions stand in for copysign, min and max (the same results, zeros' signs
    # included): builtin calls dominate this function's cost, and it runs for 7 joints every tick.
    coast = v + a * abs(a) / (2.0 * j_max)
    if coast != 0.0:
        sign = 1.0 if coast > 0.0 else -1.0
    else:
        sign = 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0)
    vs, as_ = sign * v, sign * a
    root = 0.5 * as_ * as_ + vs * j_max
    peak = -math.sqrt(0.0 if root < 0.0 else root)
    saturated = peak < -a_max
    # A state a rounding error beyond a_max holds that acceleration rather
    # than reaching it with a negative-length phase: peak = min(max(peak, -a_max), as_, 0).
    if -a_max > peak:
        peak = -a_max
    if as_ < peak:
        peak = as_
    if 0.0 < peak:
        peak = 0.0
    if saturated:
        rest = vs + (as_ * as_ - 2.0 * peak * peak) / (2.0 * j_max)
        t2 = (0.0 if rest < 0.0 else rest) / -peak
    else:
        t2 = 0.0
    return sign, (as_ - peak) / j_max, t2, -peak / j_max


def _advance(q: float, v: float, a: float, sign: float, j_max: float, t1: float, t2: float, t3: float, t: float):
    for jerk, h in ((-sign * j_max, t1), (0.0, t2), (sign * j_max, t3)):
        h = min(h, t)
        q += h * (v + h * (a / 2.0 + h * jerk / 6.0))
        v += h * (a + h * jerk / 2.0)
        a += h * jerk
        t -= h
    if t > 0.0:
        return q, 0.0, 0.0
    return q, v, a


def _rest(q: float, v: float, a: float, sign: float, j_max: float, t1: float, t2: float, t3: float) -> float:
    """Where the brake comes to rest: `_advance` to the end of all three phases, unrolled (the same
    arithmetic, so the same values), because the workspace check asks for it on every tick."""
    jerk = -sign * j_max
    q += t1 * (v + t1 * (a / 2.0 + t1 * jerk / 6.0))
    v += t1 * (a + t1 * jerk / 2.0)
    a += t1 * jerk
    if t2 > 0.0:  # the phase at zero jerk (full deceleration); its terms in jerk vanish
        q += t2 * (v + t2 * (a / 2.0))
        v += t2 * a
    return q + t3 * (v + t3 * (a / 2.0 + t3 * sign * j_max / 6.0))


def _turn(q: float, v: float, a: float, sign: float, j_max: float) -> float:
    # The only place the brake can reverse before its end: moving against the
    # braking side while the acceleration still pushes towards it (first
    # phase). Elsewhere a braked joint moves one way only.
    vs, as_ = sign * v, sign * a
    if vs >= 0.0:
        return q
    tau = (as_ - math.sqrt(max(as_ * as_ + 2.0 * j_max * vs, 0.0))) / j_max
    return q + sign * tau * (vs + tau * (as_ / 2.0 - tau * j_max / 6.0))


def reach_bound(v: float, a: float, a_max: float, j_max: float) -> float:
    """An upper bound on how far a joint moves, either way, along its brake from (v, a).

    The speed never exceeds |v| + a^2 / (2 j_max) (reached where a crosses zero) and the brake
    lasts at most (|a| + a_max) / j_max + (|v| + a^2 / (2 j_max)) / a_max + a_max / j_max; their
    product bounds the travel. Cheap, so the exact profile is only needed near a bound.
    """
    speed = abs(v) + a * a / (2.0 * j_max)
    return speed * ((abs(a) + 2.0 * a_max) / j_max + speed / a_max)


def stop_interval(q: float, v: float, a: float, a_max: float, j_max: float) -> tuple[float, float]:
    """Lowest and highest position of one joint along its brake from (q, v, a)."""
    sign, t1, t2, t3 = _phases(v, a, a_max, j_max)
    q_stop = _advance(q, v, a, sign, j_max, t1, t2, t3, math.inf)[0]
    q_turn = _turn(q, v, a, sign, j_max)
    return min(q, q_turn, q_stop), max(q, q_turn, q_stop)


@dataclass(frozen=True)
class BrakeProfile:
    """The brake of every joint from the state (q, v, a); positions as lists of floats."""

    q: list[float]
    v: list[float]
    a: list[float]
    a_max: list[float]
    j_max: list[float]

    @classmethod
    def from_state(cls, q, v, a, limits: JointLimits) -> BrakeProfile:
        q, v, a = (np.asarray(x, dtype=float).tolist() for x in (q, v, a))
        return cls(q, v, a, limits.a_max.tolist(), limits.j_max.tolist())

    @cached_property
    def phases(self) -> list[tuple[float, float, float, float]]:
        """(sign, t1, t2, t3) per joint, see :func:`_phases`; computed when first needed."""
        return [_phases(*args) for args in zip(self.v, self.a, self.a_max, self.j_max)]

    def at(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """(q, v, a) after t seconds of braking; exactly at rest once a joint's profile is over."""
        states = [_advance(*args, *p, t) for *args, p in zip(self.q, self.v, self.a, self.j_max, self.phases)]
        q, v, a = zip(*states)
        return list(q), list(v), list(a)

    @cached_property
    def q_stop(self) -> list[float]:
        """Where each joint comes to rest."""
        # the phases joint by joint, not through the cached list: the workspace check asks for this
        # every tick, and the list is needed only near a bound (extent) or when braking (at)
        stops = []
        for q, v, a, a_max, j_max in zip(self.q, self.v, self.a, self.a_max, self.j_max):
            sign, t1, t2, t3 = _phases(v, a, a_max, j_max)
            stops.append(_rest(q, v, a, sign, j_max, t1, t2, t3))
        return stops

    @cached_property
    def _q_turn(self) -> list[float]:
        return [_turn(q, v, a, p[0], j) for q, v, a, j, p in zip(self.q, self.v, self.a, self.j_max, self.phases)]

    def extent(self) -> tuple[list[float], list[float]]:
        """(lowest, highest) position of each joint along the whole brake."""
        points = list(zip(self.q, self._q_turn, self.q_stop))
        return [min(p) for p in points], [max(p) for p in points]

    @property
    def time(self) -> np.ndarray:
        """Time to standstill per joint (s)."""
        return np.array([t1 + t2 + t3 for _, t1, t2, t3 in self.phases])

    @property
    def distance(self) -> np.ndarray:
        """Path length travelled by each joint until standstill (rad)."""
        return np.array([abs(t - q) + abs(s - t) for q, t, s in zip(self.q, self._q_turn, self.q_stop)])


def braking_time_and_distance(v, a, limits: JointLimits) -> tuple[np.ndarray, np.ndarray]:
    """Predicted controlled-stop time (s) and travelled distance (rad) per joint.

    This is the brake the gate applies on a stop, so it predicts what a stop
    from the state (v, a) costs, to the tick: the gate reaches standstill at
    the first tick at or after this time.
    """
    v = np.asarray(v, dtype=float)
    profile = BrakeProfile.from_state(np.zeros_like(v), v, a, limits)
    return profile.time, profile.distance
