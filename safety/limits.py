"""Joint limits of the arm, and the defaults chosen for the KUKA LWR 4+."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _vector(name: str, value, n: int | None) -> np.ndarray:
    array = np.array(value, dtype=float).reshape(-1)
    if n is not None and array.shape != (n,):
        raise ValueError(f"JointLimits.{name}: expected {n} values, got {array.shape[0]}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"JointLimits.{name}: values must be finite, got {array}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class JointLimits:
    """Position (rad), velocity (rad/s), acceleration (rad/s^2) and jerk (rad/s^3) limits.

    Velocity, acceleration and jerk limits are symmetric magnitudes.
    """

    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    j_max: np.ndarray

    def __post_init__(self) -> None:
        n = np.size(self.q_min)
        for name in ("q_min", "q_max", "v_max", "a_max", "j_max"):
            object.__setattr__(self, name, _vector(name, getattr(self, name), n))
        if n == 0:
            raise ValueError("JointLimits: at least one joint is needed")
        if np.any(self.q_min >= self.q_max):
            raise ValueError(f"JointLimits: q_min must be below q_max, got {self.q_min} and {self.q_max}")
        for name in ("v_max", "a_max", "j_max"):
            if np.any(getattr(self, name) <= 0.0):
                raise ValueError(f"JointLimits.{name}: values must be positive, got {getattr(self, name)}")

    @property
    def dof(self) -> int:
        return self.q_min.shape[0]


def lwr4plus_limits() -> JointLimits:
    """Limits for a KUKA LWR 4+ sweeping a table (joints A1, A2, E1, A3, A4, A5, A6).

    Position and velocity limits are the vendor's data-sheet values (the
    URDF in urdf/ carries them too): +-170/120/170/120/170/120/170 deg and
    110/110/128/128/204/184/184 deg/s.

    No public acceleration or jerk limits exist, so these are choices:

    - a_max = v_max / 0.4 s (4.8 to 8.9 rad/s^2): every joint reaches its top
      speed in 0.4 s, short against a sweep of several seconds, so the DMP's
      motion is not visibly lagged; the teach-mode 0.5-0.8 rad/s^2 would need
      3-4 s to reach the data sheet's speeds. A rough check against the
      drives: A1 with the arm stretched out sees about 4 kg m^2, so
      4.8 rad/s^2 asks ~20 N m of its 176 N m.
    - j_max = a_max / 0.1 s (48 to 89 rad/s^3): full acceleration builds up in
      0.1 s. The LWR's joints are elastic (harmonic drives with torque
      sensors): much steeper ramps shake the arm, much flatter ones lengthen
      every stop.

    With these, a controlled stop from full speed takes v/a + a/j = 0.5 s and
    travels about half of v times that (0.48 rad for A1); see
    :func:`safety.braking_time_and_distance`.
    """
    deg = np.pi / 180.0
    q_lim = np.array([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0]) * deg
    v_max = np.array([110.0, 110.0, 128.0, 128.0, 204.0, 184.0, 184.0]) * deg
    a_max = v_max / 0.4
    j_max = a_max / 0.1
    return JointLimits(-q_lim, q_lim, v_max, a_max, j_max)
