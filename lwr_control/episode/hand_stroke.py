"""Where a person's hand goes to push the trash by (dx, dy): a plain plan of waypoints, no physics.

The person stands at an edge of the table beyond the camera's view (SIDES); the hand comes in
from there above the table, comes down behind the trash (on the side opposite the push), strokes
it along the push, lifts and goes back. It pushes with a flat face of its contact block
(world/hand.py) square to the push: its side sweeping, its fingertips pushing away from the
person or its heel pulling towards them. Each leg eases in and out (smooth-step)
and the hand rests briefly at each waypoint, as a hand does between moves.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world.hand import BLOCK_HALF
from ..world.layout import Layout
from ..world.trash import TrashSpec

# where the person may stand: across the table from the robot (x = table_max[0]), or beside the
# camera at the table's near edge (y = table_min[1]); from either the camera does not see the hand
SIDES = {"far": np.array([1.0, 0.0]), "camera": np.array([0.0, -1.0])}
ENTRY_BEYOND_EDGE = 0.3   # m beyond the table's edge: out of the camera's view
TRAVEL_HEIGHT = 0.08      # m, the hand's underside over the table when it moves in and out: above every object
HOVER_HEIGHT = 0.004      # m, its underside over the table while it strokes (it never touches the table)
CONTACT_GAP = 0.01        # m between the hand and the trash when the hand comes down
STROKE_PEAK_SPEED = 0.4   # m/s: a brisk push (a smooth-step's peak is 1.5 times its mean)
LEG_S = {"in": 0.3, "down": 0.15, "up": 0.12, "out": 0.3}   # s per leg besides the stroke: ~1.1 s in all
MIN_STROKE_S = 0.25
RETREAT_M, RETREAT_S = 0.15, 0.2   # an aborted push: this far from the arm, this fast, at once


@dataclass(frozen=True)
class HandPath:
    """Waypoints of the hand's frame (world xyz) at a fixed heading `yaw`; leg i goes from point i
    to point i + 1 in durations[i] seconds, shaped by `ease` (smooth: smooth-step; out: at full
    speed first, a startled hand). After `stroke_end` s the push is made and the hand only leaves."""

    points: np.ndarray
    durations: np.ndarray
    yaw: float
    ease: tuple[str, ...]
    stroke_end: float = 0.0
    side: str = "far"               # where the person stands (SIDES)

    @property
    def duration(self) -> float:
        return float(self.durations.sum())

    def at(self, t: float) -> np.ndarray:
        """The hand's position t seconds after the path's start (held at its ends)."""
        ends = np.cumsum(self.durations)
        i = int(np.searchsorted(ends, t, side="right"))
        if i >= len(self.durations):
            return self.points[-1].copy()
        u = (t - (ends[i] - self.durations[i])) / self.durations[i]
        u = float(np.clip(u, 0.0, 1.0))
        s = u * u * (3 - 2 * u) if self.ease[i] == "smooth" else 1 - (1 - u) ** 2
        return self.points[i] + s * (self.points[i + 1] - self.points[i])

    def samples(self, step: float) -> np.ndarray:
        """Positions every `step` seconds along the whole path, both ends included."""
        n = max(2, int(np.ceil(self.duration / step)) + 1)
        return np.array([self.at(t) for t in np.linspace(0.0, self.duration, n)])


def plan_strokes(trash_xy, stroke, reach: float, layout: Layout) -> list[HandPath]:
    """The hand's paths to push trash at `trash_xy` by `stroke` (dx, dy) metres, best first, the
    trash's outline reaching `reach` from its centre towards the hand (outline_reach): from each
    side of the table (SIDES), the hand's side sweeping first, then its fingertips pushing away
    from the person or its heel pulling towards them; never with the wrist away from the person."""
    d = np.asarray(stroke, dtype=float)
    if not np.hypot(*d) > 0:
        raise ValueError(f"a hand's stroke must have a length, got {tuple(d)}")
    u = d / np.hypot(*d)
    paths = []
    for side, toward in SIDES.items():
        sweeps = sorted((np.array([-u[1], u[0]]), np.array([u[1], -u[0]])), key=lambda w: -(w @ toward))
        pushes = sorted((u, -u), key=lambda w: -(w @ toward))
        paths += [plan_stroke(trash_xy, d, reach, layout, side, w) for w in (*sweeps, *pushes) if w @ toward > -1e-9]
    return paths


def plan_stroke(trash_xy, stroke, reach: float, layout: Layout, side: str, wrist) -> HandPath:
    """The path of plan_strokes with the person at the table's `side` and the hand's wrist (its x
    axis) along `wrist`, square to the stroke or along it: the hand comes down CONTACT_GAP behind
    the trash and travels the stroke plus that gap, so the trash moves by about the stroke."""
    d, wrist = np.asarray(stroke, dtype=float), np.asarray(wrist, dtype=float)
    length = float(np.hypot(*d))
    u, toward = d / length, np.array(SIDES[side])
    half = BLOCK_HALF[0] if abs(wrist @ u) > 0.5 else BLOCK_HALF[1]  # the block's half size along the push
    behind = np.asarray(trash_xy, dtype=float) - u * (reach + half + CONTACT_GAP)
    end = behind + u * (length + CONTACT_GAP)
    points = np.array([[*_beyond_edge(behind, toward, layout), TRAVEL_HEIGHT], [*behind, TRAVEL_HEIGHT],
                       [*behind, HOVER_HEIGHT], [*end, HOVER_HEIGHT], [*end, TRAVEL_HEIGHT],
                       [*_beyond_edge(end, toward, layout), TRAVEL_HEIGHT]])
    stroke_s = max(MIN_STROKE_S, 1.5 * (length + CONTACT_GAP) / STROKE_PEAK_SPEED)
    durations = np.array([LEG_S["in"], LEG_S["down"], stroke_s, LEG_S["up"], LEG_S["out"]])
    return HandPath(points, durations, float(np.arctan2(wrist[1], wrist[0])), ("smooth",) * 5,
                    stroke_end=float(durations[:3].sum()), side=side)


def _beyond_edge(xy, toward: np.ndarray, layout: Layout) -> np.ndarray:
    """The point from `xy` along the axis `toward` just beyond the table's edge there: where the
    person's hand is out of the camera's view."""
    p = np.array(xy, dtype=float)
    axis = int(np.argmax(np.abs(toward)))
    edge = layout.table_max[axis] if toward[axis] > 0 else layout.table_min[axis]
    p[axis] = edge + np.sign(toward[axis]) * (ENTRY_BEYOND_EDGE + BLOCK_HALF[0])
    return p


def outline_reach(spec: TrashSpec, yaw: float, stroke) -> float:
    """How far the outline of trash `spec` at heading `yaw` reaches from its centre against the
    push `stroke` (towards the hand), seen from above: the largest support of its parts."""
    u = -np.asarray(stroke, dtype=float) / np.hypot(*stroke)
    c, s = np.cos(yaw), np.sin(yaw)
    reach = 0.0
    for part in spec.parts:
        centre = np.array([c * part.pos[0] - s * part.pos[1], s * part.pos[0] + c * part.pos[1]]) @ u
        if part.type == "box":  # its half sizes along the trash's own x and y axes
            extent = abs(u @ (c, s)) * part.size[0] + abs(u @ (-s, c)) * part.size[1]
        else:                   # a sphere's or an upright cylinder's radius
            extent = part.size[0]
        reach = max(reach, centre + extent)
    return float(reach)


def retreat(position, yaw: float, away_xy, layout: Layout, side: str) -> HandPath:
    """From `position`, RETREAT_M along the horizontal direction `away_xy` (from the arm) at once,
    then up and back beyond the table's edge at the person's `side`."""
    a = np.asarray(away_xy, dtype=float)
    a = a / np.hypot(*a) if np.hypot(*a) > 1e-9 else SIDES[side]
    p = np.asarray(position, dtype=float)
    clear = p + RETREAT_M * np.array([a[0], a[1], 0.0])
    lifted = np.array([clear[0], clear[1], max(clear[2], TRAVEL_HEIGHT)])
    out = np.array([*_beyond_edge(clear[:2], SIDES[side], layout), TRAVEL_HEIGHT])
    return HandPath(np.array([p, clear, lifted, out]), np.array([RETREAT_S, LEG_S["up"], LEG_S["out"]]), yaw,
                    ("out", "smooth", "smooth"), side=side)
