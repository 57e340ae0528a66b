"""What a training reads: the motions split by motion, their preprocessed frames (in memory or in a
file read per batch), the data's identity.

The split is by motion (thesis 2.3.1): `validation_split` orders motions by their forcing-term
curves and takes evenly spaced ones, so the validation motions cover the range of shapes.
"""
from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from ..coords import to_normalized
from ..dataset import MANIFEST, Motion
from ..outputs import read_json_object
from ..preprocess import Cover, preprocess
from .frame_store import StoreBuilder

LabelFn = Callable[[Motion], np.ndarray]


def forcing_summary(forcing: np.ndarray) -> np.ndarray:
    """A motion's forcing-term curves (N, 3) -> its summary: mean and spread of each term."""
    forcing = np.asarray(forcing, dtype=float)
    return np.concatenate([forcing.mean(axis=0), forcing.std(axis=0)])


def validation_split(forcing_curves: Sequence[np.ndarray], n_validation: int) -> list[int]:
    """Indices of validation motions, evenly spread over the range of forcing-term shapes.

    Each motion is summarised by the mean and spread of F1..F3; the summaries are standardised
    and projected on their first principal component (sign fixed so the largest loading is
    positive), motions are ordered along it (ties by index), and the motions at the centres of
    n_validation equal parts of that order are taken: for 50 motions and 5, ranks 5, 15, ..., 45.
    Deterministic, and no extreme shape is left out of training.
    """
    n = len(forcing_curves)
    if not 1 <= n_validation < n:
        raise ValueError(f"validation_split: need 1 <= n_validation < number of motions ({n}), got {n_validation}")
    summary = np.stack([forcing_summary(f) for f in forcing_curves])
    scale = summary.std(axis=0)
    z = (summary - summary.mean(axis=0)) / np.where(scale > 1e-12, scale, 1.0)
    _, _, vt = np.linalg.svd(z, full_matrices=False)
    component = vt[0] * np.sign(vt[0][np.argmax(np.abs(vt[0]))] or 1.0)
    score = np.round(z @ component, 12)
    order = np.lexsort((np.arange(n), score))
    ranks = [int((i + 0.5) * n / n_validation) for i in range(n_validation)]
    return sorted(int(order[r]) for r in ranks)


def data_identity(motions: Sequence[Motion]) -> dict:
    """What a training folder records of its data: the motion count and a digest of every motion's
    name, data.txt rows, sidecar and lossy coding (the frames follow from them in a generated
    dataset, PNG or lossless compact)."""
    digest = hashlib.sha256()
    for m in motions:
        digest.update(m.name.encode())
        digest.update(np.ascontiguousarray(m.data, dtype=np.float64).tobytes())
        digest.update(json.dumps(m.sidecar, sort_keys=True).encode())
        crf = _lossy_crf(m)
        if crf:
            digest.update(f"crf {crf}".encode())
    return {"motions": len(motions), "sha256": digest.hexdigest()[:16]}


def _lossy_crf(motion: Motion):
    """The crf a motion's frames were coded at: its video's, else (a lossless copy of lossy frames)
    its dataset's MANIFEST's (dataset_convert.py); None if lossless."""
    if motion.video and motion.video.get("crf"):
        return motion.video["crf"]
    manifest = motion.path.parent / MANIFEST
    return read_json_object(manifest).get("crf") if manifest.is_file() else None


def check_backgrounds(motions: Sequence[Motion]) -> None:
    """Every motion has its frames without the trash (the paste augmentation needs them)."""
    missing = [m.name for m in motions if not m.has_backgrounds]
    if missing:
        raise ValueError(f"{motions[0].path.parent}: motions without background frames ({', '.join(missing)}); "
                         "record them with 'lwr dataset generate --backgrounds'")


