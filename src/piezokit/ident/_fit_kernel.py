"""Private, pure numba kernels of the hysteresis fits: residuals, analytic Jacobians, Gram sums.

Each ``*_gram`` kernel runs the model once over a record and, for every sample i >= ``start``,
folds the residual e_i and its Jacobian row j_i (exact derivatives, propagated through the
operator's memory) into ``gram += j jᵀ``, ``grad += j e``, and returns ½Σe². The N × p
Jacobian is never stored, so an iteration of :func:`piezokit.ident.hyst_common.levenberg_marquardt`
costs one pass and O(p²) memory. Every residual is written to ``res`` (length N).
The models' own steps come from :mod:`piezokit.hysteresis._play_kernel` and
:mod:`piezokit.hysteresis._bouc_wen_kernel`, so a fit simulates exactly what the model runs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from piezokit.hysteresis._play_kernel import _play, _poly


@njit(cache=True, inline="always")
def _fold(row, e, gram, grad):
    """gram += row rowᵀ, grad += row e (the inner loop is element-wise, so it vectorises)."""
    p = row.shape[0]
    for a in range(p):
        ra = row[a]
        grad[a] += ra * e
        for b in range(p):
            gram[a, b] += ra * row[b]


# --------------------------------------------------------------------------- PI (linear)
@njit(cache=True)
def play_gram(thresholds, state, u, y, start, u_shift, y_shift, gram, cross, sums):
    """Gram sums of the play outputs against ``y``, without storing the outputs.

    For every sample i >= ``start`` with play outputs z_i, d_i = z_i − u_shift and
    e_i = y_i − y_shift: ``gram += d dᵀ``, ``cross += d e``, ``sums += [1, e, e², d]``
    (3 + n entries). A shift near the data's mean (the input's mean for the plays, whose
    outputs stay within r_j of the input) keeps the centred sums free of cancellation.
    ``state`` is advanced in place, so consecutive chunks of a record can be accumulated by
    consecutive calls.
    """
    n = thresholds.shape[0]
    r = thresholds.copy()
    z = state[:n].copy()
    d = np.empty(n)
    for i in range(u.shape[0]):
        ui = u[i]
        for j in range(n):
            zj = _play(z[j], ui, r[j])
            z[j] = zj
            d[j] = zj - u_shift
        if i < start:
            continue
        e = y[i] - y_shift
        sums[0] += 1.0
        sums[1] += e
        sums[2] += e * e
        for j in range(n):
            sums[3 + j] += d[j]
        _fold(d, e, gram, cross)
    state[:n] = z


# --------------------------------------------------------------------------- MPI
@njit(cache=True)
def mpi_gram(r, w, s, i0, slopes, off, u, y, start, gram, grad, res):
    """MPI fit: e_i = S(H[u]_i) + y_0 − y_i and its row ∂e_i/∂(w, slopes, y_0).

    H = Σ w_j F_{r_j}[u] from zero memory; S is piecewise linear in the signed thresholds
    ``s`` (``s[i0] = 0``): slope 1 on [s_{i0−1}, s_{i0+1}], outward cumulative slopes
    ``slopes`` beyond (positive side first, then the negative side, each inner to outer).
    The row is slope(h_i)·z_i, the interval basis of S at h_i, and 1.
    """
    n = r.shape[0]
    m = s.shape[0]
    nw = m - 1
    npos = m - 1 - i0
    inf = np.inf
    lo_c = s[i0 - 1] if i0 > 0 else -inf
    hi_c = s[i0 + 1] if i0 + 1 < m else inf
    z = np.zeros(n)
    row = np.empty(n + nw + 1)
    row[n + nw] = 1.0
    cost = 0.0
    for i in range(u.shape[0]):
        ui = u[i]
        h = 0.0
        for j in range(n):
            zj = _play(z[j], ui, r[j])
            z[j] = zj
            h += w[j] * zj
        val = min(max(h, lo_c), hi_c)
        slope = 1.0
        for k in range(npos):
            lo = s[i0 + 1 + k]
            hi = s[i0 + 2 + k] if i0 + 2 + k < m else inf
            b = min(max(h, lo), hi) - lo
            row[n + k] = b
            val += slopes[k] * b
            if h > lo:
                slope = slopes[k]
        for k in range(nw - npos):
            hi = s[i0 - 1 - k]
            lo = s[i0 - 2 - k] if i0 - 2 - k >= 0 else -inf
            b = min(max(h, lo), hi) - hi
            row[n + npos + k] = b
            val += slopes[npos + k] * b
            if h < hi:
                slope = slopes[npos + k]
        e = val + off - y[i]
        res[i] = e
        if i < start:
            continue
        for j in range(n):
            row[j] = slope * z[j]
        cost += 0.5 * e * e
        _fold(row, e, gram, grad)
    return cost


# --------------------------------------------------------------------------- Bouc-Wen
@njit(cache=True, inline="always")
def _piece_sens(x0, tau, a, b):
    """Solution of dx/dτ = b − a x after τ from x0 and its partials (x0, a, b, τ)."""
    if a == 0.0:
        x = x0 + b * tau
        return x, 1.0, -x0 * tau - 0.5 * b * tau * tau, tau, b
    xs = b / a
    ex = math.exp(-a * tau)
    x = xs + (x0 - xs) * ex
    return x, ex, -(xs / a) * (1.0 - ex) - (x0 - xs) * tau * ex, (1.0 - ex) / a, b - a * x


@njit(cache=True)
def _advance_sens(gam, phi, psi, x, dx, u0, u1):
    """:func:`._bouc_wen_kernel.advance` with the sensitivities ``dx`` = ∂x/∂(Γ, Φ+Ψ, Φ−Ψ).

    The same closed form, differentiated: on a piece ∂x/∂x0 = e^{−aτ}, ∂x/∂b = (1 − e^{−aτ})/a,
    ∂x/∂a = −(b/a²)(1 − e^{−aτ}) − (x0 − b/a) τ e^{−aτ}, with a = Φ + sΨσ (Φ+Ψ when sσ > 0,
    else Φ−Ψ) and b = sΓ; a zero crossing at τ0 moves with the parameters by
    dτ0 = −dx(τ0)/b (the slope there is b), which shortens the second piece. ``dx`` is
    updated in place; returns the new x.
    """
    du = u1 - u0
    if du == 0.0:
        return x
    s = 1.0 if du > 0.0 else -1.0
    tau = abs(du)
    b = s * gam
    if x > 0.0:
        sig = 1.0
    elif x < 0.0:
        sig = -1.0
    else:
        sig = 1.0 if b >= 0.0 else -1.0
    a = phi + s * psi * sig
    ia = 1 if s * sig > 0.0 else 2        # which of (Φ+Ψ, Φ−Ψ) the decay rate is
    if x != 0.0 and b != 0.0 and (b > 0.0) != (x > 0.0):
        if a == 0.0:
            tau0 = -x / b
        else:
            r = (b / a) / (b / a - x)
            tau0 = -math.log(r) / a if r > 0.0 else -1.0
        if 0.0 < tau0 < tau:
            _, p_x, p_a, p_b, _ = _piece_sens(x, tau0, a, b)
            # d(tau0) = -(dx at tau0) / slope, slope = b - a*0 = b
            dt0_0 = -(p_x * dx[0] + p_b * s) / b
            dt0_1 = -(p_x * dx[1] + (p_a if ia == 1 else 0.0)) / b
            dt0_2 = -(p_x * dx[2] + (p_a if ia == 2 else 0.0)) / b
            sig = -sig
            a = phi + s * psi * sig
            ia = 3 - ia
            xn, _, q_a, q_b, q_t = _piece_sens(0.0, tau - tau0, a, b)
            dx[0] = q_b * s - q_t * dt0_0
            dx[1] = (q_a if ia == 1 else 0.0) - q_t * dt0_1
            dx[2] = (q_a if ia == 2 else 0.0) - q_t * dt0_2
            return xn
    xn, p_x, p_a, p_b, _ = _piece_sens(x, tau, a, b)
    dx[0] = p_x * dx[0] + p_b * s
    dx[1] = p_x * dx[1] + (p_a if ia == 1 else 0.0)
    dx[2] = p_x * dx[2] + (p_a if ia == 2 else 0.0)
    return xn


@njit(cache=True)
def bouc_wen_gram(theta, v, y, start, gram, grad, res):
    """Bouc-Wen fit: e_i = G_h v_i − x_h(t_i) + y_0 − y_i over θ = (Γ, Φ+Ψ, Φ−Ψ, G_h, y_0).

    x_h from 0, advanced by the exact closed form of the model (:func:`_advance_sens`
    computes the same x as ``_bouc_wen_kernel.advance``, operation for operation, plus its
    derivatives).
    """
    gam = theta[0]
    phi = 0.5 * (theta[1] + theta[2])
    psi = 0.5 * (theta[1] - theta[2])
    x = 0.0
    dx = np.zeros(3)
    row = np.empty(5)
    row[4] = 1.0
    cost = 0.0
    for i in range(v.shape[0]):
        if i > 0:
            x = _advance_sens(gam, phi, psi, x, dx, v[i - 1], v[i])
        e = theta[3] * v[i] - x + theta[4] - y[i]
        res[i] = e
        if i < start:
            continue
        row[0] = -dx[0]
        row[1] = -dx[1]
        row[2] = -dx[2]
        row[3] = v[i]
        cost += 0.5 * e * e
        _fold(row, e, gram, grad)
    return cost


# --------------------------------------------------------------------------- direct-inverse RDPI
@njit(cache=True)
def rdpi_inverse_gram(r, k, b, c, g, y, dt, u, start, cols, gram, grad, res):
    """Direct-inverse RDPI fit: e_i = û(t_i) − u_i and ∂e_i/∂(k, b, c, g) at the columns ``cols``.

    û = G(Σ_j (k_j ẏ + b_j) z_j), z_j = F_{r_j}[S(y)] from zero memory, S(y) = Σ c_l y^l,
    G(x) = Σ g_l x^l, ẏ the backward difference (0 at the first sample), as
    ``_play_kernel.rdpi_inverse_step``. A play that clips carries ∂z_j/∂c_l = y^l (the
    derivative of S(y) ∓ r_j); one that holds keeps its previous sensitivity.
    """
    n = r.shape[0]
    m = c.shape[0]
    q = g.shape[0]
    z = np.zeros(n)
    dz = np.zeros((n, m))
    ypow = np.empty(m)
    full = np.empty(2 * n + m + q)
    row = np.empty(cols.shape[0])
    y_prev = y[0]
    cost = 0.0
    for i in range(y.shape[0]):
        yi = y[i]
        rate = (yi - y_prev) / dt
        y_prev = yi
        p = 1.0
        for l in range(m):
            p *= yi
            ypow[l] = p
        sv = _poly(c, 0, m, yi)             # as the model: Horner form
        acc = 0.0
        for l in range(m):
            full[2 * n + l] = 0.0
        for j in range(n):
            zj = z[j]
            lo = sv - r[j]
            hi = sv + r[j]
            if zj < lo or zj > hi:
                zj = lo if zj < lo else hi
                for l in range(m):
                    dz[j, l] = ypow[l]
            z[j] = zj
            wj = k[j] * rate + b[j]
            acc += wj * zj
            full[j] = rate * zj
            full[n + j] = zj
            for l in range(m):
                full[2 * n + l] += wj * dz[j, l]
        # G and G'
        dg = 0.0
        p = 1.0
        for l in range(q):
            dg += (l + 1) * g[l] * p
            p *= acc
            full[2 * n + m + l] = p
        e = _poly(g, 0, q, acc) - u[i]
        res[i] = e
        if i < start:
            continue
        for t in range(2 * n + m):
            full[t] *= dg
        for t in range(cols.shape[0]):
            row[t] = full[cols[t]]
        cost += 0.5 * e * e
        _fold(row, e, gram, grad)
    return cost
