"""Private, pure numba kernels of the Bouc-Wen model (seed 000 eq 2).

Parameters ``fp[fo:fo+4] = [Γ, Φ, Ψ, G_h]``. The state is the scalar hysteretic variable x_h.

With the input interpolated linearly across a step (v̇ constant), eq 2 reads
dx_h/dt = v̇ · f(x_h) with f(x) = Γ − Φ sgn(v̇) x − Ψ |x|, so classical RK4 in time with step h
is the same arithmetic as RK4 in the input with step Δv = v̇ h: the kernels integrate in the
input increment, which also makes the model's rate independence exact.

Kernels take the parameter array and an offset (no array slicing: a slice costs a reference
count update, which dominates such small kernels inside the engine's step loop).
"""

from __future__ import annotations

import math

from numba import njit

N_FP = 4

# Largest input increment per RK4 sub-step, in units of 1/(|Φ|+|Ψ|): keeps the explicit
# integration well inside RK4's stability region (|hλ| < 2.78) and accurate to ~1e-7.
MAX_STEP = 0.1


@njit(cache=True)
def _f(gam, phi_s, psi, x):
    return gam - phi_s * x - psi * abs(x)


@njit(cache=True)
def advance(fp, fo, xh, u0, u1, nsub):
    """Hysteretic state after the input moves linearly from ``u0`` to ``u1``.

    ``nsub`` is the minimum number of RK4 sub-steps; more are taken when the increment is large,
    so that each sub-step changes v by at most ``MAX_STEP / (|Φ| + |Ψ|)`` (the model is stiff in
    v with rate Φ + Ψ).
    """
    du = u1 - u0
    if du == 0.0:
        return xh
    gam = fp[fo]
    phi = fp[fo + 1]
    psi = fp[fo + 2]
    need = int(math.ceil(abs(du) * (abs(phi) + abs(psi)) / MAX_STEP))
    if need > nsub:
        nsub = need
    h = du / nsub
    phi_s = phi if du > 0.0 else -phi
    x = xh
    for _ in range(nsub):
        k1 = _f(gam, phi_s, psi, x)
        k2 = _f(gam, phi_s, psi, x + 0.5 * h * k1)
        k3 = _f(gam, phi_s, psi, x + 0.5 * h * k2)
        k4 = _f(gam, phi_s, psi, x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


@njit(cache=True)
def output(fp, fo, xh, u):
    """Output G_h·v − x_h."""
    return fp[fo + 3] * u - xh


@njit(cache=True)
def simulate_kernel(fp, v, x0, nsub, out):
    """Open-loop response to the samples ``v`` (only their sequence matters).

    Writes the outputs into ``out`` (same length as ``v``) and returns the final state.
    """
    x = x0
    out[0] = output(fp, 0, x, v[0])
    for i in range(1, v.shape[0]):
        x = advance(fp, 0, x, v[i - 1], v[i], nsub)
        out[i] = output(fp, 0, x, v[i])
    return x


# --------------------------------------------------------------------------- eq 16 compensator
# Engine contract (discrete operator): compensator_step(fp, ip, state, u, dt) -> float with
# fp = [Gamma, Phi, Psi, G_h], ip = [nsub], state = [x_h, v_prev] (the internal Bouc-Wen copy
# and the compensator's previous output).

@njit(cache=True)
def _plant_residual(fp, nsub, xh, v0, v, ub):
    return fp[3] * v - advance(fp, 0, xh, v0, v, nsub) - ub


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
    nsub = ip[0]
    xh = state[0]
    v0 = state[1]
    bound = abs(fp[0]) / (fp[1] + fp[2])
    big = max(bound, abs(xh)) * 1.001 + 1e-9
    lo = (ub - big) / gh
    hi = (ub + big) / gh
    glo = _plant_residual(fp, nsub, xh, v0, lo, ub)
    ghi = _plant_residual(fp, nsub, xh, v0, hi, ub)
    for _ in range(60):  # widen if the bracket does not hold (never for a consistent state)
        if glo <= 0.0 and ghi >= 0.0:
            break
        big *= 2.0
        lo = (ub - big) / gh
        hi = (ub + big) / gh
        glo = _plant_residual(fp, nsub, xh, v0, lo, ub)
        ghi = _plant_residual(fp, nsub, xh, v0, hi, ub)
    tol = 1e-13 * (1.0 + abs(ub))
    v = 0.5 * (lo + hi)
    side = 0
    for _ in range(200):
        v = (lo * ghi - hi * glo) / (ghi - glo) if ghi != glo else 0.5 * (lo + hi)
        gv = _plant_residual(fp, nsub, xh, v0, v, ub)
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
    state[0] = advance(fp, 0, xh, v0, v, nsub)
    state[1] = v
    return v


@njit(cache=True)
def compensator_simulate(fp, ip, state, ub, out):
    for i in range(ub.shape[0]):
        out[i] = compensator_step(fp, ip, state, ub[i], 1.0)
