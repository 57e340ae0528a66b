"""Phase stopping: the primitive's clock slowed to a halt while its input is missing, then restarted.

A tick of dt advances the primitive by kappa * dt, with 0 <= kappa <= 1, so every equation of
dmp.primitive runs on the scaled time and the motion keeps its path at kappa times its speed:

    tau * ds/dt = -alpha * kappa * s,    tau * dx/dt = kappa * v,    ...

kappa = (1 - cos(pi p)) / 2 of a progress p that falls by dt / stop per tick while held and rises
by dt / restart otherwise, so the speed leaves and reaches each end with zero acceleration (a
linear kappa would step it, beyond what a jerk limit follows); at kappa = 0 the state (x, v, s)
stands still.
"""
from __future__ import annotations

import math


class PhaseStop:
    """The clock's scale kappa: `update(hold, dt)` once per tick, then step the primitive by kappa * dt
    (not at all while kappa is 0). `stop`, `restart`: seconds from full speed to a halt and back."""

    def __init__(self, stop: float, restart: float):
        for name, value in (("stop", stop), ("restart", restart)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a positive number of seconds, got {value!r}")
        self.stop, self.restart = float(stop), float(restart)
        self.progress = 1.0
        self.kappa = 1.0

    def update(self, hold: bool, dt: float) -> float:
        """kappa for this tick, one step from the last one towards 0 (hold) or 1."""
        p = self.progress - dt / self.stop if hold else self.progress + dt / self.restart
        self.progress = min(1.0, max(0.0, p))
        self.kappa = 0.5 - 0.5 * math.cos(math.pi * self.progress)
        return self.kappa
