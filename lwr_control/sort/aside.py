"""A push aside: when every object's way into its pan would carry an object of another class along,
the arm first pushes that object out of the way.

Two objects of different classes side by side along the pushes' direction block each other: each
lies in the other's corridor (planner.py), so whichever goes first carries the other into the
wrong pan. Then the chosen object's blocker B is pushed across the chosen object's corridor, just
far enough out of it (its footprint CLEARANCE + ASIDE_MARGIN clear of the blade), straight across it or slanted by up to TURNS, to a spot S
on the table that `allowed(S, radius)` accepts (the task keeps S off the pans and within the
blade's reach), no closer than SPACING to another object, by a push that touches no other object
and starts at a via point V that `reachable(V)` accepts;
the side B already leans to is tried first. No such spot: no push aside (the planner's choice
stands). The push ends with the tool behind S, facing along the push, B ahead of the blade.
"""
from __future__ import annotations

import math

import numpy as np

from ..policies.demonstrator import via_point_to
from .config import BLADE_HALF
from .planner import CLEARANCE, OnTable, touched

ASIDE_MARGIN = 0.02  # m beyond the corridor's edge a pushed-aside object comes to rest
SPACING = 0.03       # m between the footprints of the pushed-aside object and any other
SHORTEST = 0.03      # m the tool travels past the object's centre at least (a push, not a touch)
TURNS = (0.0, 0.5, -0.5, 1.0, -1.0)  # rad the push may slant from straight across the corridor


def push_aside(chosen: OnTable, on_table: list[OnTable], via_distance: float, allowed, reachable):
    """(index, tool's end pose (x, y, yaw)) of the push that clears `chosen`'s corridor of the first
    object of another class in it, or None where none does."""
    via, _ = via_point_to(chosen.goal_xy, chosen.xy, via_distance)
    along = np.asarray(chosen.goal_xy, dtype=float) - via
    along /= np.linalg.norm(along)
    normal = np.array([-along[1], along[0]])
    for blocker in touched(chosen, on_table, via_distance):
        if blocker.goal_xy == chosen.goal_xy:
            continue
        offset = float((np.asarray(blocker.xy) - via) @ normal)
        for side in (1.0, -1.0) if offset >= 0 else (-1.0, 1.0):
            for turn in TURNS:  # straight across the corridor first, then slanted
                c, s = math.cos(turn), math.sin(turn)
                direction = side * np.array([c * normal[0] - s * normal[1], s * normal[0] + c * normal[1]])
                edge = BLADE_HALF + blocker.radius + CLEARANCE + ASIDE_MARGIN
                shift = max((edge - side * offset) / c, blocker.radius + SHORTEST)
                pose = _aside_pose(blocker, direction, shift, on_table, via_distance, allowed, reachable)
                if pose is not None:
                    return blocker.index, pose
    return None


def _aside_pose(obj: OnTable, direction: np.ndarray, shift: float, on_table, via_distance, allowed, reachable):
    """The tool's end pose pushing `obj` by `shift` along `direction`, if its spot and way are clear."""
    spot = np.asarray(obj.xy, dtype=float) + shift * direction
    others = [o for o in on_table if o.index != obj.index]
    if not allowed(spot, obj.radius) or any(np.hypot(*(spot - o.xy)) < obj.radius + o.radius + SPACING
                                            for o in others):
        return None
    end = spot - (obj.radius + 0.005) * direction  # the blade's face behind the object's footprint
    via, _ = via_point_to(end, obj.xy, via_distance)
    if not reachable(via) or touched(obj, others, via_distance, tuple(end)):
        return None
    return float(end[0]), float(end[1]), math.atan2(direction[1], direction[0])
