"""Audit a sequence of commanded joint angles against the limits, by finite differences.

For tests, benchmarks and logs of real runs: what the arm receives is the
sequence of positions, so that is what is judged, not the gate's own v and a.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safety.limits import JointLimits

RTOL = 1e-6
"""Relative tolerance on velocity, acceleration and jerk. The commands are
exact samples of a jerk-limited motion, so the differences meet the limits up
to float rounding: about 1e-15 rad per sample, which the third difference
turns into ~1e-6 rad/s^3 at dt = 2 ms, 1e-7 of a typical jerk limit."""


@dataclass(frozen=True)
class Audit:
    samples: int
    finite: bool
    position_excess: float
    """Largest distance outside [lower, upper] (rad); 0 when inside."""
    velocity_ratio: float
    acceleration_ratio: float
    jerk_ratio: float
    """Largest |difference| / limit of each order."""

    @property
    def violations(self) -> int:
        """How many of the five requirements (finite, position, velocity, acceleration, jerk) fail."""
        return (int(not self.finite) + int(self.position_excess > 0.0)
                + sum(int(r > 1.0 + RTOL) for r in (self.velocity_ratio, self.acceleration_ratio, self.jerk_ratio)))

    @property
    def ok(self) -> bool:
        return (
            self.finite
            and self.position_excess == 0.0
            and max(self.velocity_ratio, self.acceleration_ratio, self.jerk_ratio) <= 1.0 + RTOL
        )


def audit_commands(q, dt: float, limits: JointLimits, lower=None, upper=None, at_rest_before: bool = True) -> Audit:
    """Judge commands q (samples, n) sent every dt.

    at_rest_before: the arm rested at q[0] before the first sample (as the
    gate assumes of q0), so the first differences count too.
    """
    q = np.asarray(q, dtype=float)
    if at_rest_before:
        q = np.concatenate([np.repeat(q[:1], 3, axis=0), q])
    lower = limits.q_min if lower is None else lower
    upper = limits.q_max if upper is None else upper
    finite = bool(np.all(np.isfinite(q)))
    excess = float(np.max(np.maximum(lower - q, 0.0) + np.maximum(q - upper, 0.0), initial=0.0))
    ratios = []
    d = q
    for order, limit in enumerate((limits.v_max, limits.a_max, limits.j_max), start=1):
        d = np.diff(d, axis=0)
        ratios.append(float(np.max(np.abs(d) / (dt**order * limit), initial=0.0)))
    return Audit(q.shape[0], finite, excess, *ratios)
