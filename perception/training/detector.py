"""Training the object detector (perception/detector.py) on labelled views.

The data (lwr_control/sort/detector_data.py makes it; write_detector_data, read_detector_data
store it) are network views (N, S, S, 3) uint8, per kind the label's normalized position (N, K, 2)
and whether it is in view (N, K), and each frame's episode. For every frame and kind the loss is
the cross-entropy of the detector's P_k (the map's H W pixels and "absent") with a target that puts
the kind's mass on a Gaussian of SIGMA map pixels around its label when it is in view, on "absent"
when not:

    L = - mean over frames and kinds of  sum_j target_kj log P_kj

The Gaussian target makes the windowed soft-argmax of a trained map land on the label between
pixels. Every VALIDATE-th episode is held out (with fewer episodes, the last): after each epoch its
frames give the position error (pixels of a 200x200 frame, on kinds in view), the presence
accuracy and the share of kinds in view put in the right map (arg-max of the kind's map within 3
pixels of its label). Adam, a cosine-decayed learning rate, shuffled by the seed; a checkpoint
after every epoch (checkpoints.py), which a run of the same settings resumes.
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import torch

from ..coords import PIXELS_200_PER_UNIT
from ..detector import ObjectDetector
from ..grid import coordinate_grid
from ..inference import window_for
from ..outputs import atomic_write
from ..preprocess import cover_as_dict, cover_from_dict
from ..weights import NPZ_ERRORS, save_npz
from .checkpoints import resume_stage, save_checkpoint
from .data import normalise

DATA_KEYS = ("views", "positions", "present", "episode", "kinds", "cover")
SIGMA = 1.0      # map pixels: the target's spread around the label
VALIDATE = 10    # every 10th episode is held out
STAGE = "detector"


def write_detector_data(path: Path, data: dict) -> None:
    """The labelled views (the module's arrays, `cover` a preprocess.Cover or None) as one .npz,
    written under a temporary name and renamed when complete."""
    cover = json.dumps(None if data["cover"] is None else cover_as_dict(data["cover"]))
    arrays = {**{k: data[k] for k in DATA_KEYS[:-1]}, "cover": np.array(cover)}
    atomic_write(path, lambda tmp: np.savez_compressed(tmp, **arrays))


def read_detector_data(path: Path) -> dict:
    """What write_detector_data wrote, checked: a ValueError names the file and what is wrong."""
    try:
        archive = np.load(path, allow_pickle=False)
        with archive:
            data = {k: archive[k] for k in DATA_KEYS if k in archive.files}
    except (*NPZ_ERRORS, AttributeError) as exc:
        raise ValueError(f"{path}: not a readable detector data file ({type(exc).__name__})") from None
    missing = [k for k in DATA_KEYS if k not in data]
    if missing:
        raise ValueError(f"{path}: not detector data (no {', '.join(missing)}); write it with 'lwr sort-detector data'")
    single = [key for key in DATA_KEYS[:-1] if data[key].ndim == 0]
    if single:
        raise ValueError(f"{path}: {', '.join(single)} hold(s) one value, not one per frame or kind")
    if data["positions"].dtype.kind != "f" or data["present"].dtype.kind not in "biu":
        raise ValueError(f"{path}: 'positions' must hold numbers and 'present' true or false, got "
                         f"{data['positions'].dtype} and {data['present'].dtype}")
    n, k = len(data["views"]), len(data["kinds"])
    views = data["views"]
    if (views.dtype != np.uint8 or views.ndim != 4 or views.shape[1] != views.shape[2] or views.shape[3] != 3
            or data["positions"].shape != (n, k, 2) or data["present"].shape != (n, k) or data["episode"].shape != (n,)):
        raise ValueError(f"{path}: the arrays' shapes do not agree (views {views.shape}, positions "
                         f"{data['positions'].shape}, present {data['present'].shape}, episode {data['episode'].shape})")
    _check_labels(path, data)
    try:
        cover = json.loads(str(data["cover"]))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: 'cover' is not JSON ({exc})") from None
    data["cover"] = None if cover is None else cover_from_dict(cover, str(path))
    data["present"] = data["present"].astype(bool)
    return data


def _check_labels(path: Path, data: dict) -> None:
    """The labels a hand may have edited: a ValueError names the first frame or kind that is wrong."""
    kinds = [str(k) for k in data["kinds"]]
    if data["kinds"].dtype.kind != "U" or "" in kinds or len(set(kinds)) != len(kinds):
        raise ValueError(f"{path}: 'kinds' must be distinct object names, got {kinds}")
    positions, present = data["positions"], data["present"].astype(bool)
    # an object in view has its label in the view ([-1, 1] normalized); one out of view none that counts
    wrong = ~np.isfinite(positions).all(-1) | (present & (np.abs(positions) > 1.0).any(-1))
    if wrong.any():
        frame, kind = np.argwhere(wrong)[0]
        raise ValueError(f"{path}: frame {frame}: the position of {kinds[kind]} is "
                         f"{positions[frame, kind].tolist()}, not a point in the view")
    if data["episode"].dtype.kind not in "iu":
        raise ValueError(f"{path}: 'episode' must hold integers, got {data['episode'].dtype}")


def soft_targets(positions: torch.Tensor, present: torch.Tensor, size: int) -> torch.Tensor:
    """(N, K, 2) labels and (N, K) in view -> (N, K, size * size + 1) target distributions."""
    nu, nv = coordinate_grid(size, size)
    spread = SIGMA * 2.0 / size  # a map pixel is 2 / size in normalized units
    d2 = (nu - positions[..., 0, None, None]) ** 2 + (nv - positions[..., 1, None, None]) ** 2
    g = torch.exp(-d2 / (2 * spread ** 2)).flatten(2)
    g = g / g.sum(-1, keepdim=True).clamp_min(1e-12)
    p = present.to(g.dtype)[..., None]
    return torch.cat([g * p, 1 - p], dim=-1)


def detector_loss(model: ObjectDetector, images: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    logits, absent = model(images)
    scores = torch.cat([logits.flatten(2), absent[..., None]], dim=-1)
    return -(targets * torch.log_softmax(scores, dim=-1)).sum(-1).mean()


def _batch(views: np.ndarray, index) -> torch.Tensor:
    return normalise(torch.from_numpy(views[index]).permute(0, 3, 1, 2))


def evaluate(model: ObjectDetector, data: dict, index: np.ndarray) -> dict:
    """Position error (px of 200x200) and presence accuracy over the frames `index`."""
    window = window_for(model.input_size)
    errors, right_presence, right_map, n = [], 0, 0, 0
    model.eval()
    with torch.no_grad():
        for chunk in np.array_split(index, max(1, len(index) // 256)):
            positions, _, present = model.locate(_batch(data["views"], chunk), window)
            labels, seen = data["positions"][chunk], data["present"][chunk]
            error = np.linalg.norm(positions.numpy() - labels, axis=-1) * PIXELS_200_PER_UNIT
            errors.append(error[seen])
            right_presence += int(((present.numpy() > 0.5) == seen).sum())
            right_map += int((error[seen] < 3 * 200 / model.input_size).sum())
            n += seen.size
    errors = np.concatenate(errors)
    model.train()
    return {"position_error_px_mean": float(errors.mean()), "position_error_px_median": float(np.median(errors)),
            "presence_accuracy": right_presence / n, "in_right_map": float(right_map / max(1, len(errors)))}


def held_out(episodes: np.ndarray) -> np.ndarray:
    """Which frames are held out: those of every VALIDATE-th episode (where there is none, as with
    fewer episodes, the last)."""
    held = episodes % VALIDATE == VALIDATE - 1
    return held if held.any() else episodes == episodes.max()


def training_frames(data: dict) -> int:
    """How many frames are trained on (the episodes not held out); a ValueError where none are."""
    n = int((~held_out(data["episode"])).sum())
    if not n:
        raise ValueError("detector data: needs frames of at least two episodes (one is held out)")
    return n


def data_digest(data: dict) -> str:
    """The first 16 hex digits of a SHA-256 over the labelled views, so a checkpoint resumes on its
    own data only."""
    digest = hashlib.sha256()
    for key in ("views", "positions", "present", "episode"):
        digest.update(np.ascontiguousarray(data[key]).tobytes())
    digest.update(json.dumps([str(k) for k in data["kinds"]]).encode())
    return digest.hexdigest()[:16]


def train_detector(data: dict, out: Path, epochs: int = 15, batch: int = 64, lr: float = 3e-3, seed: int = 0,
                   progress=None, log=print) -> dict:
    """Train on `data` (read_detector_data), write the weights with the data's cover to `out` (.npz)
    and return the last validation figures with the history. `progress(epoch, batch_index,
    n_batches, loss)`."""
    kinds, size = [str(k) for k in data["kinds"]], int(data["views"].shape[1])
    training_frames(data)
    held = held_out(data["episode"])
    train_index, val_index = np.flatnonzero(~held), np.flatnonzero(held)
    model = ObjectDetector(kinds, size, seed)
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    generator = torch.Generator()
    identity = {"epochs": epochs, "batch": batch, "lr": lr, "seed": seed, "kinds": kinds, "size": size,
                "frames": int(len(held)), "data_sha256": data_digest(data)}
    ckpt = out.with_name(out.name + ".ckpt")
    history, done = resume_stage(ckpt, identity, None, {"model": model}, optimizer, generator, seed, STAGE, log)
    n_batches = math.ceil(len(train_index) / batch)
    positions, present = torch.from_numpy(data["positions"]), torch.from_numpy(data["present"])
    for epoch in range(done, epochs):
        for group in optimizer.param_groups:
            group["lr"] = lr * 0.5 * (1 + math.cos(math.pi * epoch / epochs))
        order = train_index[torch.randperm(len(train_index), generator=generator).numpy()]
        total = 0.0
        for b in range(n_batches):
            index = np.sort(order[b * batch:(b + 1) * batch])
            loss = detector_loss(model, _batch(data["views"], index),
                                 soft_targets(positions[index], present[index], size))
            if not torch.isfinite(loss):   # before the step spreads it to the weights and the checkpoint
                raise ValueError(f"detector training diverged: loss {loss.item()} in epoch {epoch + 1}, batch "
                                 f"{b + 1}; try a smaller --lr than {lr:g}")
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += loss.item()
            if progress:
                progress(epoch, b, n_batches, loss.item())
        history.append({"epoch": epoch + 1, "loss": total / n_batches, **evaluate(model, data, val_index)})
        log(" ".join(f"{k} {v:.4g}" for k, v in history[-1].items()))
        save_checkpoint(ckpt, STAGE, epoch + 1, {"model": model}, optimizer, generator, history, None, identity)
    atomic_write(out, lambda path: save_npz(model, path, data["cover"]))
    return {"history": history, "validation": history[-1], "train_frames": int(len(train_index)),
            "validation_frames": int(len(val_index))}
