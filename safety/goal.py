"""The goal the gate moves towards on a tick: the target made reachable.

- Position: the target clipped into the bounds, GOAL_INSET inside them (a time-optimal approach
  to a goal exactly on a bound carries rounding that the brake check sees as crossing it, and
  the joint would never arrive).
- Velocity: the target's, clipped to +-v_max; zero where the position was clipped, and zero
  where a brake from that velocity at the goal would leave the bounds (it cannot be met there).
- Acceleration: estimated from the last two goal velocities, capped at 90 % of a_max; a goal at
  rest (or held back at a bound) is not accelerating.
"""
from __future__ import annotations

import numpy as np

from safety.braking import brake_within
from safety.compiled import kernel

GOAL_INSET = 1e-6
"""rad by which clipped goals stay inside [lower, upper]."""

ACCELERATION_CAP = 0.9
"""Fraction of a_max the estimated goal acceleration is capped at."""


@kernel
def goal_position_and_velocity(q_target, v_target, lower, upper, v_max, a_max, j_max):
    """(q_goal, v_goal, changed): the goal of the module docstring for targets within [lower, upper]
    (the gate's bounds); changed says whether it differs from the target."""
    n = q_target.size
    q_goal, v_goal = np.empty(n), np.empty(n)
    changed = False
    for i in range(n):
        q = min(max(q_target[i], lower[i] + GOAL_INSET), upper[i] - GOAL_INSET)
        v = 0.0 if q != q_target[i] else min(max(v_target[i], -v_max[i]), v_max[i])
        if v != 0.0 and not brake_within(q, v, 0.0, a_max[i], j_max[i], lower[i], upper[i]):
            v = 0.0
        changed = changed or q != q_target[i] or v != v_target[i]
        q_goal[i], v_goal[i] = q, v
    return q_goal, v_goal, changed


@kernel
def goal_acceleration(v_goal, v_goal_last, a_max, dt):
    a = np.empty(v_goal.size)
    for i in range(v_goal.size):
        cap = ACCELERATION_CAP * a_max[i]
        a[i] = 0.0 if v_goal[i] == 0.0 else min(max((v_goal[i] - v_goal_last[i]) / dt, -cap), cap)
    return a
