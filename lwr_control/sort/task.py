"""The sort task: what an episode of several objects means, sweep by sweep.

The arm starts at rest at the task's home pose (sort.home). At the start of every sweep the task
asks the policy for each object's class (the oracle reads it from the configuration:
class_predicted is then the true class), picks the next object (planner.py: least risk of pushing
another, then the shortest way) among those still on the table, and restarts the DMP from the
commanded tool pose towards the goal of that class's collection point; the policy gives the forcing terms (teacher.py). Each
sweep lasts the teacher's sweep time; then the next begins, until no object is left on the table
(within the blade's reach) or the next sweep would not end within the episode. An object still on
the table after its sweep (a miss, or knocked by another sweep) is a candidate again. Where every
object's way into its pan would carry an object of another class along, that object is first
pushed aside (aside.py), by a shorter sweep.

On its way to the object the blade is lifted by `approach_lift` over the objects (its bottom at
tool_height + approach_lift, clearing the tallest of them), and lowered before it reaches the
object's via point, so an approach across the table knocks none of them; the push itself slides
at tool_height, as in the sweeping task. Every command still goes through the gate; a stop ends
the task at standstill (no sweep begins after it).

At the end the physics judges every object (world/sort_world.py): sorted (in its class's pan),
wrong_bin, on_table or off_table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..episode.stepper import Episode, Task
from ..episode.task import NOMINAL_SEED
from ..ik import IK, tool_pose
from ..policies.demonstrator import DemoTiming, min_jerk, via_point_to
from ..world.layout import Layout
from ..world.sort_world import ON_TABLE, OFF_TABLE
from .aside import push_aside
from .config import BLADE_HALF, BLADE_POINTS, SortConfig, pan_layout, pan_radius
from .planner import BACK, OnTable, at_risk, next_object
from .teacher import SortTeacher
from .wrist import Wrist

# (start, length) of the lift and the descent, in approach times: the blade comes down in the last
# tenth of its way to the via point (min-jerk progress 0.9 to 1), behind the object, so a way that
# passes over the object (from a pan on its far side) does not come down on it
LIFT_UP, LIFT_DOWN = (0.0, 0.3), (0.75, 0.2)
# s the descent lasts at least, ending where LIFT_DOWN ends (a sweep's 3 s approach: 0.6 s): a push
# aside's 2.1 s approach came down in 0.42 s, faster than the gate's limits let the joints follow;
# the command lagged, then overshot below the sweeping height, and the blade dragged on the table
DESCENT_S = 0.6
# a push aside (aside.py) is short and needs no turn at its end: a faster demonstration
ASIDE_TIMING = DemoTiming(approach=2.1, push=1.2, turn=0.2)
# a retreat home to look again (no object): the move in `approach`, lifted as an approach; push and
# turn are the rest before it ends
RETREAT_TIMING = DemoTiming(approach=2.4, push=0.1, turn=0.1)
HOME_M = 0.05  # m from home within which the arm already is home
REACH = (0.42, 0.68)  # m from the base where a pushed-aside object may come to rest: its next sweep stays reachable
VIA_REACH = (0.40, 0.72)  # m from the base a sweep's via point may lie: the blade reaches down there


@dataclass(frozen=True)
class Plan:
    """What the next sweep does: it sweeps the object `key` (None: a retreat home, no object) into
    the class `class_name`'s pan (None: a push aside, or a retreat), timed by `timing`, towards the
    tool's goal pose (x, y, yaw), its blade's centre passing through `aim` (x, y): the object's
    centre, or beside it (aside.py); None for a retreat."""

    key: int | None
    class_name: str | None
    timing: DemoTiming
    goal: np.ndarray
    aim: tuple[float, float] | None = None


@dataclass
class Sweep:
    index: int | None        # the object's; None: a retreat home to look again (camera policy)
    class_name: str | None   # the collection point it is swept into; None: a push aside or a retreat
    t_start: float
    duration: float
    timing: DemoTiming
    key: int | None = None   # the policy's key of the object (the index for the oracle)
    t_end: float | None = None
    half_turns: int = 0      # of the blade on its way (wrist.py); odd: its back face pushes


class SortTask(Task):
    """Several objects into their classes' collection points, one sweep at a time (see the module).
    Its policy has the sort interface (teacher.py SortTeacherForcing, camera_policy.py): the objects
    it sees on the table, and begin_sweep."""

    def __init__(self, sort: SortConfig, layout: Layout, object_names, starts, timing: DemoTiming = DemoTiming()):
        self.sort, self.layout, self.names = sort, layout, tuple(object_names)
        self.starts = np.asarray(starts, dtype=float)
        self.trash_start = self.starts[0]
        self.timing = timing
        self.pans = {c.name: pan_layout(layout, c) for c in sort.classes}
        self.goals = {name: np.array(pan.goal) for name, pan in self.pans.items()}
        self.tool_height = layout.tool_height

    def initialize_episode(self, episode: Episode) -> None:
        episode.world.reset_objects(episode.q_home, self.starts)
        self.sweeps: list[Sweep] = []
        self.predicted: dict[int, str] = {}   # the class each object was swept as, at its first sweep
        self.finished = False
        self.tool_height = self.layout.tool_height
        self._next(episode, 0.0, np.array(self.sort.home, dtype=float))

    def before_step(self, episode: Episode, k: int) -> None:
        t = k * episode.config.control_dt
        sweep = self.sweeps[-1] if self.sweeps else None
        if sweep is not None and sweep.t_end is None and t - sweep.t_start >= sweep.duration:
            sweep.t_end = t
            if not episode.gate.latched:
                self._next(episode, t, episode.dmp.x)
        sweep = self.sweeps[-1] if self.sweeps else None
        lifted = sweep is not None and sweep.t_end is None
        self.tool_height = self.layout.tool_height + (self.lift(t - sweep.t_start, sweep.timing) if lifted else 0.0)

    def lift(self, tau: float, timing: DemoTiming) -> float:
        """The blade's height over tool_height at tau s into a sweep: up, over the table, down (in
        DESCENT_S at least)."""
        a = timing.approach
        up = (tau - LIFT_UP[0] * a) / (LIFT_UP[1] * a)
        length = max(LIFT_DOWN[1] * a, DESCENT_S)
        down = (tau - (sum(LIFT_DOWN) * a - length)) / length
        return self.sort.approach_lift * float(min_jerk(np.array(up)) - min_jerk(np.array(down)))

    def _next(self, episode: Episode, t: float, start) -> None:
        """Begin the next sweep at t from the commanded pose `start`, or finish the task."""
        world, policy = episode.world, episode.policy
        if not self.sweeps:
            policy.look(episode)
        seen = policy.objects_on_table(world)
        on_table = [OnTable(key, xy, radius, tuple(self.goals[c][:2])) for key, xy, c, radius in seen]
        classes = {key: c for key, _, c, _ in seen}
        via = self.timing.via_distance
        # an object knocked beyond the blade's reach stays where it is: no sweep could start behind it
        reachable = [o for o in on_table if self._reachable(via_point_to(o.goal_xy, o.xy, via)[0], o.goal_xy)]
        key = next_object(start[:2], on_table, via, reachable)
        plan = None if key is None else self._plan(key, on_table, classes)
        if plan is None and self._may_look_again(policy, start):
            plan = Plan(None, None, RETREAT_TIMING, np.array(self.sort.home))
        if plan is None or t + SortTeacher.duration(plan.timing) > episode.config.duration + 1e-9:
            self.finished = True
            return
        timing, goal = plan.timing, plan.goal
        wrist = Wrist.of(episode.q_ik, episode.ik)
        if plan.key is None:
            half_turns = wrist.half_turns(start[2], goal[2], goal[2], timing.approach)
            g = policy.begin_move(start, goal, t, timing, half_turns)
            episode.dmp.reset(np.asarray(start, dtype=float), g)
            self.sweeps.append(Sweep(None, None, t, SortTeacher.duration(timing), timing, half_turns=half_turns))
            return
        index = policy.world_index(plan.key, world)
        if plan.class_name is not None:
            self.predicted.setdefault(index, plan.class_name)
        world.select(index)
        episode.seen_xy = np.array(next(o.xy for o in on_table if o.index == plan.key))
        aim = np.asarray(plan.aim, dtype=float)
        push_yaw = via_point_to(goal[:2], aim, timing.via_distance)[1]
        half_turns = wrist.half_turns(start[2], push_yaw, goal[2], timing.approach)
        # a push aside is not planned anew when its object moves: its end pose is fixed, and the way
        # from the object's new place to it would turn the blade in the push's short last turn
        g = policy.begin_sweep(start, plan.key, aim, goal, t, timing, follow=plan.class_name is not None,
                               half_turns=half_turns)
        episode.dmp.reset(np.asarray(start, dtype=float), g)
        self.sweeps.append(Sweep(index, plan.class_name, t, SortTeacher.duration(timing), timing, plan.key,
                                 half_turns=half_turns))

    def _may_look_again(self, policy, start) -> bool:
        """Whether a camera that sees no object to sweep should first go home and look again: the arm
        at a pan hides part of the table, and the last move was no such retreat."""
        retreated = bool(self.sweeps) and self.sweeps[-1].index is None
        away = np.hypot(*(np.asarray(start[:2]) - self.sort.home[:2])) > HOME_M
        return policy.uses_camera and away and not retreated

    def _plan(self, key: int, on_table: list[OnTable], classes: dict) -> Plan:
        """The sweep of the chosen object, or the push aside that clears its way first (aside.py)."""
        chosen = next(o for o in on_table if o.index == key)
        if at_risk(chosen, on_table, self.timing.via_distance)[0]:  # every way carries another class along
            aside = push_aside(chosen, on_table, self.timing.via_distance, self.may_rest, self._reachable,
                               self._within(on_table))
            if aside is not None:
                index, pose, aim, via = aside
                return Plan(index, None, replace(ASIDE_TIMING, via_distance=via), np.array(pose), aim)
        return Plan(key, classes[key], self.timing, self.goals[classes[key]], chosen.xy)

    def _within(self, on_table: list[OnTable]) -> set[int]:
        """The keys of the objects whose time so far, a push aside and a sweep fit in
        sort.time_per_object (a second push aside of one object would not)."""
        more = SortTeacher.duration(ASIDE_TIMING) + SortTeacher.duration(self.timing)
        return {o.index for o in on_table
                if sum(s.duration for s in self.sweeps if s.key == o.index) + more <= self.sort.time_per_object + 1e-9}

    def _reachable(self, xy, toward) -> bool:
        """Whether a push towards `toward` may start at via point xy: on the table, within VIA_REACH,
        the blade (BLADE_HALF either side of xy, across the push) at least BACK clear of every pan's
        walls as it comes down there: coming down on a pan's side wall, behind an object knocked
        beside the pan, the blade was held there (a following-error stop)."""
        x, y = float(xy[0]), float(xy[1])
        if not (self.layout.on_table(x, y) and VIA_REACH[0] <= math.hypot(x, y) <= VIA_REACH[1]):
            return False
        # a pan farther than this from xy is clear of the whole blade (its walls lie within pan_radius)
        far = pan_radius(self.layout) + BLADE_HALF + BACK
        near = [pan for pan in self.pans.values()
                if math.hypot(x - pan.dustpan_center[0], y - pan.dustpan_center[1]) < far]
        if not near:
            return True
        along = np.asarray(toward, dtype=float) - (x, y)
        side = np.array([-along[1], along[0]]) / np.linalg.norm(along)
        blade = np.array([x, y]) + BLADE_POINTS[:, None] * side
        return all(pan.dustpan_wall_gap(blade[:, 0], blade[:, 1]).min() >= BACK for pan in near)

    def may_rest(self, xy, radius: float) -> bool:
        """Whether an object may be pushed (aside, or by a person: random_push.py) to xy: on the
        table, off every pan, within REACH."""
        clear = all(np.hypot(*(np.asarray(xy) - pan.dustpan_center)) > pan_radius(self.layout) + radius
                    for pan in self.pans.values())
        return clear and self.layout.on_table(*xy, margin=radius) and REACH[0] <= np.hypot(*xy) <= REACH[1]

    def should_terminate(self, episode: Episode) -> bool:
        return self.finished or episode.gate.standstill

    def summary(self, episode: Episode) -> dict:
        world = episode.world
        end = episode.k * episode.config.control_dt
        objects, times = [], []
        for i, name in enumerate(self.names):
            true, place = self.sort.class_of(name).name, world.object_place(i)
            outcome = ("sorted" if place == true else "on_table" if place == ON_TABLE
                       else "off_table" if place == OFF_TABLE else "wrong_bin")
            final = world.object_positions()[i]
            objects.append({"name": name, "class_true": true, "class_predicted": self.predicted.get(i),
                            "outcome": outcome, "start": [float(v) for v in self.starts[i]],
                            "final": [float(v) for v in final[:2]]})
            mine = [(s.t_end if s.t_end is not None else end) - s.t_start for s in self.sweeps if s.index == i]
            # (a push aside counts to the object it moved)
            times.append(float(sum(mine)) if mine else None)
        n_sorted = sum(o["outcome"] == "sorted" for o in objects)
        return {"task": "sort", "objects": objects, "time_per_object_s": times,
                "sweeps": [{"object": None if s.index is None else self.names[s.index], "class": s.class_name,
                            "aside": s.class_name is None and s.index is not None, "retreat": s.index is None,
                            "back_face": s.half_turns % 2 == 1, "t_start_s": s.t_start, "t_end_s": s.t_end}
                           for s in self.sweeps],
                "all_sorted": n_sorted == len(objects), "success": n_sorted == len(objects),
                "objects_sorted": n_sorted}


def home_configuration(ik: IK, layout: Layout, sort: SortConfig) -> np.ndarray:
    """Joint angles that put the tool at the sort task's home pose, found as task.home_configuration
    finds H, then brought to rest in the control tick's IK (IK.rest), so the arm starts still."""
    return ik.rest(*_home_solve(ik, layout, sort))


