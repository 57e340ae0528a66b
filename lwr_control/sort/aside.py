"""A push aside: when every object's way into its pan would carry an object of another class along,
the arm first pushes an object out of the way.

Two objects of different classes side by side along the pushes' direction block each other: each
lies in the other's corridor (planner.py), so whichever goes first carries the other into the wrong
pan. The candidate pushes: first the chosen object's blocker B pushed across the chosen object's
corridor, just far enough out of it (its footprint CLEARANCE + ASIDE_MARGIN clear of the blade),
straight across it or slanted by up to TURNS, the side B already leans to first (then the same for
every other object's blockers); then every object pushed by one of SHIFTS in one of DIRECTIONS
directions round it. Each ends at a spot S on the table that `allowed(S, radius)` accepts (the task
keeps S off the pans and within the blade's reach), no closer than SPACING to another object, by a
push that touches no other object and starts at a via point V that `reachable(V, end)` accepts,
within ASIDE_REACH of the arm's base; V lies the sweeps' via distance behind the object, or
CLOSE_VIA behind it where no push from that far clears the table. The push made is the first
candidate after which clean sweeps (no object of another class in the corridor) clear the table
(`clearable`), else the first after which one more push round an object and clean sweeps do, each
push of an object whose time still fits a push aside and its sweep (`within`: a second push aside of
one object would take it past the task's time per object); else the same with any object; else the
first push across a corridor, as before pushes round an object were tried. The push ends with the
tool behind S, facing along the push, the object ahead of the blade. Where a push with the blade
centred on the object would touch another object, the blade may pass beside the object's centre by
one of OFFSETS (the object still GRIP inside the blade's end): among three objects close together, a
centred push of one touches a neighbour with the blade's end where a push 2-4 cm off centre clears
it.

Why the pushes round an object: a sponge and a paper ball side by side along the pushes at the
start region's far edge (x 0.58-0.59 m) cannot be parted across their corridors (along +x the
spot lies beyond the blade's reach; along -x the push touches the other object, or ends by the
base), while a push of the sponge off its line, 14 cm towards the base, parts them. Most pairs at
the near edge stay blocked: every push centred on an object that parts them starts from a via point
by the base, where the blade cannot reach down, or touches the other object; some are parted by a
push beside the blade's centre (a paper ball and a marker 13 cm apart across the pushes, at
x 0.42-0.44 m: tests/test_sort_config.py).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..policies.demonstrator import via_point_to
from .config import BLADE_HALF
from .planner import CLEARANCE, OnTable, at_risk, touched

ASIDE_MARGIN = 0.02  # m beyond the corridor's edge a pushed-aside object comes to rest
SPACING = 0.03       # m between the footprints of the pushed-aside object and any other
SHORTEST = 0.03      # m the tool travels past the object's centre at least (a push, not a touch)
TURNS = (0.0, 0.5, -0.5, 1.0, -1.0)  # rad the push may slant from straight across the corridor
SHIFTS = (0.06, 0.10, 0.14)          # m a push round an object moves it, the shortest first
DIRECTIONS = 16                      # directions of a push round an object, evenly spaced
OFFSETS = (0.0, 0.02, -0.02, 0.04, -0.04)  # m the blade's centre may pass beside the object's, centred first
GRIP = 0.015  # m of the blade kept beyond the object's footprint on an offset push
# m behind its object's centre a push aside may come down where the sweeps' via distance leaves it no
# way: among three objects close together the blade, coming down 9 cm behind one, touches another
CLOSE_VIA = 0.06
# m from the arm's base a push aside's via point may lie at most, inside the sweeps' reach: a push
# aside is three times as quick as a sweep's, and starting it with the arm stretched out (via points
# 0.69-0.70 m out) the brake's rest pose left the workspace box (workspace stops)
ASIDE_REACH = 0.68


def push_aside(chosen: OnTable, on_table: list[OnTable], via_distance: float, allowed, reachable,
               within=None):
    """(index, tool's end pose (x, y, yaw), aim, via) of the push aside to make before `chosen`'s
    sweep, by the module's rule, or None where there is no candidate; aim: the (x, y) the blade's
    centre passes through (the object's centre, or beside it by one of OFFSETS); via: how far behind
    the aim the blade comes down (the sweeps' `via_distance`, or CLOSE_VIA where no push that far
    behind clears the table). `within`: the indices of the objects whose time still fits a push
    aside (None: all); a push that needs no others is preferred."""
    everyone = {o.index for o in on_table}
    others = [o for o in on_table if o is not chosen]
    made = {}

    def moves(via: float) -> tuple[list, list]:
        """(the pushes across a corridor, all the pushes) coming down `via` behind their aim, made
        when first asked for: most searches end among the sweeps' via distance's."""
        if via not in made:
            across = [m for obj in [chosen, *others]
                      for m in _across(obj, on_table, via_distance, via, allowed, reachable)]
            made[via] = across, across + list(_around(on_table, via, allowed, reachable, everyone))
        return made[via]

    preferred = everyone if within is None else set(within) & everyone
    for movable in [preferred] + ([everyone] if preferred != everyone else []):
        for depth in (0, 1):
            for via in _vias(via_distance):
                for index, pose, spot, aim in moves(via)[1]:
                    if index in movable and clearable(_moved(on_table, index, spot), via_distance, allowed,
                                                      reachable, depth, movable - {index}):
                        return index, pose, aim, via
    across = [(*move, via) for via in _vias(via_distance) for move in moves(via)[0]]
    if not across:
        return None
    index, pose, _, aim, via = across[0]
    return index, pose, aim, via


def _vias(via_distance: float) -> tuple[float, ...]:
    """The distances behind its object a push aside may come down at, the sweeps' first."""
    return (via_distance,) if CLOSE_VIA >= via_distance else (via_distance, CLOSE_VIA)


def clearable(on_table: list[OnTable], via_distance: float, allowed, reachable, depth: int = 0,
              movable=frozenset()) -> bool:
    """Whether clean sweeps clear the table, after at most `depth` pushes round an object of index in
    `movable`. A clean sweep only takes objects away, so sweeping any clean object first loses no way
    to clear it."""
    left = list(on_table)
    while left:
        clean = next((o for o in left if reachable(via_point_to(o.goal_xy, o.xy, via_distance)[0], o.goal_xy)
                      and not at_risk(o, left, via_distance)[0]), None)
        if clean is None:
            break
        gone = {clean.index, *(o.index for o in touched(clean, left, via_distance))}
        left = [o for o in left if o.index not in gone]
    return not left or depth > 0 and any(
        clearable(_moved(left, index, spot), via_distance, allowed, reachable, depth - 1, movable - {index})
        for via in _vias(via_distance) for index, _, spot, _ in _around(left, via, allowed, reachable, movable))


def _moved(on_table: list[OnTable], index: int, spot) -> list[OnTable]:
    """The objects with object `index` at `spot`."""
    return [replace(o, xy=(float(spot[0]), float(spot[1]))) if o.index == index else o for o in on_table]


def _across(chosen: OnTable, on_table: list[OnTable], via_distance: float, aside_via: float, allowed, reachable):
    """(index, end pose, spot, aim) of each push of a blocker of `chosen` across its corridor (of
    `via_distance`), coming down `aside_via` behind its aim."""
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
                move = _aside_pose(blocker, direction, shift, on_table, aside_via, allowed, reachable)
                if move is not None:
                    yield move


def _around(on_table: list[OnTable], aside_via: float, allowed, reachable, movable):
    """(index, end pose, spot, aim) of each push of an object of index in `movable` by one of SHIFTS
    in one of DIRECTIONS, coming down `aside_via` behind its aim; made as they are asked for (a search
    that stops at the first found makes few)."""
    angles = 2.0 * math.pi * np.arange(DIRECTIONS) / DIRECTIONS
    moves = (_aside_pose(obj, np.array([math.cos(a), math.sin(a)]), shift, on_table, aside_via, allowed,
                         reachable) for shift in SHIFTS for obj in on_table if obj.index in movable for a in angles)
    return (move for move in moves if move is not None)


def _aside_pose(obj: OnTable, direction: np.ndarray, shift: float, on_table, via_distance, allowed, reachable):
    """(index, tool's end pose, spot, aim) of the push of `obj` by `shift` along `direction`, coming
    down via_distance behind its aim, if its spot and way are clear: centred on the object if that way
    is clear, else beside it by the first of OFFSETS whose way is."""
    spot = np.asarray(obj.xy, dtype=float) + shift * direction
    others = [o for o in on_table if o.index != obj.index]
    if not allowed(spot, obj.radius) or any(np.hypot(*(spot - o.xy)) < obj.radius + o.radius + SPACING
                                            for o in others):
        return None
    normal = np.array([-direction[1], direction[0]])
    for offset in (e for e in OFFSETS if abs(e) <= BLADE_HALF - obj.radius - GRIP):
        aim = np.asarray(obj.xy, dtype=float) + offset * normal  # where the blade's centre passes
        end = spot - (obj.radius + 0.005) * direction + offset * normal  # the blade's face behind the footprint
        via, _ = via_point_to(end, aim, via_distance)
        if reachable(via, end) and math.hypot(*via) <= ASIDE_REACH and \
                not touched(replace(obj, xy=tuple(aim)), others, via_distance, tuple(end)):
            pose = (float(end[0]), float(end[1]), math.atan2(direction[1], direction[0]))
            return obj.index, pose, spot, (float(aim[0]), float(aim[1]))
    return None
