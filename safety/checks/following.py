"""The measured joints must follow the commanded ones, as arm controllers supervise it.

Each tick the joint angles measured before the command are compared with the command of the tick
before, which the arm had one tick to reach. A lag over `bound` on any joint for `ticks`
consecutive ticks is a fault: a blocked joint, a collision, a failing drive or commands the arm
cannot follow. Nominal tracking here lags by about 1e-3 rad.
"""

from __future__ import annotations

import math

import numpy as np

from safety.checks.base import MeasurementCheck
from safety.compiled import kernel
from safety.records import JointState


@kernel
def _worst_lag(q_measured, q_commanded) -> float:
    """max |q_measured - q_commanded| over the joints; inf if a measurement is not finite."""
    worst = 0.0
    for i in range(q_measured.size):
        if not np.isfinite(q_measured[i]):
            return np.inf
        worst = max(worst, abs(q_measured[i] - q_commanded[i]))
    return worst


class FollowingErrorCheck(MeasurementCheck):
    name = "following-error"

    def __init__(self, bound: float, ticks: int):
        if not (bound > 0.0 and ticks >= 1):
            raise ValueError(f"following error: need bound > 0 and ticks >= 1, got {bound} and {ticks}")
        self.bound, self.ticks = float(bound), int(ticks)
        self._over = 0

    def fault(self, q_measured: np.ndarray, commanded: JointState) -> str | None:
        if q_measured.shape != commanded.q.shape or q_measured.dtype != np.float64:
            return f"unreadable joint measurement {q_measured}"
        worst = _worst_lag(q_measured, commanded.q)
        if worst == math.inf:
            return f"unreadable joint measurement {q_measured}"
        self._over = self._over + 1 if worst > self.bound else 0
        if self._over < self.ticks:
            return None
        lag = np.abs(q_measured - commanded.q)
        joints = np.flatnonzero(lag > self.bound).tolist()
        return (f"measured joints {joints} lag the command by {lag[joints].round(4).tolist()} rad "
                f"for {self._over} ticks (bound {self.bound:g} rad)")

    def rearm(self, q: np.ndarray) -> None:
        self._over = 0
