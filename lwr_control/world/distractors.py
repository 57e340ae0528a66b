"""Clutter on the table that is not trash: a cup, a pen, a roll of tape, a phone.

Unlike every trash class (world/trash.py: a checker cube, a sponge, a paper ball, a bottle cap, a
piece of cardboard) in shape and look. Visual only: their geoms collide with nothing and they have
no joint, so they cannot change the physics; they are placed where the sweep never goes (`place`),
inside the camera's crop, where the network must learn to ignore them.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from dm_control import mjcf

from perception.coords import CROP_LEFT, CROP_SIZE

from .base_marker import BaseMarker
from .camera import Camera
from .layout import OUTSIDE_SPAN, Layout

KINDS = ("cup", "pen", "tape", "phone")
MAX_DISTRACTORS = len(KINDS)
FOOTPRINT = {"cup": 0.056, "pen": 0.075, "tape": 0.05, "phone": 0.085}   # m, radius seen from above
HEIGHT = {"cup": 0.095, "pen": 0.01, "tape": 0.048, "phone": 0.009}
PATH_CLEARANCE = 0.10    # m beyond the sweep's area: the blade's half width (8 cm) and some
MARKER_CLEARANCE = 0.02
BASE_CLEARANCE = 0.20    # m around the arm's base axis: its lowest links
VIEW_MARGIN_PX = 8
MAX_TRIES = 5000


@dataclass(frozen=True)
class Distractor:
    kind: str
    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown distractor {self.kind!r}; known: {', '.join(KINDS)}")


def _visual(body, name: str, **attrs) -> None:
    body.add("geom", name=name, contype=0, conaffinity=0, group=1, **attrs)


def _cup(body):
    _visual(body, "wall", type="cylinder", size=[0.04, 0.0475], pos=[0, 0, 0.0475], rgba=[0.85, 0.2, 0.15, 1])
    _visual(body, "inside", type="cylinder", size=[0.036, 0.0005], pos=[0, 0, 0.0951], rgba=[0.3, 0.08, 0.05, 1])
    _visual(body, "handle", type="box", size=[0.012, 0.005, 0.03], pos=[0.048, 0, 0.05], rgba=[0.85, 0.2, 0.15, 1])


def _pen(body):
    _visual(body, "barrel", type="capsule", fromto=[-0.065, 0, 0.005, 0.05, 0, 0.005], size=[0.005],
            rgba=[0.1, 0.2, 0.75, 1])
    _visual(body, "cap", type="capsule", fromto=[0.05, 0, 0.005, 0.068, 0, 0.005], size=[0.0055],
            rgba=[0.05, 0.05, 0.1, 1])


def _tape(body):
    _visual(body, "roll", type="cylinder", size=[0.048, 0.024], pos=[0, 0, 0.024], rgba=[0.78, 0.68, 0.42, 1])
    _visual(body, "core", type="cylinder", size=[0.032, 0.0242], pos=[0, 0, 0.0242], rgba=[0.9, 0.88, 0.82, 1])
    _visual(body, "hole", type="cylinder", size=[0.029, 0.0244], pos=[0, 0, 0.0244], rgba=[0.12, 0.1, 0.08, 1])


def _phone(body):
    _visual(body, "case", type="box", size=[0.075, 0.036, 0.0045], pos=[0, 0, 0.0045], rgba=[0.08, 0.08, 0.09, 1])
    _visual(body, "screen", type="box", size=[0.07, 0.032, 0.0003], pos=[0, 0, 0.0092], rgba=[0.12, 0.16, 0.24, 1])


_BUILDERS = {"cup": _cup, "pen": _pen, "tape": _tape, "phone": _phone}


def mjcf_model(distractors) -> mjcf.RootElement:
    """One fragment with a fixed body per distractor."""
    root = mjcf.RootElement(model="distractors")
    for i, d in enumerate(distractors):
        body = root.worldbody.add("body", name=f"{d.kind}{i}", pos=[d.x, d.y, 0.0], euler=[0.0, 0.0, d.yaw])
        _BUILDERS[d.kind](body)
    return root


def sweep_area(layout: Layout) -> np.ndarray:
    """The convex outline (N, 2) of where the sweep goes: H, the start region with its outside
    ring, G and the dustpan."""
    ring = (-OUTSIDE_SPAN, 1.0 + OUTSIDE_SPAN)   # the "outside" starts' ring around the region
    points = [layout.home[:2], layout.goal[:2]] + [layout.region_point(a, b) for a in ring for b in ring]
    (w, d), (t, _) = layout.dustpan_inner, layout.dustpan_wall
    c, s = np.cos(layout.dustpan_heading), np.sin(layout.dustpan_heading)
    for along in (-d / 2, d / 2 + t):
        for across in (-w / 2 - t, w / 2 + t):
            points.append((layout.dustpan_center[0] + c * along - s * across,
                           layout.dustpan_center[1] + s * along + c * across))
    return cv2.convexHull(np.array(points, dtype=np.float32)).reshape(-1, 2)


def _outside_by(outline: np.ndarray, x: float, y: float) -> float:
    """Distance of (x, y) outside a convex outline (negative inside)."""
    return -cv2.pointPolygonTest(outline.reshape(-1, 1, 2).astype(np.float32), (float(x), float(y)), True)


def in_view(d: Distractor, camera: Camera) -> bool:
    """Whether the whole object lies in the camera's 480x480 crop."""
    r, h = FOOTPRINT[d.kind], HEIGHT[d.kind]
    a = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = np.column_stack([d.x + r * np.cos(a), d.y + r * np.sin(a)])
    points = np.vstack([np.column_stack([ring, np.zeros(12)]), np.column_stack([ring, np.full(12, h)])])
    u, v = camera.project(points).T
    m = VIEW_MARGIN_PX
    return bool(np.all((CROP_LEFT + m <= u) & (u <= CROP_LEFT + CROP_SIZE - m) & (m <= v) & (v <= CROP_SIZE - m)))


def off_path(d: Distractor, layout: Layout, marker: BaseMarker = BaseMarker()) -> bool:
    """Clear of the sweep's area, the base marker and the arm's base, and on the table."""
    r = FOOTPRINT[d.kind]
    board = marker.outline()[:, :2]
    return (layout.on_table(d.x, d.y, margin=r)
            and _outside_by(sweep_area(layout), d.x, d.y) >= r + PATH_CLEARANCE
            and _outside_by(board, d.x, d.y) >= r + MARKER_CLEARANCE
            and np.hypot(d.x, d.y) >= r + BASE_CLEARANCE)


def place(n: int, layout: Layout, camera: Camera, rng: np.random.Generator) -> tuple[Distractor, ...]:
    """`n` distinct kinds at random places in view, off the path and apart from one another."""
    if not (isinstance(n, (int, np.integer)) and 0 <= n <= MAX_DISTRACTORS):
        raise ValueError(f"--distractors must be an integer in 0..{MAX_DISTRACTORS}, got {n}")
    placed: list[Distractor] = []
    (x0, y0), (x1, y1) = layout.table_min, layout.table_max
    for kind in rng.permutation(KINDS)[:n]:
        for _ in range(MAX_TRIES):
            d = Distractor(str(kind), float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)),
                           float(rng.uniform(-np.pi, np.pi)))
            apart = all(np.hypot(d.x - o.x, d.y - o.y) >= FOOTPRINT[d.kind] + FOOTPRINT[o.kind] + 0.02
                        for o in placed)
            if apart and off_path(d, layout) and in_view(d, camera):
                placed.append(d)
                break
        else:
            raise ValueError(f"no free place in view for distractor {kind} ({n} distractors)")
    return tuple(placed)
