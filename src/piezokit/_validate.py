"""Small argument checks shared by every layer.

Each check raises :class:`piezokit.errors.ParameterError` (a ``ValueError``) with a message
that names the field and what was expected. They never use ``assert``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from piezokit.errors import DataError, ParameterError


def real(name: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{name}: expected a real number, got {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name}: expected a finite number, got {v}")
    return v


def positive(name: str, value: Any) -> float:
    """Return ``value`` as a float > 0, or raise naming ``name``."""
    v = real(name, value)
    if v <= 0.0:
        raise ParameterError(f"{name}: expected a positive number, got {v}")
    return v


def nonnegative(name: str, value: Any) -> float:
    """Return ``value`` as a float >= 0, or raise naming ``name``."""
    v = real(name, value)
    if v < 0.0:
        raise ParameterError(f"{name}: expected a non-negative number, got {v}")
    return v


def in_range(name: str, value: Any, lo: float, hi: float) -> float:
    """Return ``value`` as a float in the closed interval [lo, hi], or raise."""
    v = real(name, value)
    if not (lo <= v <= hi):
        raise ParameterError(f"{name}: expected a number in [{lo}, {hi}], got {v}")
    return v


def integer(name: str, value: Any, minimum: int | None = None) -> int:
    """Return ``value`` as an int (optionally >= minimum), or raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name}: expected an integer, got {type(value).__name__} {value!r}")
    v = int(value)
    if minimum is not None and v < minimum:
        raise ParameterError(f"{name}: expected an integer >= {minimum}, got {v}")
    return v


def finite_array(name: str, value: Any, ndim: int | None = 1, min_len: int = 1) -> np.ndarray:
    """Return ``value`` as a contiguous float64 array with only finite entries.

    Raises :class:`~piezokit.errors.DataError` naming ``name`` when the array holds NaN or
    inf, has the wrong number of dimensions, or fewer than ``min_len`` samples.
    """
    try:
        a = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{name}: expected an array of real numbers ({exc})") from None
    if ndim is not None and a.ndim != ndim:
        raise DataError(f"{name}: expected a {ndim}-D array, got shape {a.shape}")
    if a.ndim >= 1 and a.shape[0] < min_len:
        raise DataError(f"{name}: expected at least {min_len} samples, got {a.shape[0]}")
    bad = ~np.isfinite(a)
    if bad.any():
        idx = np.argwhere(bad)[0]
        where = int(idx[0]) if idx.size else 0
        raise DataError(f"{name}: contains NaN or inf (first at index {where})")
    return a


def time_vector(name: str, value: Any, min_len: int = 2) -> np.ndarray:
    """Return a strictly increasing finite time vector, or raise naming ``name``."""
    t = finite_array(name, value, ndim=1, min_len=min_len)
    d = np.diff(t)
    if (d <= 0).any():
        k = int(np.argmax(d <= 0))
        raise DataError(f"{name}: time must be strictly increasing (t[{k + 1}] = {t[k + 1]} <= t[{k}] = {t[k]})")
    return t


def same_length(**arrays: np.ndarray) -> int:
    """Check that all arrays have the same first dimension; return it."""
    lens = {k: len(v) for k, v in arrays.items()}
    if len(set(lens.values())) > 1:
        desc = ", ".join(f"{k} has {n}" for k, n in lens.items())
        raise DataError(f"mismatched lengths: {desc} samples")
    return next(iter(lens.values()))
