"""The camera's pose from one frame: where it is against where it was calibrated (thesis Fig. 3.2).

Features whose world positions are known are found in the frame and the six numbers of the
offset are fitted to them by robust least squares (Levenberg-Marquardt, Huber weights):

- the inner corners of a checkerboard (the base marker beside the robot's base), found by
  OpenCV to about a tenth of a pixel; alone they leave a sideways shift and a turn nearly alike
  (the board is small and far), so
- straight edges of known objects (the table's edges against the floor): each is looked for along
  the normals of its projection at the pose so far, the points found are fitted with a line
  (RANSAC, so something in front of part of it does not count), and their distances from the
  projected edge join the fit. An edge far behind the board moves differently under a shift
  than under a turn, which separates the two.

The focal length is taken as calibrated: the features here cannot tell a longer focal length
from a move along the optical axis (with a small part of it in dy and roll).

The offset is in the calibrated camera's own frame, as the simulated camera takes it: x image
right, y image down, z along the optical axis (metres), then roll, pitch and yaw about those axes
(degrees, applied in that order, each about the axis as already turned).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

HUBER_PX = 1.0            # residuals beyond this count linearly: a mislocated point cannot pull the fit far
MARKER_SIGMA_PX = 0.15    # what a corner is good to (0.1 px RMS at the true pose in the renders)
EDGE_SIGMA_PX = 0.5       # one edge point (its step's peak in a blurred frame; 0.2-0.5 px RMS at the fit)
EDGE_STEP_PX = 6.0        # spacing of the points looked for along an edge
EDGE_SEARCH_PX = (15, 6, 3)  # half-length of the search along the normal, per round: first about how far
#                             the board's pose alone can be off, then near the fitted pose
BOARD_SEARCH_PX = 120     # around the board's calibrated image: a 10 deg turn moves it by ~100 px
BOARD_FLAT_PX = 1.0       # a detection further from a flat grid's image is not the board
EDGE_MIN_POINTS = 12      # fewer inliers: the edge is not used


def rot_x(a):
    """The rotation by `a` radians about the x axis."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a):
    """The rotation by `a` radians about the y axis."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a):
    """The rotation by `a` radians about the z axis."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class CalibratedCamera:
    """The calibrated pose: K (3x3, pixel centres at integers), the axes in the world as columns
    (x image right, y image down, z optical axis) and the optical centre."""

    K: np.ndarray
    axes: np.ndarray
    origin: np.ndarray
    size: tuple[int, int]   # width, height

    def pose(self, offset) -> tuple[np.ndarray, np.ndarray]:
        """Axes and origin of the camera moved by `offset` (dx, dy, dz m, droll, dpitch, dyaw deg)."""
        o = np.asarray(offset, dtype=float)
        roll, pitch, yaw = np.radians(o[3:])
        return self.axes @ rot_x(roll) @ rot_y(pitch) @ rot_z(yaw), self.origin + self.axes @ o[:3]

    def project(self, points, offset) -> np.ndarray:
        """(N, 2) pixel positions of world points (N, 3) seen by the camera at `offset`."""
        axes, origin = self.pose(offset)
        pc = (np.asarray(points, dtype=float) - origin) @ axes
        uv = pc @ self.K.T
        return uv[:, :2] / uv[:, 2:]


@dataclass(frozen=True)
class Checkerboard:
    corners: np.ndarray          # (N, 3) world positions of the inner corners, x fastest
    pattern: tuple[int, int]     # inner corners per row, per column (OpenCV's pattern size)


@dataclass(frozen=True)
class Edge:
    """A straight edge whose both sides differ in the image (e.g. a table top against the floor)."""

    name: str
    start: tuple[float, float, float]
    end: tuple[float, float, float]


@dataclass
class PoseEstimate:
    offset: np.ndarray                      # (6,) dx dy dz (m), droll dpitch dyaw (deg)
    residuals_px: dict                      # feature -> RMS pixel residual at the fitted pose
    points: dict = field(default_factory=dict)   # feature -> number of image points used


def _detections(window: np.ndarray, pattern: tuple[int, int]):
    """Candidate inner-corner sets (N, 1, 2) of the board in an image window: OpenCV's two detectors."""
    found, corners = cv2.findChessboardCornersSB(window, pattern, flags=cv2.CALIB_CB_ACCURACY)
    if found:
        yield corners
    found, corners = cv2.findChessboardCorners(window, pattern)
    if found:
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 0.01)
        yield cv2.cornerSubPix(window, corners, (3, 3), (-1, -1), criteria)


