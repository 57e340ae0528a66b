"""The weights that ship in the package, by object (torch-free, so the control code can name them cheaply).

The thesis trained two models: one for its single marker object and one for several real objects.
"""
from __future__ import annotations

from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent / "data"
MARKER = "marker"
SHIPPED_WEIGHTS = {"marker": DATA_DIR / "cnn_marker.npz"}


def shipped_weights(object_name: str = MARKER) -> Path:
    """The shipped CNN weights for a trash object."""
    if object_name not in SHIPPED_WEIGHTS:
        raise ValueError(f"no shipped weights for object {object_name!r}; known: {sorted(SHIPPED_WEIGHTS)}")
    return SHIPPED_WEIGHTS[object_name]
