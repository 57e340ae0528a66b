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

from safety.compiled import kernel

from .robot import load_pinocchio

REST_TOL = 1e-10  # rad: a step no larger than this is at rest


MAX_ITERATIONS = 100_000   # a full solve converges in tens; more only makes a failing one hang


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
        if int(self.max_iterations) != self.max_iterations or not 1 <= self.max_iterations <= MAX_ITERATIONS:
            raise ValueError(f"IKConfig.max_iterations must be an integer in [1, {MAX_ITERATIONS}], "
                             f"got {self.max_iterations!r}")
        if self.max_step > np.pi:   # a trust region wider than half a turn is none
            raise ValueError(f"IKConfig.max_step must be at most pi rad, got {self.max_step!r}")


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


@kernel
def _rigid_transform_fault(T) -> int:
    """0 for a 4x4 array of finite values whose rotation block R has R R^T = I (to 1e-6) and
    det R > 0; 1 for non-finite values; 2 for a block that is not a rotation."""
    for i in range(4):
        for j in range(4):
            if not np.isfinite(T[i, j]):
                return 1
    orthogonality = 0.0  # |R R^T - I|^2 over all nine entries
    for i in range(3):
        for j in range(3):
            dot = T[i, 0] * T[j, 0] + T[i, 1] * T[j, 1] + T[i, 2] * T[j, 2] - (1.0 if i == j else 0.0)
            orthogonality += dot * dot
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1]) - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    return 0 if orthogonality < 1e-12 and det > 0.0 else 2


def _as_se3(T_target) -> pin.SE3:
    """The target as pin.SE3, checked: 16 finite values, a rotation block R with R R^T = I (to 1e-6)
    and det R > 0."""
    if isinstance(T_target, pin.SE3):
        T_target = T_target.homogeneous
    T = np.asarray(T_target, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"T_target must be a 4x4 homogeneous matrix, got shape {T.shape}")
    fault = _rigid_transform_fault(T)
    if fault == 1:
        raise ValueError("T_target contains non-finite values (NaN or inf)")
    if fault == 2:
        raise ValueError("T_target's rotation block is not a rotation matrix")
    return pin.SE3(T)


@kernel
def _cholesky_solve(A, b):
    """(x, w): the solution of A x = b for a symmetric positive definite A, by its Cholesky factor
    L L^T = A, and w = prod(diag L) = sqrt(det A); w = 0 (and x undefined) if A is not positive
    definite. A plain compiled loop is all the 6x6 system of one IK tick needs."""
    n = b.size
    L = np.zeros((n, n))
    w = 1.0
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return np.zeros(n), 0.0
        L[j, j] = np.sqrt(d)
        w *= L[j, j]
        for i in range(j + 1, n):
            x = A[i, j]
            for k in range(j):
                x -= L[i, k] * L[j, k]
            L[i, j] = x / L[j, j]
    y = b.copy()
    for i in range(n):  # L y = b
        for k in range(i):
            y[i] -= L[i, k] * y[k]
        y[i] /= L[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        for k in range(i + 1, n):
            y[i] -= L[k, i] * y[k]
        y[i] /= L[i, i]
    return y, w


@kernel
def _damped_least_squares(J, e, z, damping, singular_damping, threshold):
    """dq = J^T A^-1 (e - J z) + z, A = J J^T + lambda^2 I, lambda raised as sqrt(det(J J^T)) falls
    below threshold (the module docstring's step, with z the posture task's pull)."""
    m, n = J.shape
    r = e - J @ z
    JJt = J @ J.T
    A = JJt + damping**2 * np.eye(m)
    y, w = _cholesky_solve(A, r)
    if w < threshold:
        lam2 = damping**2 + singular_damping**2 * (1.0 - w / threshold) ** 2
        y, w = _cholesky_solve(JJt + lam2 * np.eye(m), r)
    return J.T @ y + z


@kernel
def _differential_step(J, e, q, posture, gain, damping, singular_damping, threshold, v_max, dt, q_min, q_max):
    """One tick: the damped least-squares step towards e with the posture pull gain (posture - q),
    scaled so that no joint exceeds v_max over dt, the result clipped into [q_min, q_max]."""
    dq = _damped_least_squares(J, e, gain * (posture - q), damping, singular_damping, threshold)
    ratio = 0.0
    for i in range(q.size):
        ratio = max(ratio, abs(dq[i]) / (v_max[i] * dt))
    if ratio <= 1.0:
        ratio = 1.0
    out = np.empty(q.size)
    for i in range(q.size):
        out[i] = min(max(q[i] + dq[i] / ratio, q_min[i]), q_max[i])
    return out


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
        crossed = [int(j) for j in np.flatnonzero(~(self.q_min <= self.q_max))]   # NaN too
        if crossed:   # no angle lies within such limits: the solver's clip would return the upper one
            raise ValueError(f"the model's joints {crossed} have a lower position limit above the upper one")
        self.posture = (0.5 * (self.q_min + self.q_max) if posture is None
                        else self._check_q(posture, "posture"))
        self._eye = np.eye(6)

    @classmethod
    def from_urdf(cls, path: str | Path, frame: str = "tool", config: IKConfig = IKConfig(), posture=None) -> "IK":
        model = load_pinocchio(path)
        try:
            return cls(model, frame, config=config, posture=posture)
        except ValueError as exc:   # named by its file
            raise ValueError(f"{path}: {exc}") from None

    def beyond_limits(self, q) -> np.ndarray:
        """Which joint angles of q (..., nq) lie outside [q_min, q_max], as a mask of q's shape."""
        q = np.asarray(q, dtype=float)
        return (q < self.q_min) | (q > self.q_max)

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
        dq = J^T A^-1 e + (I - J^T A^-1 J) z = J^T A^-1 (e - J z) + z: one right-hand side. The
        Cholesky factor of J J^T + lambda_0^2 I gives the manipulability w = prod(diag L); only near
        a singularity is the system solved again with the larger damping.
        """
        c = self.config
        return _damped_least_squares(J, e, posture_gain * (self.posture - q), c.damping, c.singular_damping,
                                     c.manipulability_threshold)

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
        c = self.config
        return _differential_step(J, e, q, self.posture, c.posture_gain, c.damping, c.singular_damping,
                                  c.manipulability_threshold, self.v_max, dt, self.q_min, self.q_max)

    def rest(self, T_target, q_start, dt: float = 0.002, max_ticks: int = 5000) -> np.ndarray:
        """The joint angles where `step` comes to rest on T_target, stepping from q_start: its posture
        term turns the arm about the tool (the null space) until the step is zero. A full `solve`
        ends elsewhere in the null space, so an episode started there would first swing its joints
        about the still tool at their top speed for about 0.2 s. Not at rest after max_ticks (the
        sort task's home settles in about 300): the last angles, still on T_target, whose remaining
        swing the gate limits as before."""
        q = self._check_q(q_start, "q_start")
        for _ in range(max_ticks):
            q_next = self.step(T_target, q, dt)
            if np.max(np.abs(q_next - q)) <= REST_TOL:
                return q_next
            q = q_next
        return q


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
