"""`convrnn`: the thesis' first network (Fig. 2.6) as a policy, guided by the camera alone.

The network runs in perception/convrnn_inference.py: `perceive` locates each new frame (the
encoding, the probe's position, the maps' confidence), `forcing` evaluates the head at the clock.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from perception.convrnn_inference import ConvRNNPredictor

from .base import Observation, Percept, Policy


class ConvRNNForcing(Policy):
    name = "convrnn"
    uses_camera = True

    def __init__(self, weights: str | Path):
        self.predictor = ConvRNNPredictor(weights)

    def perceive(self, image: np.ndarray) -> Percept:
        """One camera frame (480x640x3 uint8 RGB) -> the probe's position and the maps' confidence."""
        position, confidence = self.predictor.locate(image)
        return Percept(position, confidence)

    def forcing(self, obs: Observation) -> np.ndarray:
        return self.predictor.head(obs.s)
