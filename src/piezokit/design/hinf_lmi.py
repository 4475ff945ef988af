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

The controller is then mapped back (D22 loop, control/measurement scaling, frequency scaling)
and verified by the caller: its closed loop on the plant as given is formed and its H∞ norm
recomputed (SLICOT AB13DD). Only that verified norm is ever reported as γ.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError, SynthesisError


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
    """

    bound: float = 1e6
    backoff: float = 2e-3
    solver_tol: float = 1e-9
    solver_time_limit: float = 300.0

    def __post_init__(self):
        V.positive("bound", self.bound)
        V.positive("backoff", self.backoff)
        V.positive("solver_tol", self.solver_tol)
        V.positive("solver_time_limit", self.solver_time_limit)


@dataclass(frozen=True)
class LmiReport:
    """What the LMI synthesis did, beside the verified γ of :class:`HinfDesign`.

    Attributes
    ----------
    gamma_lmi : float
        Stage-1 optimum of the bounded problem (not a verified norm).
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
        Solver status of the three stages.
    solve_seconds, cpu_seconds : float
        Wall and process CPU time of the three stages, s.
    """

    gamma_lmi: float
    level: float
    bound: float
    coupling_margin: float
    controller_norm: float
    frequency_scale: float
    statuses: tuple[str, ...]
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


def _solve(prob, opts: LmiOptions, stage: str) -> str:
    import cvxpy as cp

    tol = opts.solver_tol
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "may be inaccurate": status kept
            prob.solve(solver=cp.CLARABEL, tol_gap_abs=tol, tol_gap_rel=tol, tol_feas=tol,
                       tol_infeas_abs=tol, tol_infeas_rel=tol, max_iter=400,
                       time_limit=opts.solver_time_limit)
    except cp.error.SolverError as exc:
        raise SynthesisError(f"LMI {stage}: Clarabel failed ({exc})") from exc
    status = str(prob.status)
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
    """Full-order controller of the (already rescaled, D22 = 0) plant by the three stages.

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
        Bound, backoff and solver settings.
    verify : callable
        ``verify(kk, level) -> str``: empty when the controller passes the caller's closed-loop
        check, else the reason. When stages 2-3 fail or ``verify`` rejects, they are retried at
        a level 10× further above the stage-1 optimum (backoff capped at 0.5).

    Returns
    -------
    (ak, bk, ck, dk), dict
        Controller matrices and the stage figures (``gamma1``, ``level``, ``eps`` (coupling
        margin α), ``kappa``, ``bound`` (the one used), ``statuses``, ``attempts`` (rejected
        levels with reasons)).

    Raises
    ------
    SynthesisError
        Stage 1 is infeasible or the solver failed, or no level up to 1.5× the stage-1 optimum
        gave a verified controller; the message names the stage and the reason.
    """
    import cvxpy as cp

    n = a.shape[0]
    m1 = b.shape[1] - ncon
    p1 = c.shape[0] - nmeas
    b1, b2 = b[:, :m1], b[:, m1:]
    c1, c2 = c[:p1], c[p1:]
    d11, d12, d21 = d[:p1, :m1], d[:p1, m1:], d[p1:, :m1]
    bnd = opts.bound
    In = np.eye(n)
    statuses = []

    # stage 1: min gamma
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    g = cp.Variable()
    lr, ls = _projected_lmis(cp, R, S, g, a, b1, b2, c1, c2, d11, d12, d21, dt)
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

    attempts = []
    backoff = opts.backoff
    while True:
        level = (1.0 + backoff) * max(gamma1, 1e-12)
        for variant in (_controller_fixed, _controller_at):
            try:
                kk, av, kappa, st = variant(cp, level, opts, a, b1, b2, c1, c2, d11, d12, d21,
                                            dt, R, S, In, n, ncon, nmeas, m1, p1, bnd)
                verdict = verify(kk, level)
            except SynthesisError as exc:
                verdict = str(exc)
            if verdict == "":
                return kk, {"gamma1": gamma1, "level": level, "eps": av, "kappa": kappa,
                            "bound": bnd,
                            "statuses": tuple(statuses + st), "attempts": tuple(attempts)}
            attempts.append((level, verdict))
        if backoff >= 0.5:
            raise SynthesisError(f"LMI: no verified controller at levels up to {level:.6g} "
                                 f"(stage-1 optimum {gamma1:.6g}); last: {verdict}")
        backoff = min(0.5, backoff * 10.0)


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
                      nmeas, m1, p1, bnd):
    """Stages 2a, 2b, 3 at a fixed level: (R, S) most strictly feasible, then with the
    largest coupling margin, then the minimal-norm controller for that fixed (R, S)."""
    statuses = []
    # stage 2a-2b at the fixed level, maximize the relative coupling margin alpha in
    # [[R, alpha I], [alpha I, S]] >= 0 (then eig(S R) >= alpha^2, so I - S R, inverted in the
    # reconstruction, stays away from singular), with the projected LMIs strict by a margin.
    lr, ls = _projected_lmis(cp, R, S, level, a, b1, b2, c1, c2, d11, d12, d21, dt)
    # 2a: the largest uniform strictness margin at this level
    eps = cp.Variable()
    cons = [lr << -eps * np.eye(lr.shape[0]), ls << -eps * np.eye(ls.shape[0]),
            cp.bmat([[R, In], [In, S]]) >> 0, R << bnd * In, S << bnd * In, eps <= level]
    prob = cp.Problem(cp.Maximize(eps), cons)
    statuses.append(_solve(prob, opts, f"stage 2a (strictness at gamma = {level:.6g})"))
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
    # (R, S) fixed; minimal norm of [[Ah, Bh], [Ch, Dh]] keeps the controller poles bounded.
    big, th, (ah, bh, ch, dh) = _linearized_lmi(cp, level, a, b1, b2, c1, c2, d11, d12, d21, dt, rv, sv, np.block([[rv, In], [In, sv]]),
                                                n, ncon, nmeas, m1, p1)
    kappa = cp.Variable()
    nb = big.shape[0]
    cons = [_sym(big) >> 0.5 * ev * np.eye(nb),
            cp.bmat([[kappa * np.eye(n + ncon), th], [th.T, kappa * np.eye(n + nmeas)]]) >> 0]
    prob = cp.Problem(cp.Minimize(kappa), cons)
    statuses.append(_solve(prob, opts, f"stage 3 (fixed R, S: controller at gamma = {level:.6g})"))
    hv = [np.asarray(x.value, dtype=float) for x in (ah, bh, ch, dh)]
    if not all(np.all(np.isfinite(x)) for x in hv):
        raise SynthesisError("LMI stage 3: non-finite controller")
    kk = _recover(hv, rv, sv, a, b2, c2, In, n, ncon, nmeas, "3")
    return kk, av, float(kappa.value), statuses


def _controller_at(cp, level, opts, a, b1, b2, c1, c2, d11, d12, d21, dt, R, S, In, n, ncon,
                   nmeas, m1, p1, bnd):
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
    cons = [_sym(big) >> 1e-7 * level * np.eye(nb),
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


def remove_d22(kk, d22):
    """Controller for the plant with D22 from one designed with D22 = 0: K = K̃(I + D22 K̃)⁻¹.

    Parameters
    ----------
    kk : tuple of ndarray
        (A_K, B_K, C_K, D_K) of K̃ (u = K̃ ỹ, ỹ = y − D22 u).
    d22 : ndarray
        Plant feedthrough from the controls to the measurements.

    Returns
    -------
    tuple of ndarray
        (A_K, B_K, C_K, D_K) of K.

    Raises
    ------
    SynthesisError
        I + D_K D22 is singular (the loop would be ill-posed).
    """
    ak, bk, ck, dk = kk
    if not np.any(d22):
        return kk
    mm = np.eye(dk.shape[0]) + dk @ d22
    if np.linalg.cond(mm) > 1e12:
        raise SynthesisError("LMI controller: I + D_K D22 is singular (ill-posed loop)")
    q = np.linalg.inv(mm)
    return (ak - bk @ d22 @ q @ ck, bk - bk @ d22 @ q @ dk, q @ ck, q @ dk)


def lmi_sizes(b, c, nmeas, ncon) -> tuple[int, int]:
    """Check nmeas / ncon against P's size (no rank condition): return them as ints."""
    nmeas = V.integer("nmeas", nmeas, minimum=1)
    ncon = V.integer("ncon", ncon, minimum=1)
    if ncon >= b.shape[1]:
        raise ParameterError(f"ncon: {ncon} controls leave no exogenous input in P with "
                             f"{b.shape[1]} inputs")
    if nmeas >= c.shape[0]:
        raise ParameterError(f"nmeas: {nmeas} measurements leave no performance output in P "
                             f"with {c.shape[0]} outputs")
    return nmeas, ncon


