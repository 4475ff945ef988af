"""Private, pure numba kernels of the Bouc-Wen model (seed 000 eq 2).

Conventions shared by every continuous nonlinear block of the engine:

- ``fp`` float64 parameter vector, ``ip`` int64 parameter vector, ``x`` state vector;
- ``deriv(fp, ip, x, u, udot, dx)`` writes dx/dt into ``dx`` for input ``u`` and input rate
  ``udot`` (the engine interpolates the input linearly across a step, so ``udot`` is constant
  over the step);
- ``output(fp, ip, x, u)`` returns the scalar output.

Bouc-Wen parameters: ``fp = [Gamma, Phi, Psi, G_h]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

N_FP = 4
N_STATE = 1


@njit(cache=True)
def deriv(fp, ip, x, u, udot, dx):
    """dx/dt = Γ v̇ − Φ |v̇| x − Ψ v̇ |x|."""
    gam = fp[0]
    phi = fp[1]
    psi = fp[2]
    h = x[0]
    dx[0] = gam * udot - phi * abs(udot) * h - psi * udot * abs(h)


@njit(cache=True)
def output(fp, ip, x, u):
    """Output G_h·v − x."""
    return fp[3] * u - x[0]


# Largest input increment per RK4 sub-step, in units of 1/(|Φ|+|Ψ|): keeps the explicit
# integration well inside RK4's stability region (|hλ| < 2.78) and accurate to ~1e-7.
MAX_STEP = 0.1


@njit(cache=True)
def rk4_advance(fp, ip, x, u0, u1, dt, nsub, k1, k2, k3, k4, xt):
    """Advance ``x`` in place over one step of length ``dt``, input linear from u0 to u1.

    ``nsub`` is the minimum number of RK4 sub-steps; more are taken when the input increment
    is large, so that each sub-step changes v by at most ``MAX_STEP / (|Φ| + |Ψ|)`` (the model
    is stiff in v with rate Φ + Ψ). ``k1..k4`` and ``xt`` are scratch arrays of the state size.
    """
    n = x.shape[0]
    need = int(np.ceil(abs(u1 - u0) * (abs(fp[1]) + abs(fp[2])) / MAX_STEP))
    if need > nsub:
        nsub = need
    h = dt / nsub
    udot = (u1 - u0) / dt
    for s in range(nsub):
        ua = u0 + (u1 - u0) * (s / nsub)
        um = u0 + (u1 - u0) * ((s + 0.5) / nsub)
        ub = u0 + (u1 - u0) * ((s + 1.0) / nsub)
        deriv(fp, ip, x, ua, udot, k1)
        for i in range(n):
            xt[i] = x[i] + 0.5 * h * k1[i]
        deriv(fp, ip, xt, um, udot, k2)
        for i in range(n):
            xt[i] = x[i] + 0.5 * h * k2[i]
        deriv(fp, ip, xt, um, udot, k3)
        for i in range(n):
            xt[i] = x[i] + h * k3[i]
        deriv(fp, ip, xt, ub, udot, k4)
        for i in range(n):
            x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def simulate_kernel(fp, ip, v, x0, nsub, out):
    """Open-loop response to samples ``v`` (unit time step: Bouc-Wen is rate-independent).

    Writes the outputs into ``out`` (same length as ``v``) and returns the final state.
    """
    x = x0.copy()
    k1 = np.empty(1)
    k2 = np.empty(1)
    k3 = np.empty(1)
    k4 = np.empty(1)
    xt = np.empty(1)
    out[0] = output(fp, ip, x, v[0])
    for i in range(1, v.shape[0]):
        rk4_advance(fp, ip, x, v[i - 1], v[i], 1.0, nsub, k1, k2, k3, k4, xt)
        out[i] = output(fp, ip, x, v[i])
    return x


# --------------------------------------------------------------------------- eq 16 compensator
# Engine contract (discrete operator): compensator_step(fp, ip, state, u, dt) -> float with
# fp = [Gamma, Phi, Psi, G_h], ip = [nsub], state = [x_h, v_prev] (the internal Bouc-Wen copy
# and the compensator's previous output).

@njit(cache=True)
def _plant_residual(fp, ip, x, v0, v, ub, xt, k1, k2, k3, k4, xs):
    xt[0] = x[0]
    rk4_advance(fp, ip, xt, v0, v, 1.0, ip[0], k1, k2, k3, k4, xs)
    return fp[3] * v - xt[0] - ub


@njit(cache=True)
def compensator_step(fp, ip, state, u, dt):
    """Seed 000 eq 16: v = (x_h + u_b) / G_h, with x_h the Bouc-Wen state driven by v itself.

    The loop is algebraic (x_h depends on the new v through the RK4 step from v_prev), so v is
    the root of g(v) = G_h v - x_h(v) - u_b, found by Illinois false position inside the
    bracket [(u_b - B)/G_h, (u_b + B)/G_h], B >= max |x_h| (the Bouc-Wen bound). In series
    with the same Bouc-Wen model and the same RK4 sub-steps, the plant output G_h v - x_h then
    equals u_b to the solver tolerance.
    """
    ub = u
    gh = fp[3]
    x = state[0:1]
    v0 = state[1]
    xt = np.empty(1)
    k1 = np.empty(1)
    k2 = np.empty(1)
    k3 = np.empty(1)
    k4 = np.empty(1)
    xs = np.empty(1)
    bound = abs(fp[0]) / (fp[1] + fp[2])
    big = max(bound, abs(x[0])) * 1.001 + 1e-9
    lo = (ub - big) / gh
    hi = (ub + big) / gh
    glo = _plant_residual(fp, ip, x, v0, lo, ub, xt, k1, k2, k3, k4, xs)
    ghi = _plant_residual(fp, ip, x, v0, hi, ub, xt, k1, k2, k3, k4, xs)
    for _ in range(60):  # widen if the bracket does not hold (never for a consistent state)
        if glo <= 0.0 and ghi >= 0.0:
            break
        big *= 2.0
        lo = (ub - big) / gh
        hi = (ub + big) / gh
        glo = _plant_residual(fp, ip, x, v0, lo, ub, xt, k1, k2, k3, k4, xs)
        ghi = _plant_residual(fp, ip, x, v0, hi, ub, xt, k1, k2, k3, k4, xs)
    tol = 1e-13 * (1.0 + abs(ub))
    v = 0.5 * (lo + hi)
    side = 0
    for _ in range(200):
        v = (lo * ghi - hi * glo) / (ghi - glo) if ghi != glo else 0.5 * (lo + hi)
        gv = _plant_residual(fp, ip, x, v0, v, ub, xt, k1, k2, k3, k4, xs)
        if abs(gv) <= tol or hi - lo <= 1e-15 * (1.0 + abs(v)):
            break
        if gv < 0.0:
            lo, glo = v, gv
            if side == -1:
                ghi *= 0.5
            side = -1
        else:
            hi, ghi = v, gv
            if side == 1:
                glo *= 0.5
            side = 1
    _plant_residual(fp, ip, x, v0, v, ub, xt, k1, k2, k3, k4, xs)
    state[0] = xt[0]
    state[1] = v
    return v


@njit(cache=True)
def compensator_simulate(fp, ip, state, ub, out):
    for i in range(ub.shape[0]):
        out[i] = compensator_step(fp, ip, state, ub[i], 1.0)
