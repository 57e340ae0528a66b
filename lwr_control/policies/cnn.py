"""`cnn`: the thesis' CNN as a policy, guided by the camera alone.

At every new camera frame (`perceive`) the convolutional layers and the windowed soft-argmax give
the trash's image position (nu, nv) and a confidence, which the on-line filters clean; every
control tick (`forcing`) the FC head maps the latest (nu, nv) and s to the forcing terms (in numpy,
see perception.inference). A frame whose confidence is below the gate (the object lost, or hidden
for a moment under the blade or a hand) is no answer: the perception ages, the forcing keeps the
last position, the DMP's clock stops (episode/stepper.py) and the gate's watchdog holds the still
arm, then stops it once no frame has been confident for the perception timeout (0.2 s, 6 frames)
and `gate.max_hold` (1 s), as it does when the camera freezes.

It looks at the network's square of the frame rendered on its own (world/camera.network_crop).
"""
from __future__ import annotations

import numpy as np

from perception import FilterConfig, load_model

from ..world.camera import network_crop
from .base import Observation, Percept, Policy


class CNNForcing(Policy):
    name = "cnn"
    uses_camera = True

    def __init__(self, weights, filters: FilterConfig = FilterConfig(), crop_render: bool = True):
        """`crop_render` False: perceive the whole frame (the crop cut from it), as before the crop render."""
        self.predictor = load_model(weights, filters)
        self.model = self.predictor.model
        if crop_render:
            self.crop = network_crop(self.predictor.input_size)
        self.position = np.zeros(2)
        self.confidence = 0.0

    def perceive(self, image: np.ndarray) -> Percept | None:
        locate = self.predictor.locate if self.crop is None else self.predictor.locate_crop
        position, confidence, lost = locate(image)
        self.confidence = confidence
        if lost:
            return None
        self.position = position
        return Percept(position, confidence)

    def forcing(self, obs: Observation) -> np.ndarray:
        return self.predictor.head(self.position, obs.s)
