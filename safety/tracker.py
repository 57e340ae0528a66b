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
    """The law above, per joint on floats (7 joints: faster than numpy's per-call overhead)."""

    def __init__(self, limits: JointLimits, dt: float, bandwidth: float = 25.0):
        if not bandwidth > 0.0:
            raise ValueError(f"bandwidth must be positive, got {bandwidth}")
        self.dt = dt
        self._limits = list(zip(limits.a_max.tolist(), limits.j_max.tolist()))
        wc = float(bandwidth)
        self._kp, self._kv, self._ka = wc**3, 3.0 * wc**2, 3.0 * wc

    @staticmethod
    def captures(state: JointState, q_target, v_target) -> bool:
        """A moving target close enough in position and velocity for the linear law."""
        # plain loops: all() over generators costs a few microseconds more on this every-tick path
        if not any(v_target):
            return False
        for g, q in zip(q_target, state.q.tolist()):
            if not abs(g - q) < CAPTURE_POSITION:
                return False
        for g, v in zip(v_target, state.v.tolist()):
            if not abs(g - v) < CAPTURE_VELOCITY:
                return False
        return True

    def step(self, state: JointState, q_target, v_target, a_target) -> JointState:
        dt = self.dt
        h2, h3 = dt * dt / 2.0, dt**3 / 6.0
        kp, kv, ka = self._kp, self._kv, self._ka
        qs, vs, as_ = [], [], []
        for q, v, a, qt, vt, at, (a_max, j_max) in zip(state.q.tolist(), state.v.tolist(), state.a.tolist(),
                                                      q_target, v_target, a_target, self._limits):
            j = kp * (qt - q) + kv * (vt - v) + ka * (at - a)
            # j = min(max(j, -j_max, (-a_max - a) / dt), j_max, (a_max - a) / dt), spelled out as
            # comparisons (the same result): the builtins' call overhead dominated this loop
            lowest = (-a_max - a) / dt
            if -j_max > j:
                j = -j_max
            if lowest > j:
                j = lowest
            if j_max < j:
                j = j_max
            highest = (a_max - a) / dt
            if highest < j:
                j = highest
            qs.append(q + v * dt + a * h2 + j * h3)
            vs.append(v + a * dt + j * h2)
            as_.append(a + j * dt)
        return JointState(np.array(qs), np.array(vs), np.array(as_))
