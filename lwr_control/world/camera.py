"""A fixed RGB camera like the thesis' Kinect, and its exact pinhole projection.

Pixel convention (used everywhere in this project): (u, v) = (column, row) of a continuous image
coordinate whose origin is the centre of the top-left pixel; u grows to the right, v downwards.
The projection uses the renderer's own model (MuJoCo's vertical field of view, square pixels), so
the projected point lands on the pixel that renders it.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class Camera:
    name: str = "kinect"
    # beside the dustpan, looking across the table: the trash ahead of the blade stays in view while
    # it is pushed (from the far side the wrist hides it), and H, the region and the pan fill the crop
    position: tuple[float, float, float] = (0.52, -0.92, 0.84)
    aim: tuple[float, float, float] = (0.47, -0.06, 0.0)   # world point shown at `aim_pixel`
    aim_pixel: tuple[float, float] = (399.5, 239.5)         # centre of the thesis' right 480x480 crop
    fovy: float = 45.0                                      # degrees, vertical (a Kinect's is ~43-46)
    width: int = 640
    height: int = 480

    @property
    def focal(self) -> float:
        """Focal length in pixels."""
        return 0.5 * self.height / np.tan(np.radians(self.fovy) / 2)

    @property
    def intrinsics(self) -> np.ndarray:
        """3x3 matrix K of the pixel convention above."""
        f = self.focal
        return np.array([[f, 0.0, self.width / 2 - 0.5], [0.0, f, self.height / 2 - 0.5], [0.0, 0.0, 1.0]])

    @cached_property  # a constant of the frozen camera, needed at every frame's projection
    def rotation(self) -> np.ndarray:
        """Columns: the camera's x (image right), y (image up) and z (backwards) axes in the world.

        A look-at frame F points the optical axis at `aim`; F' = F Q then turns it so that `aim`
        appears at `aim_pixel`, with Q^T = Ry(alpha) Rx(beta) mapping the optical axis (0, 0, -1)
        onto the aim pixel's ray.
        """
        forward = _unit(np.subtract(self.aim, self.position))
        right = _unit(np.cross(forward, [0.0, 0.0, 1.0]))
        F = np.column_stack([right, np.cross(right, forward), -forward])
        rx = self.aim_pixel[0] - (self.width / 2 - 0.5)
        ry = -(self.aim_pixel[1] - (self.height / 2 - 0.5))
        ray = _unit([rx, ry, -self.focal])
        alpha, beta = np.arctan2(-ray[0], -ray[2]), np.arcsin(ray[1])
        ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
        Ry = np.array([[ca, 0.0, sa], [0.0, 1.0, 0.0], [-sa, 0.0, ca]])
        Rx = np.array([[1.0, 0.0, 0.0], [0.0, cb, -sb], [0.0, sb, cb]])
        return F @ (Ry @ Rx).T

    def project(self, point_world) -> np.ndarray:
        """(u, v) pixel coordinates of world points (3,) or (N, 3)."""
        p = np.asarray(point_world, dtype=float)
        pc = (p - np.asarray(self.position)) @ self.rotation
        depth = -pc[..., 2]
        f = self.focal
        u = self.width / 2 - 0.5 + f * pc[..., 0] / depth
        v = self.height / 2 - 0.5 - f * pc[..., 1] / depth
        return np.stack([u, v], axis=-1)

    def mjcf_attributes(self) -> dict:
        R = self.rotation
        return {"name": self.name, "pos": list(self.position), "fovy": self.fovy,
                "xyaxes": list(R[:, 0]) + list(R[:, 1])}

    def as_dict(self) -> dict:
        return {"name": self.name, "width": self.width, "height": self.height, "fovy_deg": self.fovy,
                "intrinsics": self.intrinsics.tolist(), "position": list(self.position),
                "rotation": self.rotation.tolist(),
                "pixel_convention": "u column, v row, origin at the centre of the top-left pixel"}

