from safety.checks.base import CommandCheck, TargetCheck
from safety.checks.finite import FiniteCheck
from safety.checks.position import PositionLimitCheck
from safety.checks.rate import RateCheck
from safety.checks.watchdog import Watchdog
from safety.checks.workspace import WorkspaceBox, WorkspaceCheck

__all__ = [
    "CommandCheck",
    "FiniteCheck",
    "PositionLimitCheck",
    "RateCheck",
    "TargetCheck",
    "Watchdog",
    "WorkspaceBox",
    "WorkspaceCheck",
]
