"""The sort task's teacher: the forcing terms of each sweep, parameterized by its start, object and goal.

In the sweeping task the start H and the goal G are fixed, so the teacher (dmp/teacher.py) is a
mixture over the trash position alone. In the sort task every sweep starts where the last one
ended (a collection point, or H) and ends at the collection point of its object's class, so start
pose P, object position T and goal pose G all vary: seven numbers. A mixture over them would need
hundreds of demonstrations to cover that space and would interpolate worse between them; the
demonstrator (policies/demonstrator.py) is a closed form in exactly these parameters. So this
teacher synthesizes the demonstration for (P, T, G) when a sweep begins, and again whenever the
object is moved while the blade is on its way to it, and gives the forcing terms fitted to it
(DMP.fit_demo), read at the DMP's phase. They are the targets a camera-driven policy for the sort
task will be trained to give.
"""
from __future__ import annotations

import numpy as np

from dmp import interpolate_forcing

from ..config import SweepConfig
from ..episode.stepper import make_dmp
from ..policies import Observation, Policy
from ..policies.demonstrator import DemoTiming, demonstration
from .config import SortConfig

SETTLE_S = 0.4   # s of rest after the demonstration's turn, before the next sweep begins
REPLAN_M = 0.01  # m an object moves (while the blade approaches it) before its sweep is planned anew


class SortTeacher:
    """F(s | P, T, G): the forcing terms of the demonstrator's sweep from P via T into G."""

    def __init__(self, config: SweepConfig):
        self.dmp, self.dt = make_dmp(config), config.control_dt

    @staticmethod
    def duration(timing: DemoTiming) -> float:
        """s a sweep of `timing` lasts: the demonstration's motion and its rest."""
        return timing.motion + SETTLE_S

    def plan(self, start, trash_xy, goal, timing: DemoTiming = DemoTiming()):
        """(F_of_s, g): the forcing terms as a function of the phase, and the DMP goal (the
        demonstration's end, its yaw continuous from the start's)."""
        t, X = demonstration(start, goal, trash_xy, self.duration(timing), self.dt, timing)
        s, F = self.dmp.fit_demo(t, X)
        return interpolate_forcing(s, F), X[-1]


class SortTeacherForcing(Policy):
    """`teacher` for --task sort: the sort teacher fed with the true position of the object being
    swept (an oracle, like TeacherForcing); the class of an object is read from the configuration."""

    name = "teacher"

    def __init__(self, teacher: SortTeacher, sort: SortConfig):
        self.teacher, self.sort = teacher, sort
        self._F_of_s = None

    def object_class(self, object_name: str) -> str:
        """The class the policy sorts an object into: the true one, from the configuration."""
        return self.sort.class_of(object_name).name

    def begin_sweep(self, start, trash_xy, goal, t0: float, timing: DemoTiming = DemoTiming()) -> np.ndarray:
        """A new sweep at time t0 from the pose `start` via the object at trash_xy into the pose
        `goal`, timed by `timing`; returns the DMP goal."""
        self._start, self._goal, self._t0 = np.asarray(start, float), np.asarray(goal, float), t0
        self._timing = timing
        self._trash = np.asarray(trash_xy, dtype=float)[:2].copy()
        self._F_of_s, g = self.teacher.plan(self._start, self._trash, self._goal, timing)
        return g

    def forcing(self, obs: Observation) -> np.ndarray:
        if self._F_of_s is None:
            raise RuntimeError("the sort teacher has no sweep: begin_sweep first")
        moved = np.hypot(*(obs.trash_xy - self._trash)) > REPLAN_M
        if moved and obs.t - self._t0 < self._timing.approach:  # the plan follows the object
            self._trash = np.asarray(obs.trash_xy, dtype=float).copy()
            self._F_of_s, _ = self.teacher.plan(self._start, self._trash, self._goal, self._timing)
        return self._F_of_s(obs.s)
