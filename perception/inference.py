"""Inference with a trained ThesisCNN: a camera frame and the clock in, the task parameter and the
forcing terms out.

    model = load_model()               # the shipped marker weights; load_model(path) for others
    out = model.predict(frame, s)      # frame: 480x640x3 uint8 RGB, s: the DMP's clock

Per frame: preprocessing (crop, resize, normalise), the conv layers, the soft-argmax restricted to
a window around the strongest activation (41x41 pixels of a 200x200 map, scaled to the model's
input size) with its confidence, then the on-line filters (perception.filters). The FC head
F = W3 relu(W2 relu(W1 [nu, nv, s] + b1) + b2) + b3 runs compiled (numba) in float64: in a 500 Hz
control loop it is called every tick with the latest position (`head`), and a torch call (or
numpy's, per layer) costs more than its layers.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from numba import njit

from .coords import PIXELS_200_PER_UNIT
from .filters import FilterConfig, OnlineFilter
from .models import ThesisCNN
from .preprocess import Cover, crop_view, network_view, normalize
from .shipped import MARKER, shipped_weights
from .softargmax import DEFAULT_WINDOW
from .weights import load_weights, weights_cover



@njit(cache=True, nogil=True)
def _dense_relu(w, b, x, relu: bool):
    y = b.copy()
    for i in range(w.shape[0]):
        for k in range(w.shape[1]):
            y[i] += w[i, k] * x[k]
        if relu and y[i] < 0.0:
            y[i] = 0.0
    return y


@njit(cache=True, nogil=True)
def _head_forward(w1, b1, w2, b2, w3, b3, u, v, s):
    x = _dense_relu(w1, b1, np.array([u, v, s]), True)
    return _dense_relu(w3, b3, _dense_relu(w2, b2, x, True), False)


def to_px200(uv) -> np.ndarray:
    """Normalized [-1, 1) coordinates -> pixels of a 200x200 frame, [0, 200)."""
    return (np.asarray(uv, dtype=float) + 1.0) * PIXELS_200_PER_UNIT


def window_for(input_size: int) -> int:
    """The odd window (map pixels) that covers what 41 pixels cover on a 200x200 map."""
    return max(3, int(round(DEFAULT_WINDOW * input_size / 200.0)) | 1)


@dataclass(frozen=True)
class Prediction:
    uv: np.ndarray          # (2,) filtered (nu, nv), normalized to [-1, 1), u horizontal
    uv_px: np.ndarray       # (2,) the same in pixels of a 200x200 frame
    forcing: np.ndarray     # (3,) forcing terms of x, y, yaw at the clock s
    confidence: float       # window mass of the soft-argmax distribution, in [0, 1]
    lost: bool              # the confidence gate rejected this frame (the position is the previous one)


class Predictor:
    """A ThesisCNN with its on-line filters; stateful (the filters remember the last position)."""

    def __init__(self, model: ThesisCNN, filters: FilterConfig = FilterConfig(), cover: Cover | None = None,
                 threads: int | None = 1):
        if not isinstance(model, ThesisCNN):
            raise ValueError(f"Predictor needs a ThesisCNN, got {type(model).__name__}")
        if threads is not None:  # one thread: a small frame is too small to share between cores
            torch.set_num_threads(threads)
        self.model = model.eval()
        self.input_size = int(model.input_size)
        self.window = window_for(self.input_size)
        self._locate = _compiled_locate(model, self.input_size, self.window)
        self.cover = cover
        self.filter = OnlineFilter(filters)
        layers = (model.fc1, model.fc2, model.out)
        self._head = [(layer.weight.detach().double().numpy(), layer.bias.detach().double().numpy())
                      for layer in layers]

    def reset(self) -> None:
        """Forget the filtered position (a new episode)."""
        self.filter.reset()

    def raw(self, frame: np.ndarray) -> tuple[np.ndarray, float]:
        """The unfiltered windowed soft-argmax position (2,) and its confidence for one frame."""
        return self.raw_view(network_view(frame, self.input_size, self.cover))

    def raw_view(self, view: np.ndarray) -> tuple[np.ndarray, float]:
        """As `raw`, for a frame already made the network's view (preprocess.network_view, with this
        predictor's input size and cover)."""
        if np.shape(view) != (self.input_size, self.input_size, 3):
            raise ValueError(f"raw_view: expected a ({self.input_size}, {self.input_size}, 3) view, got {np.shape(view)}")
        x = torch.from_numpy(normalize(view))[None]
        with torch.no_grad():
            position, confidence = self._locate(x)
        return position[0, 0].numpy().astype(float), float(confidence[0, 0])

    def locate(self, frame: np.ndarray) -> tuple[np.ndarray, float, bool]:
        """Filtered position (2,), confidence and whether the object is lost, for one new frame."""
        return self.locate_view(network_view(frame, self.input_size, self.cover))

    def locate_crop(self, crop: np.ndarray) -> tuple[np.ndarray, float, bool]:
        """As `locate`, for the frame's right square rendered on its own (preprocess.crop_view)."""
        return self.locate_view(crop_view(crop, self.input_size, self.cover))

    def locate_view(self, view: np.ndarray) -> tuple[np.ndarray, float, bool]:
        """As `locate`, for a frame already made the network's view (see raw_view)."""
        result = self.filter.update(*self.raw_view(view))
        return result.position, result.confidence, self.filter.lost

    def head(self, uv, s: float) -> np.ndarray:
        """The FC layers: forcing terms (3,) at position uv (normalized) and clock s."""
        (w1, b1), (w2, b2), (w3, b3) = self._head
        return _head_forward(w1, b1, w2, b2, w3, b3, float(uv[0]), float(uv[1]), float(s))

    def predict(self, frame: np.ndarray, s: float) -> Prediction:
        uv, confidence, lost = self.locate(frame)
        return Prediction(uv, to_px200(uv), self.head(uv, float(s)), confidence, lost)


class _Locate(torch.nn.Module):
    def __init__(self, model: ThesisCNN, window: int):
        super().__init__()
        self.model, self.window = model, window

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.model.softargmax.windowed(self.model.reduced_map(x), self.window)


def _compiled_locate(model: ThesisCNN, size: int, window: int):
    """The conv layers and the windowed soft-argmax, traced and frozen for one frame of the model's
    size: constant weights let TorchScript fold the biases and fuse each convolution with its ReLU,
    and the soft-argmax's few dozen small operations run without Python between them."""
    example = torch.zeros(1, 3, size, size)
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # TorchScript's deprecation notice
        return torch.jit.freeze(torch.jit.trace(_Locate(model, window).eval(), example))


def load_model(path: str | Path | None = None, filters: FilterConfig = FilterConfig(),
               object_name: str = MARKER, cover: Cover | None = None) -> Predictor:
    """A Predictor from a weights file written by `lwr train` (default: the shipped model for the object);
    `cover` None: the one recorded with the weights, if any."""
    path = shipped_weights(object_name) if path is None else Path(path)
    model = load_weights(path, ThesisCNN, f"weights file not found: {path} (train one with 'lwr train')")
    return Predictor(model, filters, cover if cover is not None else weights_cover(path))
