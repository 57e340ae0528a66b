"""Canonical system: the phase (clock) s that drives every transformation system.

    tau * ds/dt = -alpha * s,   s(0) = 1   =>   s(t) = exp(-alpha * t / tau)

s falls from 1 towards 0 and never reaches it; with tau equal to the
demonstration's duration, s at its end is exp(-alpha).
"""

import math

import numpy as np


def phase(t, *, alpha: float, tau: float):
    """s at time(s) t after the start (scalar or array)."""
    return np.exp(-alpha * np.asarray(t, dtype=float) / tau)


def phase_decay(dt: float, *, alpha: float, tau: float) -> float:
    """The exact one-tick factor: s(t + dt) = phase_decay(dt) * s(t)."""
    return math.exp(-alpha * dt / tau)
