"""The sweeping task on the LWR: what an episode means, the home configuration, the trash's starts."""
from __future__ import annotations

import numpy as np

from ..ik import IK, tool_pose
from ..world.layout import OUTSIDE_SPAN, Layout
from .stepper import Episode, Task


class SweepTask(Task):
    """One piece of trash, from its start into the dustpan: the arm starts at rest at H and the DMP
    runs from H to G; the episode ends early at a controlled stop's standstill; success is the
    trash inside the dustpan, as the physics judges it."""

    def __init__(self, layout: Layout, trash_start):
        self.layout = layout
        self.trash_start = np.asarray(trash_start, dtype=float)
        self.tool_height = layout.tool_height

    def initialize_episode(self, episode: Episode) -> None:
        episode.world.reset(episode.q_home, self.trash_start)
        episode.dmp.reset(np.array(self.layout.home), np.array(self.layout.goal))

    def should_terminate(self, episode: Episode) -> bool:
        return episode.gate.standstill

    def summary(self, episode: Episode) -> dict:
        world = episode.world
        final, tool = world.trash_position(), world.tool_pose()[:3, 3]
        goal = self.layout.goal
        return {
            "success": bool(world.trash_in_dustpan()),
            "object": world.spec.name,
            "trash_start": [float(v) for v in self.trash_start],
            "trash_final": [float(v) for v in final[:2]],
            "tool_final": [float(v) for v in tool],
            "goal_error_m": float(np.hypot(tool[0] - goal[0], tool[1] - goal[1])),
        }

# elbow up, flange down, blade across -y: the branch every episode starts on
NOMINAL_SEED = np.array([0.0, -0.6, 0.0, 1.4, 0.0, -1.1, -np.pi / 2])


def home_configuration(ik: IK, layout: Layout) -> np.ndarray:
    """Joint angles that put the tool at H, found from the nominal elbow-up seed."""
    q, info = ik.solve(tool_pose(*layout.home, layout.tool_height), NOMINAL_SEED)
    if not info.converged:
        raise ValueError(f"home pose H={layout.home} is not reachable (residual {info.position_error:.4f} m)")
    return q


REGIONS = ("inside", "outside", "all")


def sample_relative(rng: np.random.Generator, region: str = "inside") -> np.ndarray:
    """A start relative to the region, uniform over `region`: inside [0,1]^2, outside it in the ring
    [-0.5, 1.5]^2 minus [0,1]^2, or all of [-0.5, 1.5]^2."""
    if region not in REGIONS:
        raise ValueError(f"unknown region {region!r}; known: {', '.join(REGIONS)}")
    if region == "inside":
        return rng.uniform(0.0, 1.0, size=2)
    while True:
        ab = rng.uniform(-OUTSIDE_SPAN, 1.0 + OUTSIDE_SPAN, size=2)
        if region == "all" or not np.all((ab >= 0.0) & (ab <= 1.0)):
            return ab


def trash_start(layout: Layout, rng: np.random.Generator, trash_xy=None, trash_rel=None) -> np.ndarray:
    """Start position of the trash: given in metres, relative to the region, or drawn uniformly in it."""
    if trash_xy is not None and trash_rel is not None:
        raise ValueError("give the trash position either in metres (trash_xy) or relative (trash_rel), not both")
    if trash_xy is not None:
        xy = np.asarray(trash_xy, dtype=float)
    elif trash_rel is not None:
        xy = layout.region_point(*trash_rel)
    else:
        xy = layout.region_point(*sample_relative(rng))
    if xy.shape != (2,) or not np.all(np.isfinite(xy)):
        raise ValueError(f"trash position must be two finite numbers, got {xy!r}")
    return xy
