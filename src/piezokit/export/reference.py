"""Float reference of the generated step (feedforward, saturation, anti-windup) and the
analysed error bound of float32.

Anti-windup by back-calculation: with u = C x + D v (+ ff) and u_s = sat(u), the state update
is x' = A x + B v + L (u_s − u). Unsaturated, it is the controller itself; saturated, it is
x' = (A − L C) x + (B − L D) v + L u_s (no ff), a stable filter of the applied command when
A − L C is stable. L is the steady-state Kalman (observer) gain of (A, C) with unit
covariances, L = A P Cᵀ (C P Cᵀ + I)⁻¹, P the stabilizing solution of the discrete Riccati
equation, so A − L C is stable for any detectable (A, C).

float32 bound. Each stored signal is a sum of n terms c_j s_j. Rounding each coefficient to
float32 and evaluating the sum in float32 gives an error of at most
(γ_n + u)·Σ_j |c_j| |s_j| with u = 2⁻²⁴ and γ_n = n u / (1 − n u) (Higham, Accuracy and
Stability of Numerical Algorithms, §3.1). With |s_j| bounded by its worst case
(ℓ1 norm × the input range), each row is a rounding point r with a bounded injection e_r, and
the output error is at most Σ_r e_r ‖h_{w_r→y}‖₁, inflated by 1 % for the second-order terms.
The inputs are taken as exactly representable in float32.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from piezokit.errors import ExportError
from piezokit.export.bounds import l1_norms
from piezokit.export.realization import Realization

_U32 = 2.0 ** -24


def anti_windup_gain(r: Realization) -> np.ndarray:
    """L (n × p) of the back-calculation anti-windup of a one-section realization."""
    if len(r.sections) != 1:
        raise ExportError("anti_windup: needs a one-section realization (ss, balanced or modal)")
    s = r.sections[0]
    n, p = s.order, s.c.shape[0]
    if n == 0:
        return np.zeros((0, p))
    P = sla.solve_discrete_are(s.a.T, s.c.T, np.eye(n), np.eye(p))
    return s.a @ P @ s.c.T @ np.linalg.inv(s.c @ P @ s.c.T + np.eye(p))


def _row_terms(coefs_x, coefs_v, aw_row=None):
    """(kind, index, coefficient) of a C row in the generated order (zeros skipped)."""
    t = [("x", j, float(c)) for j, c in enumerate(coefs_x) if c != 0.0]
    t += [("v", j, float(c)) for j, c in enumerate(coefs_v) if c != 0.0]
    if aw_row is not None:
        t += [("w", j, float(c)) for j, c in enumerate(aw_row) if c != 0.0]
    return t


def _eval(terms, x, v, w) -> float:
    """Left-to-right sum as the generated C writes it: ±1 as ±s, others as ±|c|·s."""
    acc = None
    for kind, j, c in terms:
        s = x[j] if kind == "x" else (v[j] if kind == "v" else w[j])
        val = s if abs(c) == 1.0 else abs(c) * s
        neg = c < 0
        if acc is None:
            acc = -val if neg else val
        else:
            acc = acc - val if neg else acc + val
    return 0.0 if acc is None else acc


def simulate_float(r: Realization, u: np.ndarray, *, ff: np.ndarray | None = None,
                   saturation: tuple | None = None, aw_gain: np.ndarray | None = None) -> np.ndarray:
    """Float64 response (N, p) of the step as generated, from zero state, with the C's order
    of operations (so the float64 C matches it to the last bit on IEEE hardware without FMA
    contraction, which ``-std=c99`` leaves off).

    Parameters
    ----------
    r : Realization
    u : numpy.ndarray
        (N, m) inputs.
    ff : numpy.ndarray, optional
        (N, p) feedforward added before the saturation.
    saturation : (lo, hi), optional
    aw_gain : numpy.ndarray, optional
        Anti-windup L (needs ``saturation`` and one section).

    Returns
    -------
    numpy.ndarray
    """
    u = np.asarray(u, dtype=float).reshape(-1, r.ninputs)
    last = len(r.sections) - 1
    prog = []
    for i, s in enumerate(r.sections):
        outs = [_row_terms(s.c[k], s.d[k]) for k in range(s.c.shape[0])]
        aw = aw_gain if (i == last and aw_gain is not None) else None
        states = [_row_terms(s.a[k], s.b[k], None if aw is None else aw[k]) for k in range(s.order)]
        prog.append((outs, states))
    xs = [[0.0] * s.order for s in r.sections]
    y = np.empty((u.shape[0], r.noutputs))
    lo, hi = saturation if saturation is not None else (None, None)
    for k in range(u.shape[0]):
        v = [float(q) for q in u[k]]
        for i, (outs, states) in enumerate(prog):
            x = xs[i]
            w = [_eval(t, x, v, None) for t in outs]
            d = None
            if i == last:
                if ff is not None:
                    w = [wj + float(ff[k, j]) for j, wj in enumerate(w)]
                if saturation is not None:
                    ws = [min(max(wj, lo), hi) for wj in w]
                    d = [a - b for a, b in zip(ws, w)]
                    w = ws
            xs[i] = [_eval(t, x, v, d) for t in states]
            v = w
        y[k] = v
    return y


def float32_error_bound(r: Realization, input_range) -> np.ndarray:
    """Worst-case |y_float32 − y_float64| at each output for inputs |u_j| ≤ U_j (module docstring)."""
    f = r.flat()
    urange = np.broadcast_to(np.asarray(input_range, dtype=float), (r.ninputs,))
    g = l1_norms(f.a, np.hstack([f.b, f.bw]), f.cs, np.hstack([f.ds, f.dws]))
    m = r.ninputs
    peaks = g[:, :m] @ urange
    n = r.order
    inj_state, inj_out = [], []
    vb = np.asarray(urange, dtype=float)
    i0, j0 = 0, n
    for s in r.sections:
        k, p = s.order, s.c.shape[0]
        src = np.concatenate([peaks[i0:i0 + k], vb])
        for mat_x, mat_v, dst in ((s.a, s.b, inj_state), (s.c, s.d, inj_out)):
            for i in range(mat_x.shape[0]):
                coefs = np.abs(np.concatenate([mat_x[i], mat_v[i]]))
                nt = max(int(np.count_nonzero(coefs)), 1)
                gam = nt * _U32 / (1 - nt * _U32)
                dst.append((gam + _U32) * float(coefs @ src))
        vb = peaks[j0:j0 + p]
        i0 += k
        j0 += p
    e = np.array(inj_state + inj_out)
    return 1.01 * (g[f.out_rows, m:] @ e)
