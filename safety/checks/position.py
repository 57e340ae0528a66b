"""Brake in time before a joint limit.

The free Ruckig has no position limits. A candidate is admitted only if the
gate's brake from it stays inside the limits; otherwise the gate brakes from
the current state, whose brake was admitted the tick before. The current
state is therefore always one from which a stop inside the limits exists.
"""

from __future__ import annotations

import numpy as np

from safety.braking import BrakeProfile, brake_within
from safety.checks.base import CommandCheck
from safety.compiled import kernel
from safety.records import JointState

SLACK = 1e-9
"""rad kept free of the bounds, so that rounding on the brake never crosses them."""


@kernel
def _brake_within(q, v, a, a_max, j_max, lower, upper) -> bool:
    """Whether every joint's brake stays within [lower, upper]."""
    for i in range(q.size):
        if not brake_within(q[i], v[i], a[i], a_max[i], j_max[i], lower[i], upper[i]):
            return False
    return True


class PositionLimitCheck(CommandCheck):
    name = "position_limit"
    latches = False

    def __init__(self, lower: np.ndarray, upper: np.ndarray):
        self.lower = np.asarray(lower, dtype=float) + SLACK
        self.upper = np.asarray(upper, dtype=float) - SLACK

    def admits(self, candidate: JointState, brake: BrakeProfile) -> bool:
        return _brake_within(brake.q, brake.v, brake.a, brake.a_max, brake.j_max, self.lower, self.upper)
