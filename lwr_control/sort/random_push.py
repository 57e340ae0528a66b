"""`lwr eval --task sort --disturb-rate R`: a person moves objects while the arm works.

R is pushes per second, as for the sweeping task (tools/evaluation.py draw_pushes): a Poisson
process over PUSH_FROM_S .. n sweeps of the teacher (the time the arm needs when each of the n
objects takes one sweep), each push a teleport (the object is put at its new place between two
ticks, unseen), drawn from the episode's own stream ([seed, index, 1], as the sweeping task's
pushes), so the objects and starts do not depend on R. Each push:
- which: uniform among the objects on the table at its time;
- how far: 3-6 cm in a uniform direction, as the sweeping task's pushes (PUSH_DISTANCE_M), redrawn
  (up to TRIES times) until the object's new place is one it may rest at (SortTask.may_rest: on
  the table, off every pan, 0.42-0.68 m from the base), at least `min_spacing` from every other
  object and clear of the blade.
A drawn push that is not made (no object left on the table, no such place, or the episode ended
before its time) is counted in pushes_skipped.
Which object and how far depend on where the objects are at that time; the draws are made up
front and the simulation is deterministic, so the same seed gives the same pushes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..episode.hooks import at_ticks
from ..episode.stepper import Episode, Hook
from ..policies.demonstrator import DemoTiming
from ..tools.evaluation import PUSH_DISTANCE_M, PUSH_WINDOW_S
from ..world.sort_world import ON_TABLE
from ..world.trash import trash_spec
from .config import BLADE_HALF
from .planner import CLEARANCE
from .teacher import SortTeacher

PUSH_FROM_S = PUSH_WINDOW_S[0]  # s: not before the arm has set off, as in the sweeping task
TRIES = 20         # directions and lengths tried for a push before it is skipped


@dataclass(frozen=True)
class PushDraw:
    """One drawn push: its time, which of the objects on the table (a share in [0, 1)), and the
    (dx, dy) tried in turn."""

    t: float
    pick: float
    steps: tuple[tuple[float, float], ...]


def draw_sort_pushes(seed: int, index: int, rate: float, n_objects: int) -> tuple[PushDraw, ...]:
    """The pushes of episode `index` of a run seeded `seed`: `rate` per second (see above)."""
    if not (np.isfinite(rate) and rate >= 0):
        raise ValueError(f"--disturb-rate must be a finite number >= 0 (pushes per second), got {rate}")
    if not rate:
        return ()
    rng = np.random.default_rng([seed, index, 1])
    t0, t1 = PUSH_FROM_S, n_objects * SortTeacher.duration(DemoTiming())
    draws = []
    for t in np.sort(rng.uniform(t0, t1, size=rng.poisson(rate * (t1 - t0)))):
        pick = rng.uniform()
        angles, lengths = rng.uniform(0, 2 * np.pi, TRIES), rng.uniform(*PUSH_DISTANCE_M, TRIES)
        steps = tuple((float(r * np.cos(a)), float(r * np.sin(a))) for a, r in zip(angles, lengths))
        draws.append(PushDraw(float(t), float(pick), steps))
    return tuple(draws)


class RandomPush(Hook):
    """Makes the drawn pushes (draw_sort_pushes) in a sort episode (sort/task.py SortTask) of the
    objects `names`; its summary records them as the sweeping task's pushes are recorded, with the
    object's name: disturbances [[t, dx, dy, name]]."""

    def __init__(self, draws, names, min_spacing: float, dt: float):
        self.draws, self.names, self.min_spacing = tuple(draws), tuple(names), min_spacing
        self.radii = [trash_spec(name).footprint_radius() for name in self.names]
        self._at = at_ticks(self.draws, dt)

    def initialize_episode(self, episode: Episode) -> None:
        self.made = []

    def before_step(self, episode: Episode, k: int) -> None:
        for draw in self._at.get(k, ()):
            self._push(episode, draw)

    def _push(self, episode: Episode, draw: PushDraw) -> None:
        world = episode.world
        on_table = [i for i in range(len(self.names)) if world.object_place(i) == ON_TABLE]
        if not on_table:
            return
        i = on_table[int(draw.pick * len(on_table))]
        xy = world.object_positions()[:, :2]
        blade = world.tool_pose()[:2, 3]
        for d in draw.steps:
            new = xy[i] + d
            others = np.delete(xy, i, axis=0)
            if (episode.task.may_rest(new, self.radii[i])
                    and np.all(np.hypot(*(others - new).T) >= self.min_spacing)
                    and np.hypot(*(new - blade)) >= BLADE_HALF + self.radii[i] + CLEARANCE):
                world.move_object(i, *d)
                self.made.append([draw.t, d[0], d[1], self.names[i]])
                return

    def summary(self, episode: Episode) -> dict:
        # a drawn push not made: no object left on the table, no allowed place, or the episode ended first
        return {"disturbances": self.made, "push_style": "teleport",
                "pushes_skipped": len(self.draws) - len(self.made)}
