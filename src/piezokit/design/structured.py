"""Fixed-structure H∞ tuning: the parameters of a given controller structure minimizing the
closed-loop H∞ norm of a weighted problem (the idea of MATLAB's ``hinfstruct``, Apkarian &
Noll, IEEE TAC 2006).

For a generalized plant P (:class:`~piezokit.design.plants.HinfProblem`) and a controller
structure K(θ) with θ in a box [θ_lo, θ_hi],

.. math:: \\min_{\\theta \\in [\\theta_{lo}, \\theta_{hi}]} \\; \\gamma(\\theta)
          = \\| F_l(P, K(\\theta)) \\|_\\infty
          \\quad \\text{subject to} \\quad \\alpha(A_{cl}(\\theta)) < 0 .

γ(θ) is nonsmooth (a max over frequency of a max singular value, whose peak jumps between
frequencies), so the search is derivative-free: Nelder-Mead (adaptive simplex, Gao & Han
2012) on the **exact** norm of every candidate (SLICOT AB13DD, cross-checked on a frequency grid: :func:`closed_loop_norm`), restarted
from its own best point until a restart improves γ by less than ``tol`` (a restart rebuilds
the simplex, the usual cure for the simplex collapsing on a kink). The box is mapped to an
unconstrained variable, logarithmically for parameters whose box spans more than two decades.
An unstable candidate gets γ = 10⁸ (1 + α/ρ) (α the spectral abscissa of the closed loop, ρ its
spectral radius), so a start that does not stabilize is pushed towards stability. Several
starts (the structure's initial point, then points drawn uniformly in the mapped box from
``numpy.random.SeedSequence(seed)``) guard against local minima; the best per start is kept
in the result.

At the end the winning K is closed on the plant as given (:func:`~piezokit.design.verify.check_loop`:
eigenvalues of the real closed loop; norm by :func:`closed_loop_norm`) and, on request, the full-order controller of
:func:`~piezokit.design.hinf.hinf_synthesis` is computed on the same problem, so the price of
the structure, γ_struct / γ_full ≥ 1, is reported beside it.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Callable

import control
import numpy as np
from scipy.optimize import minimize

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.design.plants import HinfProblem
from piezokit.design.verify import check_loop
from piezokit.errors import ParameterError, SynthesisError

_PENALTY = 1e8


# --------------------------------------------------------------------------------------------
# structures


def _check_box(names, lower, upper, initial) -> None:
    k = len(names)
    for label, v in (("lower", lower), ("upper", upper), ("initial", initial)):
        if len(v) != k:
            raise ParameterError(f"{label}: expected {k} values ({', '.join(names)}), got {len(v)}")
        if not all(math.isfinite(float(x)) for x in v):
            raise ParameterError(f"{label}: expected finite numbers, got {tuple(v)}")
    for n, lo, hi, x0 in zip(names, lower, upper, initial):
        if not lo < hi:
            raise ParameterError(f"lower, upper: expected lower < upper for {n}, got {lo}, {hi}")
        if not lo <= x0 <= hi:
            raise ParameterError(f"initial: {n} = {x0} lies outside [{lo}, {hi}]")


class Structure(abc.ABC):
    """A controller structure K(θ): names, box and initial point of θ, and ``to_ss``.

    Subclasses are frozen dataclasses with fields ``lower``, ``upper``, ``initial`` (tuples,
    one entry per name) and implement :meth:`to_ss`.
    """

    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        _check_box(self.names, self.lower, self.upper, self.initial)

    @property
    def size(self) -> int:
        """Number of tuned parameters."""
        return len(self.names)

    @abc.abstractmethod
    def to_ss(self, theta) -> control.StateSpace:
        """Controller for the parameter vector ``theta`` (measurements → controls)."""

    def params(self, theta) -> dict:
        """``theta`` as a dict name → value."""
        return {n: float(v) for n, v in zip(self.names, theta)}


def _pad(sys: control.StateSpace, measurements: int) -> control.StateSpace:
    """Read the first measurement only: extra zero columns for the others."""
    if measurements == 1:
        return sys
    a, b, c, d = _ss.abcd(sys)
    n = a.shape[0]
    return _ss.make_ss(a, np.hstack([b, np.zeros((n, measurements - 1))]), c,
                       np.hstack([d, np.zeros((1, measurements - 1))]))


def _measurements(value) -> int:
    return V.integer("measurements", value, minimum=1)


@dataclass(frozen=True)
class PIDFilter(Structure):
    """Parallel PID with a first-order derivative filter on the error e:

    .. math:: C(s) = k_p + \\frac{k_i}{s} + \\frac{k_d s}{T_f s + 1}

    θ = (k_p, k_i, k_d, T_f). With ``measurements > 1`` the controller reads the first
    measurement (the tracking error) and ignores the others.

    Attributes
    ----------
    lower, upper : tuple of 4 floats
        Box of (k_p [u/e], k_i [u/(e·s)], k_d [u·s/e], T_f [s]); T_f's lower bound must be > 0.
    initial : tuple of 4 floats
        First start of the search.
    measurements : int
        Number of measurements of the problem (the controller's inputs).
    """

    lower: tuple = (0.0, 1.0, 0.0, 1e-6)
    upper: tuple = (10.0, 1e5, 1e-2, 1e-2)
    initial: tuple = (0.1, 100.0, 0.0, 1e-4)
    measurements: int = 1
    names: tuple = field(default=("kp", "ki", "kd", "tf"), init=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        _measurements(self.measurements)
        if self.lower[3] <= 0:
            raise ParameterError(f"lower: the filter time constant tf needs a lower bound > 0, "
                                 f"got {self.lower[3]}")

    def to_ss(self, theta) -> control.StateSpace:
        """C(s) realized with states [∫e, derivative filter]."""
        kp, ki, kd, tf = (float(x) for x in theta)
        a = np.array([[0.0, 0.0], [0.0, -1.0 / tf]])
        b = np.array([[1.0], [1.0 / tf]])
        c = np.array([[ki, -kd / tf]])
        d = np.array([[kp + kd / tf]])
        return _pad(_ss.make_ss(a, b, c, d), self.measurements)


@dataclass(frozen=True)
class PINotch(Structure):
    """PI in series with a notch at the resonance:

    .. math:: C(s) = \\Big(k_p + \\frac{k_i}{s}\\Big)
              \\frac{s^2 + 2\\zeta_z\\omega_n s + \\omega_n^2}{s^2 + 2\\zeta_p\\omega_n s + \\omega_n^2}

    θ = (k_p, k_i, ω_n [rad/s], ζ_z, ζ_p).

    Attributes
    ----------
    lower, upper, initial : tuple of 5 floats
        Box and first start of (k_p, k_i, ω_n, ζ_z, ζ_p); ω_n and ζ_p must stay > 0.
    measurements : int
        Number of measurements of the problem (reads the first).
    """

    lower: tuple = (0.0, 1.0, 2 * math.pi * 100.0, 0.0, 0.05)
    upper: tuple = (10.0, 1e5, 2 * math.pi * 1e4, 1.0, 2.0)
    initial: tuple = (0.1, 100.0, 2 * math.pi * 1e3, 0.05, 0.7)
    measurements: int = 1
    names: tuple = field(default=("kp", "ki", "wn", "zeta_z", "zeta_p"), init=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        _measurements(self.measurements)
        if self.lower[2] <= 0 or self.lower[4] <= 0:
            raise ParameterError("lower: wn and zeta_p need lower bounds > 0 (a stable notch)")

    def to_ss(self, theta) -> control.StateSpace:
        """C(s) as a 3-state StateSpace."""
        kp, ki, wn, zz, zp = (float(x) for x in theta)
        s = control.tf("s")
        c = (kp + ki / s) * (s**2 + 2 * zz * wn * s + wn**2) / (s**2 + 2 * zp * wn * s + wn**2)
        return _pad(control.ss(c), self.measurements)


def irc_controller(feedthrough: float, gain: float, tracking_gain: float,
                   tracking_proportional: float = 0.0, tracking_sign: float = -1.0) -> control.StateSpace:
    """Integral resonant control with a tracking PI (Aphale, Bhikkaji & Moheimani 2008; Fleming,
    Aphale & Moheimani, IEEE T-Nano 2010) as one controller from [e, y] to u.

    Damping loop: the feedthrough −d is added to the plant output, ỹ = y − d u, and the
    integral controller C(s) = −k/s acts on r_d − ỹ; the tracking PI on e = r − y gives r_d:

    .. math::

        u = -k x, \\quad \\dot x = r_d - y - d k x, \\quad
        r_d = s_t \\big(k_t x_t + k_{pt} e\\big), \\quad \\dot x_t = e .

    With d > G(0) the damped plant r_d → y has the DC gain G(0)/(G(0) − d) < 0, hence the sign
    s_t = −1 of the tracking loop.

    Parameters
    ----------
    feedthrough : float
        d > 0, in plant output per control unit (e.g. µm/V).
    gain : float
        k > 0, 1/s (damping integrator).
    tracking_gain : float
        k_t ≥ 0, 1/s (tracking integrator).
    tracking_proportional : float
        k_pt ≥ 0 (proportional part of the tracking controller).
    tracking_sign : {-1, +1}
        s_t; −1 when d > G(0) (the usual choice).

    Returns
    -------
    control.StateSpace
        States [x, x_t], inputs [e, y], output u.
    """
    d = V.positive("feedthrough", feedthrough)
    k = V.positive("gain", gain)
    kt = V.nonnegative("tracking_gain", tracking_gain)
    kpt = V.nonnegative("tracking_proportional", tracking_proportional)
    if tracking_sign not in (-1, 1, -1.0, 1.0):
        raise ParameterError(f"tracking_sign: expected -1 or +1, got {tracking_sign!r}")
    st = float(tracking_sign)
    a = np.array([[-d * k, st * kt], [0.0, 0.0]])
    b = np.array([[st * kpt, -1.0], [1.0, 0.0]])
    c = np.array([[-k, 0.0]])
    return control.ss(a, b, c, np.zeros((1, 2)), inputs=["e", "y"], outputs=["u"],
                      states=["x_irc", "x_track"])


@dataclass(frozen=True)
class IRC(Structure):
    """Integral resonant control with a tracking integrator (:func:`irc_controller`).

    θ = (d, k, k_t, k_pt); reads the measurements [e, y] (a problem built by
    :func:`~piezokit.design.damping.tracking_problem`).

    Attributes
    ----------
    lower, upper, initial : tuple of 4 floats
        Box and first start of (d [y/u], k [1/s], k_t [1/s], k_pt [-]); d and k must stay > 0.
    tracking_sign : float
        s_t of :func:`irc_controller` (−1 for d > G(0)).
    """

    lower: tuple = (1e-3, 1e2, 0.0, 0.0)
    upper: tuple = (1.0, 1e7, 1e5, 10.0)
    initial: tuple = (0.03, 1e4, 1e3, 0.0)
    tracking_sign: float = -1.0
    names: tuple = field(default=("d", "k", "kt", "kpt"), init=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.lower[0] <= 0 or self.lower[1] <= 0:
            raise ParameterError("lower: d and k need lower bounds > 0")

    def to_ss(self, theta) -> control.StateSpace:
        """The [e, y] → u controller of :func:`irc_controller`."""
        d, k, kt, kpt = (float(x) for x in theta)
        return irc_controller(d, k, kt, kpt, self.tracking_sign)


def ppf_controller(gain: float, frequency: float, damping: float, tracking_gain: float) -> control.StateSpace:
    """Positive position feedback (Goh & Caughey 1985; Fanson & Caughey 1990) with a tracking
    integrator, from [e, y] to u:

    .. math:: u = \\frac{k_t}{s} e + \\frac{k\\,\\omega_f^2}{s^2 + 2\\zeta_f\\omega_f s + \\omega_f^2}\\, y

    (the PPF filter feeds the measured position back *positively*; the damped plant
    G / (1 − C G) has the DC gain G(0)/(1 − k G(0)), so k G(0) < 1 is required).

    Parameters
    ----------
    gain : float
        k ≥ 0, control units per output unit.
    frequency : float
        ω_f > 0, rad/s (near the resonance).
    damping : float
        ζ_f > 0.
    tracking_gain : float
        k_t ≥ 0, 1/s.

    Returns
    -------
    control.StateSpace
        States [filter (2), x_t], inputs [e, y], output u.
    """
    k = V.nonnegative("gain", gain)
    wf = V.positive("frequency", frequency)
    zf = V.positive("damping", damping)
    kt = V.nonnegative("tracking_gain", tracking_gain)
    a = np.array([[0.0, 1.0, 0.0], [-wf * wf, -2 * zf * wf, 0.0], [0.0, 0.0, 0.0]])
    b = np.array([[0.0, 0.0], [0.0, wf * wf], [1.0, 0.0]])
    c = np.array([[k, 0.0, kt]])
    return control.ss(a, b, c, np.zeros((1, 2)), inputs=["e", "y"], outputs=["u"],
                      states=["x_ppf1", "x_ppf2", "x_track"])


@dataclass(frozen=True)
class PPF(Structure):
    """Positive position feedback with a tracking integrator (:func:`ppf_controller`).

    θ = (k, ω_f [rad/s], ζ_f, k_t); reads the measurements [e, y].

    Attributes
    ----------
    lower, upper, initial : tuple of 4 floats
        Box and first start of (k, ω_f, ζ_f, k_t); ω_f and ζ_f must stay > 0.
    """

    lower: tuple = (0.0, 2 * math.pi * 100.0, 0.05, 0.0)
    upper: tuple = (100.0, 2 * math.pi * 1e4, 2.0, 1e5)
    initial: tuple = (1.0, 2 * math.pi * 1e3, 0.3, 1e3)
    names: tuple = field(default=("k", "wf", "zf", "kt"), init=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.lower[1] <= 0 or self.lower[2] <= 0:
            raise ParameterError("lower: wf and zf need lower bounds > 0")

    def to_ss(self, theta) -> control.StateSpace:
        """The [e, y] → u controller of :func:`ppf_controller`."""
        k, wf, zf, kt = (float(x) for x in theta)
        return ppf_controller(k, wf, zf, kt)


@dataclass(frozen=True)
class ParameterizedSS(Structure):
    """Any structure given as a callable θ → StateSpace.

    Attributes
    ----------
    function : callable
        ``function(theta) -> control.StateSpace`` (θ a 1-D float array), measurements → controls.
    names : tuple of str
        Parameter names.
    lower, upper, initial : tuple of floats
        Box and first start, one value per name.
    """

    function: Callable = None
    names: tuple = ()
    lower: tuple = ()
    upper: tuple = ()
    initial: tuple = ()

    def __post_init__(self) -> None:
        if not callable(self.function):
            raise ParameterError("function: expected a callable theta -> control.StateSpace")
        if not self.names:
            raise ParameterError("names: expected at least one parameter name")
        super().__post_init__()

    def to_ss(self, theta) -> control.StateSpace:
        """``function(theta)``, checked to be a python-control system."""
        sys = self.function(np.asarray(theta, dtype=float))
        if isinstance(sys, control.TransferFunction):
            sys = control.ss(sys)
        if not isinstance(sys, control.StateSpace):
            raise ParameterError(f"function: returned {type(sys).__name__}, expected a StateSpace")
        return sys


# --------------------------------------------------------------------------------------------
# box mapping


@dataclass(frozen=True)
class _Box:
    lo: np.ndarray
    hi: np.ndarray
    log: np.ndarray

    @classmethod
    def of(cls, st: Structure) -> "_Box":
        lo = np.asarray(st.lower, dtype=float)
        hi = np.asarray(st.upper, dtype=float)
        log = (lo > 0) & (hi / np.where(lo > 0, lo, 1.0) > 100.0)
        return cls(lo, hi, log)

    def _ends(self):
        a = np.where(self.log, np.log(np.where(self.log, self.lo, 1.0)), self.lo)
        b = np.where(self.log, np.log(np.where(self.log, self.hi, 1.0)), self.hi)
        return a, b

    def theta(self, x: np.ndarray) -> np.ndarray:
        """Unconstrained x → θ in the box (a smooth sine map on the scaled interval)."""
        a, b = self._ends()
        t = a + (b - a) * 0.5 * (1.0 + np.sin(x))
        out = t.copy()
        out[self.log] = np.exp(t[self.log])
        return out

    def x(self, theta: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`theta` (principal branch)."""
        a, b = self._ends()
        t = np.where(self.log, np.log(np.where(self.log, np.maximum(theta, 1e-300), 1.0)), theta)
        u = np.clip(2.0 * (t - a) / (b - a) - 1.0, -1.0, 1.0)
        return np.arcsin(u)


# --------------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class StartResult:
    """One start of the search.

    Attributes
    ----------
    initial : ndarray
        θ at the start.
    theta : ndarray
        Best θ reached from it.
    gamma : float
        ‖F_l(P, K(θ))‖∞ at ``theta`` (inf when it does not stabilize).
    stable : bool
        The closed loop at ``theta`` is stable.
    evaluations : int
        Norm evaluations spent.
    """

    initial: np.ndarray
    theta: np.ndarray
    gamma: float
    stable: bool
    evaluations: int


@dataclass(frozen=True)
class StructuredDesign:
    """Result of :func:`hinf_structured`.

    Attributes
    ----------
    structure : Structure
        The tuned structure.
    theta : ndarray
        Best parameters (in the order of ``structure.names``).
    K : control.StateSpace
        ``structure.to_ss(theta)`` (u = K y, the LFT convention of :class:`HinfProblem`).
    gamma : float
        Verified ‖F_l(P, K)‖∞ on the problem as given (:func:`closed_loop_norm`: AB13DD
        cross-checked on a frequency grid).
    stable : bool
        The real closed loop F_l(P, K) is internally stable (eigenvalues of its A).
    gamma_full : float or None
        γ of the full-order :func:`~piezokit.design.hinf.hinf_synthesis` on the same problem
        (None when not asked or when it failed; see ``full_order_note``).
    full_order : int or None
        Order of that full-order controller.
    full_order_note : str
        How the full-order γ was obtained, or why it is missing.
    starts : tuple of StartResult
        Best per start, in the order tried.
    evaluations : int
        Norm evaluations over all starts.
    peak_frequency : float
        Frequency of the norm's peak, rad/s.
    gamma_ab13dd : float
        AB13DD's value alone (below ``gamma`` when the grid check found a higher peak).
    """

    structure: Structure
    theta: np.ndarray
    K: control.StateSpace
    gamma: float
    stable: bool
    gamma_full: float | None
    full_order: int | None
    full_order_note: str
    starts: tuple
    evaluations: int
    peak_frequency: float = math.nan
    gamma_ab13dd: float = math.nan

    @property
    def params(self) -> dict:
        """θ by name."""
        return self.structure.params(self.theta)

    @property
    def ratio(self) -> float | None:
        """γ / γ_full (the price of the structure, ≥ 1 up to the full-order tolerance)."""
        return None if self.gamma_full is None else self.gamma / self.gamma_full

    def summary(self) -> dict:
        """JSON-ready figures."""
        return {"structure": type(self.structure).__name__, "params": self.params,
                "gamma": self.gamma, "stable": self.stable, "gamma_full": self.gamma_full,
                "full_order": self.full_order, "ratio": self.ratio,
                "starts": len(self.starts), "evaluations": self.evaluations,
                "gamma_per_start": [s.gamma for s in self.starts]}


# --------------------------------------------------------------------------------------------
# tuning


def _objective(p_abcd, nmeas, ncon, st: Structure, box: _Box):
    count = [0]

    def f(x):
        count[0] += 1
        theta = box.theta(np.asarray(x, dtype=float))
        try:
            k = _ss.abcd(st.to_ss(theta), "K")
            cl = _ss.lft_lower(p_abcd, k, nmeas, ncon)
        except (ParameterError, np.linalg.LinAlgError, ValueError, ZeroDivisionError):
            return _PENALTY * 10.0
        a = cl[0]
        if not _ss.is_stable(a):
            ev = np.linalg.eigvals(a)
            if not np.all(np.isfinite(ev)):
                return _PENALTY * 10.0
            alpha = float(np.max(ev.real))
            rho = max(float(np.max(np.abs(ev))), 1e-300)
            return _PENALTY * (1.0 + max(alpha, 0.0) / rho)
        try:
            g = closed_loop_norm(*cl)[0]
        except Exception:  # SLICOT failure on a nearly unstable loop
            return _PENALTY
        return g if math.isfinite(g) else _PENALTY

    return f, count


def _sigma_max(a, b, c, d, w: np.ndarray) -> np.ndarray:
    """σ̄ of a continuous realization at the frequencies w (rad/s)."""
    return _ss._sigma_max(a, b, c, d, w, 0.0)


def closed_loop_norm(a, b, c, d) -> tuple[float, float, float]:
    """H∞ norm of a stable continuous realization: SLICOT AB13DD, cross-checked on a grid.

    The cross-check is :func:`piezokit.design._ss.hinf_norm_abcd`'s (used by every verified γ
    of the package): AB13DD can return a local peak (0.505 where σ̄ reaches 0.682 on a PID loop
    an optimizer reached, a stored case in the tests), so its value is checked against σ̄ on a
    pole-aware grid and the refined grid peak returned when larger.

    Returns
    -------
    (float, float, float)
        The norm, its peak frequency (rad/s) and AB13DD's value.
    """
    return _ss.hinf_norm_checked(a, b, c, d)


def _one_start(f, x0: np.ndarray, max_evaluations: int, tol: float, restarts: int):
    x, fx, used = x0, f(x0), 1
    for _ in range(restarts + 1):
        budget = max_evaluations - used
        if budget < 10:
            break
        r = minimize(f, x, method="Nelder-Mead",
                     options={"maxfev": budget, "xatol": 1e-6, "fatol": tol * max(fx, 1e-12) * 1e-2,
                              "adaptive": True, "initial_simplex": _simplex(x)})
        used += int(r.nfev)
        improved = fx - float(r.fun)
        if float(r.fun) < fx:
            x, fx = np.asarray(r.x), float(r.fun)
        if improved <= tol * abs(fx):
            break
    return x, fx, used


def _simplex(x: np.ndarray, step: float = 0.35) -> np.ndarray:
    pts = [x]
    for i in range(x.size):
        y = x.copy()
        y[i] += step
        pts.append(y)
    return np.array(pts)


def hinf_structured(problem: HinfProblem, structure: Structure, *, starts: int = 6, seed: int = 0,
                    max_evaluations: int = 1500, tol: float = 1e-4, restarts: int = 4,
                    full_order: bool = True, full_order_options: dict | None = None) -> StructuredDesign:
    """Tune a fixed controller structure to minimize ‖F_l(P, K(θ))‖∞ (module docstring).

    Parameters
    ----------
    problem : HinfProblem
        Weighted generalized plant (continuous time).
    structure : Structure
        :class:`PIDFilter`, :class:`PINotch`, :class:`IRC`, :class:`PPF` or
        :class:`ParameterizedSS`; its controller must map the ``nmeas`` measurements to the
        ``ncon`` controls.
    starts : int
        Number of starts: the structure's ``initial`` point, then ``starts − 1`` points drawn
        uniformly in the mapped box.
    seed : int
        Seed of the random starts (``numpy.random.SeedSequence``).
    max_evaluations : int
        Norm evaluations per start (each is one AB13DD call).
    tol : float
        Relative improvement of γ below which the restarts of a start stop.
    restarts : int
        Simplex restarts per start.
    full_order : bool
        Also compute the full-order γ of :func:`hinf_synthesis` on the same problem.
    full_order_options : dict, optional
        Keyword arguments for :func:`hinf_synthesis` (default ``{"method": "auto"}``).

    Returns
    -------
    StructuredDesign

    Raises
    ------
    ParameterError
        Bad arguments, or the structure's controller does not fit the problem's size.
    SynthesisError
        No start reached a stabilizing controller.
    """
    if not isinstance(problem, HinfProblem):
        raise ParameterError(f"problem: expected an HinfProblem, got {type(problem).__name__}")
    if not isinstance(structure, Structure):
        raise ParameterError(f"structure: expected a Structure, got {type(structure).__name__}")
    if _ss.timebase(problem.P):
        raise ParameterError("problem: expected a continuous-time generalized plant")
    n_starts = V.integer("starts", starts, minimum=1)
    V.integer("max_evaluations", max_evaluations, minimum=20)
    V.integer("restarts", restarts, minimum=0)
    V.positive("tol", tol)
    k0 = structure.to_ss(np.asarray(structure.initial, dtype=float))
    if k0.ninputs != problem.nmeas or k0.noutputs != problem.ncon:
        raise ParameterError(f"structure: its controller maps {k0.ninputs} inputs to {k0.noutputs} "
                             f"outputs, the problem has nmeas={problem.nmeas}, ncon={problem.ncon}")
    p_abcd = _ss.abcd(problem.P, "problem.P")
    box = _Box.of(structure)
    f, count = _objective(p_abcd, problem.nmeas, problem.ncon, structure, box)
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    results = []
    for i in range(n_starts):
        x0 = box.x(np.asarray(structure.initial, dtype=float)) if i == 0 else \
            rng.uniform(-math.pi / 2, math.pi / 2, structure.size)
        before = count[0]
        x, fx, _ = _one_start(f, x0, int(max_evaluations), float(tol), int(restarts))
        theta = box.theta(x)
        stable = fx < _PENALTY
        results.append(StartResult(box.theta(x0), theta, float(fx) if stable else math.inf,
                                   bool(stable), count[0] - before))
    good = [r for r in results if r.stable]
    if not good:
        raise SynthesisError(f"hinf_structured: none of the {n_starts} starts reached a controller "
                             f"of structure {type(structure).__name__} that stabilizes the loop")
    best = min(good, key=lambda r: r.gamma)
    K = structure.to_ss(best.theta)
    check = check_loop(problem.P, K, problem.nmeas, problem.ncon)
    if not check.stable:
        raise SynthesisError("hinf_structured: the best controller does not stabilize the real "
                             "closed loop (eigenvalues on the boundary)")
    gamma, peak, g_ab = closed_loop_norm(*_ss.lft_lower(p_abcd, _ss.abcd(K), problem.nmeas, problem.ncon))
    g_full, order, note = None, None, "not computed"
    if full_order:
        g_full, order, note = _full_order(problem, full_order_options)
    return StructuredDesign(structure, np.asarray(best.theta), K, float(gamma), True,
                            g_full, order, note, tuple(results), int(count[0]), float(peak), float(g_ab))


def _full_order(problem: HinfProblem, options: dict | None):
    from piezokit.design.hinf import hinf_synthesis

    kw = {"method": "auto"} if options is None else dict(options)
    try:
        des = hinf_synthesis(problem.P, problem.nmeas, problem.ncon, **kw)
    except (SynthesisError, ParameterError) as exc:
        return None, None, f"full-order synthesis failed: {exc}"
    chk = check_loop(problem.P, des.K, problem.nmeas, problem.ncon)
    if not chk.stable:
        return None, None, "full-order controller does not stabilize the real loop"
    g = closed_loop_norm(*_ss.lft_lower(_ss.abcd(problem.P), _ss.abcd(des.K), problem.nmeas, problem.ncon))[0]
    return float(g), int(des.order), f"hinf_synthesis ({des.method}{', ' + des.note if des.note else ''})"
