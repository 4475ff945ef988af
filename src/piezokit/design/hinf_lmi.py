"""H∞ synthesis by linear matrix inequalities (Gahinet & Apkarian 1994), no rank conditions.

The Riccati route of :mod:`piezokit.design.hinf` needs D12 of full column rank and D21 of full
row rank (assumption A2). The LMI characterization does not: a controller of order n with
‖F_l(P, K)‖∞ < γ exists iff there are symmetric R, S with

.. math::

    \\begin{bmatrix} N_R & 0 \\\\ 0 & I \\end{bmatrix}^T
    \\begin{bmatrix} AR + RA^T & RC_1^T & B_1 \\\\ C_1R & -\\gamma I & D_{11} \\\\
    B_1^T & D_{11}^T & -\\gamma I \\end{bmatrix}
    \\begin{bmatrix} N_R & 0 \\\\ 0 & I \\end{bmatrix} < 0, \\qquad
    \\begin{bmatrix} N_S & 0 \\\\ 0 & I \\end{bmatrix}^T
    \\begin{bmatrix} A^TS + SA & SB_1 & C_1^T \\\\ B_1^TS & -\\gamma I & D_{11}^T \\\\
    C_1 & D_{11} & -\\gamma I \\end{bmatrix}
    \\begin{bmatrix} N_S & 0 \\\\ 0 & I \\end{bmatrix} < 0, \\qquad
    \\begin{bmatrix} R & I \\\\ I & S \\end{bmatrix} \\geq 0,

N_R, N_S bases of the null spaces of [B2^T D12^T] and [C2 D21] (the discrete-time version
replaces the Lyapunov terms by ARA^T − R, A^TSA − S and adds C1RC1^T, B1^TSB1 to the γ
blocks). The three stages, each one convex program solved by cvxpy with Clarabel:

1. **min γ** over (R, S), with the bound R, S ≤ b·I (``LmiOptions.bound``, on the rescaled
   plant). In a singular problem the infimum is approached only as R or S grows without bound
   or as R − S⁻¹ becomes singular, which is what drives the controller poles to infinity; the
   bound makes the optimum attained and the reported γ is the optimum *of the bounded problem*.
2. At the level γ_fix = (1 + backoff)·γ₁, **maximize the coupling margin** ε in S − R⁻¹ ≥ εI
   (still R, S ≤ bI). A large ε keeps the closed-loop Lyapunov matrix
   X = [[S, Δ^½], [Δ^½, I]] (Δ = S − R⁻¹) well conditioned.
3. With X fixed, the bounded-real inequality of the closed loop is linear in the controller
   Θ = [[A_K, B_K], [C_K, D_K]]: **minimize ‖Θ‖₂** subject to it at γ_fix. The minimal-norm
   controller is the one with the slowest poles among those that meet γ_fix.

With ``LmiOptions(continuation=True)`` (singular problems) stage 1 is followed by a γ
continuation: fixed-level feasibility programs whose (R, S) are re-checked on the numbers, each
certificate re-balancing the coordinates (R̃ = S̃ = Σ) for the next, lower level; the controller
stages then run in the coordinates of the lowest certificate, with a local bound, a diagonal
congruence of the full inequality, and a bound on the controller poles (``pole_factor``). The
lowest certified level is an upper bound of the singular infimum γ* (docs/design.md).

The controller is then mapped back (D22 loop, control/measurement scaling, frequency scaling)
and verified by the caller: its closed loop on the plant as given is formed and its H∞ norm
recomputed (SLICOT AB13DD). Only that verified norm is ever reported as γ.
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
# plant-side helpers, importable from here too (hinf.py, hinf_refine.py and bench use L.<name>)
from piezokit.design._lmi_plant import (_psd_factor, balanced_coordinates,  # noqa: F401
                                        frequency_scale, lmi_sizes, remove_d22, timed)
from piezokit.errors import ParameterError, SynthesisError

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LmiOptions:
    """Settings of the LMI synthesis (all on the rescaled plant, see :mod:`hinf_lmi`).

    Attributes
    ----------
    bound : float
        b: R ≤ bI and S ≤ bI (dimensionless, plant rescaled to unit-norm blocks and unit
        frequency). Bounds the controller's state-space data; a larger b allows a γ closer to
        the singular infimum at the price of faster controller poles.
    backoff : float
        Relative margin of the fixed level of stages 2-3 above the stage-1 optimum:
        γ_fix = (1 + backoff)·γ₁.
    solver_tol : float
        Clarabel's feasibility and gap tolerances.
    solver_time_limit : float
        Clarabel's time limit per convex program, s (the programs are finite interior-point
        runs; this only guards a stalled solve).
    kkt_solver : {"qdldl", "faer"}
        Clarabel's ``direct_solve_method`` for the KKT systems (single-threaded). "faer" (a
        supernodal LDLᵀ) took 17 % less CPU per iteration on a 22-state certificate program.
    continuation : bool
        After stage 1, lower the level by a γ continuation with re-balanced coordinates
        (see :func:`lmi_controller`); meant for singular problems (D12 or D21 rank-deficient),
        whose certificates spread over more decades than one interior-point solve resolves.
    margin : float
        Continuation: the strictness sought for the projected inequalities, as a fraction of
        the level (dimensionless).
    continuation_tol : float
        Continuation: stop when the next trial level is within this fraction of the lowest
        certified one.
    max_programs : int
        Continuation: at most this many certificate programs.
    pole_factor : float
        Continuation, continuous time: a controller whose fastest pole exceeds pole_factor ×
        the plant's fastest pole (|λ|, rad/s) is rejected like one that misses its level (the
        singular problem's controllers have poles that grow without bound as γ → γ*; this is
        the bound on them).
    continuation_step : float
        Continuation: the first trial below the lowest certified level γ_c is step·γ_c; a
        trial without certificate replaces step by √step.
    certificate_iterations : int
        Continuation: Clarabel's iteration cap for one certificate program. The certificates
        of seed 000 took 17-58 iterations; a level without one runs to the cap (0.16 s CPU per
        iteration on the 22-state MIMO plant), so the cap is most of the cost of a miss.
    stage2_iterations : int
        Continuation: iteration cap of the strictness program (stage 2a) at a fixed level.
    """

    bound: float = 1e6
    backoff: float = 2e-3
    solver_tol: float = 1e-9
    solver_time_limit: float = 300.0
    kkt_solver: str = "qdldl"
    continuation: bool = False
    margin: float = 1e-5
    continuation_tol: float = 0.1
    max_programs: int = 30
    pole_factor: float = 1000.0
    continuation_step: float = 0.3
    certificate_iterations: int = 80
    stage2_iterations: int = 150

    def __post_init__(self):
        V.positive("bound", self.bound)
        V.positive("backoff", self.backoff)
        V.positive("solver_tol", self.solver_tol)
        V.positive("solver_time_limit", self.solver_time_limit)
        if self.kkt_solver not in ("qdldl", "faer"):
            raise ParameterError(f"kkt_solver: expected 'qdldl' or 'faer', got {self.kkt_solver!r}")
        if not isinstance(self.continuation, bool):
            raise ParameterError(f"continuation: expected a bool, got {self.continuation!r}")
        V.positive("margin", self.margin)
        if not 0.0 < self.continuation_tol < 0.5:
            raise ParameterError(f"continuation_tol: expected a value in (0, 0.5), "
                                 f"got {self.continuation_tol!r}")
        V.integer("max_programs", self.max_programs, minimum=1)
        V.positive("pole_factor", self.pole_factor)
        if not 0.0 < self.continuation_step < 1.0:
            raise ParameterError(f"continuation_step: expected a value in (0, 1), "
                                 f"got {self.continuation_step!r}")
        V.integer("certificate_iterations", self.certificate_iterations, minimum=5)
        V.integer("stage2_iterations", self.stage2_iterations, minimum=5)


@dataclass(frozen=True)
class LmiReport:
    """What the LMI synthesis did, beside the verified γ of :class:`HinfDesign`.

    Attributes
    ----------
    gamma_lmi : float
        Stage-1 optimum of the bounded problem (not a verified norm; NaN when stage 1 failed
        numerically and the continuation started without it).
    gamma_certified : float
        Lowest level at which an (R, S) certificate was found and checked on the numbers (the
        stage-1 optimum without continuation). A controller with norm below it exists: an
        upper bound of the infimum, not a verified norm.
    level : float
        γ_fix of stages 2-3: the level the controller was built for.
    bound : float
        The bound b on R and S actually used (``LmiOptions.bound``, divided by 100 per
        numerical failure of stage 1, at most twice).
    coupling_margin : float
        ε reached in stage 2 (S − R⁻¹ ≥ εI).
    controller_norm : float
        ‖Θ‖₂ of stage 3, on the rescaled plant (bounds the rescaled controller's poles).
    frequency_scale : float
        ω₀, rad/s: the plant was solved in s/ω₀ (1 in discrete time).
    statuses : tuple of str
        Solver status of the stages.
    path : tuple of (float, str)
        Continuation: every level tried and its verdict (empty without continuation).
    solve_seconds, cpu_seconds : float
        Wall and process CPU time of the three stages, s.
    """

    gamma_lmi: float
    gamma_certified: float
    level: float
    bound: float
    coupling_margin: float
    controller_norm: float
    frequency_scale: float
    statuses: tuple[str, ...]
    path: tuple
    solve_seconds: float
    cpu_seconds: float


def _null(m: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    """Orthonormal basis of the null space of m (columns)."""
    if m.shape[0] == 0:
        return np.eye(m.shape[1])
    u, s, vt = np.linalg.svd(m)
    smax = s[0] if s.size else 0.0
    r = int(np.sum(s > tol * max(smax, 1e-300))) if smax > 1e-14 else 0
    return vt[r:].T.copy()


def _sym(e):
    return (e + e.T) / 2


def _kkt(opts: LmiOptions) -> dict:
    """Clarabel's KKT settings: its defaults for qdldl, faer single-threaded (as measured)."""
    return {} if opts.kkt_solver == "qdldl" else {"direct_solve_method": "faer", "max_threads": 1}


def _solve(prob, opts: LmiOptions, stage: str, max_iter: int = 400) -> str:
    import cvxpy as cp

    tol = opts.solver_tol
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "may be inaccurate": status kept
            prob.solve(solver=cp.CLARABEL, tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol,
                       tol_infeas_abs=tol, tol_infeas_rel=tol, max_iter=max_iter,
                       time_limit=opts.solver_time_limit, **_kkt(opts))
    except cp.error.SolverError as exc:
        raise SynthesisError(f"LMI {stage}: Clarabel failed ({exc})") from exc
    status = str(prob.status)
    _log.debug("%s: %s (%s iterations, process CPU %.1f s)", stage, status,
               getattr(prob.solver_stats, "num_iters", None), time.process_time())
    if status not in ("optimal", "optimal_inaccurate"):
        raise SynthesisError(f"LMI {stage}: {status} (Clarabel)")
    return status


def _projected_lmis(cp, R, S, g, a, b1, b2, c1, c2, d11, d12, d21, dt):
    """The two projected inequalities as cvxpy expressions (must be < 0)."""
    n = a.shape[0]
    m1, p1 = b1.shape[1], c1.shape[0]
    nr = _null(np.hstack([b2.T, d12.T]))
    ns = _null(np.hstack([c2, d21]))
    wr = np.block([[nr, np.zeros((n + p1, m1))], [np.zeros((m1, nr.shape[1])), np.eye(m1)]])
    ws = np.block([[ns, np.zeros((n + m1, p1))], [np.zeros((p1, ns.shape[1])), np.eye(p1)]])
    ip, im = np.eye(p1), np.eye(m1)
    if dt == 0:
        mr = cp.bmat([[a @ R + R @ a.T, R @ c1.T, b1],
                      [c1 @ R, -g * ip, d11],
                      [b1.T, d11.T, -g * im]])
        ms = cp.bmat([[a.T @ S + S @ a, S @ b1, c1.T],
                      [b1.T @ S, -g * im, d11.T],
                      [c1, d11, -g * ip]])
    else:
        mr = cp.bmat([[a @ R @ a.T - R, a @ R @ c1.T, b1],
                      [c1 @ R @ a.T, -g * ip + c1 @ R @ c1.T, d11],
                      [b1.T, d11.T, -g * im]])
        ms = cp.bmat([[a.T @ S @ a - S, a.T @ S @ b1, c1.T],
                      [b1.T @ S @ a, -g * im + b1.T @ S @ b1, d11.T],
                      [c1, d11, -g * ip]])
    return _sym(wr.T @ mr @ wr), _sym(ws.T @ ms @ ws)


def lmi_controller(a, b, c, d, nmeas: int, ncon: int, dt: float, opts: LmiOptions, verify):
    """Full-order controller of the (already rescaled, D22 = 0) plant by the LMI stages.

    Parameters
    ----------
    a, b, c, d : ndarray
        Generalized plant, controls last among inputs, measurements last among outputs.
        ``d``'s D22 block must be zero (the caller removes it).
    nmeas, ncon : int
        Number of measurements and controls.
    dt : float
        0 for continuous time, the sample time otherwise.
    opts : LmiOptions
        Bound, backoff, continuation and solver settings.
    verify : callable
        ``verify(kk, level) -> str``: empty when the controller passes the caller's closed-loop
        check, else the reason. When the controller stages fail or ``verify`` rejects, they are
        retried at a level 10× further above the base level (backoff capped at 0.5).

    Returns
    -------
    (ak, bk, ck, dk), dict
        Controller matrices and the stage figures (``gamma1`` (stage-1 optimum, NaN when
        stage 1 failed and the continuation started without it), ``certified`` (lowest level
        with a checked (R, S) certificate), ``level``, ``eps`` (coupling margin α), ``kappa``,
        ``bound``, ``statuses``, ``attempts`` (rejected levels with reasons), ``path``
        (continuation levels tried, with their verdicts)).

    Raises
    ------
    SynthesisError
        Stage 1 is infeasible or the solver failed (without continuation), no level of the
        continuation has a certificate, or no level up to 1.5× the base level gave a verified
        controller; the message names the stage and the reason.
    """
    import cvxpy as cp

    n = a.shape[0]
    m1 = b.shape[1] - ncon
    p1 = c.shape[0] - nmeas
    d11, d12, d21 = d[:p1, :m1], d[:p1, m1:], d[p1:, :m1]
    statuses: list[str] = []
    gamma1, bnd = math.nan, opts.bound
    try:
        gamma1, bnd = _stage1_minimize(cp, a, b, c, d, nmeas, ncon, dt, opts, statuses)
    except SynthesisError:
        if not opts.continuation:
            raise
    path: list[tuple[float, str]] = []
    if opts.continuation:
        certs = _continuation(cp, a, b, c, d, nmeas, ncon, dt, opts, gamma1, bnd, statuses, path)
    else:
        certs = [(gamma1, (a, b, c), bnd, None)]
    verdict = ""
    attempts = []
    for base, (ac, bc, cc), bnd, sigma in certs:
        parts = (ac, bc[:, :m1], bc[:, m1:], cc[:p1], cc[p1:], d11, d12, d21)
        backoff = opts.backoff
        while True:
            level = (1.0 + backoff) * max(base, 1e-12)
            known = _certificate_margin(cp, level, parts, dt, sigma) if sigma is not None else None
            variants = [(_controller_fixed, {})]
            if known is not None:
                variants.insert(0, (_controller_fixed, {"known": known}))
            if not opts.continuation or backoff >= 0.5:
                # the joint program (R, S and the controller together) is the costliest (1100
                # variables on the 22-state MIMO plant, 2 s per iteration) and never gave the
                # controller on seed 000: with continuation it is the last resort only
                variants.append((_controller_at, {}))
            for variant, extra in variants:
                try:
                    R = cp.Variable((n, n), symmetric=True)
                    S = cp.Variable((n, n), symmetric=True)
                    kk, av, kappa, st = variant(cp, level, opts, *parts, dt, R, S, np.eye(n), n,
                                                ncon, nmeas, m1, p1, bnd, sigma, **extra)
                    verdict = verify(kk, level)
                except SynthesisError as exc:
                    verdict = str(exc)
                if verdict == "":
                    return kk, {"gamma1": gamma1, "certified": certs[0][0], "level": level,
                                "eps": av, "kappa": kappa, "bound": bnd,
                                "statuses": tuple(statuses + st), "attempts": tuple(attempts),
                                "path": tuple(path)}
                attempts.append((level, verdict))
            if backoff >= 0.5:
                break
            backoff = min(0.5, backoff * 10.0)
    raise SynthesisError(f"LMI: no verified controller at levels up to {level:.6g} "
                         f"(base level {certs[-1][0]:.6g}); last: {verdict}")


def _certificate_margin(cp, level, parts, dt, sigma):
    """Half the strictness of (R, S) = (Σ, Σ) in the projected inequalities at ``level``, or
    None when that point is not a certificate (inequality not negative definite, or Σ < 1:
    the coupling [[Σ, I], [I, Σ]] ⪰ 0 fails)."""
    if sigma is None or np.min(sigma) < 1.0:
        return None
    sig = np.diag(np.asarray(sigma, dtype=float))
    lr, ls = _projected_lmis(cp, sig, sig, level, *parts, dt)
    worst = max(np.linalg.eigvalsh(_sym(np.asarray(lr.value))).max(),
                np.linalg.eigvalsh(_sym(np.asarray(ls.value))).max())
    return 0.5 * float(-worst) if worst < 0 else None


def _stage1_minimize(cp, a, b, c, d, nmeas, ncon, dt, opts, statuses):
    """Stage 1: min γ over (R, S) with R, S ≤ bI; returns (γ₁, the bound used)."""
    n = a.shape[0]
    m1 = b.shape[1] - ncon
    p1 = c.shape[0] - nmeas
    In = np.eye(n)
    bnd = opts.bound
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    g = cp.Variable()
    lr, ls = _projected_lmis(cp, R, S, g, a, b[:, :m1], b[:, m1:], c[:p1], c[p1:], d[:p1, :m1],
                             d[:p1, m1:], d[p1:, :m1], dt)
    eps0 = 1e-9
    # a numerical failure or iteration limit (not infeasibility) is retried with the bound
    # divided by 100, twice
    for retry in range(3):
        cons = [lr << -eps0 * np.eye(lr.shape[0]), ls << -eps0 * np.eye(ls.shape[0]),
                cp.bmat([[R, In], [In, S]]) >> 0, R << bnd * In, S << bnd * In, g >= 0]
        prob = cp.Problem(cp.Minimize(g), cons)
        try:
            statuses.append(_solve(prob, opts, f"stage 1 (minimize gamma, bound {bnd:.3g})"))
            break
        except SynthesisError as exc:
            if not ("Clarabel failed" in str(exc) or "user_limit" in str(exc)) or retry == 2:
                raise
            bnd /= 100.0
    gamma1 = float(g.value)
    if not math.isfinite(gamma1):
        raise SynthesisError("LMI stage 1 (minimize gamma): no finite gamma")
    return gamma1, bnd


def _certificate(cp, level, a, b, c, d, nmeas, ncon, dt, opts, bnd):
    """(R, S) strictly feasible at ``level`` with R, S ≤ bI, checked on the numbers, or None.

    Maximizes the uniform strictness t ≤ margin·level of the two projected inequalities. The
    verdict is not the solver's status: the inequalities are re-evaluated at the returned
    (R, S) and must hold with negative largest eigenvalues, and [[R, I], [I, S]] must be
    positive semi-definite to 1e-9 of its scale.
    """
    n = a.shape[0]
    m1 = b.shape[1] - ncon
    p1 = c.shape[0] - nmeas
    In = np.eye(n)
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    t = cp.Variable()
    lr, ls = _projected_lmis(cp, R, S, level, a, b[:, :m1], b[:, m1:], c[:p1], c[p1:],
                             d[:p1, :m1], d[:p1, m1:], d[p1:, :m1], dt)
    cons = [lr << -t * np.eye(lr.shape[0]), ls << -t * np.eye(ls.shape[0]),
            cp.bmat([[R, In], [In, S]]) >> 0, R << bnd * In, S << bnd * In,
            t <= opts.margin * level]
    prob = cp.Problem(cp.Maximize(t), cons)
    try:
        # a level without certificate runs the interior point to its iteration limit (400
        # iterations cost 45 s CPU on the 22-state seed 000 MIMO plant); the certificates of
        # seed 000 took 17-55 iterations, except x at 1.2235 (> 200: lost at this limit, the
        # verified controller, built at the next certificate 1.319, is the same)
        status = _solve(prob, opts, f"certificate at gamma = {level:.6g}",
                        max_iter=opts.certificate_iterations)
    except SynthesisError as exc:
        return None, str(exc)
    if R.value is None or S.value is None:
        return None, status
    rv, sv = _sym(R.value), _sym(S.value)
    worst = max(np.linalg.eigvalsh(_sym(lr.value)).max(), np.linalg.eigvalsh(_sym(ls.value)).max())
    pc = np.block([[rv, In], [In, sv]])
    lam = np.linalg.eigvalsh(pc)
    if not worst < 0:
        return None, f"{status}, projected inequality max eigenvalue {worst:.3g} >= 0"
    if lam.min() < -1e-9 * max(1.0, lam.max()):
        return None, f"{status}, coupling min eigenvalue {lam.min():.3g} < 0"
    return (rv, sv), f"{status}, margin {-worst:.3g}"


def _rebalance(rv, sv, a, b, c, bnd):
    """Coordinates x = T x̃ in which the certificate is R̃ = S̃ = Σ (diagonal), and a local bound.

    R = T Σ Tᵀ and S = T⁻ᵀ Σ T⁻¹ with Σ² = eig(RS): the singular problem's certificate spreads
    over many decades (R grows without bound as γ falls to the infimum); in these coordinates
    the next program of the continuation starts from a well-scaled point. A T with condition
    number above 1e8 is not applied. The local bound, min(b, 4·max λ(R̃, S̃)), is the one the
    controller stages use with this certificate: maximizing the coupling margin under the
    global bound b would push R and S to it, where the interior-point solution loses its
    relative accuracy.
    """
    lr = _psd_factor(rv)
    ls = _psd_factor(sv)
    _, sg, vt = np.linalg.svd(ls.T @ lr)
    t = lr @ vt.T / np.sqrt(np.maximum(sg, 1e-300))[None, :]
    if sg[-1] <= 0 or not np.all(np.isfinite(t)) or np.linalg.cond(t) > 1e8:
        local = 4.0 * max(np.linalg.eigvalsh(rv).max(), np.linalg.eigvalsh(sv).max())
        return a, b, c, min(bnd, local), np.sqrt(np.maximum(np.diag(rv) * np.diag(sv), 1e-300))
    ti = np.linalg.inv(t)
    return ti @ a @ t, ti @ b, c @ t, min(bnd, 4.0 * float(sg.max())), sg


def _continuation(cp, a, b, c, d, nmeas, ncon, dt, opts, gamma1, bnd, statuses, path):
    """Lowest level with a checked certificate, by a γ continuation with re-balancing.

    Starts at 1.01·γ₁ (or, when stage 1 failed, at 1e3 raised ×10 until a certificate is
    found, up to 1e9). From the lowest certified level γ_c the next trial is q·γ_c, q = 0.3;
    a trial without certificate sets q ← √q. Every certificate re-balances the coordinates
    (:func:`_rebalance`) for the next trial. Stops when q > 1 − ``continuation_tol`` or after
    ``max_programs`` programs. Returns the certified levels, lowest first, with their
    coordinates (at most three).
    """
    level = 1.01 * gamma1 if math.isfinite(gamma1) else 1e3
    certs = []
    programs = 0
    while programs < opts.max_programs:
        programs += 1
        cert, why = _certificate(cp, level, a, b, c, d, nmeas, ncon, dt, opts, bnd)
        path.append((level, why))
        if cert is not None:
            a, b, c, local, sigma = _rebalance(*cert, a, b, c, bnd)
            certs.append((level, (a, b, c), local, sigma))
            break
        level *= 10.0
        if level > 1e9:
            break
    if not certs:
        raise SynthesisError(f"LMI continuation: no certificate at levels up to {path[-1][0]:.6g}; "
                             f"last: {path[-1][1]}")
    statuses.append(f"continuation start {certs[0][0]:.6g}")
    q = opts.continuation_step
    while programs < opts.max_programs and q < 1.0 - opts.continuation_tol:
        programs += 1
        level = certs[-1][0] * q
        cert, why = _certificate(cp, level, a, b, c, d, nmeas, ncon, dt, opts, bnd)
        path.append((level, why))
        if cert is None:
            q = math.sqrt(q)
            continue
        a, b, c, local, sigma = _rebalance(*cert, a, b, c, bnd)
        certs.append((level, (a, b, c), local, sigma))
    statuses.append(f"continuation {programs} programs, lowest {certs[-1][0]:.6g}")
    return certs[::-1][:3]


def _linearized_lmi(cp, level, a, b1, b2, c1, c2, d11, d12, d21, dt, rv, sv, pc, n, ncon, nmeas, m1, p1):
    """The bounded-real LMI in the linearizing variables of Scherer / Gahinet-Chilali.

    Returns ``(big, theta, (Ah, Bh, Ch, Dh))``: ``big`` ⪰ 0 is the performance condition at
    ``level`` (continuous: the negated Lyapunov form; discrete: the Schur form with
    ``pc`` = [[R, I], [I, S]]), ``theta`` = [[Ah, Bh], [Ch, Dh]] of the new variables.
    """
    ah = cp.Variable((n, n))
    bh = cp.Variable((n, nmeas))
    ch = cp.Variable((ncon, n))
    dh = cp.Variable((ncon, nmeas))
    th = cp.bmat([[ah, bh], [ch, dh]])
    a11 = a @ rv + b2 @ ch
    a12 = a + b2 @ dh @ c2
    a22 = sv @ a + bh @ c2
    bb1 = b1 + b2 @ dh @ d21
    bb2 = sv @ b1 + bh @ d21
    cc1 = c1 @ rv + d12 @ ch
    cc2 = c1 + d12 @ dh @ c2
    dd = d11 + d12 @ dh @ d21
    ip, im = np.eye(p1), np.eye(m1)
    if dt == 0:
        big = cp.bmat([[a11 + a11.T, a12 + ah.T, bb1, cc1.T],
                       [a12.T + ah, a22 + a22.T, bb2, cc2.T],
                       [bb1.T, bb2.T, -level * im, dd.T],
                       [cc1, cc2, dd, -level * ip]])
        big = -big
    else:
        aa = cp.bmat([[a11, a12], [ah, a22]])
        bb = cp.vstack([bb1, bb2])
        cc = cp.hstack([cc1, cc2])
        z1 = np.zeros((2 * n, p1))
        z2 = np.zeros((2 * n, m1))
        big = cp.bmat([[pc, aa, bb, z1],
                       [aa.T, pc, z2, cc.T],
                       [bb.T, z2.T, level * im, dd.T],
                       [z1.T, cc, dd, level * ip]])
    return big, th, (ah, bh, ch, dh)


def _recover(hv, rv, sv, a, b2, c2, In, n, ncon, nmeas, stage: str):
    """Controller (A_K, B_K, C_K, D_K) from the linearizing variables ``hv`` and (R, S)."""
    # recovery: N M^T = I - S R, [[Ah, Bh], [Ch, Dh]] = [[N, S B2], [0, I]] Theta [[M^T, 0], [C2 R, I]] + [[S A R, 0], [0, 0]]
    q, sg, vt = np.linalg.svd(In - sv @ rv)
    if sg[-1] <= 1e-12 * max(sg[0], 1.0):
        raise SynthesisError(f"LMI stage {stage}: I - S R is singular (coupling constraint active); "
                             "increase LmiOptions.backoff")
    nn = q * np.sqrt(sg)[None, :]
    mm = vt.T * np.sqrt(sg)[None, :]
    left = np.block([[nn, sv @ b2], [np.zeros((ncon, n)), np.eye(ncon)]])
    right = np.block([[mm.T, np.zeros((n, nmeas))], [c2 @ rv, np.eye(nmeas)]])
    mid = np.block([[hv[0] - sv @ a @ rv, hv[1]], [hv[2], hv[3]]])
    tv = np.linalg.solve(right.T, np.linalg.solve(left, mid).T).T
    if not np.all(np.isfinite(tv)):
        raise SynthesisError(f"LMI stage {stage}: non-finite controller")
    nk = n
    kk = (tv[:nk, :nk].copy(), tv[:nk, nk:].copy(), tv[nk:, :nk].copy(), tv[nk:, nk:].copy())
    return kk


def _controller_fixed(cp, level, opts, a, b1, b2, c1, c2, d11, d12, d21, dt, R, S, In, n, ncon,
                      nmeas, m1, p1, bnd, sigma=None, known=None):
    """Stages 2a, 2b, 3 at a fixed level: (R, S) most strictly feasible, then with the
    largest coupling margin, then the minimal-norm controller for that fixed (R, S)."""
    statuses = []
    # stage 2a-2b at the fixed level, maximize the relative coupling margin alpha in
    # [[R, alpha I], [alpha I, S]] >= 0 (then eig(S R) >= alpha^2, so I - S R, inverted in the
    # reconstruction, stays away from singular), with the projected LMIs strict by a margin.
    lr, ls = _projected_lmis(cp, R, S, level, a, b1, b2, c1, c2, d11, d12, d21, dt)
    # 2a: the largest uniform strictness margin at this level; with continuation capped at
    # margin·level as in the certificates (an uncapped margin drives R, S to the bound)
    cap = opts.margin * level if opts.continuation else level
    eps = cp.Variable()
    cons = [lr << -eps * np.eye(lr.shape[0]), ls << -eps * np.eye(ls.shape[0]),
            cp.bmat([[R, In], [In, S]]) >> 0, R << bnd * In, S << bnd * In, eps <= cap]
    prob = cp.Problem(cp.Maximize(eps), cons)
    max_iter = opts.stage2_iterations if opts.continuation else 400
    if known is not None:
        # the certificate (R, S) = (Σ, Σ) of these coordinates is strictly feasible at this
        # level: its re-evaluated margin replaces the strictness program
        ev = known
        statuses.append(f"stage 2a skipped (certificate margin {2 * ev:.3g})")
    else:
        statuses.append(_solve(prob, opts, f"stage 2a (strictness at gamma = {level:.6g})",
                               max_iter=max_iter))
        ev = 0.5 * float(eps.value)
    if not ev > 0:
        raise SynthesisError(f"LMI stage 2a: no strictly feasible (R, S) at gamma = {level:.6g} "
                             f"(margin {2 * ev:.3g})")
    # 2b: the largest coupling margin keeping half that strictness
    alpha = cp.Variable()
    cons = [lr << -ev * np.eye(lr.shape[0]), ls << -ev * np.eye(ls.shape[0]),
            cp.bmat([[R, alpha * In], [alpha * In, S]]) >> 0, R << bnd * In, S << bnd * In,
            alpha >= 1.0, alpha <= 2.0]
    prob = cp.Problem(cp.Maximize(alpha), cons)
    statuses.append(_solve(prob, opts, f"stage 2b (coupling margin at gamma = {level:.6g})"))
    rv, sv, av = _sym(R.value), _sym(S.value), float(alpha.value)

    # stage 3: controller data in the linearizing variables of Scherer / Gahinet-Chilali with
    # (R, S) fixed. The projected margin does not carry over to the full inequality (its
    # margin depends on the controller): with continuation 3a finds the largest full margin
    # tau* (at most ev / 2) and 3b the minimal norm of [[Ah, Bh], [Ch, Dh]] keeping tau* / 2
    # (without continuation tau* / 2 = ev / 2 is asked directly): the bounded controller data
    # keep the controller poles bounded.
    big, th, (ah, bh, ch, dh) = _linearized_lmi(cp, level, a, b1, b2, c1, c2, d11, d12, d21, dt,
                                                rv, sv, np.block([[rv, In], [In, sv]]),
                                                n, ncon, nmeas, m1, p1)
    nb = big.shape[0]
    # diagonal congruence: the rows of the R- and S-blocks scale with diag(R), diag(S), which
    # span decades in a singular problem; D big D ⪰ τ I is the same condition, better scaled
    dr = 1.0 / np.sqrt(np.maximum(np.diag(rv), 1e-300))
    ds = 1.0 / np.sqrt(np.maximum(np.diag(sv), 1e-300))
    dm = np.concatenate([dr, ds, np.ones(nb - 2 * n)])
    if opts.continuation:
        big = cp.multiply(np.outer(dm, dm), big)
        th = cp.multiply(np.outer(np.concatenate([ds, np.ones(ncon)]),
                                  np.concatenate([dr, np.ones(nmeas)])), th)
    tv = 0.5 * ev  # without continuation: the full margin asked is a quarter of the projected one
    if opts.continuation:
        tau = cp.Variable()
        prob = cp.Problem(cp.Maximize(tau), [_sym(big) >> tau * np.eye(nb), tau <= 0.5 * ev])
        statuses.append(_solve(prob, opts, f"stage 3a (fixed R, S: margin at gamma = {level:.6g})"))
        tv = 0.5 * float(tau.value)
        if not tv > 0:
            raise SynthesisError(f"LMI stage 3a: no controller for the fixed (R, S) at gamma = "
                                 f"{level:.6g} (margin {2 * tv:.3g})")
        h3a = [np.asarray(x.value, dtype=float) for x in (ah, bh, ch, dh)]
    kappa = cp.Variable()
    cons = [_sym(big) >> tv * np.eye(nb),
            cp.bmat([[kappa * np.eye(n + ncon), th], [th.T, kappa * np.eye(n + nmeas)]]) >> 0]
    prob = cp.Problem(cp.Minimize(kappa), cons)
    try:
        statuses.append(_solve(prob, opts, f"stage 3 (fixed R, S: controller at gamma = {level:.6g})"))
        hv = [np.asarray(x.value, dtype=float) for x in (ah, bh, ch, dh)]
    except SynthesisError:
        if not opts.continuation:
            raise
        # 3b is feasible by construction (3a's point satisfies it); when Clarabel declares it
        # infeasible anyway (seen on seed 000 z), the 3a controller is the candidate: it meets
        # the full inequality with margin 2·tv, and the verification decides
        statuses.append("stage 3 failed numerically: stage 3a controller")
        hv = h3a
        kappa = None
    if not all(np.all(np.isfinite(x)) for x in hv):
        raise SynthesisError("LMI stage 3: non-finite controller")
    kk = _recover(hv, rv, sv, a, b2, c2, In, n, ncon, nmeas, "3")
    knorm = math.nan if kappa is None else float(kappa.value)
    return kk, av, knorm, statuses


def _controller_at(cp, level, opts, a, b1, b2, c1, c2, d11, d12, d21, dt, R, S, In, n, ncon,
                   nmeas, m1, p1, bnd, sigma=None):
    """Stage 2 at a fixed level: (controller, coupling margin α, ‖Θ̂‖, statuses)."""
    statuses = []
    # stage 2: at the fixed level, one program in the linearizing variables of Scherer /
    # Gahinet-Chilali (R, S free again, so solver inaccuracy in stage 1 does not leave an
    # inconsistent (R, S)): the coupling [[R, alpha I], [alpha I, S]] >= 0 with alpha > 1 keeps
    # I - S R (inverted in the reconstruction) away from singular, and the minimal norm of
    # [[Ah, Bh], [Ch, Dh]] keeps the controller poles bounded.
    alpha = 1.0 + min(0.05, opts.backoff)
    rv, sv = R, S
    big, th, (ah, bh, ch, dh) = _linearized_lmi(cp, level, a, b1, b2, c1, c2, d11, d12, d21, dt, rv, sv, cp.bmat([[rv, In], [In, sv]]),
                                                n, ncon, nmeas, m1, p1)
    kappa = cp.Variable()
    nb = big.shape[0]
    floor = 1e-7 * level
    if opts.continuation:
        # in the certificate's balanced coordinates (R = S = Σ, passed as the diagonal of the
        # local bound's reference) the same diagonal congruence as in stage 3; the strictness
        # is first maximized (capped at margin·level), then half of it kept
        dm = np.concatenate([1.0 / np.sqrt(sigma), 1.0 / np.sqrt(sigma), np.ones(nb - 2 * n)])
        big = cp.multiply(np.outer(dm, dm), big)
        th = cp.multiply(np.outer(np.concatenate([dm[:n], np.ones(ncon)]),
                                  np.concatenate([dm[:n], np.ones(nmeas)])), th)
        tau = cp.Variable()
        prob = cp.Problem(cp.Maximize(tau), [
            _sym(big) >> tau * np.eye(nb), tau <= opts.margin * level,
            cp.bmat([[R, alpha * In], [alpha * In, S]]) >> 0, R << bnd * In, S << bnd * In])
        statuses.append(_solve(prob, opts, f"stage 2a (joint margin at gamma = {level:.6g})"))
        floor = 0.5 * float(tau.value)
        if not floor > 0:
            raise SynthesisError(f"LMI stage 2a (joint): no controller at gamma = {level:.6g} "
                                 f"(margin {2 * floor:.3g})")
    cons = [_sym(big) >> floor * np.eye(nb),
            cp.bmat([[R, alpha * In], [alpha * In, S]]) >> 0, R << bnd * In, S << bnd * In,
            cp.bmat([[kappa * np.eye(n + ncon), th], [th.T, kappa * np.eye(n + nmeas)]]) >> 0]
    prob = cp.Problem(cp.Minimize(kappa), cons)
    statuses.append(_solve(prob, opts, f"stage 2 (controller at gamma = {level:.6g})"))
    rv, sv, av = _sym(R.value), _sym(S.value), alpha
    hv = [np.asarray(x.value, dtype=float) for x in (ah, bh, ch, dh)]
    if not all(np.all(np.isfinite(x)) for x in hv):
        raise SynthesisError("LMI stage 2: non-finite controller")
    kk = _recover(hv, rv, sv, a, b2, c2, In, n, ncon, nmeas, "2")
    return kk, av, float(kappa.value), statuses
