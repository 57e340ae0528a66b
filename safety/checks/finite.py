"""A target that is not n finite numbers is a fault."""

from __future__ import annotations

import math


from safety.checks.base import TargetCheck
from safety.records import Target


class FiniteCheck(TargetCheck):
    name = "finite"

    def __init__(self, dof: int):
        self.dof = dof

    def fault(self, target: Target, t: float) -> str | None:
        for label, value in (("q_target", target.q), ("v_target", target.v)):
            if value is None:
                continue
            if value.shape != (self.dof,):
                return f"{label} has shape {value.shape}, expected ({self.dof},)"
            if not all(map(math.isfinite, value.tolist())):
                return f"{label} is not finite: {value}"
        return None
