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

from safety.compiled import kernel
from safety.limits import JointLimits
from safety.records import JointState

CAPTURE_POSITION = 0.005  # rad: the linear law's jerk saturates about here
CAPTURE_VELOCITY = 0.05   # rad/s


@kernel
def _captures(q_target, v_target, q, v) -> bool:
    moving = False
    for i in range(q.size):
        if not (abs(q_target[i] - q[i]) < CAPTURE_POSITION and abs(v_target[i] - v[i]) < CAPTURE_VELOCITY):
            return False
        moving = moving or v_target[i] != 0.0
    return moving


@kernel
def _track(q, v, a, q_target, v_target, a_target, a_max, j_max, dt, kp, kv, ka):
    """One tick of the law for every joint: (q, v, a) as rows of one (3, n) array."""
    h2, h3 = dt * dt / 2.0, dt**3 / 6.0
    out = np.empty((3, q.size))
    for i in range(q.size):
        j = kp * (q_target[i] - q[i]) + kv * (v_target[i] - v[i]) + ka * (a_target[i] - a[i])
        j = min(max(j, -j_max[i], (-a_max[i] - a[i]) / dt), j_max[i], (a_max[i] - a[i]) / dt)
        out[0, i] = q[i] + v[i] * dt + a[i] * h2 + j * h3
        out[1, i] = v[i] + a[i] * dt + j * h2
        out[2, i] = a[i] + j * dt
    return out


class JerkTracker:
    """The law above, for every joint at once."""

    def __init__(self, limits: JointLimits, dt: float, bandwidth: float = 25.0):
        if not bandwidth > 0.0:
            raise ValueError(f"bandwidth must be positive, got {bandwidth}")
        self.dt = float(dt)
        self._a_max = np.array(limits.a_max, dtype=float)
        self._j_max = np.array(limits.j_max, dtype=float)
        wc = float(bandwidth)
        self._kp, self._kv, self._ka = wc**3, 3.0 * wc**2, 3.0 * wc

    @staticmethod
    def captures(state: JointState, q_target, v_target) -> bool:
        """A moving target (arrays over the joints, as `step` takes) close enough in position and
        velocity for the linear law."""
        return _captures(q_target, v_target, state.q, state.v)

    def step(self, state: JointState, q_target, v_target, a_target) -> JointState:
        q, v, a = _track(state.q, state.v, state.a, q_target, v_target, a_target, self._a_max, self._j_max,
                         self.dt, self._kp, self._kv, self._ka)
        return JointState(q, v, a)
