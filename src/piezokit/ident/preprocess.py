"""Preprocessing of hysteresis records, seed 004 §3.1.

Seed 004 filters the output with a median filter, abandons the initial hysteresis loop
(the first 20 000 of 60 000 samples, keeping the middle 40 000) and aligns the output
symmetric around zero. :func:`preprocess` does the three steps; each is also available alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import medfilt

from piezokit import _validate as V
from piezokit.errors import DataError


def median_filter(y, width: int = 5) -> np.ndarray:
    """Running median of odd ``width`` samples (``scipy.signal.medfilt``, zero-padded ends
    replaced by the shrinking-window median so the first and last samples are not pulled
    towards 0)."""
    y = V.finite_array("y", y)
    w = V.integer("width", width, minimum=1)
    if w % 2 == 0:
        raise DataError(f"width: the median filter width must be odd, got {w}")
    if w == 1:
        return y.copy()
    out = medfilt(y, w)
    h = w // 2
    for i in range(min(h, y.shape[0])):
        out[i] = np.median(y[: i + h + 1])
        out[-1 - i] = np.median(y[y.shape[0] - 1 - i - h:])
    return out


def first_loop_end(u) -> int:
    """Index where the first full input cycle ends: the second return to the starting
    direction after two reversals (first loop = initial loading + one reversal + return)."""
    u = V.finite_array("u", u, min_len=3)
    d = np.sign(np.diff(u))
    d = d[d != 0]
    idx = np.flatnonzero(np.diff(u) != 0)
    if d.size < 3:
        raise DataError("u: the record has no input reversal, there is no first loop to discard")
    rev = np.flatnonzero(d[1:] != d[:-1]) + 1      # positions (in d) where the direction changes
    if rev.size < 2:
        raise DataError("u: the record has fewer than two input reversals, it holds no complete loop")
    return int(idx[rev[1]]) + 1


def centre(y) -> np.ndarray:
    """Shift ``y`` so that it is symmetric around zero: y - (max + min)/2."""
    y = V.finite_array("y", y)
    return y - 0.5 * (y.max() + y.min())


@dataclass(frozen=True, eq=False)
class Preprocessed:
    """Output of :func:`preprocess`.

    Attributes
    ----------
    time, input, output : ndarray
        The retained samples (time may be None when not given).
    start : int
        Index of the first retained sample in the original record.
    shift : float
        The constant subtracted from the (filtered) output to centre it.
    """

    time: np.ndarray | None
    input: np.ndarray
    output: np.ndarray
    start: int
    shift: float


def preprocess(u, y, t=None, median_width: int = 5, discard_first_loop: bool = True,
               centre_output: bool = True) -> Preprocessed:
    """Seed 004 §3.1: median-filter the output, discard the first loop, centre the output.

    Parameters
    ----------
    u, y : array_like, shape (N,)
        Input and measured output.
    t : array_like, shape (N,), optional
        Time (s), checked strictly increasing.
    median_width : int
        Odd median filter width (1 disables it).
    discard_first_loop : bool
        Drop the samples up to the end of the first input cycle (:func:`first_loop_end`).
    centre_output : bool
        Subtract (max + min)/2 of the retained output.

    Returns
    -------
    Preprocessed
    """
    u = V.finite_array("u", u)
    y = V.finite_array("y", y)
    V.same_length(u=u, y=y)
    if t is not None:
        t = V.time_vector("t", t)
        V.same_length(t=t, u=u)
    yf = median_filter(y, median_width)
    start = first_loop_end(u) if discard_first_loop else 0
    yk = yf[start:]
    shift = 0.5 * (yk.max() + yk.min()) if centre_output else 0.0
    return Preprocessed(None if t is None else t[start:], u[start:], yk - shift, start, float(shift))
