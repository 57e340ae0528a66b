"""The three kinds of check the gate composes."""

from __future__ import annotations

import abc

import numpy as np

from safety.braking import BrakeProfile
from safety.records import JointState, Target


class TargetCheck(abc.ABC):
    """Judges the target before it is followed; a failure latches a controlled stop."""

    name: str

    @abc.abstractmethod
    def fault(self, target: Target, t: float) -> str | None:
        """A message saying what is wrong with the target at gate time t, or None."""

    def rearm(self, q: np.ndarray) -> None:
        """Called when the gate (re)starts following targets from rest at q."""


class CommandCheck(abc.ABC):
    """Judges a candidate command, with the brake that would follow it, before it is sent."""

    name: str
    latches: bool
    """True: a rejection is a fault that latches a controlled stop. False: the
    gate brakes for this tick and follows the target again once it can."""

    @abc.abstractmethod
    def admits(self, candidate: JointState, brake: BrakeProfile) -> bool:
        """Whether the candidate may be sent: it and its brake to rest stay acceptable."""


class MeasurementCheck(abc.ABC):
    """Judges what the arm did: the joints measured this tick against the last command."""

    name: str

    @abc.abstractmethod
    def fault(self, q_measured: np.ndarray, commanded: JointState) -> str | None:
        """A message saying how the measured arm departs from its command, or None."""

    def rearm(self, q: np.ndarray) -> None:
        """Called when the gate (re)starts following targets from rest at q."""
