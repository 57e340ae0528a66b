"""On-line filtering of predicted (nu, nv) positions, thesis 2.3.3 "Optimization after training".

Each stage can be switched off; OnlineFilter applies them in this order to every new prediction:

1. Confidence gate: a prediction whose confidence is below `min_confidence` is flagged lost
   (the control loop stops on it); it changes no state.
2. Jump rejection ("Avoiding jumping"): a prediction farther than `max_jump_px` pixels of a
   200x200 frame (0.01 normalized each) from the last accepted one, in either axis (the thesis
   bounds the absolute difference), is discarded and the previous output kept. A jump that the
   next predictions confirm (`confirm_frames` in a row, each within the bound of the one before)
   is accepted: the object truly moved, as when a person pushes it, and holding the old position
   longer would steer the arm to where the trash was. Inconsistent jumps are accepted only after
   `max_rejections` consecutive rejections (the first fix was wrong, and waiting longer would
   never re-acquire it). A confirmed move glides there through the low-pass, since a step in
   the position is a step in the forcing terms and so in the DMP's acceleration; re-acquisition
   restarts the low-pass at the new position (the old one was wrong).
3. Low-pass, eq. (2.17): p = alpha * p_current + (1 - alpha) * p_prev, p_prev the previous output.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .coords import PIXELS_200_PER_UNIT


@dataclass(frozen=True)
class FilterConfig:
    smoothing: bool = True
    alpha: float = 0.3
    jump_rejection: bool = True
    max_jump_px: float = 5.0
    confirm_frames: int = 3
    max_rejections: int = 15
    confidence_gate: bool = True
    # window-mass confidence: 0.042 for a flat map (perception.softargmax); the shipped marker model gave
    # >= 0.976 on every frame showing the trash and a median of 0.14 (p99 0.66) on frames without it
    # (120 frames each, teacher sweeps from inside and around the region): 0.5 lies between them
    min_confidence: float = 0.5

    def __post_init__(self):
        if not 0.0 < self.alpha <= 1.0:
            raise ValueError(f"FilterConfig.alpha must be in (0, 1], got {self.alpha}")
        if not self.max_jump_px > 0:
            raise ValueError(f"FilterConfig.max_jump_px must be positive, got {self.max_jump_px}")
        for name in ("confirm_frames", "max_rejections"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"FilterConfig.{name} must be an integer >= 1, got {value!r}")
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ValueError(f"FilterConfig.min_confidence must be in [0, 1], got {self.min_confidence}")

    @property
    def max_jump(self) -> float:
        """The jump bound in normalized units."""
        return self.max_jump_px / PIXELS_200_PER_UNIT


def low_pass(current: np.ndarray, previous: np.ndarray, alpha: float) -> np.ndarray:
    """Eq. (2.17)."""
    return alpha * current + (1.0 - alpha) * previous


def is_jump(current: np.ndarray, previous: np.ndarray, max_jump: float) -> bool:
    """Whether either coordinate moved by more than max_jump (normalized units)."""
    return bool(np.max(np.abs(current - previous)) > max_jump)


class FilterResult(NamedTuple):
    position: np.ndarray   # (2,) filtered (nu, nv)
    confidence: float      # the prediction's confidence, passed through
    accepted: bool         # whether this prediction entered the output


class OnlineFilter:
    """Stateful composition of the three stages; `lost` says whether the last prediction failed the gate."""

    def __init__(self, config: FilterConfig = FilterConfig()):
        self.config = config
        self.reset()

    def reset(self) -> None:
        self._output: np.ndarray | None = None
        self._last_accepted: np.ndarray | None = None
        self._rejections = 0
        self._candidate: np.ndarray | None = None
        self._confirmations = 0
        self.lost = False

    def update(self, position, confidence: float = 1.0) -> FilterResult:
        c = self.config
        position = np.asarray(position, dtype=float).reshape(2)
        confidence = float(confidence)
        self.lost = c.confidence_gate and confidence < c.min_confidence
        if self.lost:
            return FilterResult(self._held(position), confidence, False)
        if self._output is None:
            return self._accept(position, confidence, restart=True)
        if c.jump_rejection and is_jump(position, self._last_accepted, c.max_jump):
            self._rejections += 1
            consistent = self._candidate is not None and not is_jump(position, self._candidate, c.max_jump)
            self._confirmations = self._confirmations + 1 if consistent else 1
            self._candidate = position
            if self._confirmations >= c.confirm_frames:
                return self._accept(position, confidence, restart=False)
            if self._rejections < c.max_rejections:
                return FilterResult(self._output.copy(), confidence, False)
            return self._accept(position, confidence, restart=True)
        return self._accept(position, confidence, restart=False)

    def _held(self, position: np.ndarray) -> np.ndarray:
        """The output to report for an unaccepted prediction: the previous one, if any."""
        return (position if self._output is None else self._output).copy()

    def _accept(self, position: np.ndarray, confidence: float, restart: bool) -> FilterResult:
        smooth = self.config.smoothing and not restart
        self._output = low_pass(position, self._output, self.config.alpha) if smooth else position.copy()
        self._last_accepted = position
        self._rejections = self._confirmations = 0
        self._candidate = None
        return FilterResult(self._output.copy(), confidence, True)
