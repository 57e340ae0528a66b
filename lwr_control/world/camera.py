"""A fixed RGB camera like the thesis' Kinect, and its exact pinhole projection.

Pixel convention (used everywhere in this project): (u, v) = (column, row) of a continuous image
coordinate whose origin is the centre of the top-left pixel; u grows to the right, v downwards.
The projection uses the renderer's own model (MuJoCo's vertical field of view, square pixels), so
the projected point lands on the pixel that renders it.

A real camera is never exactly where it was calibrated: `offset` moves it from the calibrated pose
in its own frame (x image right, y image down, z along the optical axis; metres), then turns it
by roll, pitch and yaw about those axes (degrees, applied in that order, each about the axis as
already turned), and `focal_scale` scales the focal length. The calibrated camera is
`calibrated()`; everything the perception was taught assumes it.

A `Crop` of the frame can be rendered on its own, at fewer pixels than the frame has there: a
second camera at the same pose with MuJoCo's intrinsic model (focal length and principal point in
pixels of the crop's sensor), so its pixels are the frame's square as a smaller image would show it.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from perception.camera_pose import rot_x, rot_y, rot_z
from perception.coords import CROP_LEFT, CROP_SIZE


MAX_SHIFT = 0.10      # m per axis: further, the start region leaves the crop
MAX_TURN_DEG = 10.0   # deg per axis
# the network's square is rendered at this many times its input: averaged down 3x, its positions agree
# with those on the full frame averaged down 5x within 0.05 pixel of a 200x200 frame on average over
# an episode's frames; at 2x the render aliases the marker's edges enough to move them by 0.15-0.2
# (docs/scaling.md)
CROP_RENDER_MULTIPLE = 3
_CV_TO_GL = np.diag([1.0, -1.0, -1.0])  # image down / optical axis <-> image up / backwards


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class Crop:
    """The square of the frame with columns left..left+size-1 and rows top..top+size-1, rendered at
    `resolution` pixels a side."""
    left: int
    top: int
    size: int
    resolution: int

    def __post_init__(self):
        values = (self.left, self.top, self.size, self.resolution)
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in values):
            raise ValueError(f"Crop: left, top, size and resolution must be integers, got {values}")
        if self.left < 0 or self.top < 0 or not 1 <= self.resolution <= self.size:
            raise ValueError(f"Crop: needs left, top >= 0 and 1 <= resolution <= size, got {values}")

    @property
    def scale(self) -> float:
        """Crop pixels per frame pixel."""
        return self.resolution / self.size


def network_crop(input_size: int) -> Crop:
    """The square the network sees (the frame's right 480x480, perception/coords.py), rendered at
    CROP_RENDER_MULTIPLE times the network's input, at most at the frame's own pixels."""
    return Crop(CROP_LEFT, 0, CROP_SIZE, min(CROP_RENDER_MULTIPLE * int(input_size), CROP_SIZE))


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
    offset: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    focal_scale: float = 1.0

    def __post_init__(self):
        offset = tuple(float(c) for c in self.offset)
        if len(offset) != 6 or not all(np.isfinite(offset)):
            raise ValueError(f"camera offset must be six finite numbers (DX DY DZ DROLL DPITCH DYAW), got {self.offset}")
        if max(abs(c) for c in offset[:3]) > MAX_SHIFT or max(abs(c) for c in offset[3:]) > MAX_TURN_DEG:
            raise ValueError(f"camera offset {offset} is outside what the camera can be moved by and still see the "
                             f"table (at most {MAX_SHIFT} m and {MAX_TURN_DEG} deg per axis)")
        if not (np.isfinite(self.focal_scale) and 0.8 <= self.focal_scale <= 1.2):
            raise ValueError(f"camera focal_scale must lie in [0.8, 1.2], got {self.focal_scale}")
        object.__setattr__(self, "offset", offset)

    def calibrated(self) -> "Camera":
        """The camera where it was calibrated: no offset, the nominal focal length."""
        return replace(self, offset=(0.0,) * 6, focal_scale=1.0)

    @property
    def focal(self) -> float:
        """Focal length in pixels."""
        return self.focal_scale * 0.5 * self.height / np.tan(np.radians(self.fovy) / 2)

    @property
    def rendered_fovy(self) -> float:
        """The vertical field of view (degrees) of the focal length, as MuJoCo takes it."""
        return float(np.degrees(2 * np.arctan(0.5 * self.height / self.focal)))

    @cached_property
    def origin(self) -> np.ndarray:
        """The optical centre in the world, after the offset."""
        return np.asarray(self.position, dtype=float) + self._calibrated_cv_rotation @ np.asarray(self.offset[:3])

    @property
    def intrinsics(self) -> np.ndarray:
        """3x3 matrix K of the pixel convention above."""
        f = self.focal
        return np.array([[f, 0.0, self.width / 2 - 0.5], [0.0, f, self.height / 2 - 0.5], [0.0, 0.0, 1.0]])

    @cached_property  # a constant of the frozen camera, needed at every frame's projection
    def rotation(self) -> np.ndarray:
        """Columns: the camera's x (image right), y (image up) and z (backwards) axes in the world."""
        roll, pitch, yaw = np.radians(self.offset[3:])
        turned = self._calibrated_cv_rotation @ rot_x(roll) @ rot_y(pitch) @ rot_z(yaw)
        return turned @ _CV_TO_GL

    @cached_property
    def _calibrated_cv_rotation(self) -> np.ndarray:
        """The calibrated pose's axes: x image right, y image down, z along the optical axis."""
        return self._look_at_rotation() @ _CV_TO_GL

    def _look_at_rotation(self) -> np.ndarray:
        """The calibrated pose's axes, x image right, y image up, z backwards, at the nominal focal length.

        A look-at frame F points the optical axis at `aim`; F' = F Q then turns it so that `aim`
        appears at `aim_pixel`, with Q^T = Ry(alpha) Rx(beta) mapping the optical axis (0, 0, -1)
        onto the aim pixel's ray.
        """
        forward = _unit(np.subtract(self.aim, self.position))
        right = _unit(np.cross(forward, [0.0, 0.0, 1.0]))
        F = np.column_stack([right, np.cross(right, forward), -forward])
        rx = self.aim_pixel[0] - (self.width / 2 - 0.5)
        ry = -(self.aim_pixel[1] - (self.height / 2 - 0.5))
        ray = _unit([rx, ry, -self.focal / self.focal_scale])
        alpha, beta = np.arctan2(-ray[0], -ray[2]), np.arcsin(ray[1])
        return F @ (rot_y(alpha) @ rot_x(beta)).T

    def project(self, point_world) -> np.ndarray:
        """(u, v) pixel coordinates of world points (3,) or (N, 3)."""
        p = np.asarray(point_world, dtype=float)
        pc = (p - self.origin) @ self.rotation
        depth = -pc[..., 2]
        f = self.focal
        u = self.width / 2 - 0.5 + f * pc[..., 0] / depth
        v = self.height / 2 - 0.5 - f * pc[..., 1] / depth
        return np.stack([u, v], axis=-1)

    def table_point(self, uv, z: float) -> np.ndarray:
        """The world point (x, y) at height z that projects to pixel (u, v): `project` inverted on
        the plane z (its ray from the optical centre meets the plane)."""
        u, v = np.asarray(uv, dtype=float)
        ray = self.rotation @ np.array([(u - (self.width / 2 - 0.5)) / self.focal,
                                        -(v - (self.height / 2 - 0.5)) / self.focal, -1.0])
        if ray[2] >= 0:
            raise ValueError(f"pixel ({u:.1f}, {v:.1f}) looks above the horizon: it meets no table")
        return (self.origin + (z - self.origin[2]) / ray[2] * ray)[:2]

    def mjcf_attributes(self) -> dict:
        R = self.rotation
        return {"name": self.name, "pos": list(self.origin), "fovy": self.rendered_fovy,
                "xyaxes": list(R[:, 0]) + list(R[:, 1])}

    def crop_intrinsics(self, crop: Crop) -> np.ndarray:
        """MuJoCo's intrinsic camera for `crop` (its cam_intrinsic: focal lengths x, y and the principal
        point's offset from the image centre x right, y down), in pixels of a sensor of crop.resolution pixels."""
        if crop.left + crop.size > self.width or crop.top + crop.size > self.height:
            raise ValueError(f"{crop} does not lie inside the {self.width}x{self.height} frame")
        k, f = crop.scale, self.focal
        centre = crop.size / 2 - 0.5
        du = (crop.left + centre) - (self.width / 2 - 0.5)   # the crop's centre from the principal point
        dv = (crop.top + centre) - (self.height / 2 - 0.5)
        return np.array([f * k, f * k, du * k, dv * k])

    def crop_mjcf_attributes(self, crop: Crop, name: str) -> dict:
        """A camera at this one's pose that renders `crop` (see crop_intrinsics)."""
        fx, fy, px, py = self.crop_intrinsics(crop)
        R = self.rotation
        return {"name": name, "pos": list(self.origin), "xyaxes": list(R[:, 0]) + list(R[:, 1]),
                "sensorsize": [crop.resolution] * 2, "resolution": [crop.resolution] * 2,
                "focalpixel": [fx, fy], "principalpixel": [px, py]}

    def as_dict(self) -> dict:
        return {"name": self.name, "width": self.width, "height": self.height, "fovy_deg": self.rendered_fovy,
                "intrinsics": self.intrinsics.tolist(), "position": list(self.origin),
                "offset": list(self.offset), "focal_scale": self.focal_scale,
                "rotation": self.rotation.tolist(),
                "pixel_convention": "u column, v row, origin at the centre of the top-left pixel"}

