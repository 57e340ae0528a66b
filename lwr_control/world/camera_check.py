"""The camera check before the arm moves (thesis Fig. 3.2): is the camera where it was calibrated?

The live frame, with the arm at home, is matched with what the world holds at known places: the
base marker's corners and the table's far and left edges (perception/camera_pose.py). With
the marker alone a sideways shift and a turn look nearly alike (the estimate was off by up to
0.95 cm and 0.48 deg over 30 offsets within 3 cm / 3 deg); with the two edges, by at most 0.27 cm
and 0.12 deg.

The offset along the optical axis is judged with a wider bound: the focal length is not known to
the check (a scene's varies by up to 3 %), and a 3 % longer focal length looks like a move of
3.5 cm towards the table, with up to 0.9 cm in dy and 0.5 deg in roll (measured over 30 random
scenes). So an offset is refused only when its estimate lies beyond the limit by more than an
allowance for that error (ALLOWANCE_M, ALLOWANCE_DEG): a camera at 1 cm and 1 deg passes whatever
the focal length, one at 3 cm across the image or 3 deg is refused. Along the optical axis the limit
is widened by FOCAL_AS_SHIFT (5.5 cm with the defaults, 6 cm with the allowance): a shift of
3 cm along it passes.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from perception.camera_pose import CalibratedCamera, Checkerboard, Edge, estimate_offset

MAX_SHIFT_LIMIT = 0.05   # m: the largest limit that may be set; a wider one would let a moved camera through
MAX_TURN_LIMIT = 5.0     # deg
FOCAL_AS_SHIFT = 0.04    # m along the axis that a 3 % focal-length error looks like, at the board's 1.2 m
# the estimate's error allowed for: with the focal length 3 % off it reached 0.9 cm across the image
# and 0.5 deg, so 1 cm / 1 deg read at most 1.9 cm / 1.5 deg and 3 cm / 3 deg at least 2.1 cm / 2.5 deg;
# with the default limits the line falls between them, at 2 cm and 2 deg
ALLOWANCE_M = 0.005
ALLOWANCE_DEG = 0.5
AXES = ("dx", "dy", "dz", "droll", "dpitch", "dyaw")
UNITS = ("m", "m", "m", "deg", "deg", "deg")


@dataclass(frozen=True)
class CheckLimits:
    shift_m: float = 0.015   # across the image (dx, dy): the scenes' randomization range
    turn_deg: float = 1.5    # each of roll, pitch, yaw

    def __post_init__(self):
        if not (np.isfinite(self.shift_m) and 0.0 < self.shift_m <= MAX_SHIFT_LIMIT):
            raise ValueError(f"camera check: the shift limit must lie in (0, {MAX_SHIFT_LIMIT}] m, got {self.shift_m}")
        if not (np.isfinite(self.turn_deg) and 0.0 < self.turn_deg <= MAX_TURN_LIMIT):
            raise ValueError(f"camera check: the turn limit must lie in (0, {MAX_TURN_LIMIT}] deg, got {self.turn_deg}")

    @property
    def along_axis_m(self) -> float:
        return self.shift_m + FOCAL_AS_SHIFT

    def bounds(self) -> np.ndarray:
        """What each estimated component may reach: the limit and the estimate's error."""
        shift = self.shift_m + ALLOWANCE_M
        return np.array([shift, shift, self.along_axis_m + ALLOWANCE_M] + [self.turn_deg + ALLOWANCE_DEG] * 3)

    def as_dict(self) -> dict:
        return {**asdict(self), "along_axis_m": self.along_axis_m, "allowance_m": ALLOWANCE_M,
                "allowance_deg": ALLOWANCE_DEG}


def pose_features(world) -> tuple[CalibratedCamera, Checkerboard, tuple[Edge, ...]]:
    """The calibrated camera and the features of `world` whose places are known."""
    cam = world.camera.calibrated()
    calibrated = CalibratedCamera(cam.intrinsics, cam.rotation @ np.diag([1.0, -1.0, -1.0]), cam.origin,
                                  (cam.width, cam.height))
    marker = world.base_marker
    (x0, y0), (x1, y1) = world.layout.table_min, world.layout.table_max
    # the table top's (z = 0) against the floor; of the left edge the part in front of the robot's
    # base (y < -0.12 m): behind it, the base and the arm's links stand along the edge in the image
    edges = (Edge("table far edge", (x0, y1, 0.0), (x1, y1, 0.0)),
             Edge("table left edge", (x0, y0, 0.0), (x0, -0.12, 0.0)))
    return calibrated, Checkerboard(marker.inner_corners(), marker.pattern), edges


def describe(offset) -> str:
    return ", ".join(f"{name} {value:+.3f} {unit}" if unit == "m" else f"{name} {value:+.2f} {unit}"
                     for name, value, unit in zip(AXES, offset, UNITS))


def check_camera(world, q_home, trash_xy, limits: CheckLimits = CheckLimits()) -> dict:
    """Render the frame with the arm at rest at `q_home` and judge the camera's offset: the result
    has the estimated "offset" (dx dy dz m, droll dpitch dyaw deg, as Camera.offset), the features'
    "residuals_px" (RMS) and "points", "within" the limits, the "limits" and, when not within, the
    "reason" in one line."""
    world.reset(q_home, trash_xy)
    estimate = estimate_offset(world.render(), *pose_features(world))
    out = {"limits": limits.as_dict()}
    if estimate is None:
        return {**out, "offset": None, "residuals_px": None, "points": None, "within": False,
                "reason": "camera check: the base marker is not found in the frame (covered, or the camera "
                          "looks elsewhere)"}
    offset = estimate.offset
    beyond = np.abs(offset) > limits.bounds()
    reason = None
    if beyond.any():
        named = ", ".join(f"{AXES[i]} {offset[i]:+.3f} m" if i < 3 else f"{AXES[i]} {offset[i]:+.2f} deg"
                          for i in np.flatnonzero(beyond))
        reason = (f"camera check: the camera is off its calibrated pose ({named}; limits {limits.shift_m:g} m "
                  f"across, {limits.along_axis_m:g} m along the axis, {limits.turn_deg:g} deg, each with the "
                  f"estimate's error of {ALLOWANCE_M:g} m / {ALLOWANCE_DEG:g} deg)")
    return {**out, "offset": [float(v) for v in offset], "residuals_px": estimate.residuals_px,
            "points": estimate.points, "within": not beyond.any(), "reason": reason}
