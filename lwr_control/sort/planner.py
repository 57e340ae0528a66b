"""Which object the arm sweeps next, decided at the start of every sweep from the objects' positions.

The rule: least risk of pushing another object into the wrong pan, then the shortest way. A sweep
of object i pushes it from its via point V_i (behind it, seen from its class's goal G_i:
policies/demonstrator.py) straight to G_i, so the blade (BLADE_HALF either side of its centre)
sweeps a corridor along the segment V_i G_i. Another object on the table is at risk when its
footprint reaches into that corridor (its centre within BLADE_HALF + its radius + CLEARANCE of
the segment): it would be pushed along into i's pan, or knocked aside. That is a failure for an
object of another class, and merely a less certain push for one of the same class (it belongs
in that pan). The approach to V_i is lifted over the objects (sort/task.py), so only the push
corridor and the blade's descent at V_i (the corridor's end) count. So the next object is the
one with the fewest objects of other classes at risk, then the fewest of its own class, then the
one whose V_i lies nearest the tool (the shortest approach); ties go to the first in the order.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..policies.demonstrator import via_point_to
from .config import BLADE_HALF

CLEARANCE = 0.01  # m kept between the blade's corridor and another object's footprint


@dataclass(frozen=True)
class OnTable:
    """An object still on the table: its index, centre (x, y), footprint radius and its goal's (x, y)."""

    index: int
    xy: tuple[float, float]
    radius: float
    goal_xy: tuple[float, float]


def segment_distance(p, a, b) -> float:
    """Distance of point p from the segment a-b."""
    p, a, b = (np.asarray(v, dtype=float) for v in (p, a, b))
    ab = b - a
    u = 0.0 if not ab @ ab else float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + u * ab)))


def touched(obj: OnTable, others: list[OnTable], via_distance: float, goal_xy=None) -> list[OnTable]:
    """The `others` a push of `obj` from behind it to goal_xy (None: its pan's goal) would touch."""
    goal_xy = obj.goal_xy if goal_xy is None else goal_xy
    via, _ = via_point_to(goal_xy, obj.xy, via_distance)
    return [o for o in others if o.index != obj.index
            and segment_distance(o.xy, via, goal_xy) < BLADE_HALF + o.radius + CLEARANCE]


def at_risk(obj: OnTable, others: list[OnTable], via_distance: float) -> tuple[int, int]:
    """How many of `others` of another goal, and of the same goal, the sweep of `obj` would touch."""
    near = touched(obj, others, via_distance)
    same = sum(o.goal_xy == obj.goal_xy for o in near)
    return len(near) - same, same


def next_object(tool_xy, on_table: list[OnTable], via_distance: float, candidates=None) -> int | None:
    """The index of the object to sweep next among `candidates` (None: all on the table), by the
    module's rule, the others on the table at risk; None: no candidate."""
    candidates = on_table if candidates is None else candidates
    if not candidates:
        return None

    def cost(obj: OnTable) -> tuple[int, int, float]:
        via, _ = via_point_to(obj.goal_xy, obj.xy, via_distance)
        return (*at_risk(obj, on_table, via_distance), float(np.hypot(*(via - np.asarray(tool_xy, dtype=float)))))

    return min(candidates, key=cost).index
