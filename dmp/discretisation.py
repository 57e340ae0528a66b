"""Exact discretisation of one transformation system over one control tick.

Per dimension, with the error e = x - g and the forcing term F held constant
over the tick, eq. (1.1) of the thesis

    tau * dv/dt = K (g - x) - D v - K (g - x0) s + s K F
    tau * dx/dt = v
    tau * ds/dt = -alpha s

is linear in z = (e, v, w) with w = c s and c = K (F - (g - x0)):

    dz/dt = M z / tau,    M = [[ 0,  1,      0],
                               [-K, -D,      1],
                               [ 0,  0, -alpha]]

so z(t + dt) = expm(M dt / tau) z(t) exactly. The matrix depends only on
(K, D, alpha, dt, tau), never on F, g or x0, which is why it can be cached.
"""

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .canonical import phase_decay


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a Taylor series.

    The matrix is halved until its infinity norm is <= 1/2, where 18 Taylor
    terms leave a remainder far below double precision, then squared back.
    """
    a = np.asarray(a, dtype=float)
    norm = np.abs(a).sum(axis=1).max()
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    a = a / 2.0**squarings
    result = np.eye(a.shape[0])
    term = np.eye(a.shape[0])
    for k in range(1, 19):
        term = term @ a / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


@dataclass(frozen=True)
class Transition:
    """One tick of the discretised system, as plain floats for the per-tick loop.

        e' = ee e + ev v + ew c s
        v' = ve e + vv v + vw c s
        s' = ss s
    """

    ee: float
    ev: float
    ew: float
    ve: float
    vv: float
    vw: float
    ss: float


@lru_cache(maxsize=64)
def transition(*, K: float, D: float, alpha: float, dt: float, tau: float) -> Transition:
    """The exact transition over dt, cached per parameter set."""
    m = np.array([[0.0, 1.0, 0.0], [-K, -D, 1.0], [0.0, 0.0, -alpha]])
    phi = expm(m * (dt / tau))
    return Transition(
        ee=float(phi[0, 0]),
        ev=float(phi[0, 1]),
        ew=float(phi[0, 2]),
        ve=float(phi[1, 0]),
        vv=float(phi[1, 1]),
        vw=float(phi[1, 2]),
        ss=phase_decay(dt, alpha=alpha, tau=tau),
    )
