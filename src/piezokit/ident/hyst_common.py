"""Typed fit result, data checks and solvers shared by the hysteresis identification routines.

Solvers: :func:`play_gram` accumulates the play regressor's centred Gram matrix
(:class:`Gram`) in the compiled kernel, chunk by chunk (linear fits never hold the N × n
regressor); :func:`bounded_quadratic` solves bounded least squares from a Gram matrix;
:func:`levenberg_marquardt` is a bounded LM whose iterations only see JᵀJ and Jᵀr,
accumulated by the compiled residual/Jacobian kernels of :mod:`piezokit.ident._fit_kernel`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from numpy.linalg import LinAlgError
from scipy.linalg import cholesky, solve_triangular
from scipy.optimize import lsq_linear

from piezokit import _validate as V
from piezokit.errors import DataError, IdentificationError
from piezokit.hysteresis.metrics import error_metrics, hysteresis_ratio
from piezokit.ident import _fit_kernel as _fk


@dataclass(frozen=True, eq=False)
class FitResult:
    """Result of fitting a hysteresis or creep model to measured data.

    Attributes
    ----------
    kind : str
        Model kind (``"pi"``, ``"mpi"``, ``"bouc_wen"``, ``"preisach"``, ``"creep"``,
        ``"log_creep"``, ``"rdpi_inverse"``).
    model : object
        The fitted parameter dataclass (``PIParams``, ``MPIParams``, ...).
    offset : float
        Output offset fitted with the model (output units); predictions are model + offset.
    input, measured, predicted : ndarray
        The samples used in the cost (after ``skip``): input, measured output, model output.
    rms_pct, max_pct : float
        RMS and max |error| as % of ptp(measured).
    hysteresis_pct : float
        Hysteresis ratio h/H of the measured loop, % (NaN for creep records).
    elapsed : float
        Wall time of the fit (s), compilation included on a first call.
    info : dict
        Solver details (``nfev``, ``cost``, ``status`` ... where available).
    """

    kind: str
    model: Any
    offset: float
    input: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    rms_pct: float
    max_pct: float
    hysteresis_pct: float
    elapsed: float
    info: dict = field(default_factory=dict)

    @property
    def rms(self) -> float:
        """RMS error in output units."""
        e = self.predicted - self.measured
        return float(np.sqrt(np.mean(e * e)))

    def to_dict(self) -> dict:
        """JSON-ready summary: ``model``, ``converged`` (the solver's verified status, None when the
        solver reports none), ``rms_pct``, ``max_pct``, ``hysteresis_pct`` (None for a record with
        no loop), ``params``."""
        params = self.model.to_dict()
        params["offset"] = self.offset
        h = self.hysteresis_pct if np.isfinite(self.hysteresis_pct) else None   # no loop (creep): null
        return {"model": self.kind, "converged": self.info.get("converged"),
                "rms_pct": self.rms_pct, "max_pct": self.max_pct,
                "hysteresis_pct": h, "rms": self.rms, "elapsed_s": self.elapsed,
                "n_samples": int(self.measured.shape[0]), "params": params}


def check_pair(u, y, n_params: int, u_name: str = "u", y_name: str = "y") -> tuple[np.ndarray, np.ndarray]:
    """Validate an input/output record; one-line :class:`DataError` naming the problem."""
    u = V.finite_array(u_name, u, min_len=1)
    y = V.finite_array(y_name, y, min_len=1)
    n = V.same_length(**{u_name: u, y_name: y})
    if n <= n_params:
        raise DataError(f"{n} samples is too few to fit {n_params} parameters (need more samples than parameters)")
    if np.ptp(u) == 0.0:
        raise DataError(f"{u_name}: input is constant, it does not excite the hysteresis")
    return u, y


def check_skip(skip: int, n: int, n_params: int) -> int:
    skip = V.integer("skip", skip, minimum=0)
    if n - skip <= n_params:
        raise DataError(f"skip = {skip} leaves {n - skip} samples, too few to fit {n_params} parameters")
    return skip


def make_result(kind, model, offset, u, y, yp, elapsed, info=None, loop=True) -> FitResult:
    """The :class:`FitResult` of a finished solver run, with its verdict verified.

    Non-finite predictions or offset raise :class:`IdentificationError`. ``info["converged"]``
    is the solver's own verdict (scipy ``status > 0``: a convergence test was met, not the
    evaluation limit nor a failure) and holds only for finite results.
    """
    info = dict(info or {})
    if not (np.all(np.isfinite(yp)) and np.isfinite(offset)):
        raise IdentificationError(f"{kind} fit: the solver returned non-finite predictions "
                                  f"(status {info.get('status')}); the data do not determine "
                                  "the model")
    if "status" in info:
        info["converged"] = bool(int(info["status"]) > 0)
    rms_pct, max_pct = error_metrics(y, yp)
    h = 100.0 * hysteresis_ratio(u, y) if loop else float("nan")
    return FitResult(kind=kind, model=model, offset=float(offset), input=u, measured=y, predicted=yp,
                     rms_pct=rms_pct, max_pct=max_pct, hysteresis_pct=h, elapsed=elapsed, info=info)


# --------------------------------------------------------------------------- Gram matrices
#: Samples per kernel call when the play regressor is accumulated into its Gram matrix (the
#: kernel keeps no row, so this only bounds the time between two calls).
GRAM_CHUNK = 65536


@dataclass(frozen=True, eq=False)
class Gram:
    """Centred Gram sums of a regressor A against y over N rows.

    ``gram`` = Σ (a_i − ā)(a_i − ā)ᵀ, ``cross`` = Σ (a_i − ā)(y_i − ȳ), ``ss_y`` = Σ (y_i − ȳ)²,
    with the means ``mean_a`` and ``mean_y``: ||A w + y_0 − y||² minimised over the free
    offset y_0 is wᵀ G w − 2 cᵀ w + s, reached at y_0 = ȳ − āᵀw.
    """

    count: int
    mean_a: np.ndarray
    mean_y: float
    gram: np.ndarray
    cross: np.ndarray
    ss_y: float


def play_gram(thresholds, u: np.ndarray, y: np.ndarray, skip: int = 0, chunk: int = GRAM_CHUNK) -> Gram:
    """Centred Gram sums of the play outputs F_{r_j}[u] (from zero memory) against ``y``.

    The compiled kernel computes the plays and accumulates their products sample by sample
    (:func:`piezokit.ident._fit_kernel.play_gram`), in calls of ``chunk`` samples that carry
    the play memory from one to the next: the N × n regressor is never stored, memory is
    O(n²) whatever N. The first ``skip`` samples advance the memory only.

    Parameters
    ----------
    thresholds : array_like, shape (n,)
        Play thresholds r_j (input units).
    u, y : ndarray, shape (N,)
        Input and target samples (float64, finite).
    skip : int
        Leading samples left out of the sums.
    chunk : int
        Samples per kernel call.

    Returns
    -------
    Gram
        Centred sums over the samples ``skip..N-1``.
    """

    r = np.ascontiguousarray(thresholds, dtype=np.float64)
    n = r.shape[0]
    state = np.zeros(n)
    u_shift = float(np.mean(u[skip:]))
    y_shift = float(np.mean(y[skip:]))
    gram, cross, sums = np.zeros((n, n)), np.zeros(n), np.zeros(3 + n)
    for i0 in range(0, u.shape[0], chunk):
        i1 = min(i0 + chunk, u.shape[0])
        _fk.play_gram(r, state, u[i0:i1], y[i0:i1], max(skip - i0, 0), u_shift, y_shift, gram, cross, sums)
    count = sums[0]
    md, me = sums[3:] / count, sums[1] / count
    return Gram(count=int(count), mean_a=u_shift + md, mean_y=y_shift + me,
                gram=gram - count * np.outer(md, md), cross=cross - count * md * me,
                ss_y=float(sums[2] - count * me * me))


def _sqrt_factor(gram: np.ndarray, cross: np.ndarray):
    """(M, t, d) with MᵀM = D⁻¹ G D⁻¹ and Mᵀt = D⁻¹ c, D = diag(d) the column norms.

    M is the Cholesky factor of the scaled Gram matrix. When that fails (G singular: a play
    that never moves, duplicated columns), M comes from the eigen-decomposition with the
    directions below n·eps of the largest eigenvalue dropped (columns the data leave
    undetermined).
    """
    d = np.sqrt(np.diag(gram).copy())
    d[d == 0.0] = 1.0
    gs = gram / np.outer(d, d)
    cs = cross / d
    try:
        m = cholesky(gs, lower=False, check_finite=False)
        if np.min(np.abs(np.diag(m))) > np.sqrt(gs.shape[0] * np.finfo(float).eps):
            return m, solve_triangular(m, cs, trans="T", check_finite=False), d
    except LinAlgError:
        pass
    lam, vec = np.linalg.eigh(gs)
    keep = lam > lam[-1] * gram.shape[0] * np.finfo(float).eps
    sl = np.sqrt(lam[keep])
    return sl[:, None] * vec[:, keep].T, (vec[:, keep].T @ cs) / sl, d


def bounded_quadratic(gram: np.ndarray, cross: np.ndarray, lb: np.ndarray, ub: np.ndarray):
    """argmin over lb <= x <= ub of xᵀ G x − 2 cᵀ x, i.e. of ||A x − y||² given G = AᵀA, c = Aᵀy.

    Solved as the small bounded least-squares problem ||M x' − t||² on a square-root factor
    of G (Cholesky, see :func:`_sqrt_factor`) in the column-scaled variables x' = D x: the
    unconstrained solution when it is within the bounds, otherwise
    ``scipy.optimize.lsq_linear`` (BVLS, an exact active-set method).

    Parameters
    ----------
    gram : ndarray, shape (p, p)
        G = AᵀA (symmetric, positive semi-definite).
    cross : ndarray, shape (p,)
        c = Aᵀy.
    lb, ub : ndarray, shape (p,)
        Bounds (``-inf``/``inf`` for none).

    Returns
    -------
    x : ndarray, shape (p,)
        The minimiser.
    status : int
        3 when the unconstrained solution is within the bounds, else ``lsq_linear``'s status.
    """
    m, t, d = _sqrt_factor(gram, cross)
    if m.shape[0] == m.shape[1]:
        free = solve_triangular(m, t, check_finite=False) / d
    else:
        free = np.linalg.lstsq(m, t, rcond=None)[0] / d
    if np.all(free >= lb) and np.all(free <= ub):
        return free, 3
    sol = lsq_linear(m, t, bounds=(lb * d, ub * d), method="bvls")
    return sol.x / d, int(sol.status)


# --------------------------------------------------------------------------- nonlinear LS
@dataclass(frozen=True)
class LMResult:
    """Result of :func:`levenberg_marquardt`: point, cost ½Σr², evaluations, stop reason."""

    x: np.ndarray
    cost: float
    nfev: int
    status: int
    message: str


def levenberg_marquardt(evaluate, x0, lb=None, ub=None, ftol: float = 1e-10, xtol: float = 1e-10,
                        gtol: float = 1e-10, max_nfev: int = 1000) -> LMResult:
    """Bounded Levenberg-Marquardt on Gram matrices: min ½||r(x)||² over lb <= x <= ub.

    ``evaluate(x) -> (cost, H, g)`` returns ½||r||², H = JᵀJ and g = Jᵀr, so a residual
    of N rows costs O(N p²) to accumulate (chunk by chunk) and every step after that only
    O(p³): the N × p Jacobian is never factorised. The step solves
    min ½δᵀ(H + μ D)δ + gᵀδ within the bounds (:func:`bounded_quadratic`), with Marquardt's
    scaling D = running max of diag(H) (MINPACK's, scale-invariant like ``x_scale="jac"``)
    and Nielsen's update of μ from the gain ratio. Stops, like MINPACK, when an accepted
    step lowers the cost by less than ``ftol`` relatively (status 2), when the scaled step
    is below ``xtol`` relatively (3), when every column's cosine with the residual, on the
    free variables, is below ``gtol`` (1), or after ``max_nfev`` evaluations (0). A
    non-finite cost at a trial point (a simulation that overflowed far off) rejects the step.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(x) -> (cost, H, g)`` as above.
    x0 : array_like, shape (p,)
        Initial point (clipped into the bounds).
    lb, ub : array_like, shape (p,), optional
        Bounds; none by default.
    ftol, xtol, gtol : float
        Stopping tolerances (relative cost reduction, relative scaled step, cosine).
    max_nfev : int
        Maximum number of evaluations.

    Returns
    -------
    LMResult

    Raises
    ------
    IdentificationError
        When the cost at ``x0`` is not finite.
    """
    x = np.asarray(x0, dtype=np.float64).copy()
    p = x.shape[0]
    lb = np.full(p, -np.inf) if lb is None else np.asarray(lb, dtype=np.float64)
    ub = np.full(p, np.inf) if ub is None else np.asarray(ub, dtype=np.float64)
    x = np.clip(x, lb, ub)
    cost, h, g = evaluate(x)
    nfev = 1
    if not np.isfinite(cost):
        raise IdentificationError("nonlinear fit: the model diverges at the initial point")
    diag = np.zeros(p)
    mu, nu = 1e-3, 2.0
    status, message = 0, "max_nfev reached"
    while nfev < max_nfev:
        diag = np.maximum(diag, np.diag(h))
        dd = np.where(diag > 0.0, diag, 1.0)
        free = ~(((x <= lb) & (g > 0.0)) | ((x >= ub) & (g < 0.0)))
        if cost == 0.0 or np.max(np.abs(g[free]) / np.sqrt(dd[free] * 2.0 * cost), initial=0.0) <= gtol:
            status, message = 1, "gtol"
            break
        a = h + mu * np.diag(dd)
        step, _ = bounded_quadratic(a, -g, lb - x, ub - x)
        sd = np.sqrt(dd)
        if np.linalg.norm(sd * step) <= xtol * (np.linalg.norm(sd * x) + xtol):
            status, message = 3, "xtol"
            break
        xn = np.clip(x + step, lb, ub)
        cn, hn, gn = evaluate(xn)
        nfev += 1
        pred = -(g @ step + 0.5 * step @ (h @ step))
        if np.isfinite(cn) and cn < cost and pred > 0.0:
            rho = (cost - cn) / pred
            small = cost - cn <= ftol * cost
            x, cost, h, g = xn, cn, hn, gn
            mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
            if small:
                status, message = 2, "ftol"
                break
        else:
            mu *= nu
            nu *= 2.0
    return LMResult(x=x, cost=float(cost), nfev=nfev, status=status, message=message)
