"""The weights that ship in the package, by object (torch-free, so the control code can name them cheaply).

The thesis trained two models: one for its single marker object and one for several real objects;
every object other than the marker gets the real-objects model.
"""
from __future__ import annotations

from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent / "data"
MARKER = "marker"
SHIPPED_WEIGHTS = {"marker": DATA_DIR / "cnn_marker.npz", "real objects": DATA_DIR / "cnn_real.npz"}
SHIPPED_CONVRNN = DATA_DIR / "convrnn_marker.npz"   # the thesis trained its CONVRNN on the marker only
SHIPPED_DETECTOR = DATA_DIR / "sort_detector.npz"  # the sort task's detector: one map per object kind


def shipped_weights(object_name: str = MARKER) -> Path:
    """The shipped CNN weights for a trash object: the marker model or the real-objects model."""
    if not isinstance(object_name, str) or not object_name:
        raise ValueError(f"object name must be a non-empty string, got {object_name!r}")
    return SHIPPED_WEIGHTS[MARKER if object_name == MARKER else "real objects"]
