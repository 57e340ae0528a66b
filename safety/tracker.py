"""Following a moving target that the command is already close to: a jerk-limited tracking law.

Per joint, with the target's position, velocity and acceleration (q_t, v_t, a_t):

    j = wc^3 (q_t - q) + 3 wc^2 (v_t - v) + 3 wc (a_t - a)      (a triple pole at -wc)
    j clipped to +-j_max, and so that a + j dt stays within +-a_max

and the state advances exactly under that constant jerk for one tick, so every command is a
sample of one continuous jerk-limited motion, like Ruckig's. Ruckig replans a time-optimal,
bang-bang profile every tick and chatters around a moving target (0.05-0.24 rad off a sine that
is well inside the limits); this law stays within 1e-4-5e-4 rad of it. It is linear only near
the target, so the gate uses it inside a capture zone and Ruckig everywhere else.
"""

from __future__ import annotations

import numpy as np

from safety.limits import JointLimits
from safety.records import JointState

CAPTURE_POSITION = 0.005  # rad: the linear law's jerk saturates about here
CAPTURE_VELOCITY = 0.05   # rad/s


class JerkTracker:
    def __init__(self, limits: JointLimits, dt: float, bandwidth: float = 25.0):
        if not bandwidth > 0.0:
            raise ValueError(f"bandwidth must be positive, got {bandwidth}")
        self.dt = dt
        self._j_max = np.asarray(limits.j_max, dtype=float)
        self._a_max = np.asarray(limits.a_max, dtype=float)
        wc = float(bandwidth)
        self._kp, self._kv, self._ka = wc**3, 3.0 * wc**2, 3.0 * wc

    @staticmethod
    def captures(state: JointState, q_target: np.ndarray, v_target: np.ndarray) -> bool:
        """A moving target close enough in position and velocity for the linear law."""
        return (bool(np.any(v_target))
                and float(np.max(np.abs(q_target - state.q))) < CAPTURE_POSITION
                and float(np.max(np.abs(v_target - state.v))) < CAPTURE_VELOCITY)

    def step(self, state: JointState, q_target: np.ndarray, v_target: np.ndarray,
             a_target: np.ndarray) -> JointState:
        q, v, a, dt = state.q, state.v, state.a, self.dt
        j = self._kp * (q_target - q) + self._kv * (v_target - v) + self._ka * (a_target - a)
        j = np.clip(j, -self._j_max, self._j_max)
        j = np.clip(j, (-self._a_max - a) / dt, (self._a_max - a) / dt)
        return JointState(q + v * dt + a * (dt * dt / 2) + j * (dt**3 / 6), v + a * dt + j * (dt * dt / 2), a + j * dt)
