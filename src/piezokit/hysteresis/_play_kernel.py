"""Private, pure numba kernels of the play-operator (Prandtl-Ishlinskii) family.

Every operator here follows the engine contract of :mod:`piezokit.hysteresis`:
``step(fp, ip, state, u, dt) -> float`` advances ``state`` in place for the new input sample
``u`` and returns the output. ``simulate_*`` loops run the same update (inlined, see
:func:`pi_simulate`) so there is one implementation.

Packed layouts
--------------
PI (seed 001 eq 1)
    ``fp = [r_1..r_n, w_1..w_n]``, ``ip = [n]``, ``state = [z_1..z_n]`` (play outputs).
MPI and inverse MPI (seed 002 §3.1.2)
    ``fp = [r_1..r_n, w_1..w_n, s_1..s_m, v_1..v_m]`` (play thresholds/weights, dead-zone
    thresholds/weights), ``ip = [n, m]``, ``state = [z_1..z_n]``.
Rate-dependent PI (seed 004 eq 3)
    ``fp = [r_1..r_n, k_1..k_n, b_1..b_n]``, ``ip = [n]``,
    ``state = [z_1..z_n, u_prev]``.
Direct-inverse rate-dependent PI (seed 004 eq 1-5)
    ``fp = [r_1..r_n, k_1..k_n, b_1..b_n, c_1..c_m, g_1..g_q]``, ``ip = [n, m, q]``,
    ``state = [z_1..z_n, y_prev]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _play(z, u, r):
    """Play (backlash) operator update: z <- max(u - r, min(u + r, z)).

    Written as ``min(max(z, u - r), u + r)`` (equal for r >= 0): LLVM compiles it to two
    branch-free min/max instructions, where an if-chain costs a mispredicted branch at every
    reversal of the input.
    """
    return min(max(z, u - r), u + r)


@njit(cache=True, inline="always")
def _dead_zone(z, s):
    """One-sided dead-zone: max(z - s, 0) for s > 0, min(z - s, 0) for s < 0, z for s = 0."""
    if s > 0.0:
        d = z - s
        return d if d > 0.0 else 0.0
    if s < 0.0:
        d = z - s
        return d if d < 0.0 else 0.0
    return z


# --------------------------------------------------------------------------- classical PI
@njit(cache=True, inline="always")
def _pi_core(r, ro, w, wo, n, z, u):
    """The PI step itself: plays ``z`` advanced to the input ``u``, then Σ w_j z_j in order.

    Thresholds at ``r[ro:ro+n]``, weights at ``w[wo:wo+n]`` (offsets, not slices: a slice costs
    a reference-count update). The plays are updated first, in a loop with no dependence
    between iterations (LLVM vectorises it), then summed in index order, so every caller gets
    the same bits. Inlined into every loop that runs it: one implementation.
    """
    for j in range(n):
        z[j] = _play(z[j], u, r[ro + j])
    y = 0.0
    for j in range(n):
        y += w[wo + j] * z[j]
    return y


@njit(cache=True, inline="always")
def _pi_update(fp, ip, state, u):
    """PI step on the packed layout ``fp = [r, w]``."""
    n = ip[0]
    return _pi_core(fp, 0, fp, n, n, state, u)


@njit(cache=True)
def pi_step(fp, ip, state, u, dt):
    """One sample of y = sum_j w_j F_{r_j}[u] (seed 001 eq 1)."""
    return _pi_update(fp, ip, state, u)


@njit(cache=True)
def pi_simulate(fp, ip, state, u, dt, out):
    """Run the PI step over ``u``; ``state`` is advanced in place.

    The step is inlined (a call per sample costs a quarter of the throughput) and runs on
    private copies of the thresholds, the weights and the memory, so LLVM knows that writing
    the memory cannot change a threshold or a weight and keeps them out of the store-reload
    chain.
    """
    n = ip[0]
    r = fp[:n].copy()
    w = fp[n:2 * n].copy()
    z = state[:n].copy()
    for i in range(u.shape[0]):
        out[i] = _pi_core(r, 0, w, 0, n, z, u[i])
    state[:n] = z


@njit(cache=True)
def play_matrix(thresholds, state, u, out):
    """Play outputs F_{r_j}[u](t_i) for every sample and threshold: ``out[i, j]``.

    ``state`` (the play memory) is advanced in place, so consecutive chunks of a record can
    be processed by consecutive calls.
    """
    n = thresholds.shape[0]
    r = thresholds.copy()
    z = state[:n].copy()
    for i in range(u.shape[0]):
        ui = u[i]
        for j in range(n):
            zj = _play(z[j], ui, r[j])
            z[j] = zj
            out[i, j] = zj
    state[:n] = z


# --------------------------------------------------------------------------- dead zones
@njit(cache=True)
def dead_zone_sum(fp, off, m, z):
    """S(z) = sum_i v_i S_{s_i}(z) with thresholds at fp[off:off+m], weights after them."""
    y = 0.0
    for i in range(m):
        y += fp[off + m + i] * _dead_zone(z, fp[off + i])
    return y


# --------------------------------------------------------------------------- MPI
@njit(cache=True)
def mpi_step(fp, ip, state, u, dt):
    """Modified PI: y = S[H[u]], plays then dead zones (seed 002 §3.1.2)."""
    n = ip[0]
    m = ip[1]
    h = _pi_update(fp, ip, state, u)
    return dead_zone_sum(fp, 2 * n, m, h)


@njit(cache=True)
def mpi_inverse_step(fp, ip, state, u, dt):
    """Inverse modified PI: u = H^-1[S^-1(y)], dead zones then plays (parameters inverted)."""
    n = ip[0]
    m = ip[1]
    z = dead_zone_sum(fp, 2 * n, m, u)
    return _pi_update(fp, ip, state, z)


@njit(cache=True)
def mpi_simulate(fp, ip, state, u, dt, out):
    for i in range(u.shape[0]):
        out[i] = mpi_step(fp, ip, state, u[i], dt)


@njit(cache=True)
def mpi_inverse_simulate(fp, ip, state, u, dt, out):
    for i in range(u.shape[0]):
        out[i] = mpi_inverse_step(fp, ip, state, u[i], dt)


# --------------------------------------------------------------------------- rate-dependent PI
@njit(cache=True)
def rdpi_step(fp, ip, state, u, dt):
    """y = sum_i (k_i u' + b_i) F_{r_i}[u], u' by backward difference (seed 004 eq 3)."""
    n = ip[0]
    rate = (u - state[n]) / dt
    state[n] = u
    y = 0.0
    for j in range(n):
        z = _play(state[j], u, fp[j])
        state[j] = z
        y += (fp[n + j] * rate + fp[2 * n + j]) * z
    return y


@njit(cache=True)
def rdpi_simulate(fp, ip, state, u, dt, out):
    for i in range(u.shape[0]):
        out[i] = rdpi_step(fp, ip, state, u[i], dt)


@njit(cache=True, inline="always")
def _poly(coef, off, q, x):
    """sum_{i=1..q} coef[off+i-1] x^i (no constant term), Horner form."""
    acc = 0.0
    for i in range(q - 1, -1, -1):
        acc = (acc + coef[off + i]) * x
    return acc


@njit(cache=True)
def rdpi_inverse_step(fp, ip, state, y, dt):
    """Direct inverse: u = G(sum_i (k_i y' + b_i) F_{r_i}[S(y)]) (seed 004 eq 2-5, 8).

    ``y`` is the desired (or measured) output; the return value is the modeled input.
    """
    n = ip[0]
    m = ip[1]
    q = ip[2]
    rate = (y - state[n]) / dt
    state[n] = y
    s = _poly(fp, 3 * n, m, y)
    acc = 0.0
    for j in range(n):
        z = _play(state[j], s, fp[j])
        state[j] = z
        acc += (fp[n + j] * rate + fp[2 * n + j]) * z
    return _poly(fp, 3 * n + m, q, acc)


@njit(cache=True)
def rdpi_inverse_simulate(fp, ip, state, y, dt, out):
    for i in range(y.shape[0]):
        out[i] = rdpi_inverse_step(fp, ip, state, y[i], dt)