def frequency_scale(a: np.ndarray) -> float:
    """ω₀ (a power of 2): geometric mean of the largest and smallest nonzero |λ(A)|."""
    if a.shape[0] == 0:
        return 1.0
    ev = np.abs(np.linalg.eigvals(a))
    ev = ev[ev > 1e-12 * max(1.0, ev.max())]
    if ev.size == 0:
        return 1.0
    w0 = math.sqrt(float(ev.max()) * float(ev.min()))
    return float(2.0 ** round(math.log2(w0)))


def _psd_factor(w: np.ndarray, floor: float = 1e-15) -> np.ndarray:
    """L with L Lᵀ ≈ W for a symmetric positive semi-definite W, eigenvalues floored at
    floor·λ_max (a Gramian of a nearly uncontrollable mode is singular to rounding)."""
    lam, v = np.linalg.eigh(_sym(w))
    lam = np.maximum(lam, floor * max(lam.max(), 1e-300))
    return v * np.sqrt(lam)[None, :]


def balanced_coordinates(a, b, c):
    """(A, B, C) in balanced coordinates (equal, diagonal Gramians) when A is Hurwitz.

    The LMI variables R and S then have matched scales, which is what keeps the interior-point
    solver accurate on plants whose poles span many decades. An unstable A, or Gramians too
    ill-conditioned to factor, leave the realization unchanged.
    """
    import scipy.linalg as sl

    n = a.shape[0]
    if n == 0 or np.max(np.linalg.eigvals(a).real) >= 0:
        return a, b, c
    try:
        wc = sl.solve_continuous_lyapunov(a, -b @ b.T)
        wo = sl.solve_continuous_lyapunov(a.T, -c.T @ c)
        lc = _psd_factor(wc)
        lo = _psd_factor(wo)
    except (np.linalg.LinAlgError, ValueError):
        return a, b, c
    u, sv, vt = np.linalg.svd(lo.T @ lc)
    if sv[-1] <= 1e-30 * sv[0]:
        return a, b, c
    t = lc @ vt.T / np.sqrt(sv)[None, :]
    # any invertible T is an exact change of coordinates: invert it rather than use the
    # balancing formula for T⁻¹, which loses accuracy when the Gramians are ill-conditioned
    if not np.all(np.isfinite(t)) or np.linalg.cond(t) > 1e12:
        return a, b, c
    ti = np.linalg.inv(t)
    return ti @ a @ t, ti @ b, c @ t


def timed(fn, *args):
    """Run fn(*args); return (result, wall seconds, CPU seconds of this process)."""
    t0, c0 = time.monotonic(), time.process_time()
    out = fn(*args)
    return out, time.monotonic() - t0, time.process_time() - c0
