"""Inverse kinematics of any serial arm, on Pinocchio: damped least squares on the SE(3) error.

One iteration maps the frame's pose error to a joint step:

    e   = log6(T_frame(q)^-1 T_target)                  (6,)  twist in the frame, [v; w]
    dq  = J^T (J J^T + lambda^2 I)^-1 e  +  N k_p (q_posture - q)
    N   = I - J^T (J J^T + lambda^2 I)^-1 J              nullspace of the primary task
    lambda^2 = lambda_0^2 + lambda_s^2 (1 - w / w_0)^2   when w = sqrt(det(J J^T)) < w_0

The damping grows as the manipulability w falls, so the step stays bounded near singularities
(Nakamura & Hanafusa). Joint limits are hard: every returned configuration is clipped into them,
and the posture task pulls towards the middle of the range (or a given posture). No random
restarts: a result always continues from the seed, so consecutive ticks stay on one branch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from .robot import load_pinocchio


@dataclass(frozen=True)
class IKConfig:
    """Tuning of the solver; every value is checked in __post_init__."""

    damping: float = 1e-4            # lambda_0: keeps J J^T invertible everywhere
    singular_damping: float = 0.05   # lambda_s: added as manipulability drops below w0
    manipulability_threshold: float = 0.02  # w0
    posture_gain: float = 0.05       # k_p, per iteration / tick
    max_iterations: int = 300
    position_tolerance: float = 1e-5     # m
    orientation_tolerance: float = 1e-4  # rad
    max_step: float = 0.5            # rad per solve iteration (trust region)

    def __post_init__(self):
        for name in ("damping", "singular_damping", "manipulability_threshold", "position_tolerance",
                     "orientation_tolerance", "max_step"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"IKConfig.{name} must be a positive number, got {value!r}")
        if not (np.isfinite(self.posture_gain) and 0 <= self.posture_gain <= 1):
            raise ValueError(f"IKConfig.posture_gain must lie in [0, 1], got {self.posture_gain!r}")
        if int(self.max_iterations) != self.max_iterations or self.max_iterations < 1:
            raise ValueError(f"IKConfig.max_iterations must be a positive integer, got {self.max_iterations!r}")


@dataclass(frozen=True)
class IKInfo:
    """What a full solve reached."""

    converged: bool
    position_error: float     # m, at the returned configuration
    orientation_error: float  # rad
    iterations: int

    def as_dict(self) -> dict:
        return {"converged": self.converged, "position_error": self.position_error,
                "orientation_error": self.orientation_error, "iterations": self.iterations}


def _as_se3(T_target) -> pin.SE3:
    """The target as pin.SE3, checked: 16 finite values, a rotation block R with R R^T = I (to 1e-6)
    and det R > 0. Written for the 500 Hz path: on Python floats, since numpy's per-call overhead on
    a 4x4 matrix costs more than the arithmetic (11 -> 4 us a call)."""
    if isinstance(T_target, pin.SE3):
        T_target = T_target.homogeneous
    T = np.asarray(T_target, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"T_target must be a 4x4 homogeneous matrix, got shape {T.shape}")
    (a, b, c, x), (d, e, f, y), (g, h, i, z), (l0, l1, l2, l3) = T.tolist()
    # a sum of squares is finite only if every term is (NaN and inf propagate)
    if not math.isfinite(a * a + b * b + c * c + d * d + e * e + f * f + g * g + h * h + i * i
                         + x * x + y * y + z * z + l0 * l0 + l1 * l1 + l2 * l2 + l3 * l3):
        raise ValueError("T_target contains non-finite values (NaN or inf)")
    # |R R^T - I|^2 over all nine entries: the three diagonal terms and twice the three off-diagonal ones
    rr = ((a * a + b * b + c * c - 1.0) ** 2 + (d * d + e * e + f * f - 1.0) ** 2 + (g * g + h * h + i * i - 1.0) ** 2
          + 2.0 * ((a * d + b * e + c * f) ** 2 + (a * g + b * h + c * i) ** 2 + (d * g + e * h + f * i) ** 2))
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if not (rr < 1e-12 and det > 0):
        raise ValueError("T_target's rotation block is not a rotation matrix")
    return pin.SE3(T)


class IK:
    """Damped-least-squares IK of one frame of a fixed-base serial arm."""

    def __init__(self, model, frame: str, config: IKConfig = IKConfig(), posture=None):
        if not model.existFrame(frame):
            names = ", ".join(f.name for f in model.frames)
            raise ValueError(f"frame {frame!r} is not in the model; frames: {names}")
        self.model = model
        self.data = model.createData()
        self.frame = frame
        self.frame_id = model.getFrameId(frame)
        self.config = config
        self.q_min = np.array(model.lowerPositionLimit, dtype=float)
        self.q_max = np.array(model.upperPositionLimit, dtype=float)
        self.v_max = np.array(model.velocityLimit, dtype=float)
        if model.nq != model.nv:
            raise ValueError("IK handles arms with revolute/prismatic joints only (nq == nv)")
        self.posture = (0.5 * (self.q_min + self.q_max) if posture is None
                        else self._check_q(posture, "posture"))
        self._eye = np.eye(6)
        self._damped_eye = config.damping ** 2 * self._eye

    @classmethod
    def from_urdf(cls, path: str | Path, frame: str = "tool", config: IKConfig = IKConfig(), posture=None) -> "IK":
        return cls(load_pinocchio(path), frame, config=config, posture=posture)

    @property
    def nq(self) -> int:
        return self.model.nq

    def _check_q(self, q, name: str) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,):
            raise ValueError(f"{name} must have shape ({self.model.nq},), got {q.shape}")
        if not math.isfinite(q @ q):
            raise ValueError(f"{name} contains non-finite values (NaN or inf)")
        return q

    def forward(self, q) -> np.ndarray:
        """4x4 pose of the frame at configuration q."""
        q = self._check_q(q, "q")
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.frame_id].homogeneous.copy()

    def position(self, q) -> np.ndarray:
        """Position of the frame at q (fast path for checks that run every tick)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).translation.copy()

    def _error_and_jacobian(self, q: np.ndarray, target: pin.SE3):
        pin.computeJointJacobians(self.model, self.data, q)  # also runs forward kinematics
        pin.updateFramePlacement(self.model, self.data, self.frame_id)
        J = pin.getFrameJacobian(self.model, self.data, self.frame_id, pin.LOCAL)
        e = pin.log6(self.data.oMf[self.frame_id].actInv(target)).vector
        return e, J

    def _dls_step(self, q: np.ndarray, e: np.ndarray, J: np.ndarray, posture_gain: float) -> np.ndarray:
        """One damped least-squares step with the posture task in the nullspace.

        With A = J J^T + lambda^2 I and z = k_p (q_posture - q), the step of the module docstring is
        dq = J^T A^-1 e + (I - J^T A^-1 J) z = J^T A^-1 (e - J z) + z: one right-hand side.
        LAPACK's dposv solves it and returns the Cholesky factor L of J J^T + lambda_0^2 I, whose
        diagonal gives the manipulability w = prod(diag L); only near a singularity is the system
        solved again with the larger damping. (numpy.linalg.solve costs ~5 us a call here for a 6x6
        system; dposv ~1 us.)
        """
        c = self.config
        z = posture_gain * (self.posture - q)
        r = e - J @ z
        JJt = J @ J.T
        L, y, info = dposv(JJt + self._damped_eye, r, lower=1)
        if info == 0:
            d = L.diagonal().tolist()
            w = d[0] * d[1] * d[2] * d[3] * d[4] * d[5]
        else:
            w = 0.0
        if w < c.manipulability_threshold:
            lam2 = c.damping ** 2 + c.singular_damping ** 2 * (1.0 - w / c.manipulability_threshold) ** 2
            _, y, _ = dposv(JJt + lam2 * self._eye, r, lower=1)
        return J.T @ y + z

    def _lm_step(self, q: np.ndarray, e: np.ndarray, J: np.ndarray, boost: float = 1.0) -> np.ndarray:
        """Levenberg-Marquardt step with damping lambda^2 = lambda_0^2 + |e|^2 / 100 (large far from
        the goal, vanishing at it: quadratic convergence), and an active set for the joint limits:
        a joint whose step would cross its limit is stopped there and removed from the solve."""
        free = np.ones(self.model.nv, dtype=bool)
        lam2 = boost * (self.config.damping ** 2 + 0.01 * float(e @ e))
        dq = np.zeros(self.model.nv)
        for _ in range(3):
            Jf = J[:, free]
            dq_free = Jf.T @ np.linalg.solve(Jf @ Jf.T + lam2 * self._eye, e)
            dq[:] = 0.0
            dq[free] = dq_free
            q_new = q + dq
            out = free & ((q_new < self.q_min) | (q_new > self.q_max))
            if not out.any():
                break
            free &= ~out
            if not free.any():
                break
        return dq

    def solve(self, T_target, q_seed) -> tuple[np.ndarray, IKInfo]:
        """Iterate to the target from q_seed; unreachable targets give the closest pose found.

        Never raises for an unreachable target and never returns NaN; a malformed target or seed
        (wrong shape, non-finite) raises ValueError.
        """
        target = _as_se3(T_target)
        q = np.clip(self._check_q(q_seed, "q_seed"), self.q_min, self.q_max)
        c = self.config
        e, J = self._error_and_jacobian(q, target)
        cost = float(e @ e)
        it = 0
        while it < c.max_iterations:
            if np.linalg.norm(e[:3]) < c.position_tolerance and np.linalg.norm(e[3:]) < c.orientation_tolerance:
                break
            it += 1
            # a rejected step raises the damping (towards a short gradient step, which always
            # improves): every accepted iterate lowers the error, with clipping at the limits
            for attempt in range(12):
                dq = self._lm_step(q, e, J, boost=10.0 ** attempt)
                norm = np.linalg.norm(dq)
                if norm > c.max_step:
                    dq *= c.max_step / norm
                q_new = np.clip(q + dq, self.q_min, self.q_max)
                e_new, J_new = self._error_and_jacobian(q_new, target)
                cost_new = float(e_new @ e_new)
                if cost_new < cost:
                    break
            else:
                break  # no improving step: a local minimum of the error, the closest reachable pose
            q, e, J, cost = q_new, e_new, J_new, cost_new
        self._error_and_jacobian(q, target)  # leave data at the returned configuration
        pos_err, rot_err = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        converged = pos_err < c.position_tolerance and rot_err < c.orientation_tolerance
        return q, IKInfo(converged, pos_err, rot_err, it)

    def step(self, T_target, q_current, dt: float) -> np.ndarray:
        """One control tick of differential IK: a damped Gauss-Newton step towards T_target,
        scaled so no joint exceeds its velocity limit over dt, clipped into the position limits."""
        target = _as_se3(T_target)
        q = self._check_q(q_current, "q_current")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number, got {dt!r}")
        e, J = self._error_and_jacobian(q, target)
        dq = self._dls_step(q, e, J, self.config.posture_gain)
        ratio = float((np.abs(dq) / (self.v_max * dt)).max())  # the method skips np.max's Python wrapper
        if ratio > 1.0:
            dq /= ratio
        return np.minimum(np.maximum(q + dq, self.q_min), self.q_max)


def tool_pose(x: float, y: float, yaw: float, height: float) -> np.ndarray:
    """Sweeping-task pose of the tool: (x, y) on the table at a fixed height, the blade vertical.

    The tool's z axis points down into the table and its x axis (the blade's face normal, the
    pushing direction) points along yaw in the table plane: R = Rz(yaw) Rx(pi).
    """
    x, y, yaw, height = float(x), float(y), float(yaw), float(height)
    if not math.isfinite(x + y + yaw + height):
        raise ValueError(f"tool_pose got non-finite values: x={x}, y={y}, yaw={yaw}, height={height}")
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s, 0.0, x], [s, -c, 0.0, y], [0.0, 0.0, -1.0, height], [0.0, 0.0, 0.0, 1.0]])


def planar_pose(T: np.ndarray) -> tuple[float, float, float]:
    """(x, y, yaw) of a tool pose, the inverse of tool_pose for a vertical blade."""
    return float(T[0, 3]), float(T[1, 3]), float(np.arctan2(T[1, 0], T[0, 0]))
