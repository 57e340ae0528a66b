"""The dynamic movement primitive: n independent transformation systems on one clock.

Per dimension (eq. (1.1) of the thesis, after Pervez & Lee 2017):

    tau * dv/dt = K (g - x) - D v - K (g - x0) s + s K F(s)
    tau * dx/dt = v
    tau * ds/dt = -alpha s            (s from 1 towards 0)

v is the scaled velocity tau * dx/dt; the real velocity is `xd` = v / tau.
With F = 0 the system moves on a straight line from x0 to g (critically
damped for the default D = 2 sqrt(K)); F shapes the path and fades out as s
goes to 0, so the motion always ends at g.
"""

import math

import numpy as np

from .angles import wrap, wrap_float
from .canonical import phase
from .discretisation import transition
from .validation import finite_array, finite_floats, integer, positive


class DMP:
    """n_dims transformation systems sharing K, D, alpha, tau and the phase s.

    Verbs: `reset` (start a motion), `step` (one control tick), `fit_demo`
    (target forcing terms of a demonstration), `rollout` (many ticks).

    Angular dimensions (`angular[i]` true, e.g. the blade's yaw) take the
    shortest arc: g - x and g - x0 are wrapped to (-pi, pi]. Their state x is
    kept continuous (it may leave (-pi, pi]; wrap it with `dmp.angles.wrap`
    where a wrapped angle is wanted), so a motion through pi has no jump.
    """

    def __init__(
        self,
        n_dims: int,
        *,
        K: float = 100.0,
        D: float | None = None,
        tau: float = 1.0,
        alpha: float = 4.0,
        angular=None,
        s_floor: float = 1e-3,
    ):
        self._n = integer(n_dims, "n_dims", minimum=1)
        self._K = positive(K, "K")
        if D is None:
            self._D = 2.0 * math.sqrt(self._K)
        else:
            try:
                self._D = float(D)
            except (TypeError, ValueError):
                raise ValueError(f"D must be a number, got {D!r}") from None
            if not math.isfinite(self._D) or self._D < 0.0:
                raise ValueError(f"D must be finite and >= 0, got {D!r}")
        self._tau = positive(tau, "tau")
        self._alpha = positive(alpha, "alpha")
        self._s_floor = positive(s_floor, "s_floor")
        if self._s_floor >= 1.0:
            raise ValueError(f"s_floor must be < 1, got {s_floor!r}")
        if angular is None:
            self._angular = (False,) * self._n
        else:
            flags = tuple(angular)
            if len(flags) != self._n or not all(isinstance(f, (bool, np.bool_)) for f in flags):
                raise ValueError(f"angular must be {self._n} booleans, got {angular!r}")
            self._angular = tuple(bool(f) for f in flags)
        self._x = None
        self._cached_dt = None
        self._cached_transition = None
        self._half_tick = (None, 1.0)  # (dt, exp(-alpha dt / (2 tau))): mid_tick_phase runs every tick

    # -- parameters ---------------------------------------------------------

    @property
    def n_dims(self) -> int:
        return self._n

    @property
    def K(self) -> float:
        return self._K

    @property
    def D(self) -> float:
        return self._D

    @property
    def tau(self) -> float:
        return self._tau

    @property
    def alpha(self) -> float:
        return self._alpha

    @property
    def s_floor(self) -> float:
        return self._s_floor

    @property
    def angular(self) -> tuple:
        return self._angular

    # -- state --------------------------------------------------------------

    def reset(self, x0, g) -> None:
        """Start a motion at x0 towards g: x = x0, v = 0, s = 1, t = 0."""
        self._x = finite_array(x0, "x0", (self._n,)).tolist()
        self._x0 = list(self._x)
        self._v = [0.0] * self._n
        self._s = 1.0
        self._t_base = 0.0
        self._ticks = 0
        self._tick_dt = None
        self.goal = g

    def _require_reset(self) -> None:
        if self._x is None:
            raise RuntimeError("call reset(x0, g) before using the DMP state")

    @property
    def goal(self) -> np.ndarray:
        """The goal g; assign to move it, also mid-motion.

        x and v stay continuous; dv/dt steps by K (g_new - g_old) (1 - s) / tau,
        since both K (g - x) and -K (g - x0) s change.
        """
        self._require_reset()
        return np.array(self._g)

    @goal.setter
    def goal(self, g) -> None:
        self._require_reset()
        self._g = finite_array(g, "g", (self._n,)).tolist()
        self._g_minus_x0 = [
            wrap_float(g - x0) if ang else g - x0
            for g, x0, ang in zip(self._g, self._x0, self._angular)
        ]

    @property
    def x0(self) -> np.ndarray:
        self._require_reset()
        return np.array(self._x0)

    @property
    def x(self) -> np.ndarray:
        self._require_reset()
        return np.array(self._x)

    @property
    def v(self) -> np.ndarray:
        """Scaled velocity tau * dx/dt."""
        self._require_reset()
        return np.array(self._v)

    @property
    def xd(self) -> np.ndarray:
        """Velocity dx/dt = v / tau."""
        self._require_reset()
        return np.array(self._v) / self._tau

    @property
    def s(self) -> float:
        self._require_reset()
        return self._s

    @property
    def t(self) -> float:
        """Time since reset, counted in ticks rather than summed, so n ticks of dt end at n * dt."""
        self._require_reset()
        if self._tick_dt is None:
            return self._t_base
        return self._t_base + self._ticks * self._tick_dt

    # -- integration --------------------------------------------------------

    def step(self, F, dt: float) -> np.ndarray:
        """Advance one tick of dt with the forcing term F (n_dims,) held over it; returns x.

        The step is the exact solution of the linear system over the tick
        (see `dmp.discretisation`), so its only error is holding F constant;
        evaluate a smooth F(s) at `mid_tick_phase(dt)` to make that second order.
        """
        self._require_reset()
        if dt == self._cached_dt:
            tr = self._cached_transition
        else:
            dt = positive(dt, "dt")
            tr = transition(K=self._K, D=self._D, alpha=self._alpha, dt=dt, tau=self._tau)
            self._cached_dt, self._cached_transition = dt, tr
        f = finite_floats(F, "F", self._n)
        K, s = self._K, self._s
        xs, vs = self._x, self._v
        for i in range(self._n):
            x, g = xs[i], self._g[i]
            e = -wrap_float(g - x) if self._angular[i] else x - g
            v = vs[i]
            w = K * (f[i] - self._g_minus_x0[i]) * s
            e_next = tr.ee * e + tr.ev * v + tr.ew * w
            vs[i] = tr.ve * e + tr.vv * v + tr.vw * w
            # Stepping by the increment keeps an angular x continuous through pi.
            xs[i] = x + (e_next - e)
        self._s = s * tr.ss
        if dt != self._tick_dt:
            if self._tick_dt is not None:
                self._t_base += self._ticks * self._tick_dt
            self._ticks, self._tick_dt = 0, dt
        self._ticks += 1
        return np.array(xs)

    def mid_tick_phase(self, dt: float) -> float:
        """s half-way through the next tick, s exp(-alpha dt / (2 tau)).

        `step` holds F constant over the tick; sampling a smooth F(s) here
        rather than at the tick's start (midpoint rule) makes the tick
        second-order accurate: on a 10 s demo at 500 Hz the reproduction
        error drops from ~0.2 mm to ~0.3 um.
        """
        self._require_reset()
        cached_dt, factor = self._half_tick
        if dt != cached_dt:
            factor = math.exp(-0.5 * self._alpha * positive(dt, "dt") / self._tau)
            self._half_tick = (dt, factor)
        return self._s * factor

    def rollout(self, F_of_s, dt: float, n_steps: int) -> np.ndarray:
        """Run n_steps ticks from the current state with F = F_of_s(mid_tick_phase(dt)).

        F_of_s is a callable s -> (n_dims,). Returns the positions
        (n_steps + 1, n_dims): row k is x at t0 + k dt, row 0 the state
        before the first tick. The DMP is left at the end.
        """
        self._require_reset()
        n_steps = integer(n_steps, "n_steps", minimum=0)
        if not callable(F_of_s):
            raise ValueError("F_of_s must be a callable s -> (n_dims,)")
        out = np.empty((n_steps + 1, self._n))
        out[0] = self._x
        for k in range(1, n_steps + 1):
            out[k] = self.step(F_of_s(self.mid_tick_phase(dt)), dt)
        return out

    # -- learning -----------------------------------------------------------

    def fit_demo(self, t, X):
        """Target forcing terms of a demonstration X (T, n_dims) sampled at times t (T,).

        Start and goal are the demo's first and last samples (x0 = X[0],
        g = X[-1]); s(t) = exp(-alpha (t - t[0]) / tau) with this DMP's tau
        (set tau to the demo's duration to reproduce it at its own speed).
        Solving eq. (1.1) for F, with dx/dt, d2x/dt2 from second-order finite
        differences (np.gradient):

            F = (tau^2 d2x/dt2 - K (g - x) + D tau dx/dt + K (g - x0) s) / (K max(s, s_floor))

        The floor keeps the division finite where s is tiny: below s_floor
        the reproduced forcing contribution s K F is scaled by s / s_floor,
        i.e. faded to zero with s. With tau = duration and the default
        alpha = 4, s ends at exp(-4) = 0.018 > s_floor = 1e-3, so the floor is
        never reached and the reproduction is exact up to discretisation.
        Where the demo comes to rest at g, F tends to g - x0 (it cancels the
        -K (g - x0) s term), not to 0.

        Angular columns may be given wrapped; they are unwrapped first.
        Returns (s (T,), F (T, n_dims)).
        """
        t = finite_array(t, "t", (None,))
        if t.size < 3:
            raise ValueError(f"t must have at least 3 samples, got {t.size}")
        if not np.all(np.diff(t) > 0):
            raise ValueError("t must be strictly increasing")
        X = finite_array(X, "X", (t.size, self._n)).copy()
        ang = np.array(self._angular)
        X[:, ang] = np.unwrap(X[:, ang], axis=0)
        x0, g = X[0], X[-1]
        g_minus_x = np.where(ang, wrap(g - X), g - X)
        g_minus_x0 = np.where(ang, wrap(g - x0), g - x0)
        xd = np.gradient(X, t, axis=0, edge_order=2)
        xdd = np.gradient(xd, t, axis=0, edge_order=2)
        tau, K = self._tau, self._K
        s = phase(t - t[0], alpha=self._alpha, tau=tau)
        numerator = tau**2 * xdd - K * g_minus_x + self._D * tau * xd
        numerator += K * g_minus_x0 * s[:, None]
        F = numerator / (K * np.maximum(s, self._s_floor))[:, None]
        return s, F
