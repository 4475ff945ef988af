"""Private validation helpers shared by the operator models."""

from __future__ import annotations

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError


def vector(name: str, value, min_len: int = 1) -> np.ndarray:
    """A read-only finite float64 1-D parameter vector (ParameterError if bad)."""
    try:
        a = np.array(value, dtype=np.float64, copy=True).reshape(-1) if np.ndim(value) <= 1 else None
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: expected a 1-D array of real numbers") from None
    if a is None:
        raise ParameterError(f"{name}: expected a 1-D array, got shape {np.shape(value)}")
    if a.shape[0] < min_len:
        raise ParameterError(f"{name}: expected at least {min_len} entries, got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name}: contains NaN or inf")
    a.flags.writeable = False
    return a


def thresholds(name: str, value, first_zero: bool) -> np.ndarray:
    """Strictly increasing non-negative play thresholds; the first is 0 when ``first_zero``."""
    r = vector(name, value)
    if (r < 0).any():
        raise ParameterError(f"{name}: play thresholds must be >= 0, got min {r.min()}")
    if (np.diff(r) <= 0).any():
        raise ParameterError(f"{name}: thresholds must be strictly increasing")
    if first_zero and r[0] != 0.0:
        raise ParameterError(f"{name}: the first threshold must be 0 (a play of threshold 0 "
                             f"carries the linear part), got {r[0]}")
    return r


def same_size(**arrays: np.ndarray) -> None:
    sizes = {k: v.shape[0] for k, v in arrays.items()}
    if len(set(sizes.values())) > 1:
        desc = ", ".join(f"{k} has {n}" for k, n in sizes.items())
        raise ParameterError(f"mismatched parameter sizes: {desc} entries")


def signal(name: str, u, min_len: int = 1) -> np.ndarray:
    return V.finite_array(name, u, ndim=1, min_len=min_len)


def state_vector(name: str, state, size: int) -> np.ndarray:
    s = V.finite_array(name, state, ndim=1).copy()
    if s.shape[0] != size:
        raise ParameterError(f"{name}: expected {size} entries, got {s.shape[0]}")
    return s


def kind_of(model) -> str:
    """Registered kind name of ``model`` (read from :mod:`piezokit.hysteresis.registry`, which
    imports the model modules, hence the import here)."""
    from piezokit.hysteresis.registry import kind_of as registered_kind

    return registered_kind(model)
