"""Brake in time before a joint limit.

The free Ruckig has no position limits. A candidate is admitted only if the
gate's brake from it stays inside the limits; otherwise the gate brakes from
the current state, whose brake was admitted the tick before. The current
state is therefore always one from which a stop inside the limits exists.
"""

from __future__ import annotations

import numpy as np

from safety.braking import BrakeProfile
from safety.checks.base import CommandCheck
from safety.limits import JointLimits
from safety.records import JointState

SLACK = 1e-9
"""rad kept free of the bounds, so that rounding on the brake never crosses them."""


class PositionLimitCheck(CommandCheck):
    name = "position_limit"
    latches = False

    def __init__(self, lower: np.ndarray, upper: np.ndarray, limits: JointLimits):
        self.lower = (np.asarray(lower, dtype=float) + SLACK).tolist()
        self.upper = (np.asarray(upper, dtype=float) - SLACK).tolist()
        # per joint: a_max, j_max, 2 a_max, 2 j_max, the constants of reach_bound, multiplied out once
        self._terms = [(a_max, j_max, 2.0 * a_max, 2.0 * j_max)
                       for a_max, j_max in zip(limits.a_max.tolist(), limits.j_max.tolist())]

    def admits(self, candidate: JointState, brake: BrakeProfile) -> bool:
        # far from the bounds a cheap bound on the brake's travel decides; the exact extent only near them
        for q, v, a, lo, hi, (a_max, j_max, two_a_max, two_j_max) in zip(brake.q, brake.v, brake.a, self.lower,
                                                                         self.upper, self._terms):
            # reach_bound(v, a, a_max, j_max), inlined (the same floats): this loop runs every tick
            speed = abs(v) + a * a / two_j_max
            reach = speed * ((abs(a) + two_a_max) / j_max + speed / a_max)
            if not (lo <= q - reach and q + reach <= hi):
                break
        else:
            return True
        lowest, highest = brake.extent()
        return all(lo <= x for lo, x in zip(self.lower, lowest)) and all(x <= hi for x, hi in zip(highest, self.upper))
