"""Data augmentation for several real objects (thesis 2.3.3 "Data augmentation", Figs. 2.10, 2.12, 2.13).

A real object's crop is cut from a frame with the object in place, with the same frame without it
(its background) as the reference:

    mask(p) = max_c |frame_c(p) - background_c(p)| > threshold,   p within `radius` of the labelled position

The crop keeps the object's labelled position inside it (real-valued). Pasting it onto a
background frame with an integer offset d,

    image(p) = crop(p - d)  where mask(p - d),   background(p) elsewhere,

puts the object at crop position + d, which is the composite's label, exactly, for any d. Two ways
to choose where the object goes:

    random    uniform in [margin, 1 - margin] of the map along each axis (the thesis drew patch
              centres in [50, 150] of 200: margin 0.25), for pretraining the conv layers;
    labelled  at a given position (d rounded to the nearest pixel), for end-to-end training,
              whose forcing-term labels belong to the frame's own trash position.

Everything works on the network's input maps, (3, S, S) uint8 as FrameDataset stores them, with
positions in map pixels (column, row) of perception.grid; so a fresh composite per sample and
epoch costs a copy and one masked assignment. Cutting from difference images (instead of
rendering crops) works the same on a real camera's frames with and without the object.

Where a recording has no frame without its object (a real camera's), `remove_objects` paints the
object out by inpainting over a disc around its labelled position (cv2.inpaint, Telea's method).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from .coords import PIXELS_200_PER_UNIT
from .grid import map_to_normalized, normalized_to_map

AUGMENTATIONS = ("none", "paste", "gallery")


@dataclass(frozen=True)
class Crop:
    """A cut-out object: pixels (3, h, w) uint8, mask (h, w) bool, its position (column, row) in the
    crop; `alpha` (h, w) float32 in [0, 1], where given, is the object's coverage of each pixel
    (a gallery crop resized to the map: its edge pixels are partly table), pasted as a blend."""
    pixels: np.ndarray
    mask: np.ndarray
    centre: np.ndarray
    source: str = ""
    alpha: np.ndarray | None = None

    def __post_init__(self):
        if self.pixels.ndim != 3 or self.pixels.shape[0] != 3 or self.pixels.dtype != np.uint8:
            raise ValueError(f"Crop({self.source}): pixels must be (3, h, w) uint8, got "
                             f"{self.pixels.dtype} {self.pixels.shape}")
        if self.mask.shape != self.pixels.shape[1:] or self.mask.dtype != bool or not self.mask.any():
            raise ValueError(f"Crop({self.source}): mask must be a non-empty bool array of shape "
                             f"{self.pixels.shape[1:]}, got {self.mask.dtype} {self.mask.shape}")


def radius_in_map(radius_px200: float, size: int) -> int:
    """A radius in pixels of a 200x200 frame -> whole pixels of a size x size map (at least 1)."""
    return max(1, int(np.ceil(radius_px200 / PIXELS_200_PER_UNIT * size / 2)))


def cut_crop(frame: np.ndarray, background: np.ndarray, position, radius: int, threshold: int = 12,
             min_pixels: int = 4, source: str = "") -> Crop | None:
    """The object around map position (column, row) of `frame`, or None where it cannot be cut cleanly.

    None when the window of `radius` pixels around the position leaves the map, when fewer than
    `min_pixels` pixels differ (object hidden), or when the mask reaches the window's edge (the
    object is larger than the window, or something else differs there): a partial object would
    teach a wrong shape.
    """
    frame, background = np.asarray(frame), np.asarray(background)
    if frame.shape != background.shape or frame.ndim != 3 or frame.shape[0] != 3:
        raise ValueError(f"cut_crop: frame {frame.shape} and background {background.shape} must both be (3, S, S)")
    _, height, width = frame.shape
    col, row = float(position[0]), float(position[1])
    c0, r0 = int(round(col)), int(round(row))
    top, left, bottom, right = r0 - radius, c0 - radius, r0 + radius + 1, c0 + radius + 1
    if top < 0 or left < 0 or bottom > height or right > width:
        return None
    diff = np.abs(frame[:, top:bottom, left:right].astype(np.int16)
                  - background[:, top:bottom, left:right].astype(np.int16)).max(axis=0)
    mask = diff > threshold
    if mask.sum() < min_pixels:
        return None
    if mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any():
        return None
    rows, cols = np.nonzero(mask)
    r1, r2, c1, c2 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
    return Crop(frame[:, top + r1:top + r2, left + c1:left + c2].copy(), mask[r1:r2, c1:c2].copy(),
                np.array([col - left - c1, row - top - r1]), source)


def paste(background: np.ndarray, crop: Crop, at, gain=None) -> tuple[np.ndarray, np.ndarray]:
    """Background (3, S, S) uint8 with `crop` pasted so its object lands nearest map position `at`,
    its colours times `gain` (3,) where given; with an alpha, image = alpha crop + (1 - alpha) background.

    Returns (image, label): label = crop.centre + d, the object's exact map position (column,
    row). Parts of the crop beyond the map are dropped; the label is still the object's position.
    """
    image = np.array(background, copy=True)
    _, height, width = image.shape
    d = np.rint(np.asarray(at, dtype=float) - crop.centre).astype(int)
    h, w = crop.mask.shape
    top, left = int(d[1]), int(d[0])
    r1, c1 = max(0, -top), max(0, -left)
    r2, c2 = min(h, height - top), min(w, width - left)
    if r1 < r2 and c1 < c2:
        region = image[:, top + r1:top + r2, left + c1:left + c2]
        pixels = crop.pixels[:, r1:r2, c1:c2]
        if gain is not None:
            pixels = np.clip(pixels * np.asarray(gain, dtype=np.float32)[:, None, None], 0, 255)
        if crop.alpha is None:
            m = crop.mask[r1:r2, c1:c2]
            region[:, m] = pixels[:, m]
        else:
            a = crop.alpha[r1:r2, c1:c2]
            region[:] = np.rint(a * pixels + (1.0 - a) * region)
    return image, crop.centre + d


class Paster:
    """Composites of background maps and randomly chosen crops, in batches (for FrameDataset samples)."""

    def __init__(self, crops: Sequence[Crop], size: int, margin: float = 0.25, gain_jitter: float = 0.0):
        """`gain_jitter` j: each paste's colours times a gain drawn in [1 - j, 1 + j], and each
        channel's in [1 - j/3, 1 + j/3] (a crop lit otherwise than the scene; 0: as cut)."""
        if not crops:
            raise ValueError("Paster: no crops to paste (were any objects visible and clear of the map's edge?)")
        if not 0.0 <= margin < 0.5:
            raise ValueError(f"Paster: margin must be in [0, 0.5), got {margin}")
        if not 0.0 <= gain_jitter < 1.0:
            raise ValueError(f"Paster: gain_jitter must be in [0, 1), got {gain_jitter}")
        self.crops, self.size, self.margin, self.gain_jitter = list(crops), int(size), float(margin), float(gain_jitter)

    def batch(self, backgrounds: np.ndarray, rng: np.random.Generator,
              positions: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(B, 3, S, S) uint8 backgrounds -> composites (B, 3, S, S) uint8 and normalized labels (B, 2).

        With `positions` (B, 2), normalized, every object goes there (labelled); without, each
        goes to a random position in the map's central [margin, 1 - margin] square.
        """
        backgrounds = np.asarray(backgrounds)
        n = backgrounds.shape[0]
        if backgrounds.shape[1:] != (3, self.size, self.size) or backgrounds.dtype != np.uint8:
            raise ValueError(f"Paster.batch: expected (B, 3, {self.size}, {self.size}) uint8 backgrounds, "
                             f"got {backgrounds.dtype} {backgrounds.shape}")
        which = rng.integers(len(self.crops), size=n)
        if positions is None:
            lo, hi = self.margin * self.size, (1.0 - self.margin) * self.size - 1.0
            at = rng.uniform(lo, hi, size=(n, 2))
        else:
            at = normalized_to_map(np.asarray(positions, dtype=float).reshape(n, 2), self.size)
        gains = [None] * n
        if self.gain_jitter > 0:   # drawn only then, so a paste without jitter keeps its stream
            j = self.gain_jitter
            gains = rng.uniform(1 - j, 1 + j, size=(n, 1)) * rng.uniform(1 - j / 3, 1 + j / 3, size=(n, 3))
        images = np.empty_like(backgrounds)
        labels = np.empty((n, 2))
        for k in range(n):
            images[k], labels[k] = paste(backgrounds[k], self.crops[which[k]], at[k], gains[k])
        return images, map_to_normalized(labels, self.size)


def collect_crops(frames: np.ndarray, backgrounds: np.ndarray, positions: np.ndarray, radius_px200: float,
                  threshold: int = 12, sources: Sequence[str] | None = None) -> list[Crop]:
    """Crops from stacks of maps (N, 3, S, S) uint8 with their normalized object positions (N, 2)."""
    frames, backgrounds = np.asarray(frames), np.asarray(backgrounds)
    if frames.shape != backgrounds.shape:
        raise ValueError(f"collect_crops: frames {frames.shape} and backgrounds {backgrounds.shape} differ in shape")
    size = frames.shape[-1]
    radius = radius_in_map(radius_px200, size)
    at = normalized_to_map(np.asarray(positions, dtype=float), size)
    crops = []
    for k in range(frames.shape[0]):
        crop = cut_crop(frames[k], backgrounds[k], at[k], radius, threshold,
                        source=sources[k] if sources is not None else f"frame {k}")
        if crop is not None:
            crops.append(crop)
    return crops


def remove_objects(maps: np.ndarray, positions: np.ndarray, radius_px200: float) -> np.ndarray:
    """Maps (N, 3, S, S) uint8 with the object at each normalized position (N, 2) painted out.

    The disc of `radius_px200` (pixels of a 200x200 frame) around the label, one map pixel wider
    for the resize's blend of the object's edge, is filled from its surround by cv2.inpaint.
    """
    maps = np.asarray(maps)
    n, _, height, width = maps.shape
    radius = radius_in_map(radius_px200, width) + 1
    at = normalized_to_map(np.asarray(positions, dtype=float).reshape(n, 2), width)
    rows, cols = np.mgrid[0:height, 0:width]
    out = np.empty_like(maps)
    for k in range(n):
        disc = ((cols - at[k, 0]) ** 2 + (rows - at[k, 1]) ** 2 <= radius ** 2).astype(np.uint8)
        image = np.ascontiguousarray(maps[k].transpose(1, 2, 0))
        out[k] = cv2.inpaint(image, disc, 3, cv2.INPAINT_TELEA).transpose(2, 0, 1)
    return out