def find_board(gray: np.ndarray, camera: CalibratedCamera, board: Checkerboard) -> np.ndarray | None:
    """The board's inner corners (N, 2) in the order of board.corners, None if it is not found.

    It is looked for around its calibrated projection (BOARD_SEARCH_PX each way: the detector's
    time grows with the area, 0.8 s for a whole frame). A detection must be the image of a flat
    grid (a homography within BOARD_FLAT_PX): on a wood grain the first detector once took the
    board's border for a row of squares."""
    expected = camera.project(board.corners, np.zeros(6))
    (left, top), (right, bottom) = (np.clip(np.floor(expected.min(axis=0)) - BOARD_SEARCH_PX, 0, None).astype(int),
                                    np.ceil(expected.max(axis=0) + BOARD_SEARCH_PX).astype(int))
    window = np.ascontiguousarray(gray[top:bottom + 1, left:right + 1])
    nx, ny = board.pattern
    centred = expected - expected.mean(axis=0)
    plane = board.corners[:, :2].astype(np.float32)
    for corners in _detections(window, board.pattern):
        grid = (corners.reshape(-1, 2).astype(float) + (left, top)).reshape(ny, nx, 2)
        # OpenCV may start at any corner of the board: take the order whose shape matches the
        # calibrated projection (centred, so an offset that moves the whole board does not matter)
        orders = [grid[::a, ::b].reshape(-1, 2) for a in (1, -1) for b in (1, -1)]
        uv = min(orders, key=lambda o: float(np.sum((o - o.mean(axis=0) - centred) ** 2)))
        H, _ = cv2.findHomography(plane, uv.astype(np.float32), 0)
        if H is None:
            continue
        mapped = cv2.perspectiveTransform(plane[None], H)[0]
        if np.max(np.linalg.norm(mapped - uv, axis=1)) <= BOARD_FLAT_PX:
            return uv
    return None


def _fit(residuals, x0: np.ndarray, sigmas: np.ndarray, iterations: int = 30) -> np.ndarray:
    """Levenberg-Marquardt on residuals(x) (pixels), each scaled by its sigma, Huber-weighted."""
    x, lam = np.asarray(x0, dtype=float), 1e-3
    steps = np.array([1e-4] * 3 + [1e-2] * 3)   # m, deg: finite-difference steps

    def cost(r):
        a = np.abs(r)
        return float(np.sum(np.where(a <= HUBER_PX, 0.5 * a ** 2, HUBER_PX * (a - 0.5 * HUBER_PX)) / sigmas ** 2))

    r = residuals(x)
    for _ in range(iterations):
        w = np.minimum(1.0, HUBER_PX / np.maximum(np.abs(r), 1e-12)) / sigmas ** 2
        J = np.column_stack([(residuals(x + d) - r) / d[i] for i, d in enumerate(np.diag(steps))])
        A, g = J.T @ (w[:, None] * J), J.T @ (w * r)
        while True:
            dx = -np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-9), g)
            r_new = residuals(x + dx)
            if cost(r_new) <= cost(r):
                x, r, lam = x + dx, r_new, max(lam / 3, 1e-7)
                break
            lam *= 4
            if lam > 1e6:
                return x
        if np.all(np.abs(dx) < steps * 1e-2):
            break
    return x


