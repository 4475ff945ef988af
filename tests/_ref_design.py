"""Slow, obvious reference implementations for the design tests (independent of SLICOT)."""

from __future__ import annotations

import multiprocessing as mp

import numpy as np


def freqresp(a, b, c, d, omega):
    """G(jω) by a dense solve at each frequency."""
    n = a.shape[0]
    return np.array([c @ np.linalg.solve(1j * w * np.eye(n) - a, b) + d for w in omega])


def hinf_norm_ref(a, b, c, d, rel_tol=1e-6):
    """H∞ norm of a stable continuous system: dense grid lower bound, then Hamiltonian bisection.

    γ > ‖G‖∞ iff the Hamiltonian of the bounded-real lemma has no imaginary-axis eigenvalue
    (Boyd, Balakrishnan, Kabamba 1989).
    """
    assert np.max(np.linalg.eigvals(a).real) < 0, "reference norm needs a stable system"
    ev = np.abs(np.linalg.eigvals(a))
    om = np.concatenate([[0.0], np.logspace(np.log10(ev.min()) - 3, np.log10(ev.max()) + 3, 3000)])
    lo = max(np.linalg.svd(freqresp(a, b, c, d, om), compute_uv=False)[:, 0].max(),
             np.linalg.norm(d, 2))
    hi = 2 * lo + 1e-300

    def has_imag(g):
        r = g * g * np.eye(d.shape[1]) - d.T @ d
        ri = np.linalg.inv(r)
        ae = a + b @ ri @ d.T @ c
        h = np.block([[ae, b @ ri @ b.T],
                      [-c.T @ (np.eye(d.shape[0]) + d @ ri @ d.T) @ c, -ae.T]])
        lam = np.linalg.eigvals(h)
        scale = max(1.0, np.max(np.abs(lam)))
        return np.any(np.abs(lam.real) < 1e-9 * scale)

    while has_imag(hi):
        hi *= 2
    while hi / lo - 1 > rel_tol:
        mid = np.sqrt(lo * hi)
        if has_imag(mid):
            lo = mid
        else:
            hi = mid
    return float(np.sqrt(lo * hi))


def lft_ref(P, K, nmeas, ncon):
    """F_l(P, K) by python-control (StateSpace.lft), independent of design._ss."""
    import control

    return P.lft(K, ny=nmeas, nu=ncon)


def _hinfsyn_worker(args):
    import control

    a, b, c, d, nmeas, ncon = args
    P = control.ss(a, b, c, d)
    _k, _cl, gam, _rc = control.hinfsyn(P, nmeas, ncon)
    return float(gam)


class GuardedHinfsyn:
    """control.hinfsyn run in a child process with a per-call timeout (SB10AD can hang)."""

    def __init__(self, timeout: float = 600.0):   # a hang guard, never a speed requirement
        self.timeout = timeout
        self._ctx = mp.get_context("fork")
        self._pool = self._ctx.Pool(1)
        self.timeouts = 0

    def __call__(self, P, nmeas, ncon):
        args = (np.asarray(P.A), np.asarray(P.B), np.asarray(P.C), np.asarray(P.D), nmeas, ncon)
        res = self._pool.apply_async(_hinfsyn_worker, (args,))
        try:
            return res.get(timeout=self.timeout)
        except mp.TimeoutError:
            self.timeouts += 1
            self._pool.terminate()
            self._pool = self._ctx.Pool(1)
            return None
        except Exception:  # noqa: BLE001 - hinfsyn failure: no reference value
            return None

    def close(self):
        self._pool.terminate()
