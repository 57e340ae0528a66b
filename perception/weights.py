"""Model weights as .npz files without pickle (the thesis saved 'npz' files).

The archive holds every state_dict entry as an array under its own name, plus `__model__`: a JSON
string {"class": ..., "config": {...}} from which load_npz rebuilds the model before loading.
"""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import torch

from .models import ConvRNN, ThesisCNN

MODELS = {cls.__name__: cls for cls in (ThesisCNN, ConvRNN)}
META_KEY = "__model__"


class WeightsError(ValueError):
    """A weights file that load_npz cannot use; the message names the file."""


def save_npz(model: torch.nn.Module, path) -> None:
    """Write the model's state and configuration to `path` (.npz)."""
    name = type(model).__name__
    if name not in MODELS:
        raise ValueError(f"save_npz: unsupported model class {name}; known: {sorted(MODELS)}")
    arrays = {key: value.detach().cpu().numpy() for key, value in model.state_dict().items()}
    meta = json.dumps({"class": name, "config": model.config()})
    with open(path, "wb") as f:
        np.savez(f, **{META_KEY: np.array(meta)}, **arrays)


def load_npz(path) -> torch.nn.Module:
    """Rebuild the model written by save_npz and load its weights."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            if META_KEY not in archive:
                raise WeightsError(f"{path}: no {META_KEY} entry; not written by save_npz")
            meta = json.loads(str(archive[META_KEY]))
            if meta.get("class") not in MODELS:
                raise WeightsError(f"{path}: unknown model class {meta.get('class')!r}; known: {sorted(MODELS)}")
            model = MODELS[meta["class"]](**meta["config"])
            state = {key: torch.from_numpy(archive[key]) for key in archive.files if key != META_KEY}
        model.load_state_dict(state)
    except WeightsError:
        raise
    # a truncated or foreign file fails in numpy's zip reader, json or load_state_dict
    except (OSError, EOFError, KeyError, TypeError, ValueError, RuntimeError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: not a readable weights file ({type(exc).__name__}: {exc})") from exc
    return model
