"""Private numba kernel of :func:`piezokit.export.bounds.l1_norms`: one block of impulse-
response steps with A and C in compressed sparse rows (a modal A has two entries a row)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def l1_block(a_ptr, a_idx, a_val, c_ptr, c_idx, c_val, x, tmp, blk, steps):
    """Advance x ← A x ``steps`` times, adding |C x| (before each advance) into ``blk``.

    x, tmp : (n, M) float64; blk : (rows of C, M) float64, accumulated in place.
    """
    n, m = x.shape
    p = blk.shape[0]
    row = np.empty(m)
    for _ in range(steps):
        for i in range(p):
            row[:] = 0.0
            for q in range(c_ptr[i], c_ptr[i + 1]):
                v = c_val[q]
                j = c_idx[q]
                for col in range(m):
                    row[col] += v * x[j, col]
            for col in range(m):
                blk[i, col] += abs(row[col])
        for i in range(n):
            for col in range(m):
                tmp[i, col] = 0.0
            for q in range(a_ptr[i], a_ptr[i + 1]):
                v = a_val[q]
                j = a_idx[q]
                for col in range(m):
                    tmp[i, col] += v * x[j, col]
        x[:, :] = tmp
    return 0
