"""Keeps the tool inside a box above the table.

Checked on the candidate command and on where its brake comes to rest, with
forward kinematics handed in by the caller. A candidate whose rest pose would
leave the box latches a stop from the current state, whose rest pose was
inside the box: the arm comes to rest inside it. Between those poses the
joints move a short way along jerk-limited curves; their tool path is not
checked point by point, so keep the box a few millimetres inside anything
hard.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from safety.braking import BrakeProfile
from safety.checks.base import CommandCheck, MeasurementCheck
from safety.records import JointState


@dataclass(frozen=True)
class WorkspaceBox:
    """Axis-aligned box (m) in the frame forward kinematics reports in."""

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        lower = np.array(self.lower, dtype=float)
        upper = np.array(self.upper, dtype=float)
        if lower.shape != (3,) or upper.shape != (3,) or not np.all(lower < upper):
            raise ValueError(f"WorkspaceBox: need lower < upper, 3 values each, got {lower} and {upper}")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "_bounds", tuple(zip(lower.tolist(), upper.tolist())))

    @classmethod
    def above_table(cls, x, y, table_z: float, height: float, contact_allowance: float = 0.005) -> WorkspaceBox:
        """x, y: (min, max) over the table; the tool may go ``contact_allowance``
        below the table surface (a sweeper presses on it) and ``height`` above."""
        return cls(
            np.array([x[0], y[0], table_z - contact_allowance]),
            np.array([x[1], y[1], table_z + height]),
        )

    def contains(self, p: np.ndarray) -> bool:
        # plain comparisons: numpy's all() costs microseconds per call on this every-tick path
        (x, y, z), ((x0, x1), (y0, y1), (z0, z1)) = p.tolist(), self._bounds
        return x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1


class WorkspaceCheck(CommandCheck):
    name = "workspace"
    latches = True

    def __init__(self, fk: Callable[[np.ndarray], np.ndarray], box: WorkspaceBox):
        self.fk = fk
        self.box = box

    def inside(self, q) -> bool:
        """Whether the tool at joint angles q lies in the box."""
        p = self.fk(np.asarray(q, dtype=float))
        if not (type(p) is np.ndarray and p.shape == (3,) and p.dtype == np.float64):  # else convert
            p = np.asarray(p, dtype=float).reshape(-1)
        return p.shape == (3,) and self.box.contains(p)

    def admits(self, candidate: JointState, brake: BrakeProfile) -> bool:
        return self.inside(candidate.q) and self.inside(brake.q_stop)


class MeasuredWorkspaceCheck(MeasurementCheck):
    """The measured tool must be inside the box too: commands inside it say nothing of an arm
    pushed or dragged out of it."""

    name = "measured-workspace"

    def __init__(self, workspace: WorkspaceCheck):
        self.workspace = workspace

    def fault(self, q_measured: np.ndarray, commanded: JointState) -> str | None:
        if q_measured.shape != commanded.q.shape:
            return f"unreadable joint measurement {q_measured}"
        if self.workspace.inside(q_measured):
            return None
        tool = np.asarray(self.workspace.fk(q_measured), dtype=float).round(4).tolist()
        return f"the measured tool at {tool} m is outside the workspace box"
