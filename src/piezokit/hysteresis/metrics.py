"""Hysteresis and fit metrics: the ratio h/H of seed 001 and errors as % of peak-to-peak."""

from __future__ import annotations

import numpy as np

from piezokit import _validate as V
from piezokit.errors import DataError
from piezokit.hysteresis import _metrics_kernel as _mk


def hysteresis_ratio(u, y, bins: int = 50) -> float:
    """Hysteresis ratio h/H of an input-output loop (seed 001 §III-A: 17 % and 16.67 %).

    H is the peak-to-peak of the output; h the largest vertical width of the loop, i.e. the
    largest difference between the descending and the ascending branch at the same input.
    Samples are split by the sign of the input increment; the input range (trimmed by one bin
    width at each end, where the branches meet) is cut in ``bins`` bins and each branch is
    averaged per bin, which makes the figure robust to measurement noise.

    Parameters
    ----------
    u, y : array_like, shape (N,)
        Input and output samples of one or more loops.
    bins : int
        Number of input bins (>= 4).

    Returns
    -------
    float
        h / H as a fraction (multiply by 100 for %). 0 for a single-valued relation.
    """
    u = V.finite_array("u", u, min_len=4)
    y = V.finite_array("y", y, min_len=4)
    V.same_length(u=u, y=y)
    nb = V.integer("bins", bins, minimum=4)
    span = np.ptp(y)
    if span == 0.0:
        raise DataError("y: output is constant, the hysteresis ratio is undefined")
    if np.ptp(u) == 0.0:
        raise DataError("u: input is constant, the hysteresis ratio is undefined")
    edges = np.linspace(u.min(), u.max(), nb + 3)[1:-1]
    cu, cd = np.zeros(nb, np.int64), np.zeros(nb, np.int64)
    su, sd = np.zeros(nb), np.zeros(nb)
    _mk.branch_bins(u, y, edges, cu, cd, su, sd)  # one compiled pass (np.digitize + bincount)
    width = 0.0
    both = (cu > 0) & (cd > 0)
    if both.any():
        width = float(np.max(np.abs(sd[both] / cd[both] - su[both] / cu[both])))
    return width / span


def error_metrics(y, y_model) -> tuple[float, float]:
    """RMS and max absolute error between ``y`` and ``y_model``, as % of ptp(y).

    Returns
    -------
    (rms_pct, max_pct) : tuple of float
    """
    y = V.finite_array("y", y)
    ym = V.finite_array("y_model", y_model)
    V.same_length(y=y, y_model=ym)
    span = np.ptp(y)
    if span == 0.0:
        raise DataError("y: output is constant, errors relative to its peak-to-peak are undefined")
    e = (ym - y) / span   # scaled first, so that records of any magnitude do not overflow
    return float(100.0 * np.sqrt(np.mean(e * e))), float(100.0 * np.max(np.abs(e)))