def _visible_segment(a: np.ndarray, b: np.ndarray, size, margin: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The part of the image segment a-b inside the frame shrunk by `margin` (Liang-Barsky)."""
    lo, hi = np.full(2, margin), np.asarray(size, dtype=float) - 1 - margin
    d, t0, t1 = b - a, 0.0, 1.0
    for i in range(2):
        for p, q in ((-d[i], a[i] - lo[i]), (d[i], hi[i] - a[i])):
            if abs(p) < 1e-12:
                if q < 0:
                    return None
            elif p < 0:
                t0 = max(t0, q / p)
            else:
                t1 = min(t1, q / p)
    return (a + t0 * d, a + t1 * d) if t1 > t0 else None


def _edge_points(gradient: tuple[np.ndarray, np.ndarray], camera: CalibratedCamera, edge: Edge, offset,
                 search: float) -> np.ndarray:
    """Image points (N, 2) of the strongest colour step along the normals of the edge's projection.

    Colour, not brightness: a brown table top and a grey floor can be equally bright. Each channel
    keeps the sign it has along most of the edge (one edge is one transition of colours), so a
    step between other colours (an arm's silhouette, a grain line) adds up less."""
    a, b = camera.project(np.array([edge.start, edge.end]), offset)
    seg = _visible_segment(a, b, camera.size, margin=search + 2)
    if seg is None:
        return np.empty((0, 2))
    a, b = seg
    length = float(np.linalg.norm(b - a))
    along = (b - a) / max(length, 1e-9)
    normal = np.array([-along[1], along[0]])
    trim = 10.0   # px kept clear of the ends, where the next edge meets this one
    centres = a + np.outer(np.arange(trim, length - trim, EDGE_STEP_PX), along)
    if len(centres) < EDGE_MIN_POINTS:
        return np.empty((0, 2))
    ts = np.arange(-search, search + 0.25, 0.5)
    where = (centres[:, None, :] + ts[None, :, None] * normal).astype(np.float32)
    gx = cv2.remap(gradient[0], where[..., 0], where[..., 1], cv2.INTER_LINEAR)
    gy = cv2.remap(gradient[1], where[..., 0], where[..., 1], cv2.INTER_LINEAR)
    channels = gx * normal[0] + gy * normal[1]                     # (points, ts, 3)
    rows = np.arange(len(channels))[:, None]
    peaks = np.take_along_axis(channels, np.argmax(np.abs(channels), axis=1)[:, None, :], axis=1)[:, 0]
    step = channels @ np.sign(np.median(peaks, axis=0))
    k = np.clip(np.argmax(step, axis=1), 1, len(ts) - 2)
    rows = rows[:, 0]
    y0, y1, y2 = step[rows, k - 1], step[rows, k], step[rows, k + 1]
    strong = y1 > 0.5 * np.median(y1)
    sub = np.clip(0.5 * (y0 - y2) / np.where(np.abs(y0 - 2 * y1 + y2) > 1e-9, y0 - 2 * y1 + y2, 1e-9), -0.5, 0.5)
    points = centres + ((ts[k] + 0.5 * sub)[:, None]) * normal
    return points[strong]


def _line_inliers(points: np.ndarray, tolerance: float, rng: np.random.Generator) -> np.ndarray:
    """The points within `tolerance` px of the line through most of them (RANSAC)."""
    if len(points) < EDGE_MIN_POINTS:
        return points[:0]
    best = np.zeros(len(points), dtype=bool)
    for _ in range(100):
        i, j = rng.choice(len(points), 2, replace=False)
        d = points[j] - points[i]
        if np.hypot(*d) < 1e-6:
            continue
        n = np.array([-d[1], d[0]]) / np.hypot(*d)
        inliers = np.abs((points - points[i]) @ n) <= tolerance
        if inliers.sum() > best.sum():
            best = inliers
    return points[best] if best.sum() >= EDGE_MIN_POINTS else points[:0]


def _edge_residuals(camera: CalibratedCamera, edge: Edge, points: np.ndarray, offset) -> np.ndarray:
    """Signed distances (px) of image points from the projected edge."""
    a, b = camera.project(np.array([edge.start, edge.end]), offset)
    d = (b - a) / np.linalg.norm(b - a)
    return (points - a) @ np.array([-d[1], d[0]])


def estimate_offset(image_rgb: np.ndarray, camera: CalibratedCamera, board: Checkerboard, edges=(),
                    seed: int = 0) -> PoseEstimate | None:
    """The camera's offset from its calibrated pose, seen in one RGB frame; None without the board.

    The board alone gives a first pose; then each round looks for the edges near their projection
    at the pose so far (a narrower search each time) and fits the offset to the board and the edges.
    """
    gray = cv2.cvtColor(np.ascontiguousarray(image_rgb), cv2.COLOR_RGB2GRAY)
    corners = find_board(gray, camera, board)
    if corners is None:
        return None
    blurred = cv2.GaussianBlur(np.ascontiguousarray(image_rgb, dtype=np.float32), (0, 0), 1.5)
    gradient = (cv2.Sobel(blurred, cv2.CV_32F, 1, 0, ksize=3) / 8, cv2.Sobel(blurred, cv2.CV_32F, 0, 1, ksize=3) / 8)
    rng = np.random.default_rng(seed)

    def board_residuals(x):
        return (camera.project(board.corners, x) - corners).ravel()

    x = _fit(board_residuals, np.zeros(6), np.full(corners.size, MARKER_SIGMA_PX))
    found: dict[str, tuple[Edge, np.ndarray]] = {}
    for search in EDGE_SEARCH_PX if edges else ():
        found = {}
        for edge in edges:
            points = _line_inliers(_edge_points(gradient, camera, edge, x, search), 1.5, rng)
            if len(points):
                found[edge.name] = (edge, points)

        def residuals(x):
            return np.concatenate([board_residuals(x)] + [_edge_residuals(camera, e, p, x) for e, p in found.values()])

        sigmas = np.concatenate([np.full(corners.size, MARKER_SIGMA_PX)]
                                + [np.full(len(p), EDGE_SIGMA_PX) for _, p in found.values()])
        x = _fit(residuals, x, sigmas)
    rms = {"marker": float(np.sqrt(np.mean(board_residuals(x) ** 2)))}
    rms.update({name: float(np.sqrt(np.mean(_edge_residuals(camera, e, p, x) ** 2))) for name, (e, p) in found.items()})
    points = {"marker": len(corners), **{name: len(p) for name, (_, p) in found.items()}}
    return PoseEstimate(x, rms, points)
