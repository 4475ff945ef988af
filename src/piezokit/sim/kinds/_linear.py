"""Shared numba helpers of the linear kinds (``lti``, ``lti_view``, ``lti_sampled``).

Matrices are stored transposed, so that the inner loops run over contiguous memory (and
compile to SIMD code).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# The helpers index with unsigned integers: numba then omits the negative-index wrap-around
# check, and LLVM vectorizes the inner loops (measured: 3x faster than signed offsets, and
# 5x faster than slicing 2-D views, whose reference counting dominates small systems).

@njit(cache=True, nogil=True)
def output(fp, c0, n, m, p, x, xo, u, sig, so):
    """sig[so:so+p] = C x + D u, with C^T (n×p) at fp[c0:] followed by D^T (m×p)."""
    up = np.uint64(p)
    uc = np.uint64(c0)
    ux = np.uint64(xo)
    us = np.uint64(so)
    d0 = uc + np.uint64(n) * up
    for i in range(up):
        sig[us + i] = 0.0
    for j in range(np.uint64(n)):
        xj = x[ux + j]
        base = uc + j * up
        for i in range(up):
            sig[us + i] += fp[base + i] * xj
    for j in range(np.uint64(m)):
        uj = u[j]
        base = d0 + j * up
        for i in range(up):
            sig[us + i] += fp[base + i] * uj


@njit(cache=True, nogil=True)
def update(fp, fo, n, m, x, xo, u, xn):
    """x[xo:xo+n] = A x + B u, with A^T (n×n) at fp[fo:] followed by B^T (m×n); xn scratch."""
    update_aug(fp, fo, n, n, m, x, xo, u, xn)


@njit(cache=True, nogil=True)
def update_aug(fp, fo, n, na, m, x, xo, u, xn):
    """x[xo:xo+na] = [A; CA] x[xo:xo+n] + [B; CB] u, transposed blocks (n×na), (m×na) at fp[fo:]."""
    una = np.uint64(na)
    uf = np.uint64(fo)
    ux = np.uint64(xo)
    for i in range(una):
        xn[i] = 0.0
    for j in range(np.uint64(n)):
        xj = x[ux + j]
        base = uf + j * una
        for i in range(una):
            xn[i] += fp[base + i] * xj
    b0 = uf + np.uint64(n) * una
    for j in range(np.uint64(m)):
        uj = u[j]
        base = b0 + j * una
        for i in range(una):
            xn[i] += fp[base + i] * uj
    for i in range(una):
        x[ux + i] = xn[i]


@njit(cache=True, nogil=True)
def gather(in_idx, io, ni, sig, u):
    for j in range(ni):
        u[j] = sig[in_idx[io + j]]


@njit(cache=True, nogil=True)
def foh_increments(ip, po, nf, m, na, xo, x, u, src_off, src_data, out_len, row_next):
    """u[m + i] = δ of the i-th first-order-hold input: read ahead (a source's next sample)
    or predicted (w_k − w_{k−1}, zero on the first step of a run from rest). The previous
    inputs and a started flag live after the group's augmented state, at x[xo + na:]."""
    xp = xo + na
    started = x[xp + nf] != 0.0
    for i in range(nf):
        e = po + 4 + 4 * i
        uj = u[ip[e]]
        if ip[e + 1] == 2:
            sb = ip[e + 2]
            d = src_data[src_off[sb] + row_next * out_len[sb] + ip[e + 3]] - uj
        else:
            d = uj - x[xp + i] if started else 0.0
            x[xp + i] = uj
        u[m + i] = d
    x[xp + nf] = 1.0
