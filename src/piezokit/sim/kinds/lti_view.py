"""A direct-feedthrough output y = C x + D u of a merged linear group whose state lives in the
group's own unit (so outputs that need no input are computed first). fp = C^T (n×p), D^T (m×p).
"""

from __future__ import annotations

import numpy as np
from numba import njit

CODE = 11
NAME = "lti_view"


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """y = C x + D u, written out here so that it compiles into the kernel (same order of
    sums as :func:`piezokit.sim.kinds._linear.output`)."""
    up = np.uint64(no)
    us = np.uint64(so)
    ux = np.uint64(xo)
    uc = np.uint64(fo)
    d0 = uc + np.uint64(ip[po]) * up
    ui = np.uint64(io)
    if no == 1:  # the common case: one dot product, in a register
        acc = 0.0
        for j in range(np.uint64(ip[po])):
            acc += fp[uc + j] * x[ux + j]
        for j in range(np.uint64(ip[po + 1])):
            acc += fp[d0 + j] * sig[np.uint64(in_idx[ui + j])]
        sig[us] = acc
    else:
        for i in range(up):
            sig[us + i] = 0.0
        for j in range(np.uint64(ip[po])):
            xj = x[ux + j]
            base = uc + j * up
            for i in range(up):
                sig[us + i] += fp[base + i] * xj
        for j in range(np.uint64(ip[po + 1])):
            wj = sig[np.uint64(in_idx[ui + j])]
            base = d0 + j * up
            for i in range(up):
                sig[us + i] += fp[base + i] * wj