class FrameDataset:
    """Preprocessed frames of some motions, with their labels in memory.

    images   (N, 3, S, S) uint8: preprocess()'s output before its normalisation (exact), so
             `batch()` gives exactly preprocess()'s floats at a quarter of the memory; kept as
             `frames` says (perception/training/frame_store.py): "memory", a tensor, or "disk", a
             temporary file in `folder` read per batch, so memory does not grow with the data
    s        (N,) clock; position (N, 2) normalized trash position; forcing (N, 3); motion (N,) index
    camera_shift (N, 2) where the calibrated camera would have seen the trash minus `position`
             (normalized; 0 unless the sidecar has "trash_pixels_calibrated": a scene whose camera was
             moved from its calibration). The forcing terms belong to the trash's place in the world,
             which the FC head reads from the calibrated camera's image position: it is trained on
             position + camera_shift, so a moved camera in the data does not blur the head.
    Labels come from the sidecar's "trash_pixels" (simulation); for recordings without one pass
    `labels`, a function motion -> (N, 2) full-frame trash pixels (e.g. a marker detector).
    With `backgrounds`, also `backgrounds` (N, 3, S, S) uint8: the same frames without the trash.
    The motions are decoded and preprocessed by `workers` processes (a torch DataLoader over the
    motions; 0: in this one), in order, so the frames are the same for any count.
    """

    def __init__(self, motions: Sequence[Motion], input_size: int, frame_stride: int = 1,
                 cover: Cover | None = None, labels: LabelFn | None = None, progress: bool = False,
                 backgrounds: bool = False, frames: str = "memory", folder=None, workers: int = 0):
        if backgrounds:
            check_backgrounds(motions)
        index = [(k, i) for k, m in enumerate(motions) for i in range(0, len(m), frame_stride)]
        pixels = {k: _labels(m, labels) for k, m in enumerate(motions)}
        shifts = {k: _camera_shift(m, pixels[k]) for k, m in enumerate(motions)}
        shape = (3, input_size, input_size)
        images = StoreBuilder(frames, folder, shape)
        backs = StoreBuilder(frames, folder, shape) if backgrounds else None
        for maps, background_maps in _motion_maps(motions, input_size, frame_stride, cover, backgrounds, workers,
                                                  progress):
            images.append(maps)
            if backs is not None:
                backs.append(background_maps)
        self.names = [m.name for m in motions]
        self.input_size = input_size
        self.images = images.done()
        self.backgrounds = backs.done() if backs is not None else None
        self.s = torch.tensor(np.asarray([motions[k].s[i] for k, i in index], dtype=np.float32))
        self.position = torch.tensor(np.asarray([pixels[k][i] for k, i in index], dtype=np.float32).reshape(-1, 2))
        self.forcing = torch.tensor(np.asarray([motions[k].forcing[i] for k, i in index],
                                               dtype=np.float32).reshape(-1, 3))
        self.motion = torch.tensor(np.asarray([k for k, _ in index], dtype=np.int64))
        self.camera_shift = torch.tensor(np.asarray([shifts[k][i] for k, i in index], dtype=np.float32).reshape(-1, 2))

    def __len__(self) -> int:
        return self.s.shape[0]

    def batch(self, index: torch.Tensor, device: torch.device | str = "cpu", images: bool = True) -> dict:
        """Samples `index` as float tensors on `device`; images normalised with eq. (2.16)."""
        out = {"s": self.s[index].to(device), "position": self.position[index].to(device),
               "forcing": self.forcing[index].to(device), "camera_shift": self.camera_shift[index].to(device)}
        if images:
            out["images"] = normalise(self.images[index].to(device))
        return out


class _MotionMaps(torch.utils.data.Dataset):
    """Item k: motion k's preprocessed frames (n, 3, S, S) uint8 and its backgrounds' (or None)."""

    def __init__(self, motions: Sequence[Motion], input_size: int, frame_stride: int, cover: Cover | None,
                 backgrounds: bool):
        self.motions, self.input_size, self.stride = motions, input_size, frame_stride
        self.cover, self.backgrounds = cover, backgrounds

    def __len__(self) -> int:
        return len(self.motions)

    def __getitem__(self, k: int) -> tuple[np.ndarray, np.ndarray | None]:
        m = self.motions[k]
        frames = range(0, len(m), self.stride)
        try:
            images = np.stack([_as_stored(preprocess(m.image(i), self.input_size, self.cover)) for i in frames])
            backs = (np.stack([_as_stored(preprocess(m.background(i), self.input_size, self.cover)) for i in frames])
                     if self.backgrounds else None)
        finally:
            m.close()
        return images, backs


