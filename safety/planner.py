"""One tick of Ruckig's time-optimal, jerk-limited motion towards the target."""

from __future__ import annotations

import numpy as np
import ruckig

from safety.limits import JointLimits
from safety.records import JointState


class PlannerError(RuntimeError):
    """Ruckig gave no usable next state (it raised, or returned an error result)."""


class RuckigPlanner:
    """Position interface; the state passed in each tick is the gate's last command.

    Ruckig recomputes only when its input changes, so feeding back its own
    output while the target stands still costs a table lookup.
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

    def step(self, state: JointState, q_target: np.ndarray, v_target: np.ndarray) -> JointState:
        inp, out = self._inp, self._out
        inp.current_position = state.q
        inp.current_velocity = state.v
        inp.current_acceleration = state.a
        inp.target_position = q_target
        inp.target_velocity = v_target
        try:
            result = self._otg.update(inp, out)
        except Exception as error:  # RuckigError, and whatever else the binding raises
            raise PlannerError(str(error).strip()) from error
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise PlannerError(f"Ruckig returned {result}")
        return JointState(np.array(out.new_position), np.array(out.new_velocity), np.array(out.new_acceleration))
