"""Can the three-step fit of seed 004 give Table 1 back? Data made exactly with Table 1's model.

Seed 004's model (eq 1-5) maps the scanner output y (µm) to the voltage û; Table 1 is its
identified parameter set (k, b, c, g; thresholds r_i = (i-1)·max|y|/n). This module:

1. **generates** the paper's identification records exactly with Table 1: for the voltages of
   §4.1 (5 Hz, 150 V p-p; eq 9) it solves û(y) = u sample by sample (private kernel
   ``_table1_kernel``), from rest, with the thresholds at the fixed point
   r_i = (i-1)·max|y|/n of the records they produce (max|y| = 2.42 µm, reached on eq 9). Table 1
   is the paper's whole model of the scanner (its rate dependence stands for the dynamics),
   so no other dynamics is added: the data are in the model class exactly;
2. adds seeded white noise to y (the sensor; 5 nm RMS, the bench's level), preprocesses as the
   case does (:func:`piezokit.cases.afm.procedure.preprocess`) and runs the case's fit
   (:func:`~piezokit.ident.hyst_rdpi.fit_rdpi_inverse`, n = 10, m = 5, q = 3, same starts);
3. compares the gauge-free parameters (g1·k_i, g1·b_i, c_j, g2/g1², g3/g1³: eq 5 is unchanged by
   (k, b, g_l) → (αk, αb, g_l/α^l));
4. finds the directions of parameter space the data do not determine: the eigenvectors of
   JᵀJ, J = ∂û/∂(log|θ|) on the step II-III record at Table 1 (28 parameters, relative
   units), with ``output_rms`` = the RMS change of û per unit relative step along each;
5. compares model *outputs* on held-out records (Table 1's y for other voltages), which is
   what a feedforward uses.

Everything here is about the estimator, not the plant: no bench is involved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.cases.afm import _table1_kernel as _tk
from piezokit.cases.afm import procedure as P
from piezokit.errors import ParameterError
from piezokit.hysteresis import RDPIInverseParams
from piezokit.hysteresis.rate_dependent_pi import simulate
from piezokit.ident import _fit_kernel as _fk
from piezokit.ident.hyst_rdpi import fit_rdpi_inverse

#: Sample period of the records (s), seed 004 §4.
DT = 50e-6
#: Names of the 28 raw parameters, in the kernel's order.
PARAMETERS = tuple([f"k{i}" for i in range(1, 11)] + [f"b{i}" for i in range(1, 11)]
                   + [f"c{j}" for j in range(1, 6)] + [f"g{l}" for l in range(1, 4)])
#: Names of the 27 gauge-free combinations compared with Table 1.
INVARIANTS = tuple([f"g1·k{i}" for i in range(1, 11)] + [f"g1·b{i}" for i in range(1, 11)]
                   + [f"c{j}" for j in range(1, 6)] + ["g2/g1²", "g3/g1³"])
#: Sample displacement per sensor displacement (seed 004's 75/15 in k_factor).
LEVER = 75.0 / 15.0
#: A parameter "comes back" when within this relative error (the issue's 5 %).
TOLERANCE = 0.05


def _voltages(n: int = P.N_RECORD, dt: float = DT) -> dict:
    """The voltages of §4.1 (step I, steps II-III) and a held-out one (the case's verification)."""
    t = np.arange(n) * dt
    return {"step1": 75.0 * np.sin(2 * np.pi * 5 * t),
            "step2": 50 * (np.sin(2 * np.pi * 4 * t) + np.sin(2 * np.pi * 23 * t) + np.sin(2 * np.pi * 35 * t)),
            "verify": 40 * (np.sin(2 * np.pi * 10 * t) + np.sin(2 * np.pi * 17 * t) + np.sin(2 * np.pi * 29 * t))}


def table1_outputs(model: RDPIInverseParams, u, dt: float = DT, y_lim: float = 4.0) -> np.ndarray:
    """The y (µm) that the direct-inverse model maps to the voltages ``u``: û(y) = u exactly.

    Parameters
    ----------
    model : RDPIInverseParams
        A direct-inverse model (seed 004 eq 1-5), e.g. Table 1.
    u : array_like, shape (N,)
        Voltages (V), one per sample, from rest (zero play memory, y = 0 before the first).
    dt : float
        Sample period (s).
    y_lim : float
        Bound on |y| (µm) for the search; Table 1's S is increasing for |y| below about 4.5.

    Returns
    -------
    ndarray, shape (N,)
        y, with ``simulate(model, y, dt).output`` equal to ``u`` to within 1e-9 V.

    Raises
    ------
    ParameterError
        When some u[i] cannot be reached within ±``y_lim``.
    """
    if not isinstance(model, RDPIInverseParams):
        raise ParameterError(f"model: expected RDPIInverseParams, got {type(model).__name__}")
    u = V.finite_array("u", u, min_len=1)
    dt = V.positive("dt", dt)
    fp, ip = model.pack()
    state = np.zeros(model.n + 1)
    out = np.empty_like(u)
    failed = _tk.solve_outputs(fp, ip, state, u, dt, 0.01, V.positive("y_lim", y_lim), 1e-13, out)
    if failed:
        raise ParameterError(f"u: {failed} samples are out of the model's reach within |y| <= {y_lim} µm")
    return out


def table1_model(max_iter: int = 30) -> RDPIInverseParams:
    """Table 1 with thresholds at the fixed point r_i = (i-1)·Y/10, Y = max|y| of the §4.1 records.

    The thresholds depend on the data's max|y| (paper, after eq 1), and y on the thresholds.
    Y is set by eq 9 (the 5 Hz record stays below it, checked); the secant method on
    h(Y) = max|y(Y)| − Y from Y = 2.4 µm converges to Y = 2.4214 µm in a few steps.
    """
    u = _voltages()

    def h(y_max):
        return float(np.abs(table1_outputs(RDPIInverseParams.seed004(y_max=y_max), u["step2"])).max()) - y_max

    y0, y1 = 2.4, 2.45
    h0, h1 = h(y0), h(y1)
    for _ in range(max_iter):
        if abs(h1) <= 1e-10:
            m = RDPIInverseParams.seed004(y_max=y1)
            if np.abs(table1_outputs(m, u["step1"])).max() > y1:
                raise ParameterError("the 5 Hz record exceeds eq 9's max|y|: the fixed point is not eq 9's")
            return m
        y0, y1 = y1, y1 - h1 * (y1 - y0) / (h1 - h0)
        h0, h1 = h1, h(y1)
    raise ParameterError(f"max_iter: the threshold fixed point did not converge in {max_iter} steps")


def invariants(model: RDPIInverseParams) -> np.ndarray:
    """The 27 gauge-free combinations of :data:`INVARIANTS`."""
    g = model.polynomial
    return np.r_[g[0] * model.slopes, g[0] * model.offsets, model.saturation, g[1] / g[0] ** 2, g[2] / g[0] ** 3]


def _raw(model: RDPIInverseParams) -> np.ndarray:
    return np.r_[model.slopes, model.offsets, model.saturation, model.polynomial]


def _from_raw(x: np.ndarray, thresholds: np.ndarray) -> RDPIInverseParams:
    return RDPIInverseParams(thresholds, x[:10], x[10:20], x[20:25], x[25:28])


@dataclass(frozen=True)
class Sensitivity:
    """Local identifiability of the 28 parameters at a point, on one record.

    Attributes
    ----------
    theta : ndarray, shape (28,)
        The parameters (order :data:`PARAMETERS`).
    output_rms : ndarray, shape (28,)
        sqrt(λ_i / N), ascending: the RMS change of û (V) per unit *relative* step along each
        eigenvector of JᵀJ, J = ∂û/∂(θ_j) · |θ_j| (a relative step of 0.05 changes û by
        0.05 · output_rms[i] V RMS, to first order).
    directions : ndarray, shape (28, 28)
        Unit eigenvectors (columns), in relative parameter changes δθ_j/|θ_j|.
    samples : int
        N, samples in the cost.
    """

    theta: np.ndarray
    output_rms: np.ndarray
    directions: np.ndarray
    samples: int

    def step(self, i: int, max_relative: float) -> np.ndarray:
        """Parameters moved along direction ``i`` so that the largest relative change is ``max_relative``."""
        v = self.directions[:, i]
        return self.theta + np.abs(self.theta) * (max_relative * v / np.abs(v).max())

    def top(self, i: int, count: int = 4) -> list:
        """The ``count`` parameters that dominate direction ``i``, as (name, component)."""
        v = self.directions[:, i]
        order = np.argsort(-np.abs(v))[:count]
        return [(PARAMETERS[j], float(v[j])) for j in order]


def sensitivity(model: RDPIInverseParams, y, dt: float = DT, skip: int = 0) -> Sensitivity:
    """:class:`Sensitivity` of û on the record ``y`` (µm) at ``model`` (exact Jacobian of the fit kernel)."""
    y = V.finite_array("y", y, min_len=2)
    theta = _raw(model)
    if np.any(theta == 0.0):
        raise ParameterError("model: relative sensitivities need every parameter nonzero")
    cols = np.arange(28, dtype=np.int64)
    h, g, res = np.zeros((28, 28)), np.zeros(28), np.empty_like(y)
    u = np.zeros_like(y)
    _fk.rdpi_inverse_gram(model.thresholds, model.slopes, model.offsets, model.saturation, model.polynomial,
                          y, dt, u, skip, cols, h, g, res)
    a = np.abs(theta)
    lam, vec = np.linalg.eigh(h * np.outer(a, a))
    n = y.shape[0] - skip
    return Sensitivity(theta, np.sqrt(np.clip(lam, 0.0, None) / n), vec, n)


def output_rms_difference(a: RDPIInverseParams, b: RDPIInverseParams, y, dt: float = DT, skip: int = 0) -> float:
    """RMS of û_a − û_b (V) on the record ``y`` (samples from ``skip`` on; memory from the start)."""
    ua, ub = simulate(a, y, dt).output, simulate(b, y, dt).output
    return float(np.sqrt(np.mean((ua - ub)[skip:] ** 2)))


@dataclass(frozen=True)
class IdentifiabilityStudy:
    """Result of :func:`study`.

    Attributes
    ----------
    noise_rms : float
        White noise added to y (µm RMS), before the case's preprocessing.
    truth, fitted : RDPIInverseParams
        Table 1 (fixed-point thresholds) and what the case's three-step fit returns.
    truth_invariants, fitted_invariants : ndarray, shape (27,)
        :func:`invariants` of both (order :data:`INVARIANTS`).
    relative_error : ndarray, shape (27,)
        |fitted / truth − 1| per invariant.
    residual_floor : float
        RMS of û_truth − u (V) on the preprocessed noisy step II-III record: what the noise
        alone leaves, the level an output difference is judged against.
    fit_rms : float
        The fit's RMS residual (V) on the same record.
    sensitivity : Sensitivity
        At Table 1 on the noise-free step II-III record (kept window, memory from the start).
    unidentifiable : int
        Directions along which a 5 % move (largest relative parameter change) changes û by
        less than ``residual_floor`` RMS, to first order (indistinguishable sample by sample).
    undetermined : int
        Directions whose standard deviation under white residuals of ``residual_floor`` RMS,
        floor / (sqrt(N) · output_rms_i), exceeds 5 % (not determined by the N samples either;
        the gauge direction is always one).
    rate_term_rms : float
        RMS (V) of the whole rate term g1·Σ k_i ẏ F_i of Table 1 on the noise-free record.
    held_out : dict
        Per held-out record, RMS of û_fitted − û_truth (V) on Table 1's noise-free y.
    held_out_range : dict
        Per held-out record, ptp of û_truth (V).
    fit_info : dict
        ``step_rms`` and ``chosen`` of the fit.
    """

    noise_rms: float
    truth: RDPIInverseParams
    fitted: RDPIInverseParams
    truth_invariants: np.ndarray
    fitted_invariants: np.ndarray
    relative_error: np.ndarray
    residual_floor: float
    fit_rms: float
    sensitivity: Sensitivity
    unidentifiable: int
    undetermined: int
    rate_term_rms: float
    held_out: dict
    held_out_range: dict
    fit_info: dict

    @property
    def recovered(self) -> np.ndarray:
        """Boolean mask of the invariants within :data:`TOLERANCE`."""
        return self.relative_error <= TOLERANCE


def held_out_trajectories(truth: RDPIInverseParams) -> dict:
    """Held-out y records (µm, at the sensor): Table 1's response to the verification voltage,
    and the sensor-side references of the case's tracking signals (eq 10, eq 11, beyond)."""
    t = np.arange(P.N_RECORD) * DT
    out = {"verification (10+17+29 Hz, 40 V)": table1_outputs(truth, _voltages()["verify"])}
    for label, freqs in P.TRACKING:
        out[f"tracking {label}"] = P.TRACK_AMPLITUDE / LEVER * sum(np.sin(2 * np.pi * f * t) for f in freqs)
    return out


def study(noise_rms: float = 5e-3, seed: int = 1, truth: RDPIInverseParams | None = None,
          preprocess: bool = True) -> IdentifiabilityStudy:
    """Table 1 → exact records → noise → the case's preprocessing and fit → compare (module docstring).

    Parameters
    ----------
    noise_rms : float
        White noise on the measured y (µm RMS), >= 0; the bench's sensor has 5 nm.
    seed : int
        Seed of the noise (one stream per record, from ``SeedSequence(seed).spawn(2)``).
    truth : RDPIInverseParams, optional
        The data-generating model; default :func:`table1_model`.
    preprocess : bool
        Apply the case's preprocessing (median filter, centring on the kept window); with
        ``False`` the fit sees y + noise as it is (the estimator alone).

    Returns
    -------
    IdentifiabilityStudy
    """
    noise_rms = V.real("noise_rms", noise_rms)
    if noise_rms < 0.0:
        raise ParameterError(f"noise_rms: expected >= 0, got {noise_rms}")
    truth = table1_model() if truth is None else truth
    u = _voltages()
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)]
    y_true = {k: table1_outputs(truth, u[k]) for k in ("step1", "step2")}
    pre = {k: y_true[k] + noise_rms * rng.standard_normal(P.N_RECORD) for k, rng in zip(("step1", "step2"), rngs)}
    if preprocess:
        pre = {k: P.preprocess(y) for k, y in pre.items()}
    fit = fit_rdpi_inverse(u["step1"], pre["step1"], DT, u["step2"], pre["step2"], DT, n=10, m=5, q=3,
                           skip=P.N_DISCARD)
    model = fit.model
    kept = slice(P.N_DISCARD, P.N_RECORD)
    floor = float(np.sqrt(np.mean((simulate(truth, pre["step2"], DT).output - u["step2"])[kept] ** 2)))
    sens = sensitivity(truth, y_true["step2"], DT, skip=P.N_DISCARD)
    unident = int(np.sum(TOLERANCE * sens.output_rms < floor))
    undetermined = int(np.sum(floor / (np.sqrt(sens.samples) * np.maximum(sens.output_rms, 1e-300)) > TOLERANCE))
    # the rate term alone: Table 1 minus Table 1 with k = 0, both through G
    no_rate = RDPIInverseParams(truth.thresholds, np.zeros(10), truth.offsets, truth.saturation, truth.polynomial)
    rate_rms = output_rms_difference(truth, no_rate, y_true["step2"], skip=P.N_DISCARD)
    held, rng_ = {}, {}
    for name, y in held_out_trajectories(truth).items():
        held[name] = output_rms_difference(model, truth, y, skip=P.N_DISCARD)
        rng_[name] = float(np.ptp(simulate(truth, y, DT).output[kept]))
    ti, fi = invariants(truth), invariants(model)
    return IdentifiabilityStudy(noise_rms, truth, model, ti, fi, np.abs(fi / ti - 1.0), floor, fit.rms, sens,
                                unident, undetermined, rate_rms, held, rng_,
                                {"step_rms": fit.info["step_rms"], "chosen": fit.info["chosen"]})