def _as_is(item):
    return item


def _motion_maps(motions: Sequence[Motion], input_size: int, frame_stride: int, cover: Cover | None,
                 backgrounds: bool, workers: int, progress: bool):
    """Every motion's (maps, background maps or None), in order, made by `workers` processes."""
    for m in motions:   # a decoder open here (e.g. a labels function read frames) must not be shared
        m.close()
    loader = torch.utils.data.DataLoader(_MotionMaps(motions, input_size, frame_stride, cover, backgrounds),
                                         batch_size=None, num_workers=min(workers, len(motions)),
                                         collate_fn=_as_is)
    if progress:
        from tqdm import tqdm
        return tqdm(loader, desc="loading frames", unit="motion", leave=False)
    return loader


def _labels(m: Motion, labels: LabelFn | None) -> np.ndarray:
    """A motion's normalized trash positions (N, 2), from its sidecar or `labels`."""
    uv = labels(m) if labels is not None else m.trash_pixels
    if uv is None:
        raise ValueError(f"{m.path}: no trash pixel labels (its motion.json has no 'trash_pixels'); "
                         "real recordings need labels: pass labels=<function motion -> (N, 2) pixels>")
    uv = np.asarray(uv, dtype=float)
    if uv.shape != (len(m), 2):
        raise ValueError(f"{m.path}: trash pixel labels have shape {uv.shape}, expected ({len(m)}, 2)")
    return to_normalized(uv)


def _camera_shift(m: Motion, position: np.ndarray) -> np.ndarray:
    """A motion's calibrated-camera labels minus its labels (N, 2), normalized; zeros without them."""
    calibrated = m.calibrated_pixels
    return np.zeros_like(position) if calibrated is None else to_normalized(calibrated) - position


def _as_stored(x: np.ndarray) -> np.ndarray:
    """preprocess()'s floats -> the uint8 they came from (exact: they are (k - 128) / 128)."""
    return np.rint(x * 128.0 + 128.0).astype(np.uint8)


def normalise(images: torch.Tensor) -> torch.Tensor:
    """Stored uint8 maps -> network input, eq. (2.16): (x - 128) / 128."""
    return (images.float() - 128.0) / 128.0


@dataclass
class Sets:
    """A training's data: the split motions and their frames."""
    train_motions: list[Motion]
    val_motions: list[Motion]
    train: FrameDataset
    val: FrameDataset
    load_seconds: float

    @classmethod
    def load(cls, motions: Sequence[Motion], config, labels: LabelFn | None, progress: bool,
             backgrounds: bool = False, folder=None) -> Sets:
        """Split `motions` (config.n_validation) and load their frames (config.input_size,
        frame_stride, cover; kept as config.frames says, "disk" in `folder`, made by
        config.load_workers processes); `backgrounds` loads the training frames' backgrounds too."""
        val_index = validation_split([m.forcing for m in motions], config.n_validation)
        train_motions = [m for i, m in enumerate(motions) if i not in val_index]
        val_motions = [motions[i] for i in val_index]
        t_load = time.perf_counter()
        store = {"frames": config.frames, "folder": folder, "workers": config.load_workers}
        train = FrameDataset(train_motions, config.input_size, config.frame_stride, config.cover, labels, progress,
                             backgrounds=backgrounds, **store)
        val = FrameDataset(val_motions, config.input_size, config.frame_stride, config.cover, labels, progress,
                           **store)
        return cls(train_motions, val_motions, train, val, time.perf_counter() - t_load)

    def summary(self) -> str:
        return (f"{len(self.train)} training frames from {len(self.train_motions)} motions, {len(self.val)} "
                f"validation frames from {len(self.val_motions)} ({', '.join(m.name for m in self.val_motions)}); "
                f"loaded in {self.load_seconds:.1f} s")

    def split(self) -> dict:
        return {"train": [m.name for m in self.train_motions], "validation": [m.name for m in self.val_motions]}
