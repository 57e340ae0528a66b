"""The sort task's teacher: the forcing terms of each sweep, parameterized by its start, object and goal.

In the sweeping task the start H and the goal G are fixed, so the teacher (dmp/teacher.py) is a
mixture over the trash position alone. In the sort task every sweep starts where the last one ended
(a collection point, or H) and ends at the collection point of its object's class, so start pose P,
object position T and goal pose G all vary: eight numbers (x, y, yaw; x, y; x, y, yaw). A mixture
over them would need hundreds of demonstrations to cover that space and would interpolate worse
between them; the demonstrator (policies/demonstrator.py) is a closed form in exactly these
parameters. So this teacher synthesizes the demonstration for (P, T, G) when a sweep begins, and
again whenever the object is moved while the blade is on its way to it, and gives the forcing terms
fitted to it (DMP.fit_demo), read at the DMP's phase. They are the targets a camera-driven policy
for the sort task will be trained to give.
"""
from __future__ import annotations

import numpy as np

from dmp import interpolate_forcing

from ..config import SweepConfig
from ..episode.stepper import make_dmp
from ..policies import Observation, Policy
from ..policies.demonstrator import DemoTiming, demonstration, min_jerk, turn_yaws
from ..world.sort_world import ON_TABLE
from ..world.trash import trash_spec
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

    def plan(self, start, trash_xy, goal, timing: DemoTiming = DemoTiming(), half_turns: int = 0):
        """(F_of_s, g): the forcing terms as a function of the phase, and the DMP goal (the
        demonstration's end, its yaw continuous from the start's, with `half_turns` half turns)."""
        t, X = demonstration(start, goal, trash_xy, self.duration(timing), self.dt, timing, half_turns)
        s, F = self.dmp.fit_demo(t, X)
        return interpolate_forcing(s, F), X[-1]

    def plan_move(self, start, goal, timing: DemoTiming, half_turns: int = 0):
        """(F_of_s, g) of a move with no object: from the pose `start` straight to the pose `goal`
        (its yaw the short way, plus `half_turns` half turns) in timing.approach s, min-jerk, then at rest."""
        n = int(round(self.duration(timing) / self.dt)) + 1
        t = np.arange(n) * self.dt
        start, goal = np.asarray(start, dtype=float), np.array(goal, dtype=float)
        goal[2] = turn_yaws(start[2], goal[2], goal[2], half_turns)[0]
        X = start + min_jerk(t / timing.approach)[:, None] * (goal - start)
        s, F = self.dmp.fit_demo(t, X)
        return interpolate_forcing(s, F), X[-1]


class SortTeacherForcing(Policy):
    """`teacher` for --task sort: the sort teacher fed with the true position of the object being
    swept (an oracle, like TeacherForcing); the objects on the table and their classes are the
    physics' and the configuration's. The sort interface the task (task.py) plans with:
    `look`, `objects_on_table`, `world_index` and `begin_sweep`; camera_policy.py has the camera's."""

    name = "teacher"

    def __init__(self, teacher: SortTeacher, sort: SortConfig):
        self.teacher, self.sort = teacher, sort
        self._F_of_s = None
        self.tracked, self.moving = None, False

    def look(self, episode) -> None:
        """Before the first sweep (the oracle needs no frame)."""

    def objects_on_table(self, world) -> list[tuple[int, tuple, str, float]]:
        """(key, (x, y), class, footprint radius) of every object on the table; the key is its index."""
        positions = world.object_positions()
        return [(i, (float(positions[i, 0]), float(positions[i, 1])), self.sort.class_of(name).name,
                 trash_spec(name).footprint_radius())
                for i, name in enumerate(world.object_names) if world.object_place(i) == ON_TABLE]

    def world_index(self, key: int, world) -> int:
        """The physics' object of key `key`: the key is its index."""
        return key

    def marks(self, world) -> list[tuple[np.ndarray, str]]:
        """Full-frame pixel (u, v) and "kind class" of every object on the table, for the video."""
        positions = world.object_positions()
        return [(world.project(positions[key]), f"{world.object_names[key]} {c}")
                for key, _, c, _ in self.objects_on_table(world)]

    def begin_sweep(self, start, key, trash_xy, goal, t0: float, timing: DemoTiming = DemoTiming(), *,
                    follow: bool = True, half_turns: int = 0) -> np.ndarray:
        """A new sweep at time t0 from the pose `start` via the object `key` at trash_xy into the pose
        `goal`, timed by `timing`, the blade turning `half_turns` half turns more on its way (wrist.py);
        returns the DMP goal. `follow`: plan it anew when the object moves while the blade is on
        its way (see forcing)."""
        self._start, self._goal, self._t0 = np.asarray(start, float), np.asarray(goal, float), t0
        self._timing, self.tracked, self.moving, self._follow = timing, key, False, follow
        self._trash, self._half_turns = np.asarray(trash_xy, dtype=float)[:2].copy(), half_turns
        self._F_of_s, g = self.teacher.plan(self._start, self._trash, self._goal, timing, half_turns)
        return g

    def begin_move(self, start, goal, t0: float, timing: DemoTiming, half_turns: int = 0) -> np.ndarray:
        """A move with no object (SortTeacher.plan_move) at time t0; returns the DMP goal."""
        self._t0, self._timing, self.moving = t0, timing, True
        self._F_of_s, g = self.teacher.plan_move(start, goal, timing, half_turns)
        return g

    def object_xy(self, obs: Observation) -> np.ndarray:
        """Where the object being swept is: for the oracle, the truth."""
        return obs.trash_xy

    def forcing(self, obs: Observation) -> np.ndarray:
        if self._F_of_s is None:
            raise RuntimeError("the sort teacher has no sweep: begin_sweep first")
        if self.moving:  # no object to follow
            return self._F_of_s(obs.s)
        xy = self.object_xy(obs)
        moved = np.hypot(*(xy - self._trash)) > REPLAN_M
        if moved and self._follow and obs.t - self._t0 < self._timing.approach:  # the plan follows the object
            self._trash = np.asarray(xy, dtype=float).copy()
            self._F_of_s, _ = self.teacher.plan(self._start, self._trash, self._goal, self._timing, self._half_turns)
        return self._F_of_s(obs.s)
