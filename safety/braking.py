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

Per-joint arithmetic, compiled (safety.compiled): it runs for 7 joints on every tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from safety.compiled import kernel
from safety.limits import JointLimits


@kernel
def coast_velocity(v: float, a: float, j_max: float) -> float:
    """The velocity left once the acceleration a is brought to zero at full jerk: v + a |a| / (2 j_max)."""
    return v + a * abs(a) / (2.0 * j_max)


@kernel
def _phases(v: float, a: float, a_max: float, j_max: float) -> tuple[float, float, float, float]:
    """(sign, t1, t2, t3): jerk -sign*j_max for t1, 0 for t2, +sign*j_max for t3."""
    # In the frame where the velocity left after zeroing the acceleration is
    # non-negative, braking means negative jerk first.
    # Conditional expressions stand in for copysign, min and max: the same results, zeros' signs
    # included (min and max would pick either of -0.0 and 0.0).
    coast = coast_velocity(v, a, j_max)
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


@kernel
def _advance(q: float, v: float, a: float, sign: float, j_max: float, t1: float, t2: float, t3: float, t: float):
    for phase in range(3):
        jerk, h = (-sign * j_max, t1) if phase == 0 else ((0.0, t2) if phase == 1 else (sign * j_max, t3))
        h = min(h, t)
        q += h * (v + h * (a / 2.0 + h * jerk / 6.0))
        v += h * (a + h * jerk / 2.0)
        a += h * jerk
        t -= h
    if t > 0.0:
        return q, 0.0, 0.0
    return q, v, a


@kernel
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


@kernel
def _turn(q: float, v: float, a: float, sign: float, j_max: float) -> float:
    # The only place the brake can reverse before its end: moving against the
    # braking side while the acceleration still pushes towards it (first
    # phase). Elsewhere a braked joint moves one way only.
    vs, as_ = sign * v, sign * a
    if vs >= 0.0:
        return q
    tau = (as_ - math.sqrt(max(as_ * as_ + 2.0 * j_max * vs, 0.0))) / j_max
    return q + sign * tau * (vs + tau * (as_ / 2.0 - tau * j_max / 6.0))


@kernel
def reach_bound(v: float, a: float, a_max: float, j_max: float) -> float:
    """An upper bound on how far a joint moves, either way, along its brake from (v, a).

    The speed never exceeds |v| + a^2 / (2 j_max) (reached where a crosses zero) and the brake
    lasts at most (|a| + a_max) / j_max + (|v| + a^2 / (2 j_max)) / a_max + a_max / j_max; their
    product bounds the travel. Cheap, so the exact profile is only needed near a bound.
    """
    speed = abs(v) + a * a / (2.0 * j_max)
    return speed * ((abs(a) + 2.0 * a_max) / j_max + speed / a_max)


@kernel
def stop_interval(q: float, v: float, a: float, a_max: float, j_max: float) -> tuple[float, float]:
    """Lowest and highest position of one joint along its brake from (q, v, a)."""
    sign, t1, t2, t3 = _phases(v, a, a_max, j_max)
    q_stop = _advance(q, v, a, sign, j_max, t1, t2, t3, math.inf)[0]
    q_turn = _turn(q, v, a, sign, j_max)
    return min(q, q_turn, q_stop), max(q, q_turn, q_stop)


@kernel
def brake_within(q: float, v: float, a: float, a_max: float, j_max: float, lower: float, upper: float) -> bool:
    """Whether one joint's brake from (q, v, a) stays within [lower, upper]: far from the bounds the
    cheap reach_bound decides, the exact extent only near them."""
    reach = reach_bound(v, a, a_max, j_max)
    if lower <= q - reach and q + reach <= upper:
        return True
    lowest, highest = stop_interval(q, v, a, a_max, j_max)
    return lower <= lowest and highest <= upper


@kernel
def _brake_at(q, v, a, a_max, j_max, t):
    """(q, v, a) of every joint after t seconds of braking, as rows of one (3, n) array."""
    out = np.empty((3, q.size))
    for i in range(q.size):
        sign, t1, t2, t3 = _phases(v[i], a[i], a_max[i], j_max[i])
        out[0, i], out[1, i], out[2, i] = _advance(q[i], v[i], a[i], sign, j_max[i], t1, t2, t3, t)
    return out


@kernel
def _stop_positions(q, v, a, a_max, j_max):
    out = np.empty(q.size)
    for i in range(q.size):
        sign, t1, t2, t3 = _phases(v[i], a[i], a_max[i], j_max[i])
        out[i] = _rest(q[i], v[i], a[i], sign, j_max[i], t1, t2, t3)
    return out


@kernel
def _extent(q, v, a, a_max, j_max):
    """(lowest, highest) position of every joint along its brake, as rows of one (2, n) array."""
    out = np.empty((2, q.size))
    for i in range(q.size):
        out[0, i], out[1, i] = stop_interval(q[i], v[i], a[i], a_max[i], j_max[i])
    return out


@kernel
def _times_and_distances(q, v, a, a_max, j_max):
    """Time to standstill and path length of every joint's brake, as rows of one (2, n) array."""
    out = np.empty((2, q.size))
    for i in range(q.size):
        sign, t1, t2, t3 = _phases(v[i], a[i], a_max[i], j_max[i])
        q_turn = _turn(q[i], v[i], a[i], sign, j_max[i])
        q_stop = _rest(q[i], v[i], a[i], sign, j_max[i], t1, t2, t3)
        out[0, i] = t1 + t2 + t3
        out[1, i] = abs(q_turn - q[i]) + abs(q_stop - q_turn)
    return out


def _vector(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=float)


@dataclass(frozen=True)
class BrakeProfile:
    """The brake of every joint from the state (q, v, a), each an array over the joints."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    a_max: np.ndarray
    j_max: np.ndarray

    @classmethod
    def from_state(cls, q, v, a, limits: JointLimits) -> BrakeProfile:
        return cls(_vector(q), _vector(v), _vector(a), _vector(limits.a_max), _vector(limits.j_max))

    def _args(self):
        return self.q, self.v, self.a, self.a_max, self.j_max

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, a) after t seconds of braking; exactly at rest once a joint's profile is over."""
        q, v, a = _brake_at(*self._args(), float(t))
        return q, v, a

    @cached_property
    def q_stop(self) -> np.ndarray:
        """Where each joint comes to rest."""
        return _stop_positions(*self._args())

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """(lowest, highest) position of each joint along the whole brake."""
        lowest, highest = _extent(*self._args())
        return lowest, highest

    @cached_property
    def _account(self) -> np.ndarray:
        """Rows: time to standstill and path length per joint, computed together once."""
        return _times_and_distances(*self._args())

    @property
    def time(self) -> np.ndarray:
        """Time to standstill per joint (s)."""
        return self._account[0]

    @property
    def distance(self) -> np.ndarray:
        """Path length travelled by each joint until standstill (rad)."""
        return self._account[1]


def braking_time_and_distance(v, a, limits: JointLimits) -> tuple[np.ndarray, np.ndarray]:
    """Predicted controlled-stop time (s) and travelled distance (rad) per joint.

    This is the brake the gate applies on a stop, so it predicts what a stop
    from the state (v, a) costs, to the tick: the gate reaches standstill at
    the first tick at or after this time.
    """
    v = np.asarray(v, dtype=float)
    profile = BrakeProfile.from_state(np.zeros_like(v), v, a, limits)
    return profile.time, profile.distance
