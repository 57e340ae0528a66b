"""Perception: from camera frames to the task parameter, the trash's image position.

The torch-based names load on first use, so that importing the coordinate helpers (as the control
code does) does not pull in torch and OpenCV. The function preprocess is not exported
here: its name is also its submodule's, which Python binds on the package once imported; use
`from perception.preprocess import preprocess`.
"""
from importlib import import_module

from .coords import CROP_LEFT, CROP_SIZE, from_normalized, to_normalized
from .shipped import shipped_weights

_LAZY = {
    "FilterConfig": "filters", "FilterResult": "filters", "OnlineFilter": "filters",
    "coordinate_grid": "grid", "map_to_normalized": "grid", "normalized_to_map": "grid",
    "ConvRNN": "models", "ThesisCNN": "models",
    "Cover": "preprocess", "apply_cover": "preprocess", "preprocess_batch": "preprocess",
    "SpatialSoftArgmax": "softargmax", "soft_argmax": "softargmax", "windowed_soft_argmax": "softargmax",
    "load_npz": "weights", "save_npz": "weights",
    "Prediction": "inference", "Predictor": "inference", "load_model": "inference",
}

__all__ = ["CROP_LEFT", "CROP_SIZE", "from_normalized", "shipped_weights", "to_normalized"] + list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
