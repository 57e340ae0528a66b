"""Table textures: procedural ones (wood grain, laminate planks, speckle, plain), or an image file.

Each is an RGB uint8 image stretched once over the table top (MJCF texrepeat 1 1), so a feature
`scale` in metres is converted with the table's longer side (`extent`). Every random choice comes
from the `seed`. A file (`load_image`) may be any RGB PNG or JPEG, a photograph of a desk say.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

SIZE = 1024         # texels per side: ~1.5 mm a texel on the 1.5 m table, finer than the camera's pixel there
MAX_FILE_SIDE = 2048  # a larger photograph is scaled down: the camera never resolves more
MIN_FILE_SIDE = 16
FAMILIES = ("wood", "laminate", "speckle", "plain")


def _smooth_noise(rng: np.random.Generator, size: int, feature_px: float) -> np.ndarray:
    """A smooth random field, (size, size) float32 of about unit spread, varying over `feature_px`."""
    n = max(2, int(round(size / max(feature_px, 1.0))) + 1)
    coarse = rng.standard_normal((n, n)).astype(np.float32)
    field = cv2.resize(coarse, (size, size), interpolation=cv2.INTER_CUBIC)
    return field / max(float(field.std()), 1e-6)


def _streaks(rng: np.random.Generator, size: int, across_px: float, along_px: float) -> np.ndarray:
    """A random field stretched along the rows: fibres `along_px` long, `across_px` apart; unit spread."""
    n_across = max(2, int(round(size / max(across_px, 1.0))) + 1)
    n_along = max(2, int(round(size / max(along_px, 1.0))) + 1)
    coarse = rng.standard_normal((n_across, n_along)).astype(np.float32)
    field = cv2.resize(coarse, (size, size), interpolation=cv2.INTER_CUBIC)
    return field / max(float(field.std()), 1e-6)


def _grain(rng: np.random.Generator, size: int, ring_px: float) -> np.ndarray:
    """Wood rings seen from the side, running along the image's rows, of uneven spacing: in [0, 1]."""
    rows = np.arange(size, dtype=np.float32)[:, None]
    warp = (2.5 * ring_px * _smooth_noise(rng, size, 25 * ring_px)
            + 0.6 * ring_px * _streaks(rng, size, 3 * ring_px, 12 * ring_px))
    phase = (rows + warp) / ring_px
    phase += 0.35 * np.sin(2 * np.pi * phase / 5.3)  # late and early wood: rings of uneven width
    return (0.5 + 0.5 * np.cos(2 * np.pi * phase)) ** 4


def _wood(rng, colour, scale_px):
    rings = _grain(rng, SIZE, scale_px)
    bands = _streaks(rng, SIZE, 4 * scale_px, 40 * scale_px)
    fibres = _streaks(rng, SIZE, max(scale_px / 8, 1.0), 6 * scale_px)
    shade = 1.0 - 0.22 * rings + 0.05 * bands + 0.03 * fibres
    return colour[None, None, :] * shade[..., None]


def _laminate(rng, colour, scale_px):
    """Planks `scale_px` wide, of random lengths, staggered, each of its own tint, with faint grain and seams."""
    image = np.empty((SIZE, SIZE, 3), dtype=np.float32)
    rows = int(np.ceil(SIZE / scale_px))
    grain = 1.0 - 0.12 * _grain(rng, SIZE, scale_px / 6) + 0.03 * _streaks(rng, SIZE, scale_px / 40, scale_px)
    for r in range(rows):
        top, bottom = int(r * scale_px), min(SIZE, int((r + 1) * scale_px))
        x = -int(rng.uniform(0, 4 * scale_px))
        while x < SIZE:
            length = int(rng.uniform(3, 8) * scale_px)
            tint = colour * rng.uniform(0.88, 1.1) * rng.uniform(0.97, 1.03, size=3)  # lighter or darker, hardly another hue
            left, right = max(0, x), min(SIZE, x + length)
            image[top:bottom, left:right] = tint * grain[top:bottom, left:right, None]
            if left > 0:
                image[top:bottom, left:left + 2] *= 0.7  # the butt joint
            x += length
        image[top:top + 2] *= 0.7  # the long seam
    return image


def _speckle(rng, colour, scale_px):
    """A base colour with dots about `scale_px` across, darker and lighter (terrazzo, granite laminate)."""
    image = np.broadcast_to(colour, (SIZE, SIZE, 3)).astype(np.float32).copy()
    image *= (1.0 + 0.03 * _smooth_noise(rng, SIZE, 40 * scale_px))[..., None]
    count = int(0.15 * SIZE * SIZE / max(scale_px, 1.0) ** 2)
    centres = rng.uniform(0, SIZE, size=(count, 2)).astype(int)
    radii = np.maximum(1, rng.uniform(0.3, 0.7, size=count) * scale_px).astype(int)
    shades = rng.choice([0.45, 0.7, 1.25], size=count)
    for (cx, cy), radius, shade in zip(centres, radii, shades):
        cv2.circle(image, (int(cx), int(cy)), int(radius), tuple(float(c) for c in np.clip(colour * shade, 0, 1)), -1)
    return image


def _plain(rng, colour, scale_px):
    noise = 0.015 * _smooth_noise(rng, SIZE, scale_px) + 0.01 * rng.standard_normal((SIZE, SIZE)).astype(np.float32)
    return colour[None, None, :] * (1.0 + noise)[..., None]


_MAKERS = {"wood": _wood, "laminate": _laminate, "speckle": _speckle, "plain": _plain}


def make_texture(family: str, colour, scale: float, seed: int, extent: float = 1.5) -> np.ndarray:
    """The (SIZE, SIZE, 3) uint8 texture of a family with base `colour` (RGB in 0..1) and features
    `scale` metres large (wood: ring spacing; laminate: plank width; speckle: dot size; plain: blotches)."""
    if family not in _MAKERS:
        raise ValueError(f"unknown table texture family {family!r}; known: {', '.join(FAMILIES)}")
    rng = np.random.default_rng(seed)
    scale_px = scale * SIZE / extent
    image = _MAKERS[family](rng, np.asarray(colour, dtype=np.float32), scale_px)
    return np.clip(np.rint(255 * image), 0, 255).astype(np.uint8)


def load_image(path: str | Path) -> np.ndarray:
    """An image file as HxWx3 uint8 RGB (at most MAX_FILE_SIDE a side); ValueError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"table texture {path}: no such file")
    try:
        data = np.fromfile(path, dtype=np.uint8)
    except OSError as exc:
        raise ValueError(f"table texture {path}: cannot be read ({exc.strerror})") from None
    try:
        image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    except cv2.error:   # e.g. a header claiming more pixels than OpenCV will allocate
        image = None
    if image is None:
        raise ValueError(f"table texture {path}: not a readable image (give an RGB PNG or JPEG)")
    h, w = image.shape[:2]
    if min(h, w) < MIN_FILE_SIDE:
        raise ValueError(f"table texture {path}: {w}x{h} pixels is too small (at least {MIN_FILE_SIDE} a side)")
    if max(h, w) > MAX_FILE_SIDE:
        k = MAX_FILE_SIDE / max(h, w)
        image = cv2.resize(image, (max(1, round(w * k)), max(1, round(h * k))), interpolation=cv2.INTER_AREA)
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def png_bytes(image: np.ndarray) -> bytes:
    ok, data = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("PNG encoding of a table texture failed")
    return data.tobytes()
