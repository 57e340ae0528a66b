"""The base marker: a flat black-and-white checkerboard on the table beside the robot's base.

Like the thesis' marker at the base (Fig. 2.4), it is where the camera's pose is checked from
(`lwr camera-check`), and the network never sees it: the preprocessing's cover hides its part of
the frame (`cover`), as the thesis pasted a desk-coloured patch over it. It is present in every
scene. Visual only: it is a printed sheet, nothing collides with it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from dm_control import mjcf

from perception.preprocess import Cover

from .camera import Camera

COVER_MARGIN_PX = 24   # beyond the board's image: what a camera offset within 1.5 cm / 1.5 deg moves it by
COVER_COLOUR = (128, 128, 128)  # 0 after the preprocessing's (x - 128) / 128


@dataclass(frozen=True)
class BaseMarker:
    center: tuple[float, float] = (0.12, -0.22)   # on the table top, clear of the base and the dustpan
    squares: tuple[int, int] = (5, 4)             # along x, along y
    square: float = 0.03                          # m
    border: float = 0.015                         # white margin around the squares (a detector needs it)
    thickness: float = 0.001

    @property
    def pattern(self) -> tuple[int, int]:
        """Inner corners along x and y (OpenCV's pattern size)."""
        return self.squares[0] - 1, self.squares[1] - 1

    def inner_corners(self) -> np.ndarray:
        """World positions (N, 3) of the inner corners on the board's top, x fastest."""
        nx, ny = self.pattern
        x0 = self.center[0] - (nx - 1) * self.square / 2
        y0 = self.center[1] - (ny - 1) * self.square / 2
        xs, ys = np.meshgrid(x0 + self.square * np.arange(nx), y0 + self.square * np.arange(ny))
        return np.column_stack([xs.ravel(), ys.ravel(), np.full(nx * ny, self.thickness)])

    def outline(self) -> np.ndarray:
        """World positions (4, 3) of the board's corners, border included."""
        hx = self.squares[0] * self.square / 2 + self.border
        hy = self.squares[1] * self.square / 2 + self.border
        cx, cy = self.center
        return np.array([[cx + sx * hx, cy + sy * hy, self.thickness] for sx, sy in
                         ((-1, -1), (1, -1), (1, 1), (-1, 1))])

    def cover(self, camera: Camera) -> Cover:
        """The rectangle of the calibrated camera's frame that hides the board, with a margin."""
        uv = camera.calibrated().project(self.outline())
        left, top = np.floor(uv.min(axis=0)).astype(int) - COVER_MARGIN_PX
        right, bottom = np.ceil(uv.max(axis=0)).astype(int) + COVER_MARGIN_PX
        return Cover(int(left), int(top), int(right - left + 1), int(bottom - top + 1), COVER_COLOUR)

    def mjcf_model(self) -> mjcf.RootElement:
        root = mjcf.RootElement(model="base_marker")
        t = self.thickness
        hx = self.squares[0] * self.square / 2 + self.border
        hy = self.squares[1] * self.square / 2 + self.border
        body = root.worldbody.add("body", name="board", pos=[*self.center, 0.0])
        body.add("geom", name="sheet", type="box", pos=[0, 0, t / 4], size=[hx, hy, t / 4],
                 rgba=[0.95, 0.95, 0.95, 1], contype=0, conaffinity=0)
        nx, ny = self.squares
        for i in range(nx):
            for j in range(ny):
                if (i + j) % 2:
                    continue
                pos = [(i - (nx - 1) / 2) * self.square, (j - (ny - 1) / 2) * self.square, 3 * t / 4]
                body.add("geom", name=f"sq{i}_{j}", type="box", pos=pos,
                         size=[self.square / 2, self.square / 2, t / 4], rgba=[0.05, 0.05, 0.05, 1],
                         contype=0, conaffinity=0)
        return root
