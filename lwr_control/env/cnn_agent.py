"""The shipped `cnn` policy as an agent of SweepEnv: perception's predictor on the observed image.

It does what policies/cnn.py and the activation check (episode/activation.py) do inside `lwr eval`,
from the observation alone: at reset it perceives the first image until the position holds (the
scene is still, so the activation's frames are that image again; exact for scenes without sensor
noise), then every new image (a new info["frame_time"]) updates the filtered position, and each
step's forcing is the FC head at that position and the observed clock s. A refused activation
gives non-finite forcing, which stops the arm.
"""
from __future__ import annotations

import numpy as np

from perception import FilterConfig, load_model

from ..episode.activation import MAX_FRAMES, held_position
from ..policies import Percept


class CNNAgent:
    def __init__(self, weights=None, filters: FilterConfig = FilterConfig()):
        """`weights` None: the shipped marker model (perception.shipped)."""
        self.predictor = load_model(weights, filters)
        self.position, self.refused, self._frame_t = np.zeros(2), None, None

    def reset(self, obs: dict, info: dict) -> None:
        """A new episode: forget the filtered position, then the activation check on the first image."""
        self.predictor.reset()
        self.position = np.zeros(2)
        self.refused = held_position(self._perceive, [obs["image"]] * MAX_FRAMES)
        self._frame_t = None

    def act(self, obs: dict, info: dict) -> np.ndarray:
        """The forcing terms for the next camera period."""
        if self.refused is not None:
            return np.full(3, np.nan)
        if info["frame_time"] != self._frame_t:
            self._frame_t = info["frame_time"]
            self._perceive(obs["image"])
        return self.predictor.head(self.position, float(obs["s"][0]))

    def _perceive(self, view: np.ndarray) -> Percept | None:
        position, confidence, lost = self.predictor.locate_view(view)
        if lost:
            return None
        self.position = position
        return Percept(position, confidence)
