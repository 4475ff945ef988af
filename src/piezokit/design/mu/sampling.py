"""Monte Carlo of sampled uncertain loops, to cross-check a μ robust-stability verdict.

μ < 1 is *sufficient* for robust stability against every complex Δ of the structure with
‖Δ‖∞ ≤ 1; a finite sample can only find instability, never prove its absence. Three samplers:

* :func:`gain_delay_plants` — the physical set of seed 002 §3.2.3 (and seed 001 with no
  delay): G_p = (k / k̄) e^{−θ s} G, k uniform in [a_m, a_M], θ uniform in [0, T_r]; the delay
  by a cascade of ``sections`` first-order Padé sections ((1 − θs/2q)/(1 + θs/2q))^q, whose
  phase error 2q·atan(ωθ/2q) − ωθ stays below 0.4 % for ωθ ≤ 2 with q = 10;
* :func:`ball_perturbations` — random stable Δ(s) in the complex unit ball:
  r σ ∏_{l ≤ q} (a_l − s)/(a_l + s), r uniform in [0, 1], σ = ±1, q ∈ {0, 1, 2}, a_l
  log-uniform over the frequency band (|Δ(jω)| = r at every ω, phases covering the circle);
* :func:`worst_case_perturbation` — a real-rational Δ(s) of ‖Δ‖∞ = 1 with Δ(jω₀) equal to the
  μ lower-bound direction at the worst frequency (an all-pass per scalar or per vector entry),
  scaled by a factor: at factor 1/μ_lower·(1 + ε) the loop must be unstable, at
  1/μ·(1 − ε) stable.

Every sampler takes a seed (``numpy.random.default_rng``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.design.mu.structure import BlockStructure
from piezokit.errors import ParameterError


@dataclass(frozen=True)
class MonteCarloStability:
    """Counts of unstable closed loops over samples of an uncertainty set.

    Attributes
    ----------
    kind : str
        Which sampler (``"gain-delay"``, ``"complex ball"``, ``"worst-case direction"``…).
    n_samples : int
    n_unstable : int
    abscissa : np.ndarray
        Largest real part of the closed-loop poles of each sample, 1/s (≥ 0: unstable).
    seed : int or None
    """

    kind: str
    n_samples: int
    n_unstable: int
    abscissa: np.ndarray
    seed: int | None

    @property
    def unstable_fraction(self) -> float:
        """n_unstable / n_samples."""
        return self.n_unstable / self.n_samples if self.n_samples else 0.0


def pade_cascade(theta: float, sections: int = 10) -> control.StateSpace:
    """e^{−θ s} ≈ ((1 − a s)/(1 + a s))^q, a = θ / (2q) (well conditioned at any q).

    Parameters
    ----------
    theta : float
        Delay, s (≥ 0; 0 gives the identity).
    sections : int
        q.
    """
    th = V.nonnegative("theta", theta)
    q = V.integer("sections", sections, 1)
    if th == 0:
        return control.ss([], [], [], [[1.0]])
    a = th / (2 * q)
    # (1 − a s)/(1 + a s) = −1 + 2/(1 + a s): x' = −x/a + u, y = (2/a) x − u
    sec = _ss.make_ss([[-1.0 / a]], [[1.0]], [[2.0 / a]], [[-1.0]])
    out = sec
    for _ in range(q - 1):
        out = control.series(out, sec)
    return _ss.make_ss(*_ss.abcd(out))


def _loop_abscissa(g, k, sign: float) -> float:
    """max Re λ of the loop u = sign · K y, y = G u (both as (A, B, C, D)); inf if ill-posed.

    With E = I − sign D_K D_G: u = sign E^{-1} (C_K ξ + D_K C_G x). The well-posedness test is
    relative to the size of the feedthrough (σ_min(E) ≤ 1e-12 (1 + ‖D_K‖ ‖D_G‖)), so a
    controller with a large D (10⁸ is seen on seed 001 z) is not mistaken for an ill-posed loop.
    """
    ag, bg, cg, dg = g
    ak, bk, ck, dk = k
    e = np.eye(dk.shape[0]) - sign * dk @ dg
    if np.linalg.svd(e, compute_uv=False).min() <= 1e-12 * (1.0 + np.linalg.norm(dk, 2) * np.linalg.norm(dg, 2)):
        return math.inf
    ux = sign * np.linalg.solve(e, dk @ cg)
    uk = sign * np.linalg.solve(e, ck)
    acl = np.block([[ag + bg @ ux, bg @ uk], [bk @ (cg + dg @ ux), ak + bk @ dg @ uk]])
    return _ss.spectral_abscissa(acl)


def _unity_feedback_abscissa(g, k) -> float:
    return _loop_abscissa(g, k, -1.0)


def _positive_feedback_abscissa(n11, delta) -> float:
    return _loop_abscissa(n11, delta, 1.0)


def gain_delay_plants(G, gain_min: float, gain_max: float, delay_max: float = 0.0, *, n: int = 1000,
                      seed: int = 0, nominal_gain: float | None = None, sections: int = 10):
    """Sampled plants (k/k̄) e^{−θs} G, k ~ U[a_m, a_M], θ ~ U[0, T_r].

    Parameters
    ----------
    G : LTI
        Nominal plant k̄ G_0.
    gain_min, gain_max : float
        a_m < a_M (same unit as k̄).
    delay_max : float
        T_r ≥ 0, s.
    n : int
        Number of samples.
    seed : int
    nominal_gain : float, optional
        k̄ (default (a_m + a_M)/2).
    sections : int
        Padé sections of the delay.

    Returns
    -------
    (list of control.StateSpace, np.ndarray, np.ndarray)
        The plants, the gains k and the delays θ.
    """
    a_m, a_M = V.positive("gain_min", gain_min), V.positive("gain_max", gain_max)
    if a_M < a_m:
        raise ParameterError(f"gain_max: expected >= gain_min, got [{a_m}, {a_M}]")
    tr = V.nonnegative("delay_max", delay_max)
    kbar = 0.5 * (a_m + a_M) if nominal_gain is None else V.positive("nominal_gain", nominal_gain)
    rng = np.random.default_rng(seed)
    ks = rng.uniform(a_m, a_M, V.integer("n", n, 1))
    ths = rng.uniform(0.0, tr, n) if tr > 0 else np.zeros(n)
    g = control.ss(G)
    plants = [control.series(pade_cascade(th, sections), (k / kbar) * g) for k, th in zip(ks, ths)]
    return plants, ks, ths


def plant_samples_stability(plants, K, *, kind: str = "plants", seed: int | None = None) -> MonteCarloStability:
    """Count the unstable loops u = −K y over sampled plants (negative feedback of the cases).

    Parameters
    ----------
    plants : list of LTI
    K : LTI
        Controller (u = K e, e = r − y).
    kind : str
        Label of the sampler.
    seed : int, optional
        The sampler's seed, for the record.

    Returns
    -------
    MonteCarloStability
    """
    kk = _ss.abcd(K, "K")
    ab = np.array([_unity_feedback_abscissa(_ss.abcd(p, "plants"), kk) for p in plants])
    return MonteCarloStability(kind, len(plants), int(np.sum(ab >= 0)), ab, seed)


def _allpass(value: complex, omega0: float) -> control.StateSpace:
    """Stable real-rational f(s) with |f(jω)| = |value| for all ω and f(jω₀) = value."""
    mag = abs(value)
    if mag == 0:
        return control.ss([], [], [], [[0.0]])
    phi = float(np.angle(value))
    if omega0 == 0 or abs(math.sin(phi)) < 1e-12:
        return control.ss([], [], [], [[mag * (1.0 if math.cos(phi) >= 0 else -1.0)]])
    sign = 1.0
    if phi > 0:                     # bring the phase into (−π, 0): σ = −1 adds π
        phi, sign = phi - math.pi, -1.0
    a = omega0 / math.tan(-phi / 2.0)   # phase of (a − jω)/(a + jω) is −2 atan(ω/a)
    # (a − s)/(a + s) = −1 + 2a/(s + a)
    return _ss.make_ss([[-a]], [[1.0]], [[sign * mag * 2 * a]], [[-sign * mag]])


def worst_case_perturbation(delta: np.ndarray, omega0: float, structure: BlockStructure,
                            scale: float = 1.0) -> control.StateSpace:
    """Real-rational stable Δ(s) of the structure with Δ(jω₀) = scale · delta.

    Scalar blocks: an all-pass times I; full blocks: the rank-one part σ₁ u v^H of the block,
    each entry of u and v^H realized by its own all-pass (‖Δ_i(jω)‖ = scale·σ₁ at every ω).

    Parameters
    ----------
    delta : array (n_in × n_out)
        Structured Δ (e.g. :attr:`MuAnalysis.worst_delta`).
    omega0 : float
        rad/s (≥ 0).
    structure : BlockStructure
    scale : float
        Factor applied to Δ (e.g. 1/μ_lower).

    Returns
    -------
    control.StateSpace
    """
    V.nonnegative("omega0", omega0)
    delta = np.asarray(delta, dtype=complex)
    if delta.shape != (structure.n_in, structure.n_out):
        raise ParameterError(f"delta: expected {structure.n_in}x{structure.n_out}, got {delta.shape}")
    parts = []
    for b, r, c in zip(structure.blocks, structure.row_slices(), structure.col_slices()):
        blk = delta[r, c] * scale
        if b.kind == "scalar":
            f = _allpass(blk[0, 0], omega0)
            parts.append(control.append(*([f] * b.rows)) if b.rows > 1 else f)
        else:
            u, s, vh = np.linalg.svd(blk)
            col = [_allpass(math.sqrt(s[0]) * u[i, 0], omega0) for i in range(b.rows)]
            row = [_allpass(math.sqrt(s[0]) * vh[0, j], omega0) for j in range(b.cols)]
            # Δ_i(s) = col(s) row(s): (rows × 1)(1 × cols)
            colsys = control.append(*col) * control.ss([], [], [], np.ones((b.rows, 1))) if b.rows > 1 else col[0]
            rowsys = control.ss([], [], [], np.ones((1, b.cols))) * control.append(*row) if b.cols > 1 else row[0]
            parts.append(control.series(rowsys, colsys))
    out = control.append(*parts) if len(parts) > 1 else parts[0]
    a, bb, cc, d = _ss.abcd(out)
    return _ss.make_ss(a, bb, cc, d)


def ball_perturbations(n: int, *, seed: int = 0, omega_range: tuple[float, float] = (1e-1, 1e5),
                       max_sections: int = 2, radius: float | None = None):
    """Random SISO Δ(s) = r σ ∏ (a_l − s)/(a_l + s) in the complex unit ball.

    Parameters
    ----------
    n : int
        Number of samples.
    seed : int
    omega_range : (float, float)
        Band of the all-pass corners a_l, rad/s.
    max_sections : int
        q is drawn from {0, …, max_sections}.
    radius : float, optional
        Fixed r (e.g. 1 for the boundary of the ball); default r ~ U[0, 1].

    Returns
    -------
    list of control.StateSpace
    """
    V.integer("n", n, 1)
    lo, hi = (V.positive("omega_range", x) for x in omega_range)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        r = rng.uniform(0.0, 1.0) if radius is None else radius
        sig = rng.choice([-1.0, 1.0])
        q = int(rng.integers(0, max_sections + 1))
        f = control.ss([], [], [], [[r * sig]])
        for _ in range(q):
            a = math.exp(rng.uniform(math.log(lo), math.log(hi)))
            f = control.series(f, _ss.make_ss([[-a]], [[1.0]], [[2 * a]], [[-1.0]]))
        out.append(f)
    return out


def perturbation_stability(N11, deltas, *, kind: str = "perturbations", seed: int | None = None) -> MonteCarloStability:
    """Count the unstable N_11-Δ loops (w = Δ z, z = N_11 w) over sampled Δ(s).

    Parameters
    ----------
    N11 : LTI
        Stable nominal closed loop seen by the uncertainty.
    deltas : list of LTI
        Stable perturbations (n_in × n_out of N_11's inputs × outputs).
    kind : str
    seed : int, optional

    Returns
    -------
    MonteCarloStability
    """
    nn = _ss.abcd(N11, "N11")
    ab = np.array([_positive_feedback_abscissa(nn, _ss.abcd(d, "deltas")) for d in deltas])
    return MonteCarloStability(kind, len(ab), int(np.sum(ab >= 0)), ab, seed)
