"""Private, pure numba kernels of the discretized Preisach model and the LTI creep operator.

Engine contract of :mod:`piezokit.hysteresis`: ``step(fp, ip, state, u, dt) -> float``.

Preisach: ``fp = [alpha_1..alpha_R, beta_1..beta_R, mu_1..mu_R, offset]``, ``ip = [R]``,
``state = [s_1..s_R]`` with relay outputs s in {-1, +1}.

Creep operator: ``fp = [g0, tau_1..tau_K, c_1..c_K]`` (time constants rather than pole
factors, since those depend on ``dt``), ``ip = [K]``,
``state = [x_1..x_K, u_prev]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def preisach_step(fp, ip, state, u, dt):
    """Relays switch up at u >= alpha, down at u <= beta; y = offset + sum mu_k s_k."""
    nr = ip[0]
    y = fp[3 * nr]
    for k in range(nr):
        if u >= fp[k]:
            state[k] = 1.0
        elif u <= fp[nr + k]:
            state[k] = -1.0
        y += fp[2 * nr + k] * state[k]
    return y


@njit(cache=True)
def preisach_simulate(fp, ip, state, u, dt, out):
    for i in range(u.shape[0]):
        out[i] = preisach_step(fp, ip, state, u[i], dt)


@njit(cache=True)
def relay_matrix(alpha, beta, state, u, out):
    """Relay outputs ``out[i, k]`` (the Preisach regressor)."""
    nr = alpha.shape[0]
    for i in range(u.shape[0]):
        ui = u[i]
        for k in range(nr):
            if ui >= alpha[k]:
                state[k] = 1.0
            elif ui <= beta[k]:
                state[k] = -1.0
            out[i, k] = state[k]


@njit(cache=True)
def creep_step(fp, ip, state, u, dt):
    """ZOH-exact lags x_k <- a_k x_k + (1 - a_k) u_prev, a_k = exp(-dt/tau_k);
    y = g0 u + sum c_k x_k."""
    nk = ip[0]
    up = state[nk]
    y = fp[0] * u
    for k in range(nk):
        a = np.exp(-dt / fp[1 + k])
        x = a * state[k] + (1.0 - a) * up
        state[k] = x
        y += fp[1 + nk + k] * x
    state[nk] = u
    return y


@njit(cache=True)
def creep_simulate(fp, ip, state, u, dt, out):
    for i in range(u.shape[0]):
        out[i] = creep_step(fp, ip, state, u[i], dt)


@njit(cache=True)
def lag_matrix(taus, x0, up0, u, dt, out):
    """Lag states x_k(t_i) of the creep operator for unit weights (the creep regressor)."""
    nk = taus.shape[0]
    x = x0.copy()
    a = np.exp(-dt / taus)
    up = up0
    for i in range(u.shape[0]):
        for k in range(nk):
            x[k] = a[k] * x[k] + (1.0 - a[k]) * up
            out[i, k] = x[k]
        up = u[i]
