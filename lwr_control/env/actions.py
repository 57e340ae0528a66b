"""How an action becomes what the Episode's DMP gets: forcing terms held over the camera period.

`forcing`: the action is F itself. `tool`: the DMP's goal moves to the target and F = g - x0
(yaw wrapped), which cancels the -K (g - x0) s term of eq. (1.1), so the DMP is a critically damped
attractor to the target: tau dv = K (g - x) - D v. Either way the DMP's output goes through the IK
and the safety gate. Actions are clipped to the action space; a non-finite one reaches the Episode
as non-finite forcing, which stops the arm (stepper.Episode._control).
"""
from __future__ import annotations

import numpy as np

from dmp import DMP, wrap

from ..policies import Observation, Policy


class HeldForcing(Policy):
    """The environment's action as the Episode's policy: the same F every tick of the period."""

    name = "env"

    def __init__(self):
        self.F = np.zeros(3)

    def forcing(self, obs: Observation) -> np.ndarray:
        return self.F


def to_forcing(action, kind: str, space, dmp: DMP) -> np.ndarray:
    """The forcing terms for an action of `kind` (spaces.ACTIONS); a tool target moves dmp's goal."""
    a = np.asarray(action, dtype=float).reshape(3)
    if not np.all(np.isfinite(a)):
        return np.full(3, np.nan)
    a = np.clip(a, space.low, space.high)
    if kind == "forcing":
        return a
    dmp.goal = a
    offset = a - dmp.x0
    offset[2] = wrap(offset[2])
    return offset
