"""Verified H∞ synthesis by γ-bisection on fixed-γ SLICOT calls.

python-control's :func:`control.hinfsyn` is a bare call of SLICOT SB10AD, whose internal γ
search can spin forever (seed 000's x axis with D12 = 0) or report a γ that is not the
closed-loop norm of the controller it returns (badly scaled plants). :func:`hinf_synthesis`
instead

1. checks the standard assumptions up front and names the one that fails
   (A1 stabilizability/detectability, A2 rank of D12/D21, A3/A4 no zeros on the stability
   boundary);
2. optionally regularizes a rank-deficient D12 / D21 with an explicit, reported penalty;
3. rescales states (balancing), controls and measurements — transformations that leave the
   problem unchanged — and maps the controller back;
4. bisects γ with fixed-γ calls (SB10FD in continuous time, SB10DD in discrete time), each
   candidate controller being closed on the *original* plant and its H∞ norm recomputed
   (SLICOT AB13DD); a level counts as feasible only when that verified loop is stable with
   norm ≤ γ;
5. stops at a wall-clock ``time_limit`` and returns the best verified controller found.

``method="lmi"`` (:mod:`piezokit.design.hinf_lmi`) replaces steps 2 and 4 by convex
programs that need no rank condition on D12 / D21; its controller is verified the same way.

The reported :attr:`HinfDesign.gamma` is always the recomputed ‖F_l(P, K)‖∞ of the returned
controller, never a level of the search.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import control
import numpy as np

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.design.hinf_lmi import LmiOptions, LmiReport
from piezokit.errors import ParameterError, SynthesisError


class RegularizationWarning(UserWarning):
    """Emitted when :func:`hinf_synthesis` adds a control or noise penalty to the plant."""


class TimeLimitWarning(UserWarning):
    """Emitted when the γ bisection stopped at its time limit before reaching ``tol``."""


@dataclass(frozen=True)
class BisectionStep:
    """One fixed-γ attempt of the bisection.

    Attributes
    ----------
    level : float
        The γ level passed to SB10FD / SB10DD.
    status : str
        ``"feasible"`` (verified loop stable with norm ≤ level), ``"infeasible"`` (SLICOT
        reported no admissible controller), ``"unstable"`` (a controller came back but the
        verified loop is unstable), ``"norm_exceeds"`` (stable, verified norm > level) or
        ``"error"``; for ``method="lmi"``: ``"lmi_optimum"`` (stage-1 optimum, ``level`` is
        that γ, not verified), ``"rejected"`` (a level whose controller failed a stage or the
        verification, ``message`` says which) and ``"feasible"`` (the returned controller).
    norm : float
        Verified closed-loop H∞ norm of the candidate (NaN when there is no candidate, inf when
        the loop is unstable).
    message : str
        SLICOT's reason for a failure, empty otherwise.
    seconds : float
        Wall time of this attempt (synthesis + verification), s.
    """

    level: float
    status: str
    norm: float
    message: str
    seconds: float


@dataclass(frozen=True)
class Regularization:
    """Penalty added to a singular H∞ problem.

    Attributes
    ----------
    control_penalty : float
        ρ: extra performance outputs z_ρ = ρ·u (0 if D12 was full column rank).
    noise_penalty : float
        μ: extra exogenous inputs w_μ entering the measurements as μ·w_μ (0 if D21 was full row
        rank).
    """

    control_penalty: float
    noise_penalty: float


@dataclass(frozen=True)
class HinfDesign:
    """Result of :func:`hinf_synthesis`.

    Attributes
    ----------
    K : control.StateSpace
        Controller from the measurements y to the controls u (positive feedback convention of
        the LFT: u = K y).
    gamma : float
        Verified ‖F_l(P, K)‖∞ of ``K`` on the plant as given (recomputed after synthesis).
    closed_loop : control.StateSpace
        F_l(P, K), states ``[x_P, x_K]``.
    plant : control.StateSpace
        The generalized plant P as given.
    nmeas, ncon : int
        Number of measurements and controls.
    level : float
        γ level of the SLICOT call that produced ``K`` (≥ ``gamma`` up to rounding).
    gamma_lower : float
        Largest level at which no verified controller was found (0 when none was tried);
        when ``converged`` the optimum lies (up to SLICOT's accuracy) in
        ``(gamma_lower, gamma]``.
    peak_frequency : float
        Frequency of the closed-loop norm peak (rad/s).
    history : tuple of BisectionStep
        Every fixed-γ attempt in order.
    converged : bool
        True when the bisection reached ``tol`` before the time limit.
    method : str
        ``"riccati"`` (γ bisection on SLICOT calls) or ``"lmi"`` (:mod:`hinf_lmi`).
    lmi : LmiReport or None
        Stage figures of the LMI synthesis (bound, coupling margin, controller norm, times).
    note : str
        Why ``method="auto"`` chose the LMI route (empty otherwise).
    regularization : Regularization or None
        Penalty that was added to make the problem regular, if any.
    gamma_regularized : float or None
        Verified norm of the closed loop of the *regularized* plant (≥ ``gamma``).
    elapsed : float
        Total wall time, s.
    """

    K: control.StateSpace
    gamma: float
    closed_loop: control.StateSpace
    plant: control.StateSpace
    nmeas: int
    ncon: int
    level: float
    gamma_lower: float
    peak_frequency: float
    history: tuple[BisectionStep, ...]
    converged: bool
    regularization: Regularization | None
    gamma_regularized: float | None
    elapsed: float
    dt: float = field(default=0.0)
    method: str = field(default="riccati")
    lmi: "LmiReport | None" = field(default=None)
    note: str = field(default="")

    @property
    def order(self) -> int:
        """Number of controller states."""
        return int(self.K.nstates)

    @property
    def closed_loop_poles(self) -> np.ndarray:
        """Eigenvalues of the closed-loop state matrix."""
        return np.linalg.eigvals(np.asarray(self.closed_loop.A, dtype=float))

    @property
    def stable(self) -> bool:
        """True when the closed loop is internally stable."""
        return _ss.is_stable(np.asarray(self.closed_loop.A, dtype=float), self.dt)

    @property
    def iterations(self) -> int:
        """Number of fixed-γ SLICOT calls."""
        return len(self.history)

    def summary(self) -> dict:
        """The figures a user asks for first, as a JSON-ready dict."""
        return {"gamma": self.gamma, "level": self.level, "gamma_lower": self.gamma_lower,
                "order": self.order, "stable": self.stable, "converged": self.converged,
                "iterations": self.iterations, "elapsed_s": self.elapsed,
                "peak_frequency_rad_s": self.peak_frequency,
                "method": self.method, "note": self.note,
                "lmi": None if self.lmi is None else
                {"gamma_lmi": self.lmi.gamma_lmi, "gamma_certified": self.lmi.gamma_certified,
                 "level": self.lmi.level,
                 "bound": self.lmi.bound, "coupling_margin": self.lmi.coupling_margin,
                 "controller_norm": self.lmi.controller_norm,
                 "cpu_s": self.lmi.cpu_seconds},
                "regularization": None if self.regularization is None else
                {"control_penalty": self.regularization.control_penalty,
                 "noise_penalty": self.regularization.noise_penalty}}


# --------------------------------------------------------------------------------------------
# assumption checks


def _rank(m: np.ndarray, tol: float) -> int:
    """Rank relative to the largest singular value (what SB10PD's conditioning sees), with an
    absolute floor of 1e-14 for matrices that are zero up to rounding (P prescaled, so the
    blocks [B2; D12] and [C2 D21] have unit norm)."""
    if m.size == 0:
        return 0
    s = np.linalg.svd(m, compute_uv=False)
    if s.size == 0 or s[0] <= 1e-14:
        return 0
    return int(np.sum(s > tol * s[0]))


def _pbh_fail(a: np.ndarray, b: np.ndarray, dt: float, tol: float, transpose: bool) -> complex | None:
    """An eigenvalue λ outside the open stability region at which [A − λI, B] loses rank."""
    n = a.shape[0]
    if n == 0:
        return None
    ev = np.linalg.eigvals(a)
    rho = max(1.0, float(np.max(np.abs(ev))))
    for lam in ev:
        bad = lam.real >= -1e-13 * rho if dt == 0 else abs(lam) >= 1.0 - 1e-12
        if not bad:
            continue
        mat = np.hstack([a - lam * np.eye(n), b]) if not transpose else np.vstack([a - lam * np.eye(n), b])
        s = np.linalg.svd(mat, compute_uv=False)
        scale = max(1.0, np.linalg.norm(a, 2), np.linalg.norm(b, 2))
        if s[min(mat.shape) - 1] <= tol * scale:
            return complex(lam)
    return None


def _boundary_zeros(a, b, c, d, dt: float) -> np.ndarray:
    """Invariant zeros of (A, B, C, D) on the imaginary axis (or unit circle)."""
    if a.shape[0] == 0:
        return np.zeros(0, dtype=complex)
    try:
        z = control.ss(a, b, c, d).zeros()
    except Exception:  # noqa: BLE001 - AB08ND failure: no verdict, SLICOT will check again
        return np.zeros(0, dtype=complex)
    z = np.asarray(z, dtype=complex)
    z = z[np.isfinite(z)]
    if z.size == 0:
        return z
    scale = max(1.0, float(np.max(np.abs(np.linalg.eigvals(a)))))
    if dt == 0:
        return z[np.abs(z.real) <= 1e-8 * np.abs(z) + 1e-13 * scale]
    return z[np.abs(np.abs(z) - 1.0) <= 1e-8]


def check_assumptions(P, nmeas: int, ncon: int, *, rank_tol: float = 1e-9) -> list[str]:
    """Return the standard H∞ assumptions that ``P`` violates (empty list when all hold).

    The assumptions (Glover-Doyle, as in SLICOT SB10FD/SB10DD) for

    .. math:: P = \\left[\\begin{array}{c|cc} A & B_1 & B_2 \\\\ \\hline C_1 & D_{11} & D_{12}
              \\\\ C_2 & D_{21} & D_{22}\\end{array}\\right]

    are A1: (A, B2) stabilizable and (C2, A) detectable; A2: D12 full column rank, D21 full
    row rank; A3: [A − jωI, B2; C1, D12] full column rank ∀ω; A4: [A − jωI, B1; C2, D21] full
    row rank ∀ω (unit circle e^{jθ} in discrete time).

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, controls last among the inputs, measurements last among outputs.
    nmeas, ncon : int
        Number of measurements and controls.
    rank_tol : float
        Relative singular-value threshold of the rank tests.

    Returns
    -------
    list of str
        One message per failed assumption, each starting with its label (``"A2: ..."``).
    """
    a, b, c, d = _ss.abcd(P, "P")
    nmeas, ncon = _check_sizes(b, c, nmeas, ncon)
    return _assumption_failures(a, b, c, d, nmeas, ncon, _ss.timebase(P), rank_tol)


def _assumption_failures(a, b, c, d, nmeas, ncon, dt, rank_tol) -> list[str]:
    a, b, c, d, _, _, _ = _prescale(a, b, c, d, nmeas, ncon)
    m1 = b.shape[1] - ncon
    p1 = c.shape[0] - nmeas
    b1, b2, c1, c2 = b[:, :m1], b[:, m1:], c[:p1], c[p1:]
    d12, d21 = d[:p1, m1:], d[p1:, :m1]
    out = []
    lam = _pbh_fail(a, b2, dt, 1e-10, False)
    if lam is not None:
        out.append(f"A1: (A, B2) is not stabilizable (uncontrollable mode at {lam:.6g})")
    lam = _pbh_fail(a.T, c2.T, dt, 1e-10, False)
    if lam is not None:
        out.append(f"A1: (C2, A) is not detectable (unobservable mode at {lam:.6g})")
    r12 = _rank(d12, rank_tol)
    if r12 < ncon:
        out.append(f"A2: D12 ({p1}x{ncon}, controls to performance outputs) is rank-deficient "
                   f"(rank {r12} < {ncon}); add a control weight or pass regularize=True")
    r21 = _rank(d21, rank_tol)
    if r21 < nmeas:
        out.append(f"A2: D21 ({nmeas}x{m1}, exogenous inputs to measurements) is rank-deficient "
                   f"(rank {r21} < {nmeas}); add measurement noise or pass regularize=True")
    if r12 == ncon:
        z = _boundary_zeros(a, b2, c1, d12, dt)
        if z.size:
            out.append(f"A3: P12 = (A, B2, C1, D12) has zeros on the stability boundary at "
                       f"{', '.join(f'{x:.4g}' for x in z[:4])} (e.g. an integrator in a weight: "
                       "shift it to a small negative pole)")
    if r21 == nmeas:
        z = _boundary_zeros(a, b1, c2, d21, dt)
        if z.size:
            out.append(f"A4: P21 = (A, B1, C2, D21) has zeros on the stability boundary at "
                       f"{', '.join(f'{x:.4g}' for x in z[:4])}")
    return out


def _check_sizes(b, c, nmeas, ncon) -> tuple[int, int]:
    nmeas = V.integer("nmeas", nmeas, minimum=1)
    ncon = V.integer("ncon", ncon, minimum=1)
    m, p = b.shape[1], c.shape[0]
    if ncon >= m:
        raise ParameterError(f"ncon: {ncon} controls leave no exogenous input in P with {m} inputs")
    if nmeas >= p:
        raise ParameterError(f"nmeas: {nmeas} measurements leave no performance output in P with "
                             f"{p} outputs")
    if m - ncon < nmeas:
        raise ParameterError(f"nmeas: {nmeas} measurements but only {m - ncon} exogenous inputs; "
                             "D21 cannot have full row rank")
    if p - nmeas < ncon:
        raise ParameterError(f"ncon: {ncon} controls but only {p - nmeas} performance outputs; "
                             "D12 cannot have full column rank")
    return nmeas, ncon


# --------------------------------------------------------------------------------------------
# scaling


def _prescale(a, b, c, d, nmeas, ncon):
    """Equivalence transformations of P that leave the H∞ problem unchanged.

    States: x = T x̃ with T diagonal (powers of 2) balancing row and column norms of
    [A B; C 0]. Controls u = S_u ũ and measurements ỹ = S_y y normalise the columns of
    [B2; D12] and the rows of [C2 D21]. Exogenous inputs and performance outputs are not
    touched (that would change ‖F_l‖∞). Returns the scaled matrices and (t, s_u, s_y).
    """
    m1 = b.shape[1] - ncon
    p1 = c.shape[0] - nmeas
    t = _ss.balance_states(a, b, c)
    a, b, c = _ss.apply_state_scaling(a, b, c, t)
    b2n = np.sqrt(np.sum(b[:, m1:] ** 2, axis=0) + np.sum(d[:p1, m1:] ** 2, axis=0))
    c2n = np.sqrt(np.sum(c[p1:] ** 2, axis=1) + np.sum(d[p1:, :m1] ** 2, axis=1))
    su = 1.0 / _ss._pow2(b2n)
    sy = 1.0 / _ss._pow2(c2n)
    b = b.copy()
    c = c.copy()
    d = d.copy()
    b[:, m1:] *= su[None, :]
    d[:, m1:] *= su[None, :]
    c[p1:] *= sy[:, None]
    d[p1:] *= sy[:, None]
    return a, b, c, d, t, su, sy


def _unscale_controller(kk, su, sy, w0: float = 1.0):
    """A controller of the plant scaled by :func:`_prescale` (and time-scaled s̃ = s/w0), as a
    controller of the plant as given: u = S_u ũ, ỹ = S_y y, s = w0 s̃ (contiguous arrays)."""
    ak, bk, ck, dk = kk
    return (np.ascontiguousarray(ak * w0), np.ascontiguousarray(bk * w0 * sy[None, :]),
            np.ascontiguousarray(ck * su[:, None]), np.ascontiguousarray((su[:, None] * dk) * sy[None, :]))


def _scale_controller(kk, su, sy, w0: float = 1.0):
    """The inverse of :func:`_unscale_controller`: a controller of the plant as given, in the
    scaled coordinates."""
    ak, bk, ck, dk = kk
    return ak / w0, bk / w0 / sy[None, :], ck / su[:, None], dk / (su[:, None] * sy[None, :])


# --------------------------------------------------------------------------------------------
# synthesis


def _regularize(a, b, c, d, nmeas, ncon, rho, mu):
    """Append z_ρ = ρ u to the performance outputs and μ w_μ to the measurements' inputs."""
    n = a.shape[0]
    m1 = b.shape[1] - ncon
    p1 = c.shape[0] - nmeas
    if rho > 0:
        c = np.vstack([c[:p1], np.zeros((ncon, n)), c[p1:]])
        dz = np.hstack([np.zeros((ncon, m1)), rho * np.eye(ncon)])
        d = np.vstack([d[:p1], dz, d[p1:]])
        p1 += ncon
    if mu > 0:
        b = np.hstack([b[:, :m1], np.zeros((n, nmeas)), b[:, m1:]])
        dw = np.vstack([np.zeros((p1, nmeas)), mu * np.eye(nmeas)])
        d = np.hstack([d[:, :m1], dw, d[:, m1:]])
    return a, b, c, d


def _parse_regularize(regularize) -> tuple[float, float] | None:
    if regularize is None or regularize is False:
        return None
    if regularize is True:
        return (1e-3, 1e-3)
    if isinstance(regularize, (int, float)) and not isinstance(regularize, bool):
        v = V.positive("regularize", regularize)
        return (v, v)
    if isinstance(regularize, (tuple, list)) and len(regularize) == 2:
        return (V.nonnegative("regularize[0] (control penalty)", regularize[0]),
                V.nonnegative("regularize[1] (noise penalty)", regularize[1]))
    raise ParameterError(f"regularize: expected None, True, a positive float or a (rho, mu) pair, "
                         f"got {regularize!r}")


def hinf_synthesis(P, nmeas: int, ncon: int, *, gamma_range: tuple[float, float] | None = None,
                   tol: float = 1e-3, time_limit: float = 20.0, regularize=None,
                   scale: bool = True, max_iter: int = 80, method: str = "riccati",
                   lmi_options: LmiOptions | None = None) -> HinfDesign:
    """H∞ (sub)optimal controller with a verified closed-loop norm.

    Finds K minimizing :math:`\\gamma = \\|F_l(P, K)\\|_\\infty` with
    :math:`F_l(P, K) = P_{11} + P_{12} K (I - P_{22} K)^{-1} P_{21}` by bisection on γ; at
    each level a single fixed-γ Glover-Doyle synthesis (SLICOT SB10FD, or SB10DD for a
    discrete-time P) is run on the rescaled plant, the controller is mapped back, the loop is
    closed on the given P and its norm recomputed (SLICOT AB13DD).

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, inputs ``[w, u]`` and outputs ``[z, y]``: the last ``ncon`` inputs
        are the controls, the last ``nmeas`` outputs the measurements. Continuous time or
        discrete time with a numeric ``dt``.
    nmeas, ncon : int
        Number of measurements y and controls u.
    gamma_range : (float, float), optional
        Bracket (γ_min, γ_max) of the search; γ_max must be feasible. By default the bracket
        is found by factor-10 steps from γ = 1.
    tol : float
        Relative width of the final bracket: stop when level/γ_lower − 1 < tol.
    time_limit : float
        Wall-clock budget, s. When reached, the best verified controller found so far is
        returned with ``converged=False`` and a :class:`TimeLimitWarning`; if there is none a
        :class:`SynthesisError` is raised. Each fixed-γ call takes milliseconds, so the limit is
        honoured to within one call.
    regularize : None, True, float or (float, float)
        What to do when D12 is not of full column rank or D21 not of full row rank (seed 000 as
        written, with no control weight: D12 = 0). ``None`` (default): raise
        :class:`SynthesisError` naming assumption A2. Otherwise the problem is regularized by
        appending performance outputs :math:`z_\\rho = \\rho u` (if D12 is deficient) and/or
        exogenous inputs :math:`w_\\mu` entering the measurements as :math:`\\mu w_\\mu` (if D21
        is deficient); ``True`` means ρ = μ = 1e-3, a float sets both, a pair sets (ρ, μ). The
        synthesis then minimizes the regularized norm; a :class:`RegularizationWarning` names
        the penalty; ``gamma`` is still the verified norm on the plant as given and
        ``gamma_regularized`` the one on the regularized plant.
    scale : bool
        Rescale states, controls and measurements before calling SLICOT (default True).
    max_iter : int
        Cap on the bisection steps after bracketing (each is one SLICOT call).
    method : {"riccati", "lmi", "auto"}
        ``"riccati"`` (default): the γ bisection above. ``"lmi"``: the LMI synthesis of
        :mod:`piezokit.design.hinf_lmi` (Gahinet-Apkarian projection lemma, cvxpy + Clarabel),
        which needs neither A2 nor A3/A4, only A1; ``gamma_range``, ``tol``, ``time_limit``,
        ``max_iter`` and ``regularize`` do not apply to it. ``"auto"``: Riccati first, the LMI
        when Riccati raises for anything but A1 (A2 rank deficiency, boundary zeros, no
        admissible γ); :attr:`HinfDesign.note` says why.
    lmi_options : LmiOptions, optional
        Bound on the LMI variables, backoff of the level, solver tolerances (``"lmi"`` /
        ``"auto"`` only).

    Returns
    -------
    HinfDesign

    Raises
    ------
    ParameterError
        P is not a system, or nmeas / ncon do not fit its size.
    SynthesisError
        An assumption fails (message names it: A1…A4), γ_max of ``gamma_range`` is infeasible,
        no admissible γ was found below 1e12·‖P‖, or the time limit passed with no controller.
        With ``method="lmi"``: A1 fails, a convex program is infeasible or the solver fails
        (the message names the stage), or no level up to 1.5× the LMI optimum gave a verified
        stabilizing controller.
    """
    if method not in ("riccati", "lmi", "auto"):
        raise ParameterError(f"method: expected 'riccati', 'lmi' or 'auto', got {method!r}")
    if lmi_options is not None and not isinstance(lmi_options, LmiOptions):
        raise ParameterError(f"lmi_options: expected an LmiOptions, got {type(lmi_options).__name__}")
    opts = lmi_options if lmi_options is not None else LmiOptions()
    kw = dict(gamma_range=gamma_range, tol=tol, time_limit=time_limit, regularize=regularize,
              scale=scale, max_iter=max_iter)
    if method == "riccati":
        return _hinf_riccati(P, nmeas, ncon, **kw)
    if method == "lmi":
        if regularize not in (None, False):
            raise ParameterError("regularize: not used by method='lmi' (it needs no rank "
                                 "condition on D12/D21); pass regularize=None")
        return _hinf_lmi(P, nmeas, ncon, opts, note="")
    try:
        return _hinf_riccati(P, nmeas, ncon, **kw)
    except SynthesisError as exc:
        msg = str(exc)
        if msg.startswith("A1"):
            raise
        return _hinf_lmi(P, nmeas, ncon, opts, note=f"Riccati failed: {msg}")


def _hinf_lmi(P, nmeas, ncon, opts: LmiOptions, note: str) -> HinfDesign:
    """The LMI route: rescale, three convex stages, map back, verify on the plant as given."""
    from piezokit.design import hinf_lmi as L

    t_start = time.monotonic()
    a0, b0, c0, d0 = _ss.abcd(P, "P")
    dt = _ss.timebase(P)
    nmeas, ncon = L.lmi_sizes(b0, c0, nmeas, ncon)
    m1 = b0.shape[1] - ncon
    p1 = c0.shape[0] - nmeas
    As, Bs, Cs, Ds, _, su, sy = _prescale(a0, b0, c0, d0, nmeas, ncon)
    lam = _pbh_fail(As, Bs[:, m1:], dt, 1e-10, False)
    if lam is not None:
        raise SynthesisError(f"A1: (A, B2) is not stabilizable (uncontrollable mode at {lam:.6g})")
    lam = _pbh_fail(As.T, Cs[p1:].T, dt, 1e-10, False)
    if lam is not None:
        raise SynthesisError(f"A1: (C2, A) is not detectable (unobservable mode at {lam:.6g})")
    w0 = L.frequency_scale(As) if dt == 0 else 1.0
    As, Bs = As / w0, Bs / w0
    if dt == 0 and not opts.continuation:
        As, Bs, Cs = L.balanced_coordinates(As, Bs, Cs)
    plant_fastest = max(float(np.max(np.abs(np.linalg.eigvals(a0)))) if a0.size else 0.0, 1.0)
    d22 = Ds[p1:, m1:].copy()
    Dz = Ds.copy()
    Dz[p1:, m1:] = 0.0
    checked = {}

    def map_back(kk):
        return _unscale_controller(L.remove_d22(kk, d22), su, sy, w0)

    def verify(kk, level):
        kb = map_back(kk)
        if not all(np.all(np.isfinite(x)) for x in kb):
            return "the reconstructed controller is not finite"
        try:
            cl = _ss.lft_lower((a0, b0, c0, d0), kb, nmeas, ncon)
        except ParameterError as exc:
            return f"verification failed: {exc}"
        if opts.continuation and dt == 0 and kb[0].size:
            fastest = float(np.max(np.abs(np.linalg.eigvals(kb[0]))))
            if fastest > opts.pole_factor * plant_fastest:
                return (f"controller pole {fastest:.3g} rad/s above {opts.pole_factor:g} x the "
                        f"plant's fastest ({plant_fastest:.3g} rad/s)")
        gamma, wpk = _ss.hinf_norm_abcd(*cl, dt)
        if not math.isfinite(gamma):
            return "verified closed loop unstable"
        if gamma > level * (1.0 + 1e-6):
            return f"verified norm {gamma:.6g} exceeds the level {level:.6g}"
        checked.update(K=kb, cl=cl, gamma=gamma, wpk=wpk)
        return ""

    (kk, info), wall, cpu = L.timed(L.lmi_controller, As, Bs, Cs, Dz, nmeas, ncon, dt, opts,
                                    verify)
    t0 = time.monotonic()
    kk, cl, gamma, wpk = checked["K"], checked["cl"], checked["gamma"], checked["wpk"]
    level = float(info["level"])
    steps = ((BisectionStep(float(info["gamma1"]), "lmi_optimum", math.nan,
                            f"stage 1 {info['statuses'][0]}", wall),)
             + tuple(BisectionStep(float(lv), "rejected", math.nan, why, 0.0)
                     for lv, why in info["attempts"])
             + (BisectionStep(level, "feasible", float(gamma),
                              "stages 2-3 " + "/".join(info["statuses"][1:]),
                              time.monotonic() - t0),))
    report = L.LmiReport(gamma_lmi=float(info["gamma1"]), gamma_certified=float(info["certified"]),
                         level=level, bound=float(info["bound"]), path=info["path"],
                         coupling_margin=float(info["eps"]), controller_norm=float(info["kappa"]),
                         frequency_scale=float(w0), statuses=info["statuses"],
                         solve_seconds=float(wall), cpu_seconds=float(cpu))
    return HinfDesign(K=_ss.make_ss(*kk, dt), gamma=float(gamma), closed_loop=_ss.make_ss(*cl, dt),
                      plant=P, nmeas=nmeas, ncon=ncon, level=level, gamma_lower=0.0,
                      peak_frequency=float(wpk), history=steps, converged=True,
                      regularization=None, gamma_regularized=None,
                      elapsed=time.monotonic() - t_start, dt=dt, method="lmi", lmi=report,
                      note=note)


def _hinf_riccati(P, nmeas: int, ncon: int, *, gamma_range, tol, time_limit, regularize, scale,
                  max_iter) -> HinfDesign:
    """The Riccati route of :func:`hinf_synthesis` (arguments as documented there)."""
    t_start = time.monotonic()
    a0, b0, c0, d0 = _ss.abcd(P, "P")
    dt = _ss.timebase(P)
    nmeas, ncon = _check_sizes(b0, c0, nmeas, ncon)
    tol = V.positive("tol", tol)
    time_limit = V.positive("time_limit", time_limit)
    max_iter = V.integer("max_iter", max_iter, minimum=1)
    reg = _parse_regularize(regularize)
    if gamma_range is not None:
        if len(gamma_range) != 2:
            raise ParameterError(f"gamma_range: expected (gamma_min, gamma_max), got {gamma_range!r}")
        g_lo = V.nonnegative("gamma_range[0]", gamma_range[0])
        g_hi = V.positive("gamma_range[1]", gamma_range[1])
        if g_lo >= g_hi:
            raise ParameterError(f"gamma_range: expected gamma_min < gamma_max, got {gamma_range!r}")

    m1 = b0.shape[1] - ncon
    p1 = c0.shape[0] - nmeas
    # A2 first: it decides the regularization
    _, bs, cs, ds, *_ = _prescale(a0, b0, c0, d0, nmeas, ncon)
    rho = mu = 0.0
    if _rank(ds[:p1, m1:], 1e-9) < ncon:
        if reg is None:
            raise SynthesisError(f"A2: D12 ({p1}x{ncon}, controls to performance outputs) is "
                                 "rank-deficient; add a control weight or pass regularize=True "
                                 "(adds z = rho*u)")
        rho = reg[0]
    if _rank(ds[p1:, :m1], 1e-9) < nmeas:
        if reg is None:
            raise SynthesisError(f"A2: D21 ({nmeas}x{m1}, exogenous inputs to measurements) is "
                                 "rank-deficient; add measurement noise or pass regularize=True "
                                 "(adds mu*w to y)")
        mu = reg[1]
    if (rho == 0 and _rank(ds[:p1, m1:], 1e-9) < ncon) or (mu == 0 and _rank(ds[p1:, :m1], 1e-9) < nmeas):
        raise SynthesisError("A2: regularize gives a zero penalty for a rank-deficient D12/D21")
    regularization = None
    if rho > 0 or mu > 0:
        regularization = Regularization(rho, mu)
        parts = []
        if rho > 0:
            parts.append(f"control penalty z = {rho:g}*u (D12 rank-deficient)")
        if mu > 0:
            parts.append(f"noise penalty y += {mu:g}*w (D21 rank-deficient)")
        warnings.warn("hinf_synthesis regularized the plant: " + "; ".join(parts),
                      RegularizationWarning, stacklevel=3)
    ar, br, cr, dr = _regularize(a0, b0, c0, d0, nmeas, ncon, rho, mu)
    fails = _assumption_failures(ar, br, cr, dr, nmeas, ncon, dt, 1e-9)
    if fails:
        raise SynthesisError("; ".join(fails))

    if scale:
        As, Bs, Cs, Ds, _, su, sy = _prescale(ar, br, cr, dr, nmeas, ncon)
    else:
        As, Bs, Cs, Ds = ar, br, cr, dr
        su, sy = np.ones(ncon), np.ones(nmeas)

    from slycot import sb10dd, sb10fd
    from slycot.exceptions import SlycotError

    n, m, p = As.shape[0], Bs.shape[1], Cs.shape[0]
    history: list[BisectionStep] = []
    best: dict | None = None
    preg = (ar, br, cr, dr)
    porig = (a0, b0, c0, d0)

    def attempt(level: float) -> bool:
        nonlocal best
        t0 = time.monotonic()
        try:
            if dt == 0:
                ak, bk, ck, dk, _rc = sb10fd(n, m, p, ncon, nmeas, level, As, Bs, Cs, Ds)
            else:
                _g, ak, bk, ck, dk, _x, _z, _rc = sb10dd(n, m, p, ncon, nmeas, level, As, Bs, Cs, Ds)
        except SlycotError as exc:
            msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
            history.append(BisectionStep(level, "infeasible", math.nan, msg, time.monotonic() - t0))
            return False
        except ValueError as exc:  # slycot argument errors
            history.append(BisectionStep(level, "error", math.nan, str(exc), time.monotonic() - t0))
            return False
        kk = _unscale_controller((ak, bk, ck, dk), su, sy)
        if not all(np.all(np.isfinite(x)) for x in kk):
            history.append(BisectionStep(level, "error", math.nan, "non-finite controller",
                                         time.monotonic() - t0))
            return False
        try:
            cl = _ss.lft_lower(preg, kk, nmeas, ncon)
        except ParameterError as exc:
            history.append(BisectionStep(level, "error", math.nan, str(exc), time.monotonic() - t0))
            return False
        norm, wpk = _ss.hinf_norm_abcd(*cl, dt)
        if not math.isfinite(norm):
            history.append(BisectionStep(level, "unstable", math.inf, "", time.monotonic() - t0))
            return False
        ok = norm <= level * (1.0 + 1e-6)
        history.append(BisectionStep(level, "feasible" if ok else "norm_exceeds", norm, "",
                                     time.monotonic() - t0))
        if best is None or norm < best["norm"]:
            best = {"K": kk, "norm": norm, "level": level, "cl": cl, "w": wpk}
        return ok

    def out_of_time() -> bool:
        return time.monotonic() - t_start > time_limit

    # bracket
    lo = 0.0
    if gamma_range is not None:
        hi = g_hi
        if not attempt(hi):
            raise SynthesisError(f"gamma_range: gamma_max = {hi:g} is not achievable "
                                 f"({history[-1].status}: {history[-1].message or history[-1].norm})")
        lo = g_lo
    else:
        level = 1.0
        if attempt(level):
            hi = level
            while not out_of_time():
                level /= 10.0
                if level < 1e-14 or not attempt(level):
                    lo = level if level >= 1e-14 else 0.0
                    break
                hi = level
        else:
            lo = level
            hi = math.nan
            while not out_of_time() and level < 1e14:
                level *= 10.0
                if attempt(level):
                    hi = level
                    break
                lo = level
            if not math.isfinite(hi):
                if best is not None:
                    hi = best["level"]
                else:
                    raise SynthesisError("no admissible gamma found up to 1e14 (or time limit "
                                         f"{time_limit:g} s reached); last: {history[-1].message}")
    # bisection (geometric). Upper end: the lower of the lowest feasible level and the best
    # verified norm (a verified controller proves γ_opt ≤ its norm). Lower end: the largest
    # failed level below that upper end (failures above a verified norm are numerical noise).
    converged = False
    for _ in range(max_iter):
        upper = min(hi, best["norm"]) if best is not None else hi
        fails_below = [h.level for h in history if h.status != "feasible" and h.level < upper]
        lo = max(fails_below) if fails_below else (lo if lo < upper else 0.0)
        if lo > 0 and upper / lo - 1.0 < tol:
            converged = True
            break
        if lo == 0 and upper < 1e-14:
            converged = True
            break
        if out_of_time():
            break
        mid = math.sqrt(lo * upper) if lo > 0 else upper / 1.5
        if attempt(mid):
            hi = mid
    if best is None:
        raise SynthesisError("no stabilizing controller found within the time limit "
                             f"({time_limit:g} s)")
    if not converged:
        warnings.warn(f"hinf_synthesis stopped at time_limit = {time_limit:g} s with bracket "
                      f"({lo:.4g}, {hi:.4g}); returning the best verified controller",
                      TimeLimitWarning, stacklevel=3)
    kk = best["K"]
    cl0 = _ss.lft_lower(porig, kk, nmeas, ncon)
    gamma, wpk = _ss.hinf_norm_abcd(*cl0, dt)
    g_reg = best["norm"] if regularization is not None else None
    if regularization is None:
        wpk = best["w"]
    K = _ss.make_ss(*kk, dt)
    closed = _ss.make_ss(*cl0, dt)
    return HinfDesign(K=K, gamma=float(gamma), closed_loop=closed, plant=P, nmeas=nmeas,
                      ncon=ncon, level=float(best["level"]), gamma_lower=float(lo),
                      peak_frequency=float(wpk), history=tuple(history), converged=converged,
                      regularization=regularization, gamma_regularized=g_reg,
                      elapsed=time.monotonic() - t_start, dt=dt)
