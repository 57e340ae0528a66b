"""The command gate between the control loop and the arm (ruckig, numpy and numba only).

It never imports the robot stack: limits and forward kinematics are handed in.
"""

from safety.audit import Audit, audit_commands
from safety.braking import BrakeProfile, braking_time_and_distance
from safety.checks import WorkspaceBox, WorkspaceCheck
from safety.gate import SafetyGate
from safety.limits import JointLimits, lwr4plus_limits
from safety.records import FAULT_PREFIX, LIMITED, OK, STOPPED, STOPPING, Command, JointState, StopRecord, fault
from safety.stop_hook import StopServer, default_stop_path, press_stop

__all__ = [
    "FAULT_PREFIX",
    "LIMITED",
    "OK",
    "STOPPED",
    "STOPPING",
    "Audit",
    "BrakeProfile",
    "Command",
    "JointLimits",
    "JointState",
    "SafetyGate",
    "StopRecord",
    "StopServer",
    "WorkspaceBox",
    "WorkspaceCheck",
    "audit_commands",
    "braking_time_and_distance",
    "default_stop_path",
    "fault",
    "lwr4plus_limits",
    "press_stop",
]
