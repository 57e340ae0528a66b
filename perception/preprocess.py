"""Camera frame -> network input, after thesis section 2.3.3 "Data preprocessing".

A 640x480 RGB frame is (optionally) covered with a filled rectangle where the base marker is
(the thesis pasted a desk-coloured patch over it so the network cannot mistake it for the trash
marker), cropped to its right 480x480 square (columns 160..639), resized to S x S with
cv2.INTER_AREA, normalized with eq. (2.16)

    I = (x - 128) / 128

and put channels first. The square may also come rendered on its own at R x R pixels (a camera whose
intrinsics show just it, R a small multiple of S): `crop_view` covers and resizes it the same way.
Map pixel i of the result sits at normalized coordinate
n = (2 i + 1) / S - 1 - 1/480 (see perception.grid), the physical point coords.py assigns to it.
"""
from __future__ import annotations

from dataclasses import dataclass

import math

import cv2
import numpy as np
import torch

from .coords import CROP_LEFT, CROP_SIZE

FRAME_SHAPE = (480, 640, 3)


@dataclass(frozen=True)
class Cover:
    """A rectangle of the full frame, columns left..left+width-1, rows top..top+height-1, and its fill colour (RGB)."""
    left: int
    top: int
    width: int
    height: int
    colour: tuple[int, int, int]

    def __post_init__(self):
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"Cover: width and height must be positive, got {self.width}x{self.height}")
        if len(self.colour) != 3 or not all(0 <= c <= 255 for c in self.colour):
            raise ValueError(f"Cover: colour must be three values in 0..255, got {self.colour}")


def cover_as_dict(cover: Cover) -> dict:
    return {"left": cover.left, "top": cover.top, "width": cover.width, "height": cover.height,
            "colour": list(cover.colour)}


def cover_from_dict(d, where: str) -> Cover:
    """A Cover from {"left", "top", "width", "height", "colour"}; `where` names the source in errors."""
    keys = ("left", "top", "width", "height", "colour")
    if not isinstance(d, dict) or set(d) != set(keys):
        raise ValueError(f"{where}: 'cover' must be an object with exactly the keys {', '.join(keys)}")
    ints = [d[k] for k in keys[:4]]
    colour = d["colour"]
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in ints) or not (
            isinstance(colour, list) and len(colour) == 3
            and all(isinstance(c, int) and not isinstance(c, bool) for c in colour)):
        raise ValueError(f"{where}: 'cover' needs integer left, top, width, height and three integer colour values")
    try:
        return Cover(*ints, tuple(colour))
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def apply_cover(frame_rgb: np.ndarray, cover: Cover) -> np.ndarray:
    """A copy of the frame with the rectangle filled (clipped to the frame)."""
    out = frame_rgb.copy()
    # clipping both ends: a negative slice end would count from the far side of the frame
    top, bottom = max(cover.top, 0), max(cover.top + cover.height, 0)
    left, right = max(cover.left, 0), max(cover.left + cover.width, 0)
    out[top:bottom, left:right] = np.asarray(cover.colour, dtype=out.dtype)
    return out


def network_view(frame_rgb: np.ndarray, size: int = 200, cover: Cover | None = None) -> np.ndarray:
    """640x480 RGB uint8 frame (480, 640, 3) -> what the network looks at, uint8 (size, size, 3):
    covered, cropped to its right square and resized, before the normalisation."""
    frame_rgb = np.asarray(frame_rgb)
    if frame_rgb.shape != FRAME_SHAPE or frame_rgb.dtype != np.uint8:
        raise ValueError(f"preprocess: expected a uint8 frame of shape {FRAME_SHAPE}, "
                         f"got {frame_rgb.dtype} {frame_rgb.shape}")
    return crop_view(frame_rgb[:, CROP_LEFT:CROP_LEFT + CROP_SIZE], size, cover)


def crop_view(crop_rgb: np.ndarray, size: int = 200, cover: Cover | None = None) -> np.ndarray:
    """The frame's right 480x480 square at R x R pixels (R >= size), RGB uint8 -> what the network
    looks at, uint8 (size, size, 3): the frame's `cover` over it, resized."""
    crop_rgb = np.asarray(crop_rgb)
    resolution = crop_rgb.shape[0]
    if crop_rgb.dtype != np.uint8 or crop_rgb.shape != (resolution, resolution, 3) or resolution < size:
        raise ValueError(f"preprocess: expected a square uint8 crop of at least {size} pixels a side, "
                         f"got {crop_rgb.dtype} {crop_rgb.shape}")
    if cover is not None:
        crop_rgb = apply_cover(crop_rgb, crop_cover(cover, resolution / CROP_SIZE))
    if resolution != size:
        crop_rgb = cv2.resize(crop_rgb, (size, size), interpolation=cv2.INTER_AREA)
    return crop_rgb


def crop_cover(cover: Cover, scale: float) -> Cover:
    """A cover of the full frame in the pixels of its right square rendered at `scale` times the
    frame's pixels: every crop pixel the rectangle touches (exact at scale 1)."""
    left, top = math.floor((cover.left - CROP_LEFT) * scale), math.floor(cover.top * scale)
    right = math.ceil((cover.left + cover.width - CROP_LEFT) * scale)
    bottom = math.ceil((cover.top + cover.height) * scale)
    return Cover(left, top, right - left, bottom - top, cover.colour)


def normalize(view: np.ndarray) -> np.ndarray:
    """A network view (S, S, 3) uint8 -> float32 (3, S, S) in [-1, 1), eq. (2.16)."""
    # channels first in the one copy that converts; (x - 128) / 128 in place (exact in float32)
    out = np.asarray(view).transpose(2, 0, 1).astype(np.float32, order="C")
    out -= np.float32(128.0)
    out /= np.float32(128.0)
    return out


def preprocess(frame_rgb: np.ndarray, size: int = 200, cover: Cover | None = None) -> np.ndarray:
    """640x480 RGB uint8 frame (480, 640, 3) -> float32 array (3, size, size) in [-1, 1)."""
    return normalize(network_view(frame_rgb, size, cover))


def preprocess_batch(frames_rgb, size: int = 200, cover: Cover | None = None) -> torch.Tensor:
    """A sequence of frames (or a (B, 480, 640, 3) array) -> float32 tensor (B, 3, size, size)."""
    return torch.from_numpy(np.stack([preprocess(f, size, cover) for f in frames_rgb]))