def _home_solve(ik: IK, layout: Layout, sort: SortConfig) -> tuple[np.ndarray, np.ndarray]:
    """(the home pose T, a full IK solve's joint angles for it from the nominal seed); out of reach:
    a ValueError naming the field."""
    T = tool_pose(*sort.home, layout.tool_height)
    q, info = ik.solve(T, NOMINAL_SEED)
    if not info.converged:
        raise ValueError(f"config field 'sort.home' {sort.home} is out of the arm's reach "
                         f"(IK residual {info.position_error:.4f} m)")
    return T, q


def check_reach(ik: IK, layout: Layout, sort: SortConfig) -> None:
    """The home pose, every collection point's goal and the start region's corners within the arm's
    reach, the blade down, as home_configuration finds H (from the nominal elbow-up seed)."""
    _home_solve(ik, layout, sort)  # its rest (IK.rest) is the episode's to find, once
    points = [(f"the collection point of {c.name!r} at {c.center}", pan_layout(layout, c).goal)
              for c in sort.classes]
    lo, hi = sort.region_min, sort.region_max
    points += [(f"the start region's corner ({x:g}, {y:g})", (x, y, yaw))
               for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for yaw in (c.heading for c in sort.classes)]
    for what, (x, y, yaw) in points:
        _, info = ik.solve(tool_pose(x, y, yaw, layout.tool_height), NOMINAL_SEED)
        if not info.converged:
            raise ValueError(f"config field 'sort': {what} is out of the arm's reach "
                             f"(IK residual {info.position_error:.4f} m)")
