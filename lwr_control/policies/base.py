"""Policies: what gives the DMPs their forcing terms F (x, y, yaw) each tick.

Each has one verb, `forcing(obs) -> (3,)`, where obs carries the phase s, the latest camera frame
and the trash's true position (for the oracle policies). A policy that looks at the camera
(`uses_camera`) also has `perceive(image) -> Percept | None`, which the control loop calls once
per new frame (timed apart from the tick): the 640x480 frame, or for a policy with a `crop` that crop of it rendered
on its own (world/camera.py). None means no answer this frame (a timeout), which
ages the perception for the watchdog, and an exception stops the arm.
"""
from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from ..world.camera import Crop


@dataclass
class Observation:
    """What a policy may look at this tick: the clock, the latest camera frame, the true trash."""

    t: float
    s: float
    image: np.ndarray | None
    trash_xy: np.ndarray


@dataclass(frozen=True)
class Percept:
    """What perception made of one frame: the filtered image position (normalized) and its confidence."""

    position: np.ndarray
    confidence: float


class Policy(abc.ABC):
    """The interface every policy has; the oracle ones use only `name` and `forcing`."""

    name: str
    uses_camera: bool = False
    """True: `perceive` is called with every new camera frame (and frames are rendered for it)."""
    crop: Crop | None = None
    """The crop of the frame `perceive` takes instead of the frame; None: the frame."""

    @abc.abstractmethod
    def forcing(self, obs: Observation) -> np.ndarray:
        """The forcing terms F (3,) for this tick."""

    def perceive(self, image: np.ndarray) -> Percept | None:
        """A new camera frame (or its crop, see `crop`); called only for a policy that `uses_camera` (which overrides it)."""
        raise TypeError(f"the {self.name} policy does not look at the camera")

    def close(self) -> None:
        """Release what the policy holds (a socket, for a remote one)."""
