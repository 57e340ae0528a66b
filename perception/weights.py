"""Model weights as .npz files without pickle (the thesis saved 'npz' files).

The archive holds every state_dict entry as an array under its own name, plus `__model__`: a JSON
string {"class": ..., "config": {...}} from which load_npz rebuilds the model before loading, and
"cover" where the frames it learned from had one (the base marker's, preprocess.Cover): inference
must hide the same rectangle.
"""
from __future__ import annotations

import json
import zipfile
import zlib
from pathlib import Path

import numpy as np
import torch

from .detector import ObjectDetector
from .models import ConvRNN, ThesisCNN
from .preprocess import Cover, cover_as_dict, cover_from_dict

MODELS = {cls.__name__: cls for cls in (ThesisCNN, ConvRNN, ObjectDetector)}
META_KEY = "__model__"
# the camera's 480x480 crop is resized to the input size: far past it only costs memory (a 2048x2048
# map of the CNN's 32 channels is half a gigabyte)
MAX_INPUT_SIZE = 2048
# what a truncated or foreign .npz fails with in numpy's zip reader (a damaged header can claim an
# unsupported zip version), a missing entry or a cast
NPZ_ERRORS = (OSError, EOFError, KeyError, TypeError, ValueError, OverflowError, NotImplementedError,
              zipfile.BadZipFile, zlib.error)


class WeightsError(ValueError):
    """A weights file that load_npz cannot use; the message names the file."""


def save_npz(model: torch.nn.Module, path, cover: Cover | None = None) -> None:
    """Write the model's state and configuration (and the cover its frames had) to `path` (.npz)."""
    name = type(model).__name__
    if name not in MODELS:
        raise ValueError(f"save_npz: unsupported model class {name}; known: {sorted(MODELS)}")
    arrays = {key: value.detach().cpu().numpy() for key, value in model.state_dict().items()}
    meta = {"class": name, "config": model.config()}
    if cover is not None:
        meta["cover"] = cover_as_dict(cover)
    meta = json.dumps(meta)
    with open(path, "wb") as f:
        np.savez(f, **{META_KEY: np.array(meta)}, **arrays)


def load_weights(path, cls: type, missing: str) -> torch.nn.Module:
    """The model in the weights file `path`, which must be a `cls`; `missing`: the one line for a file
    that is not there (it says how to make one)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(missing)
    model = load_npz(path)
    if not isinstance(model, cls):
        raise ValueError(f"{path}: holds a {type(model).__name__}; this needs {cls.__name__} weights")
    return model


def weights_cover(path) -> Cover | None:
    """The cover recorded with the weights at `path` (None: the frames had none)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            meta = json.loads(str(archive[META_KEY]))
    except NPZ_ERRORS as exc:
        raise ValueError(f"{path}: not a readable weights file ({type(exc).__name__})") from exc
    return cover_from_dict(meta["cover"], str(path)) if isinstance(meta, dict) and "cover" in meta else None


def load_npz(path) -> torch.nn.Module:
    """Rebuild the model written by save_npz and load its weights."""
    path = Path(path)
    try:
        with open(path, "rb") as head:   # numpy takes any other file for a pickle, and says so
            magic = head.read(6)
        if magic and not magic.startswith((b"PK", b"\x93NUMPY")):
            raise WeightsError(f"{path}: not an .npz archive (weights are written by 'lwr train')")
        archive = np.load(path, allow_pickle=False)
        if not hasattr(archive, "files"):  # a single .npy array
            raise WeightsError(f"{path}: an .npy array, not an .npz archive written by save_npz")
        with archive:
            if META_KEY not in archive:
                raise WeightsError(f"{path}: no {META_KEY} entry; not written by save_npz")
            meta = json.loads(str(archive[META_KEY]))
            if not isinstance(meta, dict) or meta.get("class") not in MODELS:
                name = meta.get("class") if isinstance(meta, dict) else None
                raise WeightsError(f"{path}: unknown model class {name!r}; known: {sorted(MODELS)}")
            config = meta.get("config")
            size = config.get("input_size") if isinstance(config, dict) else None
            if not isinstance(size, int) or isinstance(size, bool) or not 1 <= size <= MAX_INPUT_SIZE:
                raise WeightsError(f"{path}: recorded input size {size!r} is not an integer in 1..{MAX_INPUT_SIZE}")
            model = MODELS[meta["class"]](**config)
            state = {key: torch.from_numpy(archive[key]) for key in archive.files if key != META_KEY}
        bad = [key for key, value in state.items() if value.is_floating_point() and not torch.isfinite(value).all()]
        if bad:
            raise WeightsError(f"{path}: non-finite values in {', '.join(bad)}")
        model.load_state_dict(state)
    except WeightsError:
        raise
    # or load_state_dict (whose message spans lines: one line here)
    except (*NPZ_ERRORS, RuntimeError) as exc:
        detail = " ".join(str(exc).split())
        raise ValueError(f"{path}: not a readable weights file ({type(exc).__name__}: {detail})") from exc
    return model
