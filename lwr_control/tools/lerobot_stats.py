"""The statistics LeRobot keeps per feature (meta/stats.json, and per episode in meta/episodes):
min, max, mean, std, count and the quantiles q01, q10, q50, q90, q99 (its normalisers read them).

Numbers are reduced over the frames, per component; images per colour channel over every pixel,
on LeRobot's 0-1 scale with the shape (3, 1, 1), from a 256-bin histogram per channel, so a long
video needs no frame kept in memory. `count` is the number of frames.
"""
from __future__ import annotations

import numpy as np

QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}


def numeric_stats(values: np.ndarray) -> dict:
    """Stats of (frames, components) values, per component, as JSON lists."""
    values = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    stats = {"min": values.min(axis=0), "max": values.max(axis=0), "mean": values.mean(axis=0),
             "std": values.std(axis=0)}
    stats.update({name: np.quantile(values, q, axis=0) for name, q in QUANTILES.items()})
    out = {k: v.tolist() for k, v in stats.items()}
    out["count"] = [len(values)]
    return out


def channel_histogram(image: np.ndarray) -> np.ndarray:
    """(3, 256) counts of each grey level per channel of an HxWx3 uint8 image."""
    return np.stack([np.bincount(image[..., c].ravel(), minlength=256) for c in range(3)])


def histogram_stats(hist: np.ndarray, frames: int) -> dict:
    """Stats of images from their summed channel histograms; a quantile is the lowest level whose
    cumulative share reaches it."""
    levels = np.arange(256) / 255.0
    total = hist.sum(axis=1)
    mean = hist @ levels / total
    std = np.sqrt(np.maximum(hist @ levels**2 / total - mean**2, 0.0))
    seen = hist > 0
    stats = {"min": levels[seen.argmax(axis=1)], "max": levels[255 - seen[:, ::-1].argmax(axis=1)],
             "mean": mean, "std": std}
    share = np.cumsum(hist, axis=1) / total[:, None]
    stats.update({name: levels[(share >= q - 1e-12).argmax(axis=1)] for name, q in QUANTILES.items()})
    out = {k: v.reshape(3, 1, 1).tolist() for k, v in stats.items()}
    out["count"] = [frames]
    return out
