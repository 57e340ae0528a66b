"""Pixel indices of a map that covers the crop <-> normalized crop coordinates.

perception.coords puts crop pixel j (0..479) at n = (j - 240) / 240, i.e. pixel *centres* at
-1, -1 + 1/240, ... . A map of S pixels along an axis that covers the same 480-pixel crop
(INTER_AREA resizing, or a SAME-padded feature map of such an input) has its pixel i centred on
crop position j = (i + 0.5) * 480 / S - 0.5, hence

    n(i) = (2 i + 1) / S - 1 - 1 / 480,        i(n) = ((n + 1 + 1/480) * S - 1) / 2.

For S = 480 this is coords.py's (j - 240) / 240 exactly. For S = 200 it is (i - 100) / 100 +
0.0029: the thesis' eq. (2.10)-(2.11) grid (i - 100) / 100 would sit 0.29 of a 200-pixel off the
physical point. The horizontal axis uses the map's width, the vertical axis its height, so a
non-square map keeps (nu, nv) = (column, row) order.
"""
from __future__ import annotations

import numpy as np
import torch

from .coords import CROP_SIZE


def map_to_normalized(index, size: int):
    """Map pixel index (any real, along an axis of `size` pixels; an array or a tensor) -> normalized coordinate."""
    if not isinstance(index, torch.Tensor):
        index = np.asarray(index, dtype=float)
    return (2 * index + 1) / size - 1 - 1 / CROP_SIZE


def normalized_to_map(n, size: int):
    """Normalized coordinate -> map pixel index along an axis of `size` pixels (real-valued)."""
    return ((np.asarray(n, dtype=float) + 1 + 1 / CROP_SIZE) * size - 1) / 2


def coordinate_grid(height: int, width: int, dtype=torch.float32, device=None) -> tuple[torch.Tensor, torch.Tensor]:
    """(nu, nv) of every pixel of a height x width map, each of shape (height, width)."""
    nu = torch.as_tensor(map_to_normalized(np.arange(width), width), dtype=dtype, device=device)
    nv = torch.as_tensor(map_to_normalized(np.arange(height), height), dtype=dtype, device=device)
    return nu.expand(height, width), nv[:, None].expand(height, width)
