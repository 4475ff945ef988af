"""μ over frequency, robust-stability and robust-performance margins of an N-Δ loop.

For a stable closed loop N (python-control system, inputs ``[w_Δ…, w_perf…]``, outputs
``[z_Δ…, z_perf…]``) and complex uncertainty Δ of a :class:`BlockStructure` with
‖Δ‖∞ ≤ 1, the structured small-gain theorem (Packard & Doyle 1993; Skogestad &
Postlethwaite, *Multivariable Feedback Control*, 2nd ed., ch. 8) gives

* **robust stability** (RS) ⟺ sup_ω μ_Δ(N_11(jω)) < 1;
* **robust performance** (RP, ‖F_u(N, Δ)‖∞ < 1 for all Δ) ⟺
  sup_ω μ_{diag(Δ, Δ_P)}(N(jω)) < 1, Δ_P a full complex block of size
  (number of performance inputs × outputs).

μ is evaluated on :func:`~piezokit.design.robust.refined_grid` of N (a log grid plus dense
clusters around every lightly damped pole and zero, and ω = 0 for continuous time); the
largest grid maxima of the upper bound are then refined by a bounded scalar search in ω, and
at the peak both bounds are recomputed with more effort (LMI upper bound when asked). The
margin 1/μ is the factor by which the uncertainty weight can grow before the loop can be
destabilized (for complex Δ; for real parametric uncertainty it is a guaranteed lower bound).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import control
import numpy as np

from piezokit.design import _ss
from piezokit.design.mu.bounds import lower_bound, upper_bound
from piezokit.design.mu.structure import BlockStructure, UncertaintyBlock
from piezokit.design.robust import refined_grid
from piezokit.errors import ParameterError


@dataclass(frozen=True)
class MuAnalysis:
    """μ bounds of a frequency response, and their peak.

    Attributes
    ----------
    omega : np.ndarray
        Grid, rad/s (the refined peak frequency included).
    upper, lower : np.ndarray
        μ upper and lower bounds on ``omega``.
    scaling : np.ndarray
        (len(omega), number of blocks): d_i(ω) of the upper bound (last block d = 1).
    peak : float
        sup_ω of the upper bound (refined in ω).
    peak_lower : float
        Lower bound at :attr:`peak_frequency` (certified: ρ(N Δ) of :attr:`worst_delta`).
    peak_frequency : float
        Frequency of :attr:`peak`, rad/s.
    worst_delta : np.ndarray
        Structured Δ (σ̄ = 1 per block) at the peak; Δ / peak_lower makes I − N(jω)Δ singular.
    structure : BlockStructure
    method : str
        Upper-bound route at the peak (``"osborne"`` or ``"lmi"``).
    nominal_stable : bool
        N itself is stable (without it the μ test says nothing about the uncertain loop).
    """

    omega: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    scaling: np.ndarray
    peak: float
    peak_lower: float
    peak_frequency: float
    worst_delta: np.ndarray
    structure: BlockStructure
    method: str
    nominal_stable: bool

    @property
    def margin(self) -> float:
        """1 / peak: the uncertainty can be scaled by this factor with stability guaranteed."""
        return 1.0 / self.peak if self.peak > 0 else math.inf

    @property
    def gap(self) -> float:
        """Relative gap (peak − peak_lower) / peak of the bounds at the peak."""
        return (self.peak - self.peak_lower) / self.peak if self.peak > 0 else 0.0


def _response(sys, name):
    a, b, c, d = _ss.abcd(sys, name)
    dt = _ss.timebase(sys)

    def fr(w):
        return _ss.freqresp_abcd(a, b, c, d, np.atleast_1d(np.asarray(w, dtype=float)), dt)
    return a, dt, fr


def _grid(sys, a, dt, n):
    w = refined_grid(sys, n=n)
    # ω = 0 (continuous time) unless N has a pole there (N(0) is then not defined)
    if not dt and (a.shape[0] == 0 or np.min(np.abs(np.linalg.eigvals(a))) > 1e-12 * max(1.0, np.abs(a).max())):
        w = np.concatenate([[0.0], w])
    return w


def mu_analysis(N, structure: BlockStructure, *, omega: np.ndarray | None = None,
                method: str = "osborne", n: int = 400, peak_refine: int = 5) -> MuAnalysis:
    """μ_Δ(N(jω)) bounds on a refined grid, with the peak located.

    Parameters
    ----------
    N : control.StateSpace or TransferFunction
        The N of the N-Δ loop (continuous or discrete), ``structure.n_out`` outputs and
        ``structure.n_in`` inputs.
    structure : BlockStructure
    omega : array, optional
        Grid, rad/s (default: :func:`refined_grid` with ``n`` log points, plus ω = 0 in
        continuous time).
    method : {"osborne", "lmi"}
        Upper bound at the peak: ``"lmi"`` solves the optimal-D LMI there (the sweep always
        uses the Osborne route, warm-started from the previous frequency).
    n : int
        Log points of the default grid.
    peak_refine : int
        How many of the largest local maxima are refined by a bounded search in ω.

    Returns
    -------
    MuAnalysis
    """
    if not isinstance(structure, BlockStructure):
        raise ParameterError(f"structure: expected a BlockStructure, got {type(structure).__name__}")
    if method not in ("osborne", "lmi"):
        raise ParameterError(f"method: expected 'osborne' or 'lmi', got {method!r}")
    a, dt, fr = _response(N, "N")
    shp = fr(1.0).shape[1:]
    if shp != (structure.n_out, structure.n_in):
        raise ParameterError(f"N: expected {structure.n_out} outputs x {structure.n_in} inputs for the block "
                             f"structure, got {shp[0]}x{shp[1]}")
    w = _grid(N, a, dt, n) if omega is None else np.asarray(omega, dtype=float)
    if w.ndim != 1 or w.size < 1 or np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ParameterError("omega: expected a 1-D array of frequencies >= 0 (rad/s)")
    try:
        h = fr(w)
    except np.linalg.LinAlgError:
        raise ParameterError("omega: N has a pole on the imaginary axis at a grid frequency") from None
    keep = np.all(np.isfinite(h.reshape(w.size, -1)), axis=1)
    w, h = w[keep], h[keep]
    k = len(structure.blocks)
    up = np.empty(w.size)
    lo = np.empty(w.size)
    sc = np.empty((w.size, k))
    logd = None
    for i in range(w.size):
        up[i], d = upper_bound(h[i], structure, logd0=logd)
        logd = np.log(d)
        sc[i] = d
        lo[i] = lower_bound(h[i], structure, iters=12, starts=1)[0]
    w_pk = _refine_peak(lambda x: upper_bound(fr(x)[0], structure)[0], w, up, peak_refine)
    m_pk = fr(w_pk)[0]
    u_pk, d_pk = upper_bound(m_pk, structure, method=method)
    l_pk, delta = lower_bound(m_pk, structure, iters=100, starts=6)
    i = int(np.searchsorted(w, w_pk))
    w = np.insert(w, i, w_pk)
    up = np.insert(up, i, u_pk)
    lo = np.insert(lo, i, l_pk)
    sc = np.insert(sc, i, d_pk, axis=0)
    j = int(np.argmax(up))
    if up[j] > u_pk:   # a grid point beats the refined peak (e.g. the peak is at ω = 0)
        u_pk, w_pk = float(up[j]), float(w[j])
        l_pk, delta = lower_bound(fr(w_pk)[0], structure, iters=100, starts=6)
    stable = _ss.is_stable(a, dt)
    return MuAnalysis(w, up, lo, sc, float(u_pk), float(l_pk), float(w_pk), delta, structure, method,
                      bool(stable))


def _refine_peak(fun, w, vals, k: int) -> float:
    import scipy.optimize as so

    j = int(np.argmax(vals))
    best_w, best = float(w[j]), float(vals[j])
    inner = np.nonzero((vals[1:-1] >= vals[:-2]) & (vals[1:-1] >= vals[2:]))[0] + 1
    cand = set(int(c) for c in inner[np.argsort(vals[inner])[::-1][:k]]) | {j}
    for c in cand:
        lo_w, hi_w = w[max(c - 1, 0)], w[min(c + 1, w.size - 1)]
        if hi_w <= lo_w:
            continue
        r = so.minimize_scalar(lambda x: -fun(x), bounds=(lo_w, hi_w), method="bounded",
                               options={"xatol": 1e-9 * hi_w})
        if -r.fun > best:
            best, best_w = float(-r.fun), float(r.x)
    return best_w


@dataclass(frozen=True)
class RobustStabilityMargin:
    """Robust stability of an N-Δ loop by μ.

    Attributes
    ----------
    analysis : MuAnalysis
        μ of N_11 over frequency.
    peak_mu : float
        sup_ω μ upper bound.
    peak_mu_lower : float
        Certified lower bound at the worst frequency.
    margin : float
        1 / peak_mu: stability is guaranteed for every Δ with ‖Δ‖∞ < margin.
    destabilizing_size : float
        1 / peak_mu_lower: a complex Δ of this size (``analysis.worst_delta`` scaled) makes
        I − N_11(jω)Δ singular at the worst frequency.
    worst_frequency : float
        rad/s.
    nominal_stable : bool
    robust : bool
        ``nominal_stable`` and peak_mu < 1.
    """

    analysis: MuAnalysis
    peak_mu: float
    peak_mu_lower: float
    margin: float
    destabilizing_size: float
    worst_frequency: float
    nominal_stable: bool
    robust: bool


def _rs(an: MuAnalysis) -> RobustStabilityMargin:
    lo = an.peak_lower
    return RobustStabilityMargin(an, an.peak, lo, an.margin, 1.0 / lo if lo > 0 else math.inf,
                                 an.peak_frequency, an.nominal_stable,
                                 bool(an.nominal_stable and an.peak < 1.0))


def _sub(N, n_out, n_in):
    a, b, c, d = _ss.abcd(N, "N")
    return _ss.make_ss(a, b[:, :n_in], c[:n_out], d[:n_out, :n_in], _ss.timebase(N))


def robust_stability_margin(N, structure: BlockStructure, **kw) -> RobustStabilityMargin:
    """Robust stability margin of the N-Δ loop by μ (only N's first channels, Δ's, are used).

    Parameters
    ----------
    N : control.StateSpace
        Closed loop with inputs ``[w_Δ…, …]`` and outputs ``[z_Δ…, …]``; its leading
        ``structure.n_out`` × ``structure.n_in`` part is N_11.
    structure : BlockStructure
        Structure of Δ.
    **kw
        Passed to :func:`mu_analysis` (``omega``, ``method``, ``n``).

    Returns
    -------
    RobustStabilityMargin
    """
    an = mu_analysis(_sub(N, structure.n_out, structure.n_in), structure, **kw)
    full_stable = _ss.is_stable(_ss.abcd(N)[0], _ss.timebase(N))
    if not full_stable:
        an = dataclasses.replace(an, nominal_stable=False)
    return _rs(an)


@dataclass(frozen=True)
class RobustPerformanceMargin:
    """Robust performance of an N-Δ loop by μ with a full performance block.

    Attributes
    ----------
    stability : RobustStabilityMargin
        μ of N_11 (Δ only).
    nominal_performance : float
        ‖N_22‖∞ (H∞ norm of the performance channel, no uncertainty), by SLICOT AB13DD.
    analysis : MuAnalysis
        μ of N with structure diag(Δ, Δ_P).
    peak_mu : float
        sup_ω μ_{diag(Δ, Δ_P)}(N): ‖F_u(N, Δ)‖∞ ≤ peak_mu for every ‖Δ‖∞ ≤ 1/peak_mu.
    peak_mu_lower : float
    margin : float
        1 / peak_mu.
    worst_frequency : float
        rad/s.
    robust : bool
        Nominally stable and peak_mu < 1 (robust performance met).
    """

    stability: RobustStabilityMargin
    nominal_performance: float
    analysis: MuAnalysis
    peak_mu: float
    peak_mu_lower: float
    margin: float
    worst_frequency: float
    robust: bool


def robust_performance_margin(N, structure: BlockStructure, **kw) -> RobustPerformanceMargin:
    """Robust stability and robust performance of N (inputs [w_Δ, w_P], outputs [z_Δ, z_P]).

    Parameters
    ----------
    N : control.StateSpace
        Closed loop; the channels after the Δ channels are the performance inputs and outputs.
    structure : BlockStructure
        Structure of Δ (the performance block is added here, full complex).
    **kw
        Passed to :func:`mu_analysis`.

    Returns
    -------
    RobustPerformanceMargin
    """
    a, b, c, d = _ss.abcd(N, "N")
    n_pin, n_pout = b.shape[1] - structure.n_in, c.shape[0] - structure.n_out
    if n_pin < 1 or n_pout < 1:
        raise ParameterError(f"N: expected performance channels after the {structure.n_out}x{structure.n_in} "
                             f"uncertainty channels, got {c.shape[0]}x{b.shape[1]} in total")
    rs = robust_stability_margin(N, structure, **kw)
    dt = _ss.timebase(N)
    npf = _ss.hinf_norm_abcd(a, b[:, structure.n_in:], c[structure.n_out:], d[structure.n_out:, structure.n_in:], dt)[0]
    rp_struct = structure.with_block(UncertaintyBlock("full", n_pin, n_pout, "performance"))
    an = mu_analysis(N, rp_struct, **kw)
    stable = rs.nominal_stable
    if not stable:
        an = dataclasses.replace(an, nominal_stable=False)
    return RobustPerformanceMargin(rs, float(npf), an, an.peak, an.peak_lower, an.margin,
                                   an.peak_frequency, bool(stable and an.peak < 1.0))


def closed_loop(P, K, nmeas: int, ncon: int) -> control.StateSpace:
    """N = F_l(P, K) (u = K y, the convention of :func:`~piezokit.design.hinf.hinf_synthesis`).

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, inputs ``[w…, u…]``, outputs ``[z…, y…]``.
    K : LTI
        Controller y → u.
    nmeas, ncon : int
        Number of measurements y and controls u.

    Returns
    -------
    control.StateSpace
    """
    pa = _ss.abcd(P, "P")
    ka = _ss.abcd(K, "K")
    dt, dtk = _ss.timebase(P), _ss.timebase(K)
    if dt != dtk:
        raise ParameterError(f"K: expected the sample time of P ({dt}), got {dtk}")
    if ka[3].shape != (ncon, nmeas):
        raise ParameterError(f"K: expected {ncon}x{nmeas} (controls x measurements), got "
                             f"{ka[3].shape[0]}x{ka[3].shape[1]}")
    return _ss.make_ss(*_ss.lft_lower(pa, ka, nmeas, ncon), dt)
