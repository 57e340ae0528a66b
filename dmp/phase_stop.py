"""Phase stopping: the primitive's clock slowed to a halt while its input is missing, then restarted.

A tick of dt advances the primitive by kappa * dt, with 0 <= kappa <= 1, so every equation of
dmp.primitive runs on the scaled time and the motion keeps its path at kappa times its speed:

    tau * ds/dt = -alpha * kappa * s,    tau * dx/dt = kappa * v,    ...

kappa moves towards 0 (hold) or 1 as fast as a bounded second derivative allows and arrives at
rest: its rate changes by at most A dt per tick, towards sign(e) sqrt(2 A |e|), the rate from
which braking at A ends exactly at the goal (e: the goal minus kappa). So the motion's speed and
acceleration stay continuous, also when a hold ends half-way, but for the last tick, which lands
on the goal from a small rate (the discrete brake ends early); from rest the way takes a little
under 2 / sqrt(A).
At kappa = 0 the state (x, v, s) stands still.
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
        self.kappa, self.rate = 1.0, 0.0

    def update(self, hold: bool, dt: float) -> float:
        """kappa for this tick, one step from the last one towards 0 (hold) or 1."""
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        goal, duration = (0.0, self.stop) if hold else (1.0, self.restart)
        e = goal - self.kappa
        accel = 4.0 / duration ** 2
        wanted = math.copysign(math.sqrt(2.0 * accel * abs(e)), e)
        self.rate += min(accel * dt, max(-accel * dt, wanted - self.rate))
        self.kappa += self.rate * dt
        if not 0.0 < self.kappa < 1.0 or abs(e) < 1e-12:  # arrived (or past): at rest there
            self.kappa = min(1.0, max(0.0, self.kappa if abs(e) >= 1e-12 else goal))
            self.rate = 0.0
        return self.kappa
