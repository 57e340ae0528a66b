"""The object detector at inference: one frame's square -> every kind's position, confidence and presence.

The detector (detector.py) is run on the network's view of the frame's right square (rendered on
its own, preprocess.crop_view), with the cover its training frames had; positions are windowed
soft-argmaxes over the same window as the one-object network's (inference.window_for).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from .detector import ObjectDetector
from .inference import window_for
from .preprocess import Cover, crop_view, normalize
from .weights import load_weights, weights_cover


@dataclass(frozen=True)
class Detection:
    kind: str
    position: np.ndarray   # (nu, nv), normalized as coords.py
    confidence: float      # the window's share of the map's mass, [0, 1]
    present: float         # the probability that the kind is in view, [0, 1]


class _Locate(torch.nn.Module):
    def __init__(self, model: ObjectDetector, window: int):
        super().__init__()
        self.model, self.window = model, window

    def forward(self, x: torch.Tensor):
        return self.model.locate(x, self.window)


class DetectorPredictor:
    """An ObjectDetector for one frame at a time; stateless."""

    def __init__(self, model: ObjectDetector, cover: Cover | None = None, threads: int | None = 1):
        if not isinstance(model, ObjectDetector):
            raise ValueError(f"DetectorPredictor needs an ObjectDetector, got {type(model).__name__}")
        if threads is not None:  # one thread: a small frame is too small to share between cores
            torch.set_num_threads(threads)
        self.model, self.kinds, self.cover = model.eval(), model.kinds, cover
        self.input_size = int(model.input_size)
        example = torch.zeros(1, 3, self.input_size, self.input_size)
        with warnings.catch_warnings(), torch.no_grad():
            warnings.simplefilter("ignore")  # TorchScript's deprecation notice
            self._locate = torch.jit.freeze(torch.jit.trace(_Locate(model, window_for(self.input_size)).eval(),
                                                            example))

    def detect_view(self, view: np.ndarray) -> list[Detection]:
        """Every kind's detection in a network view (S, S, 3) uint8 (preprocess.crop_view)."""
        if np.shape(view) != (self.input_size, self.input_size, 3):
            raise ValueError(f"detect_view: expected a ({self.input_size}, {self.input_size}, 3) view, "
                             f"got {np.shape(view)}")
        with torch.no_grad():
            positions, confidence, present = self._locate(torch.from_numpy(normalize(view))[None])
        return [Detection(kind, positions[0, k].numpy().astype(float), float(confidence[0, k]), float(present[0, k]))
                for k, kind in enumerate(self.kinds)]

    def detect_crop(self, crop: np.ndarray) -> list[Detection]:
        """As detect_view, for the frame's right square rendered on its own (preprocess.crop_view)."""
        return self.detect_view(crop_view(crop, self.input_size, self.cover))


def load_detector(path: str | Path) -> DetectorPredictor:
    """A DetectorPredictor from a weights file written by `lwr sort-detector train`."""
    model = load_weights(path, ObjectDetector,
                         f"detector weights not found: {path} (train them with 'lwr sort-detector train')")
    return DetectorPredictor(model, weights_cover(path))
