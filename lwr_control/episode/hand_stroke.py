"""Where a person's hand goes to push the trash by (dx, dy): a plain plan of waypoints, no physics.

The person stands across the table from the robot, beyond its far edge (x = table_max[0]), which
the camera does not see; the hand comes in from there above the table, comes down behind the
trash (on the side opposite the push), strokes it along the push, lifts and goes back. It pushes
with the long side of its contact block (world/hand.py), a flat face square to the push, the
wrist towards the person's side. Each leg eases in and out (smooth-step) and the hand rests
briefly at each waypoint, as a hand does between moves.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..world.hand import BLOCK_HALF
from ..world.layout import Layout
from ..world.trash import TrashSpec

ENTRY_BEYOND_EDGE = 0.3   # m beyond the table's far edge: out of the camera's view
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


def plan_stroke(trash_xy, stroke, reach: float, layout: Layout) -> HandPath:
    """The hand's path to push trash at `trash_xy` by `stroke` (dx, dy) metres, the trash's outline
    reaching `reach` from its centre towards the hand (outline_reach): the hand comes down
    CONTACT_GAP behind it and travels the stroke plus that gap, so the trash moves by about (dx, dy)."""
    d = np.asarray(stroke, dtype=float)
    length = float(np.hypot(*d))
    if not length > 0:
        raise ValueError(f"a hand's stroke must have a length, got {tuple(d)}")
    u = d / length
    # the wrist square to the push, on the side away from the robot
    wrist = np.array([-u[1], u[0]]) if -u[1] >= 0 else np.array([u[1], -u[0]])
    yaw = float(np.arctan2(wrist[1], wrist[0]))
    hx, hy = BLOCK_HALF[0], BLOCK_HALF[1]  # the block's half length lies along the wrist, its half width along u
    behind = np.asarray(trash_xy, dtype=float) - u * (reach + hy + CONTACT_GAP)
    end = behind + u * (length + CONTACT_GAP)
    x_entry = layout.table_max[0] + ENTRY_BEYOND_EDGE + hx
    points = np.array([[x_entry, behind[1], TRAVEL_HEIGHT], [*behind, TRAVEL_HEIGHT], [*behind, HOVER_HEIGHT],
                       [*end, HOVER_HEIGHT], [*end, TRAVEL_HEIGHT], [x_entry, end[1], TRAVEL_HEIGHT]])
    stroke_s = max(MIN_STROKE_S, 1.5 * (length + CONTACT_GAP) / STROKE_PEAK_SPEED)
    durations = np.array([LEG_S["in"], LEG_S["down"], stroke_s, LEG_S["up"], LEG_S["out"]])
    return HandPath(points, durations, yaw, ("smooth",) * 5, stroke_end=float(durations[:3].sum()))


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


def retreat(position, yaw: float, away_xy, layout: Layout) -> HandPath:
    """From `position`, RETREAT_M along the horizontal direction `away_xy` (from the arm) at once,
    then up and back beyond the table's far edge."""
    a = np.asarray(away_xy, dtype=float)
    a = a / np.hypot(*a) if np.hypot(*a) > 1e-9 else np.array([1.0, 0.0])
    p = np.asarray(position, dtype=float)
    clear = p + RETREAT_M * np.array([a[0], a[1], 0.0])
    lifted = np.array([clear[0], clear[1], max(clear[2], TRAVEL_HEIGHT)])
    out = np.array([layout.table_max[0] + ENTRY_BEYOND_EDGE + BLOCK_HALF[0], clear[1], TRAVEL_HEIGHT])
    return HandPath(np.array([p, clear, lifted, out]), np.array([RETREAT_S, LEG_S["up"], LEG_S["out"]]), yaw,
                    ("out", "smooth", "smooth"))
