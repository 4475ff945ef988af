"""Private, pure numba kernels of the Bouc-Wen model (seed 000 eq 2).

Parameters ``fp[fo:fo+4] = [Γ, Φ, Ψ, G_h]``. The state is the scalar hysteretic variable x_h.

Exact integration. With the input interpolated linearly across a step (v̇ constant, of sign
s), eq 2 divided by v̇ reads, in τ = s (v − v0) ∈ [0, |Δv|]:

    dx/dτ = sΓ − (Φ + sΨ σ) x,   σ = sgn(x),

a linear ODE on each piece where σ is constant, whose solution is
x(τ) = b/a + (x0 − b/a) e^{−aτ} (a = Φ + sΨσ, b = sΓ; x0 + bτ if a = 0). At x = 0 the slope is b,
so x crosses zero at most once per step, in the direction of b; the kernel finds that crossing
in closed form and continues on the other piece. The result is exact for the interpolated
input, for any increment (no sub-steps, no stiffness limit), and the model's rate
independence holds to round-off.

Kernels take the parameter array and an offset (no array slicing: a slice costs a reference
count update, which dominates such small kernels inside the engine's step loop).
"""

from __future__ import annotations

import math

from numba import njit

N_FP = 4


@njit(cache=True)
def _piece(x0, tau, a, b):
    """Solution of dx/dτ = b − a x after τ from x0."""
    if a == 0.0:
        return x0 + b * tau
    xs = b / a
    return xs + (x0 - xs) * math.exp(-a * tau)


@njit(cache=True)
def advance(fp, fo, xh, u0, u1):
    """Hysteretic state after the input moves linearly from ``u0`` to ``u1`` (exact)."""
    du = u1 - u0
    if du == 0.0:
        return xh
    gam = fp[fo]
    phi = fp[fo + 1]
    psi = fp[fo + 2]
    s = 1.0 if du > 0.0 else -1.0
    tau = abs(du)
    b = s * gam
    x = xh
    if x > 0.0:
        sig = 1.0
    elif x < 0.0:
        sig = -1.0
    else:
        sig = 1.0 if b >= 0.0 else -1.0
    a = phi + s * psi * sig
    if x != 0.0 and b != 0.0 and (b > 0.0) != (x > 0.0):
        # moving towards zero: where does it get there?
        if a == 0.0:
            tau0 = -x / b
        else:
            r = (b / a) / (b / a - x)
            tau0 = -math.log(r) / a if r > 0.0 else -1.0
        if 0.0 < tau0 < tau:
            tau -= tau0
            x = 0.0
            sig = -sig
            a = phi + s * psi * sig
    return _piece(x, tau, a, b)


@njit(cache=True)
def output(fp, fo, xh, u):
    """Output G_h·v − x_h."""
    return fp[fo + 3] * u - xh


@njit(cache=True)
def simulate_kernel(fp, v, x0, out):
    """Open-loop response to the samples ``v`` (only their sequence matters).

    Writes the outputs into ``out`` (same length as ``v``) and returns the final state.
    """
    x = x0
    out[0] = output(fp, 0, x, v[0])
    for i in range(1, v.shape[0]):
        x = advance(fp, 0, x, v[i - 1], v[i])
        out[i] = output(fp, 0, x, v[i])
    return x


# --------------------------------------------------------------------------- eq 16 compensator
# Engine contract (discrete operator): compensator_step(fp, ip, state, u, dt) -> float with
# fp = [Gamma, Phi, Psi, G_h], ip unused (empty), state = [x_h, v_prev] (the internal Bouc-Wen copy
# and the compensator's previous output).

@njit(cache=True)
def _plant_residual(xh, v0, v, ub, fp):
    return fp[3] * v - advance(fp, 0, xh, v0, v) - ub


@njit(cache=True)
def compensator_step(fp, ip, state, u, dt):
    """Seed 000 eq 16: v = (x_h + u_b) / G_h, with x_h the Bouc-Wen state driven by v itself.

    The loop is algebraic (x_h depends on the new v through the RK4 step from v_prev), so v is
    the root of g(v) = G_h v - x_h(v) - u_b, found by Illinois false position inside the
    bracket [(u_b - B)/G_h, (u_b + B)/G_h], B >= max |x_h| (the Bouc-Wen bound). In series
    with the same Bouc-Wen model, the plant output G_h v - x_h then
    equals u_b to the solver tolerance.
    """
    ub = u
    gh = fp[3]
    xh = state[0]
    v0 = state[1]
    bound = abs(fp[0]) / (fp[1] + fp[2])
    big = max(bound, abs(xh)) * 1.001 + 1e-9
    lo = (ub - big) / gh
    hi = (ub + big) / gh
    glo = _plant_residual(xh, v0, lo, ub, fp)
    ghi = _plant_residual(xh, v0, hi, ub, fp)
    for _ in range(60):  # widen if the bracket does not hold (never for a consistent state)
        if glo <= 0.0 and ghi >= 0.0:
            break
        big *= 2.0
        lo = (ub - big) / gh
        hi = (ub + big) / gh
        glo = _plant_residual(xh, v0, lo, ub, fp)
        ghi = _plant_residual(xh, v0, hi, ub, fp)
    tol = 1e-13 * (1.0 + abs(ub))
    v = 0.5 * (lo + hi)
    side = 0
    for _ in range(200):
        v = (lo * ghi - hi * glo) / (ghi - glo) if ghi != glo else 0.5 * (lo + hi)
        gv = _plant_residual(xh, v0, v, ub, fp)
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
    state[0] = advance(fp, 0, xh, v0, v)
    state[1] = v
    return v


@njit(cache=True)
def compensator_simulate(fp, ip, state, ub, out):
    for i in range(ub.shape[0]):
        out[i] = compensator_step(fp, ip, state, ub[i], 1.0)
