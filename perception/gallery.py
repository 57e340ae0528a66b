"""An object gallery: RGBA crops of each object, to paste on frames of the marker (thesis 2.3.3,
"Data augmentation": photographs of the objects pasted onto the marker-less scene).

Layout:

    DIR/<object>/<name>.png   RGBA images (any name, any PNG with an alpha channel): the object's
                              pixels opaque, the rest transparent
    DIR/gallery.json          optional: {"view_pixels": 480, "centres": {"<object>/<name>.png": [x, y]}, ...}

`view_pixels` is the scale the crops were cut at: the number of pixels the network's square view
(the 640x480 frame's right 480x480 square, perception/coords.py) spans at that scale, so a crop
becomes a map crop of an S x S input by the factor S / view_pixels (480, the camera's own
resolution, when not given). `centres` gives, per file, the object's labelled point in the crop
(x column, y row, pixel centres at integers), where the labels of a recording would put it (the
projection of the object's centre, for rendered crops); a file without one is labelled at its
alpha's centroid, the best guess for a photograph.

`cut_rgba` makes such a crop from a frame and the same frame without the object (the alpha is
what differs); `read_gallery` turns a folder into perception.augment Crops at a map's resolution.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np

from .augment import Crop
from .coords import CROP_SIZE
from .outputs import finite_number, read_json_object, write_json

GALLERY_JSON = "gallery.json"
VIEW_PIXELS = (16, 16384)   # the sizes of the view a crop may come from: beyond, its resize to a map fails


def cut_rgba(view: np.ndarray, background: np.ndarray, centre, threshold: int = 8) -> tuple[np.ndarray, np.ndarray] | None:
    """The object in `view` (H, W, 3) uint8 against `background`: (RGBA crop, its centre), or None.

    The alpha is where some channel differs by more than `threshold`, with holes filled (an object
    pixel that happens to match the table is still the object); the crop is the alpha's bounding
    box, `centre` (x, y) of the view is returned in the crop's coordinates. None when nothing
    differs or the object touches the view's edge (a partial object would teach a wrong shape).
    """
    view, background = np.asarray(view), np.asarray(background)
    if view.shape != background.shape or view.ndim != 3 or view.shape[2] != 3:
        raise ValueError(f"cut_rgba: view {view.shape} and background {background.shape} must both be (H, W, 3)")
    differs = (np.abs(view.astype(np.int16) - background.astype(np.int16)).max(axis=2) > threshold).astype(np.uint8)
    contours, _ = cv2.findContours(differs, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    mask = np.zeros_like(differs)
    cv2.drawContours(mask, contours, -1, 1, thickness=cv2.FILLED)
    if not mask.any() or mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any():
        return None
    rows, cols = np.nonzero(mask)
    r1, r2, c1, c2 = rows.min(), rows.max() + 1, cols.min(), cols.max() + 1
    rgba = np.dstack([view[r1:r2, c1:c2], mask[r1:r2, c1:c2] * np.uint8(255)])
    return rgba, np.asarray(centre, dtype=float) - (c1, r1)


def write_crop(path: Path, rgba: np.ndarray) -> None:
    """An RGBA crop (h, w, 4) uint8 as a PNG."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGRA)):
        raise OSError(f"{path}: could not be written")


def write_manifest(directory: Path, settings: dict, centres: dict, view_pixels: int = CROP_SIZE) -> None:
    """gallery.json: `settings` (how the crops were made), the scale and every crop's centre."""
    write_json(Path(directory) / GALLERY_JSON, {**settings, "view_pixels": view_pixels,
                                                "centres": {k: [float(c) for c in v] for k, v in centres.items()}})


def _manifest(directory: Path) -> tuple[float, dict]:
    """(view_pixels, centres) of gallery.json (defaults without one); ValueError naming it if malformed."""
    path = directory / GALLERY_JSON
    if not path.is_file():
        return float(CROP_SIZE), {}
    doc = read_json_object(path)
    scale = doc.get("view_pixels", CROP_SIZE)
    lo, hi = VIEW_PIXELS
    if not (finite_number(scale) and lo <= scale <= hi):
        raise ValueError(f"{path}: view_pixels must be a number of pixels in {lo}..{hi}, got {scale!r}")
    centres = doc.get("centres", {})
    ok = isinstance(centres, dict) and all(
        isinstance(c, list) and len(c) == 2 and all(finite_number(x) for x in c) for c in centres.values())
    if not ok:
        raise ValueError(f"{path}: centres must map '<object>/<file>' to [x, y] pixel positions")
    return float(scale), centres


def gallery_files(directory) -> dict[str, list[Path]]:
    """Every object's files (DIR/<object>/*, hidden ones left out), sorted; ValueError for an empty gallery."""
    directory = Path(directory)
    if not directory.is_dir():
        raise ValueError(f"{directory}: no gallery folder there")
    files = {}
    for folder in sorted(p for p in directory.iterdir() if p.is_dir() and not p.name.startswith(".")):
        found = sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith("."))
        if found:
            files[folder.name] = found
    if not files:
        raise ValueError(f"{directory}: empty gallery (no image in {directory}/<object>/)")
    return files


