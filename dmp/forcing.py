"""Forcing terms as a function of the phase: a table (s_k, F_k) read by linear interpolation."""

import numpy as np

from .validation import finite_array


def interpolate_forcing(s, F):
    """A callable s -> F(s) (n_dims,) interpolating the table linearly in s.

    s need not be sorted (a demo's s decreases with time). Outside the
    table's range F is held at the nearest end value, as np.interp does.
    """
    s = finite_array(s, "s", (None,))
    F = finite_array(F, "F", (s.size, None))
    order = np.argsort(s)
    s_sorted, F_sorted = s[order], F[order]
    columns = [np.ascontiguousarray(F_sorted[:, i]) for i in range(F.shape[1])]

    def F_of_s(phase: float) -> np.ndarray:
        return np.array([np.interp(phase, s_sorted, c) for c in columns])

    return F_of_s
