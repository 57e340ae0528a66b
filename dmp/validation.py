"""Input checks shared by the package; every failure is a ValueError naming the argument."""

import math

import numpy as np


def positive(value, name: str) -> float:
    """A finite scalar > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return x


def integer(value, name: str, *, minimum: int) -> int:
    """An integer (not a bool) >= minimum."""
    is_int = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if not is_int or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def finite_array(value, name: str, shape: tuple) -> np.ndarray:
    """A float array of exactly `shape` (None in `shape` matches any length), all finite."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric with shape {shape}") from None
    if a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape)):
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def finite_floats(value, name: str, n: int) -> list:
    """A length-n vector as a list of Python floats, for the per-tick path.

    Cheaper than `finite_array` for small n: one tolist() and plain math.isfinite.
    """
    if isinstance(value, np.ndarray):
        if value.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},), got {value.shape}")
        if value.dtype.kind not in "fiu":
            raise ValueError(f"{name} must be real numbers, got dtype {value.dtype}")
        items = value.tolist()
    else:
        try:
            items = [float(v) for v in value]
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a sequence of {n} numbers") from None
        if len(items) != n:
            raise ValueError(f"{name} must have shape ({n},), got length {len(items)}")
    for v in items:
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite real numbers, got {items}")
    return items
