"""Angle wrapping for angular DMP dimensions (e.g. the yaw of the sweeper blade).

    wrap(a) = pi - ((pi - a) mod 2 pi)   in (-pi, pi]

Applied to differences (g - x, g - x0) it picks the shortest arc, so a motion
from 3.0 rad to -3.0 rad turns 0.28 rad through pi instead of 6.0 rad back.
"""

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap(a):
    """Wrap angles (scalar or array) to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), TWO_PI)


def wrap_float(a: float) -> float:
    """`wrap` for one Python float; the control tick uses it to avoid numpy overhead."""
    return math.pi - (math.pi - a) % TWO_PI
