"""D-K iteration: μ synthesis by alternating D-scaling fits and H∞ syntheses.

For an :class:`~piezokit.design.mu.problems.UncertainProblem` with robust-performance
structure diag(Δ, Δ_P) (Doyle 1985; Skogestad & Postlethwaite 2005, ch. 8; Zhou, Doyle &
Glover, *Robust and Optimal Control*, 1996):

1. **K step** — :func:`~piezokit.design.hinf.hinf_synthesis` on D P D^{-1} (D = I at the start),
   its verified γ_k = ‖D F_l(P, K_k) D^{-1}‖∞ ≥ sup_ω μ;
2. **μ step** — the μ upper bound of N_k = F_l(P, K_k) on its refined grid
   (:func:`~piezokit.design.mu.analysis.mu_analysis`); every μ reported is this one, computed
   on the unscaled closed loop;
3. **D step** — each block's d_i(ω) of the upper bound (performance block d = 1) is fitted by a
   stable, minimum-phase, biproper d_i(s) = k ∏_{l=1}^{n} (s + z_l)/(s + p_l) (z_l, p_l > 0,
   so d_i and d_i^{-1} are stable): least squares on log|d_i(jω)| weighted by μ(ω)/max μ
   (the fit matters where μ is large), orders 0…``order``, the best weighted fit kept;
4. stop when the peak μ decreased by less than ``tol`` (relative) or after ``max_iter``;
   return the controller of lowest peak μ.

Scalar d_i are used for every block (repeated scalar blocks included: a restriction of the
full D_i, still a valid scaling).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import control
import numpy as np

from piezokit import _validate as V
from piezokit.design.hinf import RegularizationWarning, hinf_synthesis
from piezokit.design.mu.analysis import RobustPerformanceMargin, mu_analysis, robust_performance_margin
from piezokit.design.mu.problems import UncertainProblem, scaled_plant
from piezokit.errors import ParameterError, SynthesisError


@dataclass(frozen=True)
class ScalingFit:
    """A rational fit of one D-scaling.

    Attributes
    ----------
    system : control.TransferFunction
        d(s) = k ∏ (s + z_l)/(s + p_l), stable and minimum phase.
    order : int
        n (number of pole/zero pairs).
    rms_log_error : float
        Weighted RMS of log10|d(jω)| − log10 d(ω) (decades).
    """

    system: control.TransferFunction
    order: int
    rms_log_error: float


@dataclass(frozen=True)
class DKStep:
    """One D-K iteration.

    Attributes
    ----------
    iteration : int
        0 for the unscaled H∞ design (or the given initial controller).
    gamma : float
        Verified ‖D P D^{-1} closed with K‖∞ of this step's synthesis (NaN for a given controller).
    peak_mu : float
        sup_ω μ upper bound of F_l(P, K) (unscaled), robust-performance structure.
    peak_mu_lower : float
        Certified lower bound at the worst frequency.
    peak_frequency : float
        rad/s.
    controller_order : int
    scaling_orders : tuple of int
        Orders of the fitted d_i(s) used for *this* step's synthesis (empty at step 0).
    """

    iteration: int
    gamma: float
    peak_mu: float
    peak_mu_lower: float
    peak_frequency: float
    controller_order: int
    scaling_orders: tuple[int, ...]


@dataclass(frozen=True)
class DKResult:
    """Result of :func:`dk_iteration`.

    Attributes
    ----------
    K : control.StateSpace
        Controller of lowest peak μ (u = K y).
    steps : tuple of DKStep
        Every iteration in order.
    best : int
        Index in ``steps`` of ``K``.
    initial : RobustPerformanceMargin
        Robust performance of the step-0 controller (recomputed).
    final : RobustPerformanceMargin
        Robust performance of ``K`` (recomputed on its closed loop).
    scalings : tuple of ScalingFit
        The last D fits.
    stop_reason : str
        ``"mu stopped decreasing"`` or ``"max_iter"``.
    """

    K: control.StateSpace
    steps: tuple[DKStep, ...]
    best: int
    initial: RobustPerformanceMargin
    final: RobustPerformanceMargin
    scalings: tuple[ScalingFit, ...]
    stop_reason: str

    @property
    def reduction(self) -> float:
        """Relative decrease of the peak μ, 1 − μ_final / μ_initial."""
        return 1.0 - self.final.peak_mu / self.initial.peak_mu


def _dtf(logk, z, p) -> control.TransferFunction:
    num, den = np.array([1.0]), np.array([1.0])
    for zl, pl in zip(z, p):
        num = np.polymul(num, [1.0, zl])
        den = np.polymul(den, [1.0, pl])
    return control.tf(math.exp(logk) * num, den)


def _logmag(logk, z, p, w):
    s = 1j * w
    out = np.full(w.shape, logk)
    for zl, pl in zip(z, p):
        out = out + np.log(np.abs(s + zl)) - np.log(np.abs(s + pl))
    return out


def fit_scaling(omega, d, weight=None, *, order: int = 2) -> ScalingFit:
    """Stable, minimum-phase, biproper d(s) with |d(jω)| ≈ d(ω) (log-magnitude least squares).

    Parameters
    ----------
    omega : array
        Frequencies, rad/s (≥ 0).
    d : array
        Positive scaling values on ``omega``.
    weight : array, optional
        Non-negative weights (default uniform).
    order : int
        Largest number of pole/zero pairs tried (0 … order); the best weighted fit is kept.

    Returns
    -------
    ScalingFit
    """
    import scipy.optimize as so

    w = V.finite_array("omega", omega)
    dv = V.finite_array("d", d)
    if dv.size != w.size or np.any(dv <= 0) or np.any(w < 0):
        raise ParameterError("d: expected positive values, one per frequency >= 0")
    wt = np.ones_like(w) if weight is None else np.asarray(weight, dtype=float)
    if wt.shape != w.shape or np.any(wt < 0) or not np.any(wt > 0):
        raise ParameterError("weight: expected non-negative weights, one per frequency, not all 0")
    V.integer("order", order, 0)
    y = np.log(dv)
    sw = np.sqrt(wt / wt.sum())
    pos = w[w > 0]
    lo, hi = (math.log(pos.min()), math.log(pos.max())) if pos.size else (0.0, 1.0)
    best = None
    for n in range(order + 1):
        inits = [np.full(1, float(np.average(y, weights=wt)))] if n == 0 else []
        if n:
            for shift in (-0.5, 0.0, 0.5):
                cs = np.exp(np.linspace(lo, hi, n + 2)[1:-1])
                inits.append(np.concatenate([[np.average(y, weights=wt)], np.log(cs * math.exp(shift)),
                                             np.log(cs * math.exp(-shift))]))
            if best is not None and best[1] >= 1:
                x = best[0]
                k1 = x[1:1 + best[1]]
                p1 = x[1 + best[1]:]
                inits.append(np.concatenate([[x[0]], k1, [hi], p1, [hi]]))

        def res(x, n=n):
            z, p = np.exp(x[1:1 + n]), np.exp(x[1 + n:])
            return sw * (_logmag(x[0], z, p, w) - y)

        for x0 in inits:
            r = so.least_squares(res, x0, bounds=([-50.0] + [lo - 5] * (2 * n), [50.0] + [hi + 5] * (2 * n)),
                                 method="trf")
            cost = float(np.sqrt(np.sum(r.fun**2)))
            if best is None or cost < best[2] * (1 - 1e-3):
                best = (r.x, n, cost)
    x, n, cost = best
    z, p = np.exp(x[1:1 + n]), np.exp(x[1 + n:])
    return ScalingFit(_dtf(x[0], z, p), n, cost / math.log(10.0))


def _synthesize(P, prob: UncertainProblem, synthesis_options: dict):
    kw = {"time_limit": 30.0}
    kw.update(synthesis_options)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RegularizationWarning)
        return hinf_synthesis(P, prob.nmeas, prob.ncon, **kw)


def dk_iteration(problem: UncertainProblem, *, max_iter: int = 4, order: int = 2, tol: float = 0.01,
                 initial=None, n: int = 300, synthesis_options: dict | None = None) -> DKResult:
    """μ synthesis by D-K iteration for robust performance.

    Parameters
    ----------
    problem : UncertainProblem
        With a performance channel (the RP structure adds a full block).
    max_iter : int
        Largest number of D-K steps after step 0.
    order : int
        Largest order of each fitted d_i(s).
    tol : float
        Stop when the peak μ decreases by less than this fraction from one step to the next.
    initial : LTI, optional
        Step-0 controller (e.g. a case's design); default the H∞ design of the unscaled P.
    n : int
        Log points of each μ grid.
    synthesis_options : dict, optional
        Keyword arguments of :func:`~piezokit.design.hinf.hinf_synthesis` (default
        ``time_limit=30``).

    Returns
    -------
    DKResult

    Raises
    ------
    SynthesisError
        When the step-0 loop is unstable (there is no μ to decrease).
    """
    if not isinstance(problem, UncertainProblem):
        raise ParameterError(f"problem: expected an UncertainProblem, got {type(problem).__name__}")
    V.integer("max_iter", max_iter, 1)
    V.positive("tol", tol)
    opts = dict(synthesis_options or {})
    struct = problem.performance_structure
    k_blocks = len(problem.structure.blocks)
    if initial is None:
        des = _synthesize(problem.P, problem, opts)
        K, gamma = des.K, des.gamma
    else:
        K, gamma = control.ss(initial), math.nan
    an = mu_analysis(problem.closed_loop(K), struct, n=n)
    if not an.nominal_stable:
        raise SynthesisError("initial: the step-0 closed loop is unstable; μ synthesis needs a stabilizing start")
    steps = [DKStep(0, float(gamma), an.peak, an.peak_lower, an.peak_frequency, control.ss(K).nstates, ())]
    ks, analyses = [control.ss(K)], [an]
    fits: tuple[ScalingFit, ...] = ()
    reason = "max_iter"
    for it in range(1, max_iter + 1):
        weight = an.upper / an.upper.max()
        fits = tuple(fit_scaling(an.omega, np.clip(an.scaling[:, i], 1e-12, 1e12), weight, order=order)
                     for i in range(k_blocks))
        pd = scaled_plant(problem, [f.system for f in fits])
        try:
            des = _synthesize(pd, problem, opts)
        except SynthesisError as exc:
            reason = f"synthesis failed at step {it}: {exc}"
            break
        an_new = mu_analysis(problem.closed_loop(des.K), struct, n=n)
        if not an_new.nominal_stable:
            reason = f"step {it}: closed loop on the unscaled plant unstable"
            break
        steps.append(DKStep(it, float(des.gamma), an_new.peak, an_new.peak_lower, an_new.peak_frequency,
                            des.K.nstates, tuple(f.order for f in fits)))
        ks.append(des.K)
        analyses.append(an_new)
        decreased = an_new.peak < an.peak * (1 - tol)
        an = an_new if an_new.peak < an.peak else an
        if not decreased:
            reason = "mu stopped decreasing"
            break
    best = int(np.argmin([s.peak_mu for s in steps]))
    init_rp = robust_performance_margin(problem.closed_loop(ks[0]), problem.structure, n=n)
    final_rp = robust_performance_margin(problem.closed_loop(ks[best]), problem.structure, n=n)
    return DKResult(ks[best], tuple(steps), best, init_rp, final_rp, fits, reason)
