"""Identification of the discretized Preisach model by non-negative least squares."""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import lsq_linear

from piezokit import _validate as V
from piezokit.hysteresis.preisach import PreisachParams, preisach_grid, relay_outputs
from piezokit.ident.hyst_common import FitResult, check_pair, check_skip, make_result


def fit_preisach(u, y, levels: int = 10, skip: int = 0, nonnegative: bool = True) -> FitResult:
    """Fit relay weights mu >= 0 and an offset y_0 by NNLS: min || R mu + y_0 - y ||².

    R[i, k] in {-1, +1} are the relay outputs of the triangular grid
    :func:`~piezokit.hysteresis.preisach.preisach_grid` over the input range, starting from
    the state reached by loading from negative saturation to u[0]. Non-negative weights give
    counter-clockwise loops, the physical case; the offset is unconstrained
    (``scipy.optimize.lsq_linear``, BVLS).

    Parameters
    ----------
    u, y : array_like, shape (N,)
    levels : int
        Grid cells per side; L(L+1)/2 relays.
    skip : int
        Leading samples left out of the cost.
    nonnegative : bool
        Constrain mu >= 0.

    Returns
    -------
    FitResult
        ``model`` is a :class:`~piezokit.hysteresis.PreisachParams` (offset included in it).
    """
    t0 = time.perf_counter()
    L = V.integer("levels", levels, minimum=1)
    nr = L * (L + 1) // 2
    u, y = check_pair(u, y, nr + 1)
    skip = check_skip(skip, u.shape[0], nr + 1)
    pad = 1e-9 * max(1.0, np.ptp(u))
    alpha, beta = preisach_grid(L, u.min() - pad, u.max() + pad)
    R = relay_outputs(alpha, beta, u)
    A = np.hstack([R, np.ones((u.shape[0], 1))])[skip:]
    lb = np.full(nr + 1, -np.inf)
    if nonnegative:
        lb[:nr] = 0.0
    sol = lsq_linear(A, y[skip:], bounds=(lb, np.inf), method="bvls")
    model = PreisachParams(alpha, beta, sol.x[:nr], float(sol.x[-1]))
    yp = A @ sol.x
    return make_result("preisach", model, 0.0, u[skip:], y[skip:], yp, time.perf_counter() - t0,
                       {"status": int(sol.status), "cost": float(sol.cost)})
