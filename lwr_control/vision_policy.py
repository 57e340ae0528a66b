"""`cnn`: the thesis' CNN as a policy, guided by the camera alone.

At every new camera frame the convolutional layers and the windowed soft-argmax give the trash's
image position (nu, nv) and a confidence; the on-line filters (low-pass, jump rejection,
confidence gate) clean it. Every control tick the FC head maps (nu, nv, s) to the forcing terms:
the head is three small dense layers, evaluated in numpy because a torch call per 2 ms tick costs
more than the layers themselves. A lost object (confidence below the gate) raises, which the
control loop turns into a controlled stop.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from perception import FilterConfig, OnlineFilter, load_npz
from perception.preprocess import preprocess

from .policies import Observation


class CNNForcing:
    name = "cnn"
    needs_images = True

    def __init__(self, weights: str | Path, filters: FilterConfig = FilterConfig()):
        weights = Path(weights)
        if not weights.is_file():
            raise ValueError(f"weights file not found: {weights} (train one with 'lwr train')")
        # one thread: a 96x96 frame is too small to share, and evaluation runs one episode per core
        torch.set_num_threads(1)
        self.model = load_npz(weights).eval()
        self.size = int(self.model.input_size)
        self.filter = OnlineFilter(filters)
        layers = (self.model.fc1, self.model.fc2, self.model.out)
        self._head = [(layer.weight.detach().numpy().astype(float), layer.bias.detach().numpy().astype(float))
                      for layer in layers]
        self._frame = None
        self.position = np.zeros(2)
        self.confidence = 0.0

    def _perceive(self, image: np.ndarray) -> None:
        x = torch.from_numpy(preprocess(image, self.size))[None]
        with torch.no_grad():
            position, confidence = self.model.position_windowed(x)
        result = self.filter.update(position[0].numpy().astype(float), float(confidence[0]))
        if self.filter.lost:
            raise ValueError(f"object lost: confidence {result.confidence:.3f} below the gate")
        self.position, self.confidence = result.position, result.confidence

    def forcing(self, obs: Observation) -> np.ndarray:
        if obs.image is not self._frame:
            self._frame = obs.image
            self._perceive(obs.image)
        x = np.array([self.position[0], self.position[1], obs.s])
        (w1, b1), (w2, b2), (w3, b3) = self._head
        x = np.maximum(w1 @ x + b1, 0.0)
        x = np.maximum(w2 @ x + b2, 0.0)
        return w3 @ x + b3
