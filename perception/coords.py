"""Image coordinates of the task parameter, after eq. (2.15) of the thesis.

The network sees the right 480x480 square of a 640x480 frame. A pixel position (u, v) of the full
frame (u column, v row, origin at the centre of the top-left pixel) maps to

    nu = (u - 160 - 240) / 240,    nv = (v - 240) / 240

so pixel indices 0..479 of the crop span [-1, 1). A difference of 0.01 in normalized units is one
pixel of a 200x200 input (the thesis' Table 3.1 unit), at any resolution the network uses.
"""
from __future__ import annotations

import numpy as np

CROP_LEFT = 160   # first column of the right 480x480 square of a 640x480 frame
CROP_SIZE = 480
PIXELS_200_PER_UNIT = 100.0  # [-1, 1) spans 200 pixels of a 200x200 frame


def to_normalized(uv) -> np.ndarray:
    """Full-frame pixel coordinates (..., 2) -> normalized crop coordinates in [-1, 1)."""
    uv = np.asarray(uv, dtype=float)
    half = CROP_SIZE / 2
    return np.stack([(uv[..., 0] - CROP_LEFT - half) / half, (uv[..., 1] - half) / half], axis=-1)


def from_normalized(n) -> np.ndarray:
    """Normalized crop coordinates (..., 2) -> full-frame pixel coordinates."""
    n = np.asarray(n, dtype=float)
    half = CROP_SIZE / 2
    return np.stack([n[..., 0] * half + CROP_LEFT + half, n[..., 1] * half + half], axis=-1)
