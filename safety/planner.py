"""One tick of Ruckig's time-optimal, jerk-limited motion towards the target."""

from __future__ import annotations

import numpy as np
import ruckig

from safety.limits import JointLimits
from safety.records import JointState


REST_EPS = 1e-12
"""rad/s and rad/s^2 below which Ruckig's velocity and acceleration are rounding, set to zero."""


class PlannerError(RuntimeError):
    """Ruckig gave no usable next state (it raised, or returned an error result)."""


class RuckigPlanner:
    """Position interface; the state passed in each tick is the gate's last command.

    Ruckig recomputes only when its input changes, and otherwise continues
    the trajectory it planned last. The state fed in may be the gate's own
    brake, not Ruckig's output; then Ruckig is reset, since an input equal to
    an earlier one must not advance a stale plan (it carried a joint resting
    at its bound past it).

    Each joint plans on its own (no time synchronisation) towards the
    target's position, velocity and acceleration. With Ruckig's default time
    synchronisation and zero target acceleration the fast joints wait for the
    slowest one, stall and even reverse: 0.1-0.19 rad behind a smooth IK
    sweep well inside the limits, against 0.005-0.05 rad this way (measured
    on teacher sweeps). Closer than that, the gate hands over to
    :class:`safety.tracker.JerkTracker`.
    """

    def __init__(self, limits: JointLimits, dt: float):
        n = limits.dof
        self._otg = ruckig.Ruckig(n, dt)
        self._inp = ruckig.InputParameter(n)
        self._out = ruckig.OutputParameter(n)
        self._inp.max_velocity = limits.v_max
        self._inp.max_acceleration = limits.a_max
        self._inp.max_jerk = limits.j_max
        self._inp.target_acceleration = np.zeros(n)
        self._inp.synchronization = ruckig.Synchronization.No
        self._last: JointState | None = None

    def step(self, state: JointState, q_target: np.ndarray, v_target: np.ndarray,
             a_target: np.ndarray) -> JointState:
        inp, out = self._inp, self._out
        inp.current_position = state.q
        inp.current_velocity = state.v
        inp.current_acceleration = state.a
        inp.target_position = q_target
        inp.target_velocity = v_target
        inp.target_acceleration = a_target
        if self._last is not state:
            self._otg.reset()
        try:
            result = self._otg.update(inp, out)
        except Exception as error:  # RuckigError, and whatever else the binding raises
            raise PlannerError(str(error).strip()) from error
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise PlannerError(f"Ruckig returned {result}")
        v, a = np.array(out.new_velocity), np.array(out.new_acceleration)
        # unsynchronised profiles end with residues like 1e-37 rad/s: a joint that has arrived is at rest
        v[np.abs(v) < REST_EPS] = 0.0
        a[np.abs(a) < REST_EPS] = 0.0
        self._last = JointState(np.array(out.new_position), v, a)
        return self._last
