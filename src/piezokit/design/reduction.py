"""Controller order reduction by balanced truncation, with the reduced loop re-checked.

Procedure of :func:`balanced_reduction` (Moore 1981, the "balanced realization technique" of
seed 001 §V-C, which reduces K_Y 6 → 2 and K_Z 7 → 4):

1. residualize modes faster than the sampling band (|λ| > π·f_s, optional): singular
   perturbation keeps their DC contribution, :math:`D \\leftarrow D - C_f A_f^{-1} B_f`;
2. split off unstable and near-integrator modes (Re λ ≥ 0 or |λ| < ``integrator_frequency``),
   which
   balanced truncation cannot treat; they are kept exactly;
3. square-root balanced truncation of the stable part. Hankel singular values σ_i come from the
   Gramians; the additive error bound is :math:`\\|K - K_r\\|_\\infty \\le 2\\sum_{i>r}\\sigma_i`.
   Non-finite σ_i raise an error instead of being returned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.errors import ParameterError, SynthesisError


@dataclass(frozen=True)
class ReductionResult:
    """Result of :func:`balanced_reduction`.

    Attributes
    ----------
    system : control.StateSpace
        Reduced system.
    hankel_singular_values : ndarray
        σ_i of the stable part, decreasing.
    error_bound : float
        :math:`2\\sum_{i>r}\\sigma_i` (bound on ‖K − K_r‖∞ from the truncation step; the
        residualized fast modes add their own, reported in ``residualized_error``).
    order : int
        Order of the reduced system.
    n_kept_unstable : int
        Unstable / near-integrator modes kept unreduced.
    n_residualized : int
        Fast modes removed by residualization.
    residualized_error : float
        ‖K_before − K_after‖∞ of the residualization step (computed, not bounded).
    """

    system: control.StateSpace
    hankel_singular_values: np.ndarray
    error_bound: float
    order: int
    n_kept_unstable: int
    n_residualized: int
    residualized_error: float


def _modal_split(a, b, c, select):
    """Real block-diagonalizing split: returns (a1, b1, c1), (a2, b2, c2) with λ(a1) selected."""
    n = a.shape[0]
    ev, vec = np.linalg.eig(a)
    sel = np.array([bool(select(x)) for x in ev])
    # keep conjugate pairs together
    for i, x in enumerate(ev):
        if abs(x.imag) > 0:
            j = int(np.argmin(np.abs(ev - np.conj(x))))
            sel[j] = sel[i] = sel[i] or sel[j]
    k = int(sel.sum())
    m, p = b.shape[1], c.shape[0]
    empty = (np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)))
    if k == n:
        return (a, b, c), empty
    if k == 0:
        return empty, (a, b, c)

    def basis(mask):
        v = vec[:, mask]
        q, _r, _p = sla.qr(np.hstack([v.real, v.imag]), pivoting=True, mode="economic")
        return q[:, : int(mask.sum())]
    q1 = basis(sel)
    q2 = basis(~sel)
    t = np.hstack([q1, q2])
    if t.shape[1] != n or np.linalg.cond(t) > 1e12:
        raise SynthesisError("modal split failed: eigenvectors are (nearly) dependent")
    ti = np.linalg.inv(t)
    at = ti @ a @ t
    bt = ti @ b
    ct = c @ t
    return (at[:k, :k], bt[:k], ct[:, :k]), (at[k:, k:], bt[k:], ct[:, k:])


def hankel_singular_values(a, b, c) -> np.ndarray:
    """Hankel singular values of a stable continuous realization (raises if not finite)."""
    p = sla.solve_continuous_lyapunov(a, -b @ b.T)
    q = sla.solve_continuous_lyapunov(a.T, -c.T @ c)
    hsv = np.sqrt(np.abs(np.linalg.eigvals(p @ q)))
    hsv = np.sort(hsv.real)[::-1]
    if not np.all(np.isfinite(hsv)):
        raise SynthesisError("Hankel singular values are not finite (ill-conditioned Gramians); "
                             "balance or residualize the system first")
    return hsv


def _sqrt_factor(m):
    m = 0.5 * (m + m.T)
    w, v = np.linalg.eigh(m)
    w = np.clip(w, 0.0, None)
    return v * np.sqrt(w)[None, :]


def _balanced_truncate(a, b, c, r):
    """Square-root balanced truncation of a stable part (SLICOT AB09AD, with equilibration)."""
    import warnings

    from slycot import ab09ad
    from slycot.exceptions import SlycotError

    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    if n == 0:
        return a, b, c, np.zeros(0)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            nr, ar, br, cr, hsv = ab09ad("C", "B", "S", n, m, p, a.copy(), b.copy(), c.copy(), nr=r)
    except SlycotError as exc:
        raise SynthesisError(f"balanced truncation failed: {exc}") from None
    hsv = np.asarray(hsv, dtype=float)
    if not np.all(np.isfinite(hsv)):
        raise SynthesisError("Hankel singular values are not finite (ill-conditioned Gramians); "
                             "balance or residualize the system first")
    return ar[:nr, :nr], br[:nr], cr[:, :nr], hsv


def balanced_reduction(sys, order: int, *, sample_rate: float | None = None,
                       integrator_frequency: float = 1e-4) -> ReductionResult:
    """Reduce a continuous system (typically a controller) to ``order`` states.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time system.
    order : int
        Target order (≥ number of kept unstable / near-integrator modes).
    sample_rate : float, optional
        Real-time rate f_s (Hz). Modes with |λ| > π f_s are residualized first.
    integrator_frequency : float
        Modes with |λ| < integrator_frequency (rad/s) count as near-integrators and are kept
        exactly, as are modes with Re λ ≥ 0.

    Returns
    -------
    ReductionResult
    """
    a, b, c, d = _ss.abcd(sys)
    if _ss.timebase(sys):
        raise ParameterError("sys: balanced_reduction expects a continuous-time system")
    r = V.integer("order", order, minimum=0)
    n = a.shape[0]
    if r >= n:
        return ReductionResult(_ss.make_ss(a, b, c, d), np.zeros(0), 0.0, n, 0, 0, 0.0)
    a, b, c = _ss.apply_state_scaling(a, b, c, _ss.balance_states(a, b, c))
    d_new = d.copy()
    n_res = 0
    res_err = 0.0
    if sample_rate is not None:
        wn = math.pi * V.positive("sample_rate", sample_rate)
        slow, fast = _modal_split(a, b, c, lambda x: abs(x) <= wn)
        if fast[0].shape[0]:
            af, bf, cf = fast
            if np.any(np.abs(np.linalg.eigvals(af)) < 1e-300):
                raise SynthesisError("cannot residualize a mode at the origin")
            d_new = d - cf @ np.linalg.solve(af, bf)
            a, b, c = slow
            n_res = af.shape[0]
            before = _ss.make_ss(*_ss.abcd(sys))
            after = _ss.make_ss(a, b, c, d_new)
            res_err = _ss.hinf_norm(before - after) if _ss.is_stable(af) else math.inf
    n = a.shape[0]
    if r >= n:
        return ReductionResult(_ss.make_ss(a, b, c, d_new), np.zeros(0), 0.0, n, 0, n_res, res_err)
    wi = V.nonnegative("integrator_frequency", integrator_frequency)
    (au, bu, cu), (as_, bs, cs) = _modal_split(a, b, c, lambda x: x.real >= 0 or abs(x) < wi)
    nu = au.shape[0]
    if r < nu:
        raise SynthesisError(f"order {r}: below the {nu} unstable / near-integrator modes that "
                             "must be kept")
    ar, br, cr, hsv = _balanced_truncate(as_, bs, cs, r - nu)
    bound = 2.0 * float(np.sum(hsv[r - nu:]))
    a_out = sla.block_diag(au, ar)
    b_out = np.vstack([bu, br])
    c_out = np.hstack([cu, cr])
    red = _ss.make_ss(a_out, b_out, c_out, d_new)
    return ReductionResult(red, hsv, bound, r, nu, n_res, res_err)


@dataclass(frozen=True)
class ReducedDesign:
    """An H∞ design with a reduced controller, re-checked on the generalized plant.

    Attributes
    ----------
    K : control.StateSpace
        Reduced controller.
    gamma : float
        Verified ‖F_l(P, K_r)‖∞ (inf when the reduced loop is unstable).
    stable : bool
        Reduced closed loop stable.
    reduction : ReductionResult
    """

    K: control.StateSpace
    gamma: float
    stable: bool
    reduction: ReductionResult

    @property
    def order(self) -> int:
        """Number of states of the reduced controller."""
        return int(self.K.nstates)


def reduce_design(design, order: int, *, sample_rate: float | None = None) -> ReducedDesign:
    """Reduce the controller of an :class:`~piezokit.design.hinf.HinfDesign` and re-close the loop.

    Parameters
    ----------
    design : HinfDesign
    order : int
    sample_rate : float, optional
        See :func:`balanced_reduction`.
    """
    res = balanced_reduction(design.K, order, sample_rate=sample_rate)
    p = _ss.abcd(design.plant)
    cl = _ss.lft_lower(p, _ss.abcd(res.system), design.nmeas, design.ncon)
    stable = _ss.is_stable(cl[0])
    gamma = _ss.hinf_norm_abcd(*cl)[0] if stable else math.inf
    return ReducedDesign(res.system, float(gamma), bool(stable), res)
