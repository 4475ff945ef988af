"""Slow, obvious reference implementations of the hysteresis kernels (pure Python loops)."""

import numpy as np


def pi_ref(r, w, u):
    z = np.zeros(len(r))
    out = []
    for ui in u:
        for j in range(len(r)):
            z[j] = max(ui - r[j], min(ui + r[j], z[j]))
        out.append(float(np.dot(w, z)))
    return np.array(out)


def dead_zone_ref(s, w, z):
    total = 0.0
    for si, wi in zip(s, w):
        if si > 0:
            total += wi * max(z - si, 0.0)
        elif si < 0:
            total += wi * min(z - si, 0.0)
        else:
            total += wi * z
    return total


def mpi_ref(r, w, s, ws, u):
    return np.array([dead_zone_ref(s, ws, h) for h in pi_ref(r, w, u)])


def rdpi_inverse_ref(r, k, b, c, g, y, dt):
    z = np.zeros(len(r))
    prev = y[0]
    out = []
    for yi in y:
        rate = (yi - prev) / dt
        prev = yi
        s = sum(cj * yi ** (j + 1) for j, cj in enumerate(c))
        acc = 0.0
        for i in range(len(r)):
            z[i] = max(s - r[i], min(s + r[i], z[i]))
            acc += (k[i] * rate + b[i]) * z[i]
        out.append(sum(gl * acc ** (l + 1) for l, gl in enumerate(g)))
    return np.array(out)


def preisach_ref(alpha, beta, mu, offset, u):
    s = np.where(alpha <= u[0], 1.0, -1.0)
    out = []
    for ui in u:
        for k in range(len(alpha)):
            if ui >= alpha[k]:
                s[k] = 1.0
            elif ui <= beta[k]:
                s[k] = -1.0
        out.append(offset + float(np.dot(mu, s)))
    return np.array(out)


def creep_ref(g0, tau, c, u, dt):
    x = np.full(len(tau), u[0])
    prev = u[0]
    out = []
    for ui in u:
        x = np.exp(-dt / tau) * x + (1 - np.exp(-dt / tau)) * prev
        prev = ui
        out.append(g0 * ui + float(np.dot(c, x)))
    return np.array(out)


def pi_numpy_loop(r, w, u):
    """Per-sample numpy loop (vectorised over operators): the benchmark baseline."""
    z = np.zeros(len(r))
    out = np.empty(len(u))
    for i, ui in enumerate(u):
        z = np.maximum(ui - r, np.minimum(ui + r, z))
        out[i] = w @ z
    return out


def hysteresis_ratio_ref(u, y, bins=50):
    """h/H with numpy's digitize and bincount (the formulation the compiled pass replaced)."""
    du = np.diff(u)
    um, ym = u[1:], y[1:]
    edges = np.linspace(u.min(), u.max(), bins + 3)[1:-1]
    idx = np.digitize(um, edges) - 1
    ok = (idx >= 0) & (idx < bins)
    up, dn = ok & (du > 0), ok & (du < 0)
    cu, cd = np.bincount(idx[up], minlength=bins), np.bincount(idx[dn], minlength=bins)
    su = np.bincount(idx[up], weights=ym[up], minlength=bins)
    sd = np.bincount(idx[dn], weights=ym[dn], minlength=bins)
    both = (cu > 0) & (cd > 0)
    width = float(np.max(np.abs(sd[both] / cd[both] - su[both] / cu[both]))) if both.any() else 0.0
    return width / np.ptp(y)