def read_rgba(path: Path) -> np.ndarray:
    """An image file as (h, w, 4) RGBA uint8; ValueError naming it if it is none, has no alpha or an empty one."""
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValueError(f"{path}: not an image")
    if image.ndim != 3 or image.shape[2] != 4:
        raise ValueError(f"{path}: has no alpha channel (the gallery needs RGBA images, transparent around the object)")
    if image.dtype == np.uint16:
        image = (image // 257).astype(np.uint8)
    if not image[..., 3].any():
        raise ValueError(f"{path}: its alpha channel is empty (fully transparent)")
    return cv2.cvtColor(image, cv2.COLOR_BGRA2RGBA)


PHASES = 5   # grid phases per axis a gallery crop is resized at (at most; read_gallery)


def grid_period(factor: float) -> int | None:
    """The fewest source pixels that resize to a whole number of map pixels at `factor` (5 for 96
    of 480, 12 for 200 of 480), up to 64; None when there is none."""
    for n in range(1, 65):
        period = n / factor
        if abs(period - round(period)) < 1e-6 and round(period) <= 64:
            return int(round(period))
    return None


def rgba_to_crop(rgba: np.ndarray, centre, factor: float, source: str = "", phase=(0, 0)) -> Crop:
    """An RGBA crop at `factor` times its size -> a Crop (mask: alpha >= 1/2; its alpha, the resized
    one, pasted as a blend: the map of a frame averages an object's edge with the table likewise).

    `phase` (x, y): transparent source pixels put before the crop, and after it up to whole grid
    periods, so the crop resizes exactly (x `factor`) and its object lies that far off the map's
    pixel grid, as an object does wherever it stands in a frame. Colours are resized premultiplied
    by the alpha, so the transparent surround does not bleed into the object's edge; the centre
    moves with the pixel grid: x' = (x + 0.5) w' / w - 0.5.
    """
    period = grid_period(factor) if factor < 1 else None
    if period is not None:
        (h, w), (left, top) = rgba.shape[:2], phase
        padded = np.zeros((_whole(h + top, period), _whole(w + left, period), 4), np.uint8)
        padded[top:top + h, left:left + w] = rgba
        rgba, centre = padded, np.asarray(centre, dtype=float) + (left, top)
    h, w = rgba.shape[:2]
    size = (max(1, round(w * factor)), max(1, round(h * factor)))
    alpha = rgba[..., 3].astype(np.float32) / 255.0
    premultiplied = rgba[..., :3].astype(np.float32) * alpha[..., None]
    interpolation = cv2.INTER_AREA if factor < 1 else cv2.INTER_LINEAR
    a = cv2.resize(alpha, size, interpolation=interpolation)
    rgb = cv2.resize(premultiplied, size, interpolation=interpolation)
    mask = a >= 0.5
    if not mask.any():
        raise ValueError(f"{source}: the object vanishes at this resolution (x{factor:.3g} of {w}x{h} pixels)")
    a = np.clip(a, 0.0, 1.0).astype(np.float32)
    pixels = np.clip(np.rint(rgb / np.maximum(a, 1e-6)[..., None]), 0, 255).astype(np.uint8)
    pixels[a <= 0] = 0
    scale = np.array([size[0] / w, size[1] / h])
    return Crop(pixels.transpose(2, 0, 1).copy(), mask, (np.asarray(centre, dtype=float) + 0.5) * scale - 0.5,
                source, a)


def _whole(n: int, period: int) -> int:
    return -(-n // period) * period


def rgba_to_crops(rgba: np.ndarray, centre, factor: float, source: str = "") -> list[Crop]:
    """The crop at up to PHASES x PHASES phases of the map's grid, spread over its period (one
    crop where the factor has no period, or enlarges)."""
    period = grid_period(factor) if factor < 1 else None
    if period is None:
        return [rgba_to_crop(rgba, centre, factor, source)]
    steps = range(0, period, -(-period // PHASES))
    return [rgba_to_crop(rgba, centre, factor, source, (x, y)) for y in steps for x in steps]


def read_gallery(directory, size: int) -> list[Crop]:
    """Every crop of a gallery folder as Crops of an S x S map (S = `size`), object by object, each
    at several phases of the map's grid (rgba_to_crops).

    ValueError with one line naming the file for an empty gallery, a file that is not an image,
    one without alpha or with an empty alpha, a malformed gallery.json.
    """
    directory = Path(directory)
    view_pixels, centres = _manifest(directory)
    crops = []
    for name, paths in gallery_files(directory).items():
        for path in paths:
            rgba = read_rgba(path)
            key = f"{name}/{path.name}"
            if key in centres:
                centre = centres[key]
            else:  # the alpha's centroid
                rows, cols = np.nonzero(rgba[..., 3] >= 128)
                centre = (cols.mean(), rows.mean()) if rows.size else (rgba.shape[1] / 2, rgba.shape[0] / 2)
            crops += rgba_to_crops(rgba, centre, size / view_pixels, str(path))
    return crops


def gallery_identity(directory) -> dict:
    """What a training records of its gallery: the crops per object and a digest of every file."""
    directory = Path(directory)
    files = gallery_files(directory)
    digest = hashlib.sha256()
    manifest = directory / GALLERY_JSON
    for path in ([manifest] if manifest.is_file() else []) + [p for paths in files.values() for p in paths]:
        digest.update(str(path.relative_to(directory)).encode())
        digest.update(path.read_bytes())
    return {"objects": {name: len(paths) for name, paths in files.items()}, "sha256": digest.hexdigest()[:16]}
