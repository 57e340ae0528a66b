"""Which object the arm sweeps next, decided at the start of every sweep from the objects' positions.

The rule: least risk of pushing another object into the wrong pan, then the shortest way. A sweep
of object i pushes it from its via point V_i (behind it, seen from its class's goal G_i:
policies/demonstrator.py) straight to G_i, so the blade (BLADE_HALF either side of its centre)
sweeps a corridor along the segment V_i G_i: a rectangle, from BACK behind V_i (where the blade
comes down) to G_i. Another object on the table is at risk when its footprint, widened by
CLEARANCE, reaches into that corridor: it would be pushed along into i's pan, or knocked aside.
(A rounded corridor, every point within BLADE_HALF of the segment, also took objects behind the
blade's back at V_i as at risk, up to BLADE_HALF behind it, and left pushes aside untried.) That
is a failure for an object of another class. One of the same class is carried along into the pan
it belongs in when its whole footprint lies ahead of V_i and within the blade's span; otherwise
the blade's end knocks it, often into another object's way or beyond the reach, so it is at risk
as one of another class is. The approach to V_i is lifted over the objects (sort/task.py), so only the push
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
BACK = 0.02       # m behind the via point the blade may touch: half its thickness and its descent's drift


@dataclass(frozen=True)
class OnTable:
    """An object still on the table: its index, centre (x, y), footprint radius and its goal's (x, y)."""

    index: int
    xy: tuple[float, float]
    radius: float
    goal_xy: tuple[float, float]


def touched(obj: OnTable, others: list[OnTable], via_distance: float, goal_xy=None) -> list[OnTable]:
    """The `others` a push of `obj` from behind it to goal_xy (None: its pan's goal) would touch."""
    goal_xy = obj.goal_xy if goal_xy is None else goal_xy
    via, _ = via_point_to(goal_xy, obj.xy, via_distance)
    return [o for o in others if o.index != obj.index and in_path(o, via, goal_xy)]


def in_path(obj: OnTable, via, goal_xy, clearance: float = CLEARANCE) -> bool:
    """Whether obj's footprint reaches into the rectangle the blade sweeps from via to goal_xy: across
    the push BLADE_HALF either side of the line, along it from BACK behind via to goal_xy (the blade
    comes down at via), each widened by the footprint and `clearance`."""
    u, w = _push_frame(obj, via, goal_xy)
    margin = obj.radius + clearance
    length = float(np.linalg.norm(np.subtract(goal_xy, via)))
    return abs(w) < BLADE_HALF + margin and -(BACK + margin) < u < length + margin


def _push_frame(obj: OnTable, via, goal_xy) -> tuple[float, float]:
    """obj's centre along the push from via to goal_xy (from via) and across it (to its left)."""
    via, goal = np.asarray(via, dtype=float), np.asarray(goal_xy, dtype=float)
    along = (goal - via) / float(np.linalg.norm(goal - via))
    d = np.asarray(obj.xy, dtype=float) - via
    return float(d @ along), float(d @ np.array([-along[1], along[0]]))


def carried(obj: OnTable, via, goal_xy) -> bool:
    """Whether obj's whole footprint lies ahead of via and within the blade's span on the way to
    goal_xy: the blade pushes it along, not aside."""
    u, w = _push_frame(obj, via, goal_xy)
    return u > obj.radius and abs(w) + obj.radius < BLADE_HALF


def at_risk(obj: OnTable, others: list[OnTable], via_distance: float) -> tuple[int, int]:
    """How many of `others` the sweep of `obj` would touch and not carry along into its pan (of
    another goal, or of its own but knocked: see the module), and how many of its own it carries."""
    via, _ = via_point_to(obj.goal_xy, obj.xy, via_distance)
    near = touched(obj, others, via_distance)
    same = sum(o.goal_xy == obj.goal_xy and carried(o, via, obj.goal_xy) for o in near)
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
