"""Geometry of the sweeping task, in the robot's base frame (metres, radians).

The base stands on the table top (z = 0) near the table's edge, x points away from the edge,
y to the robot's left. The tool starts at H on the +y side, the dustpan lies at G on the -y side,
and the trash starts in a region further out than the straight line H-G, so zero forcing misses it.
The region lies at mid-reach: with the blade down the arm reaches from about 0.4 to 0.73 m, and
every sweep from the ring of "outside" starts around the region (half its size wide), via points
behind the trash included, stays within that band.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


BASE_RADIUS = 0.08   # m: the arm's base, a cylinder on the table round the origin (urdf/lwr4plus_sweeper.urdf)
OUTSIDE_SPAN = 0.5   # "outside" starts lie within this share of the region's size around it (episode/task.py)


def relative_point(corner_min, corner_max, a: float, b: float) -> np.ndarray:
    """The point (a, b) of the rectangle between two corners: (0, 0) and (1, 1) are the corners."""
    lo, hi = np.array(corner_min), np.array(corner_max)
    return lo + np.array([a, b], dtype=float) * (hi - lo)


@dataclass(frozen=True)
class Layout:
    table_min: tuple[float, float] = (-0.12, -0.75)   # table top corners (x, y)
    table_max: tuple[float, float] = (1.05, 0.75)
    tool_height: float = 0.006                         # blade bottom above the table top
    home: tuple[float, float, float] = (0.37, 0.40, -np.pi / 2)    # H: x, y, yaw
    region_min: tuple[float, float] = (0.50, -0.10)   # start region of the trash, corner to corner
    region_max: tuple[float, float] = (0.62, 0.12)
    dustpan_center: tuple[float, float] = (0.37, -0.45)
    # heading of the way into the pan: the opening faces the region, so trash pushed from anywhere
    # in it arrives within ~12 degrees of the pan's axis
    dustpan_heading: float = -np.pi / 2 - 0.38
    dustpan_inner: tuple[float, float] = (0.26, 0.16)  # inner width (across the axis), depth (along it)
    dustpan_wall: tuple[float, float] = (0.01, 0.04)   # thickness, height
    goal_setback: float = 0.02                         # G lies this far before the pan's centre

    def __post_init__(self):
        if not self.tool_height > 0:
            raise ValueError(f"Layout.tool_height must be positive, got {self.tool_height}")
        for lo, hi, what in ((self.table_min, self.table_max, "table"), (self.region_min, self.region_max, "region")):
            if not (lo[0] < hi[0] and lo[1] < hi[1]):
                raise ValueError(f"Layout.{what}_min must lie below {what}_max in x and y, got {lo} and {hi}")
        if not all(self.on_table(x, y) for x, y in (self.region_min, self.region_max, self.home[:2], self.goal[:2])):
            raise ValueError("Layout: home, goal and the start region must lie on the table")

    @property
    def goal(self) -> tuple[float, float, float]:
        """G: where the blade ends, facing into the pan, with the pushed trash just ahead of it."""
        c, h = self.dustpan_center, self.dustpan_heading
        return (c[0] - self.goal_setback * np.cos(h), c[1] - self.goal_setback * np.sin(h), h)

    def region_point(self, a: float, b: float) -> np.ndarray:
        """Point of the table given relative to the start region: (0, 0) and (1, 1) are its corners;
        values outside [0, 1] lie outside it."""
        return relative_point(self.region_min, self.region_max, a, b)

    def in_region(self, x: float, y: float) -> bool:
        return self.region_min[0] <= x <= self.region_max[0] and self.region_min[1] <= y <= self.region_max[1]

    def on_table(self, x: float, y: float, margin: float = 0.0) -> bool:
        return (self.table_min[0] + margin <= x <= self.table_max[0] - margin
                and self.table_min[1] + margin <= y <= self.table_max[1] - margin)

    def start_problem(self, x: float, y: float, margin: float = 0.0) -> str | None:
        """Why an object of footprint radius `margin` cannot be put at (x, y), or None where it can."""
        if not self.on_table(x, y, margin):
            return "is off the table"
        if np.hypot(x, y) < BASE_RADIUS + margin:
            return f"overlaps the arm's base (a cylinder of radius {BASE_RADIUS:g} m round the origin)"
        return None

    def dustpan_distance(self, xy) -> float:
        """Distance (m) of the table point xy (x, y, ...: the first two) from the dustpan's centre:
        an episode's final_distance_m, the Gym env's progress."""
        return float(np.hypot(*(np.asarray(xy[:2], dtype=float) - np.array(self.dustpan_center))))

    def in_dustpan(self, x: float, y: float, beyond_walls: float = 0.0) -> bool:
        """Whether (x, y) lies inside the dustpan's inner footprint, widened by `beyond_walls` past its
        back and side walls (not its opening)."""
        along, across = self._in_dustpan_frame(x, y)
        w, d = self.dustpan_inner
        return abs(across) <= w / 2 + beyond_walls and -d / 2 <= along <= d / 2 + beyond_walls

    def dustpan_wall_gap(self, x, y) -> np.ndarray:
        """Distance (m) from each point (x, y) (numbers or arrays) to the nearest of the dustpan's walls
        (world/dustpan.py: a back wall and two side walls round the inner footprint; its open side and
        its floor stop nothing); 0 on one."""
        along, across = self._in_dustpan_frame(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        (w, d), (t, _) = self.dustpan_inner, self.dustpan_wall
        walls = [((d / 2, d / 2 + t), (-w / 2 - t, w / 2 + t)),   # back
                 ((-d / 2, d / 2), (w / 2, w / 2 + t)), ((-d / 2, d / 2), (-w / 2 - t, -w / 2))]  # sides
        return np.min([np.hypot(np.maximum(np.maximum(a0 - along, along - a1), 0.0),
                                np.maximum(np.maximum(c0 - across, across - c1), 0.0))
                       for (a0, a1), (c0, c1) in walls], axis=0)

    def _in_dustpan_frame(self, x, y) -> tuple:
        """(x, y) along the way into the dustpan and across it, from its centre."""
        dx, dy = x - self.dustpan_center[0], y - self.dustpan_center[1]
        c, s = np.cos(self.dustpan_heading), np.sin(self.dustpan_heading)
        return c * dx + s * dy, -s * dx + c * dy
