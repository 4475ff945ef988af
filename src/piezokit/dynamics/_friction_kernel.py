"""Private, pure numba kernels of the LuGre stick-slip slider (see :mod:`.friction`).

Parameters ``fp[fo:fo+8] = [m, σ0, σ1, σ2, Fc, Fs, vs, F_load]``; state ``[x_s, v_s, z]``.
The piezo tip position x_p is interpolated linearly across a step, so its velocity
v_p = Δx_p/dt is constant over the step. Kernels index by offset (no slicing in step loops).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def _rates(fp, fo, xs, vs, z, vp):
    """(dx_s, dv_s, dz) of the LuGre slider for tip velocity vp."""
    m = fp[fo]
    s0 = fp[fo + 1]
    s1 = fp[fo + 2]
    s2 = fp[fo + 3]
    fc = fp[fo + 4]
    fs = fp[fo + 5]
    vstr = fp[fo + 6]
    fload = fp[fo + 7]
    vr = vp - vs
    g = fc + (fs - fc) * math.exp(-(vr / vstr) * (vr / vstr))
    dz = vr - s0 * abs(vr) * z / g
    f = s0 * z + s1 * dz + s2 * vr
    return vs, (f - fload) / m, dz


@njit(cache=True)
def advance(fp, fo, x, xo, xp0, xp1, dt, nsub):
    """Advance the state x[xo:xo+3] over one step of length dt, tip moving from xp0 to xp1.

    Classical RK4 with ``nsub`` fixed sub-steps (the block chooses them: the bristle dynamics
    are stiff, with rate σ0 |v_r| / g).
    """
    vp = (xp1 - xp0) / dt
    h = dt / nsub
    xs = x[xo]
    vs = x[xo + 1]
    z = x[xo + 2]
    for _ in range(nsub):
        a1, b1, c1 = _rates(fp, fo, xs, vs, z, vp)
        a2, b2, c2 = _rates(fp, fo, xs + 0.5 * h * a1, vs + 0.5 * h * b1, z + 0.5 * h * c1, vp)
        a3, b3, c3 = _rates(fp, fo, xs + 0.5 * h * a2, vs + 0.5 * h * b2, z + 0.5 * h * c2, vp)
        a4, b4, c4 = _rates(fp, fo, xs + h * a3, vs + h * b3, z + h * c3, vp)
        xs += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        vs += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        z += h / 6.0 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    x[xo] = xs
    x[xo + 1] = vs
    x[xo + 2] = z


@njit(cache=True)
def simulate_kernel(fp, xp, dt, nsub, x, out):
    """Slider position for the tip positions ``xp`` sampled every ``dt``; state x updated."""
    out[0] = x[0]
    for i in range(1, xp.shape[0]):
        advance(fp, 0, x, 0, xp[i - 1], xp[i], dt, nsub)
        out[i] = x[0]
