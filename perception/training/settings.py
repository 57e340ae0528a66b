"""What the training configurations (perception/training/cnn_config.py, convrnn_config.py) share:
field checks that name the field, the check of a stage name, the settings as a dict."""
from __future__ import annotations

import dataclasses

import numpy as np
import torch

from ..outputs import finite_number
from ..preprocess import Cover
from .frame_store import STORES


def need(config, ok: bool, name: str, what: str) -> None:
    """ValueError naming the config's field `name` unless `ok`."""
    if not ok:
        raise ValueError(f"{type(config).__name__}.{name} must be {what}, got {getattr(config, name)!r}")


def is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def is_pos(v) -> bool:
    return finite_number(v) and v > 0


def check_common(config) -> None:
    """The fields every training config has: the FC rates (a list becomes a tuple), seed, frames, load_workers,
    cover, device."""
    if isinstance(config.fc_lrs, list):
        object.__setattr__(config, "fc_lrs", tuple(config.fc_lrs))
    need(config, isinstance(config.fc_lrs, tuple) and len(config.fc_lrs) > 0 and all(is_pos(v) for v in config.fc_lrs),
         "fc_lrs", "a non-empty sequence of positive learning rates")
    need(config, is_int(config.seed) and config.seed >= 0, "seed", "a non-negative integer")
    need(config, config.frames in STORES, "frames", f"one of {STORES}")
    need(config, is_int(config.load_workers) and config.load_workers >= 0, "load_workers", "a non-negative integer")
    need(config, config.cover is None or isinstance(config.cover, Cover), "cover",
         "None or a perception.preprocess.Cover")
    try:
        torch.device(config.device)
    except (RuntimeError, TypeError):
        need(config, False, "device", "a torch device name such as 'cpu' or 'cuda'")


def check_stage(stage: str, stages: tuple[str, ...], what: str = "training stage") -> str:
    if stage not in stages:
        raise ValueError(f"unknown {what} {stage!r}; known: {stages}")
    return stage


def config_dict(config) -> dict:
    """The config as JSON-ready values (tuples as lists)."""
    d = dataclasses.asdict(config)
    d["fc_lrs"] = list(config.fc_lrs)
    if config.cover is not None:
        d["cover"]["colour"] = list(config.cover.colour)
    return d
