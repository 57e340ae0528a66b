"""A target that jumps further than a bound in one tick is a fault, not a goal."""

from __future__ import annotations

import numpy as np

from safety.checks.base import TargetCheck
from safety.records import Target


class RateCheck(TargetCheck):
    """Per joint, |q_target - previous q_target| <= max_step (rad).

    The first target after construction or reset is compared with the joint
    angles the gate starts from: a control loop should start its target where
    the arm is.
    """

    name = "rate"

    def __init__(self, max_step, q0: np.ndarray):
        self.max_step = np.broadcast_to(np.asarray(max_step, dtype=float), q0.shape).copy()
        if not np.all(self.max_step > 0.0):
            raise ValueError(f"max_target_step must be positive, got {max_step}")
        self._bounds = self.max_step.tolist()
        self._previous = np.array(q0, dtype=float).tolist()

    def fault(self, target: Target, t: float) -> str | None:
        # on floats: this runs every tick, and numpy's per-call overhead on 7 values costs more
        q = target.q.tolist()
        for x, x_previous, bound in zip(q, self._previous, self._bounds):
            if abs(x - x_previous) > bound:
                jump = np.abs(target.q - np.array(self._previous))
                joints = np.flatnonzero(jump > self.max_step).tolist()
                return f"target jumped {jump[joints]} rad on joints {joints} (bound {self.max_step[joints]})"
        self._previous = q
        return None

    def rearm(self, q: np.ndarray) -> None:
        self._previous = np.array(q, dtype=float).tolist()
