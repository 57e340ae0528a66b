"""The ConvRNN's probe: the position step's linear readout R^32 -> R^2 of the LSTM outputs (the
normalized trash position), trained with the encoder (perception/training/convrnn.py) and kept
beside the weights as plain arrays for the convrnn policy (lwr_control/policies/convrnn.py)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from ..models import ConvRNN
from ..outputs import atomic_write
from ..weights import NPZ_ERRORS


def probe_path(weights) -> Path:
    """Where the probe of a weights file lies: beside it, `<name>.probe.npz`."""
    weights = Path(weights)
    return weights.with_name(weights.name.removesuffix(".npz") + ".probe.npz")


def make_probe(seed: int) -> nn.Linear:
    """The position step's extra layer, R^32 -> R^2 (LSTM outputs -> normalized position), seeded."""
    probe = nn.Linear(2 * ConvRNN.HIDDEN, 2)
    g = torch.Generator().manual_seed(seed + 7919)
    with torch.no_grad():
        nn.init.xavier_uniform_(probe.weight, generator=g)
        probe.bias.zero_()
    return probe


def save_probe(probe: nn.Linear, path) -> None:
    """The probe's weight (2, 32) and bias (2,) as plain arrays (.npz, no pickle), written atomically."""
    arrays = {"weight": probe.weight.detach().cpu().double().numpy(),
              "bias": probe.bias.detach().cpu().double().numpy()}

    def write(p: Path):
        with open(p, "wb") as f:
            np.savez(f, **arrays)
    atomic_write(Path(path), write)


def load_probe(path) -> tuple[np.ndarray, np.ndarray]:
    """(weight (2, 32), bias (2,)) from save_probe's file; nu, nv = weight @ encoding + bias."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"probe file not found: {path} (lwr train --model convrnn writes it beside the weights)")
    try:
        with np.load(path, allow_pickle=False) as archive:
            weight, bias = archive["weight"].astype(float), archive["bias"].astype(float)
    except NPZ_ERRORS as exc:
        raise ValueError(f"{path}: not a readable probe file ({type(exc).__name__}: {exc})") from exc
    if weight.shape != (2, 2 * ConvRNN.HIDDEN) or bias.shape != (2,):
        raise ValueError(f"{path}: probe weight {weight.shape} and bias {bias.shape}, "
                         f"expected (2, {2 * ConvRNN.HIDDEN}) and (2,)")
    return weight, bias
