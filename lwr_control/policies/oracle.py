"""The oracle policies: they see the trash's true position (or follow a script), not the camera."""
from __future__ import annotations

import numpy as np

from dmp import DMP, TaskParameterizedGMR, interpolate_forcing

from .base import Observation, Policy


class ZeroForcing(Policy):
    """`straight`: F = 0, so the DMP moves on the straight line from H to G."""

    name = "straight"

    def forcing(self, obs: Observation) -> np.ndarray:
        return np.zeros(3)


class DemoForcing(Policy):
    """`demo`: the forcing terms fitted to one scripted demonstration, replayed open loop over s."""

    name = "demo"

    def __init__(self, dmp: DMP, t: np.ndarray, X: np.ndarray):
        s, F = dmp.fit_demo(t, X)
        self._F_of_s = interpolate_forcing(s, F)

    def forcing(self, obs: Observation) -> np.ndarray:
        return self._F_of_s(obs.s)


class TeacherForcing(Policy):
    """`teacher`: the task-parameterized GMR fed with the trash's true current position (an oracle)."""

    name = "teacher"

    def __init__(self, teacher: TaskParameterizedGMR):
        self.teacher = teacher

    def forcing(self, obs: Observation) -> np.ndarray:
        return self.teacher.predict(obs.s, obs.trash_xy)
