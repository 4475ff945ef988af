"""Private numba kernel: the output y that Table 1's direct-inverse model maps to a given u.

Seed 004's model (eq 1-5) is y -> û. To generate data *exactly* with it on the paper's voltage
excitations we need the converse: for each sample, the y[i] with û(y[i]; history) = u[i].
Given the play memory and y[i-1], û is continuous and increasing in y[i] as long as every
partial sum of the moving plays' weights is positive and S, G are increasing (true for Table 1
over the range used, checked by the caller on the result), so bisection on a bracket that is
widened until it holds the root finds it to ``tol``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from piezokit.hysteresis._play_kernel import rdpi_inverse_step


@njit(cache=True)
def _u_of(fp, ip, state, trial, y, dt):
    for j in range(state.shape[0]):
        trial[j] = state[j]
    return rdpi_inverse_step(fp, ip, trial, y, dt)


@njit(cache=True)
def solve_outputs(fp, ip, state, u, dt, step, y_lim, tol, out):
    """out[i] = the y with rdpi_inverse_step(state, y) = u[i]; ``state`` advanced in place.

    The root is bracketed around the previous output, y[i-1] ± d with d = ``step`` doubled
    until the bracket holds u[i] or reaches ± ``y_lim`` (a local bracket: far off, the rate
    term (y - y[i-1])/dt makes û non-monotone), then bisected to ``tol``. Returns the number
    of samples that could not be bracketed (the nearer end is then taken); 0 on success.
    """
    n = ip[0]
    trial = np.empty_like(state)
    failed = 0
    for i in range(u.shape[0]):
        y0 = state[n]
        d = step
        lo = y0 - d
        while _u_of(fp, ip, state, trial, lo, dt) > u[i] and y0 - d > -y_lim:
            d *= 2.0
            lo = max(y0 - d, -y_lim)
        d = step
        hi = y0 + d
        while _u_of(fp, ip, state, trial, hi, dt) < u[i] and y0 + d < y_lim:
            d *= 2.0
            hi = min(y0 + d, y_lim)
        if _u_of(fp, ip, state, trial, lo, dt) > u[i] or _u_of(fp, ip, state, trial, hi, dt) < u[i]:
            failed += 1
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if _u_of(fp, ip, state, trial, mid, dt) < u[i]:
                lo = mid
            else:
                hi = mid
            if hi - lo <= tol:
                break
        y = 0.5 * (lo + hi)
        rdpi_inverse_step(fp, ip, state, y, dt)
        out[i] = y
    return failed
