from safety.checks.base import CommandCheck, MeasurementCheck, TargetCheck
from safety.checks.finite import FiniteCheck
from safety.checks.following import FollowingErrorCheck
from safety.checks.position import PositionLimitCheck
from safety.checks.rate import RateCheck
from safety.checks.watchdog import SLOWDOWN_S, Watchdog
from safety.checks.workspace import MeasuredWorkspaceCheck, WorkspaceBox, WorkspaceCheck

__all__ = [
    "CommandCheck",
    "FiniteCheck",
    "FollowingErrorCheck",
    "MeasuredWorkspaceCheck",
    "MeasurementCheck",
    "PositionLimitCheck",
    "RateCheck",
    "TargetCheck",
    "SLOWDOWN_S",
    "Watchdog",
    "WorkspaceBox",
    "WorkspaceCheck",
]
