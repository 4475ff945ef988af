"""Local refinement of a full-order H∞ controller on the exact closed-loop norm (no rank condition).

The singular problems of seed 000 (D12 = 0) have an infimum γ* approached only by controllers
whose poles go to infinity; the Riccati route reaches it through a penalty z = ρu and the LMI
route through a bound on (R, S), and both lose accuracy long before γ*. This module starts from
any stabilizing controller K₀ (e.g. the verified Riccati design with ρ = 1e-3) and lowers the
closed-loop norm of the plant **as given**,

.. math:: \\min_{\\Theta} \\; f(\\Theta) = \\| F_l(P, K(\\Theta)) \\|_\\infty, \\qquad
          \\Theta = \\begin{bmatrix} A_K & B_K \\\\ C_K & D_K \\end{bmatrix},

over all entries of the controller realization (same order as K₀). f is nonsmooth: the σ̄ of a
near-optimal loop is flat over decades of frequency, so a step must lower it at all those
frequencies at once. Each iteration therefore linearizes σ̄ at every grid frequency within
``spread`` of the peak (and at AB13DD's peak), with gradients

.. math:: \\nabla_\\Theta \\bar\\sigma(\\omega_k) = \\mathrm{Re}\\big[\\, \\overline{T_{zv}(j\\omega_k)^H u_k}
          \\; (T_{\\bar y w}(j\\omega_k)\\, v_k)^T \\big]

(u_k, v_k the top singular vectors of F_l(P, K)(jω_k); T_zv the closed-loop map from a
perturbation δv added to v = [ẋ_K; u], T_ȳw the map from w to ȳ = [x_K; y]), and takes the
proximal step of the linearized max, min_d max_k (σ̄_k + g_k·d) + μ/2 ‖d‖², a small QP (Clarabel),
with proximity control of μ (a step is accepted when the true norm falls by ≥ 10 % of the
predicted decrease; μ is raised ×4 otherwise) — the nonsmooth method of hinfstruct (Apkarian &
Noll, IEEE TAC 2006), here on the full-order realization.

The search runs on the plant rescaled as for Riccati (states, controls, measurements) and, in
continuous time, on the frequency s/ω₀ (:func:`piezokit.design.hinf_lmi.frequency_scale`); the
closed-loop norm is invariant under both. An unstable or ill-posed iterate has f = ∞ (the proximity
parameter is raised). Every accepted point's norm is SLICOT AB13DD's; **the returned γ is
recomputed on the plant as given with the grid cross-check** (:func:`_ss.hinf_norm_checked`),
and a result no lower than the start's verified norm raises :class:`SynthesisError`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import control
import numpy as np

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.errors import ParameterError, SynthesisError


@dataclass(frozen=True)
class RefineOptions:
    """Settings of :func:`refine_controller`.

    Attributes
    ----------
    max_iter : int
        Descent iterations (each one local model and its proximal steps).
    tol : float
        Stop when ``window`` iterations together lowered the norm by less than this fraction.
    window : int
        Iterations over which the relative decrease is measured.
    max_evaluations : int
        Cap on closed-loop norm evaluations (AB13DD calls).
    spread : float
        Peaks of σ̄ within this fraction of the norm enter the local model (the equalized
        σ̄ of a near-optimal loop has many).
    grid_points : int
        Log-spaced frequencies on which the peaks are located.
    pole_factor : float
        Continuous time: an iterate whose fastest controller pole exceeds pole_factor × the
        larger of the plant's and the starting controller's fastest pole (|λ|, rad/s) counts
        as f = ∞ (the singular problem's infimum is approached with poles going to infinity;
        this bounds them).
    """

    max_iter: int = 200
    tol: float = 1e-4
    window: int = 20
    max_evaluations: int = 3000
    spread: float = 0.05
    grid_points: int = 400
    pole_factor: float = 10.0

    def __post_init__(self):
        V.integer("max_iter", self.max_iter, minimum=1)
        V.positive("tol", self.tol)
        V.integer("window", self.window, minimum=1)
        V.integer("max_evaluations", self.max_evaluations, minimum=2)
        if not 0.0 < self.spread < 1.0:
            raise ParameterError(f"spread: expected a value in (0, 1), got {self.spread!r}")
        V.integer("grid_points", self.grid_points, minimum=10)
        V.positive("pole_factor", self.pole_factor)


@dataclass(frozen=True)
class RefineResult:
    """A refined controller and its verified closed-loop norm.

    Attributes
    ----------
    K : control.StateSpace
        The refined controller (same order and timebase as the start).
    gamma : float
        ‖F_l(P, K)‖∞ recomputed on the plant as given (AB13DD with the grid cross-check).
    gamma_start : float
        The same for the starting controller.
    peak_frequency : float
        Frequency of γ, rad/s.
    closed_loop : control.StateSpace
        F_l(P, K).
    iterations, evaluations : int
        Descent iterations and norm evaluations.
    stop : str
        Why the search stopped.
    fastest_pole : float
        Largest |λ(A_K)| of the refined controller, rad/s (continuous time).
    cpu_seconds : float
        Process CPU time of the refinement, s.
    """

    K: control.StateSpace
    gamma: float
    gamma_start: float
    peak_frequency: float
    closed_loop: control.StateSpace
    iterations: int
    evaluations: int
    stop: str
    fastest_pole: float
    cpu_seconds: float


def _augmented(a, b, c, d, nmeas, ncon, nk):
    """P̄ with the controller states pulled out, as blocks: v = [ẋ_K; u] = Θ ȳ, ȳ = [x_K; y].

    Returns (Ā, B̄1, B̄2, C̄1, C̄2, D11, D̄12, D̄21, D̄22)."""
    n = a.shape[0]
    m1 = b.shape[1] - ncon
    p1 = c.shape[0] - nmeas
    b1, b2, c1, c2 = b[:, :m1], b[:, m1:], c[:p1], c[p1:]
    d11, d12, d21, d22 = d[:p1, :m1], d[:p1, m1:], d[p1:, :m1], d[p1:, m1:]
    nv = nk + ncon
    abar = np.block([[a, np.zeros((n, nk))], [np.zeros((nk, n + nk))]])
    b1bar = np.vstack([b1, np.zeros((nk, m1))])
    b2bar = np.block([[np.zeros((n, nk)), b2], [np.eye(nk), np.zeros((nk, ncon))]])
    c1bar = np.hstack([c1, np.zeros((p1, nk))])
    c2bar = np.block([[np.zeros((nk, n)), np.eye(nk)], [c2, np.zeros((nmeas, nk))]])
    d12bar = np.hstack([np.zeros((p1, nk)), d12])
    d21bar = np.vstack([np.zeros((nk, m1)), d21])
    d22bar = np.block([[np.zeros((nk, nv))], [np.zeros((nmeas, nk)), d22]])
    return abar, b1bar, b2bar, c1bar, c2bar, d11, d12bar, d21bar, d22bar


def _closed(parts, th):
    """Closed loop of P̄ with v = Θ ȳ + δv: (A, [B_w, B_δv], [C_z; C_ȳ], D) or None if ill-posed."""
    abar, b1, b2, c1, c2, d11, d12, d21, d22 = parts
    mm = np.eye(th.shape[0]) - th @ d22
    try:
        q = np.linalg.solve(mm, th)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(q)):
        return None
    e_rows = np.hstack([c2, d21, d22])          # e = C̄2 x̄ + D̄21 w + D̄22 δv; v = Θ ȳ = Q e
    qe = q @ e_rows
    nx, m1 = abar.shape[0], b1.shape[1]
    top = np.hstack([abar, b1, b2]) + b2 @ qe
    z = np.hstack([c1, d11, d12]) + d12 @ qe
    ybar = e_rows + d22 @ qe
    acl, bcl = top[:, :nx], top[:, nx:]
    ccl = np.vstack([z[:, :nx], ybar[:, :nx]])
    dcl = np.vstack([z[:, nx:], ybar[:, nx:]])
    return acl, bcl, ccl, dcl, m1


class _Objective:
    """σ̄ of F_l(P̃, K(θ)) on the scaled plant: the norm (AB13DD), the active peaks and their
    gradients with respect to θ = vec(Θ)."""

    def __init__(self, plant, nmeas, ncon, nk, dt, pole_limit, grid):
        self.parts = _augmented(*plant, nmeas, ncon, nk)
        self.nv, self.ny = nk + ncon, nk + nmeas
        self.m1 = plant[1].shape[1] - ncon
        self.p1 = plant[2].shape[0] - nmeas
        self.nk, self.dt, self.pole_limit, self.grid = nk, dt, pole_limit, grid
        self.evaluations = 0

    def loop(self, x):
        """Closed loop at θ = x, or None when it is ill-posed, unstable or too fast."""
        th = x.reshape(self.nv, self.ny)
        nk = self.nk
        if self.dt == 0 and nk and np.max(np.abs(np.linalg.eigvals(th[:nk, :nk]))) > self.pole_limit:
            return None
        cl = _closed(self.parts, th)
        if cl is None or not _ss.is_stable(cl[0], self.dt):
            return None
        return cl[:4]

    def norm(self, x):
        """(‖F_l‖∞ by AB13DD, peak frequency, closed loop); ∞ for a bad point."""
        self.evaluations += 1
        cl = self.loop(x)
        if cl is None:
            return math.inf, math.nan, None
        acl, bcl, ccl, dcl = cl
        m1, p1 = self.m1, self.p1
        try:
            g, w = _ss.ab13dd_norm(acl, bcl[:, :m1], ccl[:p1], dcl[:p1, :m1], self.dt)
        except Exception:  # noqa: BLE001 - SLICOT failure at an iterate: a bad point
            return math.inf, math.nan, None
        return (float(g), float(w), cl) if math.isfinite(g) else (math.inf, math.nan, None)

    def peaks(self, cl, f, w_peak, spread):
        """Local maxima of σ̄ within ``spread`` (relative) of f: (values, gradients)."""
        m1, p1 = self.m1, self.p1
        w = self.grid
        if math.isfinite(w_peak):
            w = np.sort(np.append(w, w_peak))
        h = _ss.freqresp_batched(*cl, w, self.dt)
        sv = np.linalg.svd(h[:, :p1, :m1], compute_uv=False)[:, 0]
        # every grid point near the top, not only the local maxima: the σ̄ of a near-optimal
        # loop is flat over decades, and a step must lower it on the whole flat band
        loc = [i for i in range(len(w)) if sv[i] >= (1.0 - spread) * f]
        vals, grads = [], []
        for i in loc:
            hi = h[i]
            u, s, vh = np.linalg.svd(hi[:p1, :m1])
            left = hi[:p1, m1:].conj().T @ u[:, 0]
            right = hi[p1:, :m1] @ vh[0].conj()
            vals.append(float(s[0]))
            grads.append(np.real(np.outer(left.conj(), right)).ravel())
        return np.array(vals), np.array(grads)


def _qp_step(vals, grads, scale, mu):
    """Proximal step d = argmin_d max_k (f_k + g_k·d) + μ/2 |G d / scale|² (a small QP, Clarabel),
    G the largest scaled gradient norm (so μ is dimensionless: the predicted decrease of a
    step is about 1/μ in units of σ̄).

    Returns (d, predicted max of the linearized σ̄ at the step)."""
    import cvxpy as cp

    gs = grads * scale[None, :]
    big = float(np.max(np.linalg.norm(gs, axis=1)))
    if not big > 0:
        return np.zeros_like(scale), float(np.max(vals))
    e = cp.Variable(gs.shape[1])
    t = cp.Variable()
    top = float(np.max(vals))
    prob = cp.Problem(cp.Minimize(t + 0.5 * mu * cp.sum_squares(e)),
                      [(vals - top) + (gs / big) @ e <= t])
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return np.zeros_like(scale), top
    if e.value is None:
        return np.zeros_like(scale), top
    d = scale * np.asarray(e.value) / big
    return d, float(np.max(vals + grads @ d))


def _descend(f, x0, opts: RefineOptions):
    """Proximity-control descent on the active peaks (Apkarian & Noll, IEEE TAC 2006)."""
    fx, wx, cl = f.norm(x0)
    if not math.isfinite(fx):
        raise SynthesisError("refine: the starting controller does not stabilize the plant")
    x = x0.copy()
    scale = np.maximum(np.abs(x0), 1e-6 * max(np.abs(x0).max(), 1.0))
    mu = 10.0
    hist = [fx]
    stop = "max_iter"
    it = 0
    for it in range(1, opts.max_iter + 1):
        vals, grads = f.peaks(cl, fx, wx, opts.spread)
        vals = np.append(vals, fx) if not np.any(np.isclose(vals, fx, rtol=1e-9)) else vals
        if grads.shape[0] < len(vals):
            # the AB13DD peak lies between grid points: its gradient from the loop itself
            v1, g1 = f.peaks(cl, fx, wx, 1e-9)
            vals, grads = (np.append(vals[:-1], v1), np.vstack([grads, g1])) if len(v1) else (vals[:-1], grads)
        accepted = False
        for _ in range(30):
            d, pred = _qp_step(vals, grads, scale, mu)
            ft, wt, clt = f.norm(x + d)
            if math.isfinite(ft) and fx - ft >= 0.1 * (fx - pred) and ft < fx:
                good = fx - ft >= 0.5 * (fx - pred)
                x, fx, wx, cl = x + d, ft, wt, clt
                mu = max(mu / (8.0 if good else 2.0), 1e-8)
                accepted = True
                break
            mu *= 4.0
            if f.evaluations >= opts.max_evaluations:
                break
        if not accepted:
            stop = "no descent step (local minimum to the model's accuracy)"
            break
        hist.append(fx)
        if len(hist) > opts.window and hist[-1 - opts.window] - fx < opts.tol * fx:
            stop = "converged"
            break
        if f.evaluations >= opts.max_evaluations:
            stop = "max_evaluations"
            break
    return x, fx, wx, it, stop


def _grid(a, ak, dt, points):
    """Log-spaced frequencies over the pole magnitudes of plant and controller ×10^∓2."""
    ev = np.abs(np.concatenate([np.linalg.eigvals(a), np.linalg.eigvals(ak) if ak.size else []]))
    ev = ev[ev > 1e-12]
    lo, hi = (ev.min() / 100.0, ev.max() * 100.0) if ev.size else (1e-3, 1e3)
    if dt:
        hi = min(hi, math.pi / dt)
    return np.concatenate([[0.0], np.logspace(math.log10(lo), math.log10(hi), points)])


def refine_controller(P, nmeas: int, ncon: int, K, *, options: RefineOptions | None = None) -> RefineResult:
    """Lower ‖F_l(P, K)‖∞ from a stabilizing K by proximal descent over K's realization (see module doc).

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant as in :func:`~piezokit.design.hinf.hinf_synthesis` (controls last among
        inputs, measurements last among outputs); D12 and D21 may be rank-deficient.
    nmeas, ncon : int
        Number of measurements and controls.
    K : control.StateSpace
        Stabilizing starting controller (y → u), same timebase as P.
    options : RefineOptions, optional

    Returns
    -------
    RefineResult

    Raises
    ------
    ParameterError
        P or K is not a system, sizes or timebases do not fit.
    SynthesisError
        K does not stabilize P, or the refined controller's verified norm is not below the
        start's.
    """
    from piezokit.design import hinf_lmi as L
    from piezokit.design.hinf import _prescale, _scale_controller, _unscale_controller

    opts = options if options is not None else RefineOptions()
    if not isinstance(opts, RefineOptions):
        raise ParameterError(f"options: expected a RefineOptions, got {type(opts).__name__}")
    c0 = time.process_time()
    a0, b0, c0m, d0 = _ss.abcd(P, "P")
    ak, bk, ck, dk = _ss.abcd(K, "K")
    dt = _ss.timebase(P)
    if _ss.timebase(K) != dt:
        raise ParameterError(f"K: timebase {_ss.timebase(K)} differs from P's ({dt})")
    nmeas, ncon = L.lmi_sizes(b0, c0m, nmeas, ncon)
    if dk.shape != (ncon, nmeas):
        raise ParameterError(f"K: expected {nmeas} inputs and {ncon} outputs, got "
                             f"{dk.shape[1]} inputs and {dk.shape[0]} outputs")
    plant0 = (a0, b0, c0m, d0)
    cl0 = _ss.lft_lower(plant0, (ak, bk, ck, dk), nmeas, ncon)
    g_start = _ss.hinf_norm_checked(*cl0, dt)[0]
    if not math.isfinite(g_start):
        raise SynthesisError("refine: the starting controller does not stabilize the plant")
    a, b, c, d, _, su, sy = _prescale(a0, b0, c0m, d0, nmeas, ncon)
    w0 = L.frequency_scale(a) if dt == 0 else 1.0
    a, b = a / w0, b / w0
    # controller in the scaled coordinates: u = su ũ, ỹ = sy y, s̃ = s / w0
    akt, bkt, ckt, dkt = _scale_controller((ak, bk, ck, dk), su, sy, w0)
    tk = _ss.balance_states(akt, bkt, ckt)
    akt, bkt, ckt = _ss.apply_state_scaling(akt, bkt, ckt, tk)
    nk = akt.shape[0]
    fastest = lambda m: float(np.max(np.abs(np.linalg.eigvals(m)))) if m.size else 0.0  # noqa: E731
    limit = opts.pole_factor * max(fastest(a), fastest(akt), 1.0)
    f = _Objective((a, b, c, d), nmeas, ncon, nk, dt, limit if dt == 0 else math.inf,
                   _grid(a, akt, dt, opts.grid_points))
    x0 = np.block([[akt, bkt], [ckt, dkt]]).ravel()
    x, _fx, _w, iters, stop = _descend(f, x0, opts)
    th = x.reshape(nk + ncon, nk + nmeas)
    akr, bkr, ckr, dkr = th[:nk, :nk], th[:nk, nk:], th[nk:, :nk], th[nk:, nk:]
    kb = _unscale_controller((akr, bkr, ckr, dkr), su, sy, w0)
    cl = _ss.lft_lower(plant0, kb, nmeas, ncon)
    gamma, wpk, _ = _ss.hinf_norm_checked(*cl, dt)
    if not gamma < g_start:
        raise SynthesisError(f"refine: no improvement on the verified norm ({gamma:.6g} vs start "
                             f"{g_start:.6g}; stop: {stop})")
    return RefineResult(K=_ss.make_ss(*kb, dt), gamma=float(gamma), gamma_start=float(g_start),
                        peak_frequency=float(wpk), closed_loop=_ss.make_ss(*cl, dt),
                        iterations=int(iters), evaluations=int(f.evaluations), stop=stop,
                        fastest_pole=fastest(kb[0]) if dt == 0 else math.nan,
                        cpu_seconds=time.process_time() - c0)
