"""Damping and tracking controllers for a lightly damped piezo actuator: integral resonant
control (IRC), positive position feedback (PPF) and the PI loop they are compared with.

Every controller here maps the measurements [e, y] (tracking error e = r − y, measured
position y) to the actuator command u; a PI reads e only. A design is judged on the loop it
really makes (:func:`analyze_tracking`): with ``LoopSpec.sample_time > 0`` the plant is
ZOH-sampled (the DAC) and the controller discretized by Tustin, as it runs on the board. The
figures are measured on that loop:

* the −3 dB bandwidth of T(jω) = y/r, the first frequency where |T| < 10^{−3/20} |T(0)|
  (located on a grid, refined by bisection);
* the 2 % settling time and overshoot of the unit step of T;
* gain and phase margins of the loop broken at the plant input,
  L = (K_e − K_y) G (both loops of a damping + tracking controller at once), which every design
  must meet (``LoopSpec``), together with a peak of |T| below ``max_peak_db`` and a command
  per unit reference |u/r| below ``max_effort_db`` relative to the static inverse 1/G(0).

Designs:

* :func:`pi_design`: the PI (k_p, k_i) of the widest bandwidth meeting the spec.
* :func:`irc_design`: IRC (Aphale, Bhikkaji & Moheimani 2008; Fleming, Aphale & Moheimani,
  IEEE T-Nano 2010): the feedthrough −d makes the plant's zeros interlace below the
  resonance, an integral controller −k/s closes the damping loop, a tracking integrator (or
  PI) the outer loop (:func:`~piezokit.design.structured.irc_controller`). The parameters
  (d, k, k_t) are searched for the widest bandwidth meeting the spec.
* :func:`ppf_design`: PPF (Goh & Caughey 1985) tuned to the least damped mode with a tracking
  integrator (:func:`~piezokit.design.structured.ppf_controller`).

A search whose candidates all miss the spec raises :class:`SynthesisError`; every candidate
evaluated is kept in the result (``candidates``), so the search is there to be inspected.
The loop figures and the tracking problem are in :mod:`piezokit.design.tracking` (re-exported
here). :func:`add_tracking_controller` builds any of these controllers into a
:class:`piezokit.sim.Diagram` from existing blocks (a ``Sum`` for e, one ``LTI`` block).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import minimize

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.design.discretize import discretize
from piezokit.design.structured import irc_controller, ppf_controller
from piezokit.design.tracking import (_DB3, LoopAnalysis, LoopSpec, _dc, _freq_grid, _rows, _siso,
                                      _track_plant, _two_inputs, analyze_tracking, tracking_problem)
from piezokit.errors import ParameterError, SynthesisError

__all__ = ["Candidate", "DampingDesign", "LoopAnalysis", "LoopSpec", "add_tracking_controller",
           "analyze_tracking", "irc_damping_loop", "irc_design", "pi_design", "ppf_design",
           "tracking_problem"]


@dataclass(frozen=True)
class Candidate:
    """One point of a design search.

    Attributes
    ----------
    params : dict
        Controller parameters.
    bandwidth_hz : float
        Measured −3 dB bandwidth (NaN if unstable).
    gain_margin_db, phase_margin_deg, peak_db : float
        Measured margins at the plant input and peak of |T|.
    meets : bool
        Within the spec.
    """

    params: dict
    bandwidth_hz: float
    gain_margin_db: float
    phase_margin_deg: float
    peak_db: float
    meets: bool


@dataclass(frozen=True)
class DampingDesign:
    """Result of :func:`pi_design`, :func:`irc_design` or :func:`ppf_design`.

    Attributes
    ----------
    kind : str
        ``"pi"``, ``"irc"`` or ``"ppf"``.
    params : dict
        The chosen parameters (k_p, k_i; d, k, k_t, k_pt; k, ω_f, ζ_f, k_t).
    loop : LoopAnalysis
        The chosen loop, measured.
    damping_ratio : float
        Smallest damping ratio of the complex poles of the damping loop alone (IRC/PPF, the
        tracking loop open), or of the full loop (PI).
    candidates : tuple of Candidate
        Every candidate evaluated, in order (grid, then local refinement).
    spec : LoopSpec
        The spec every candidate was held to.
    """

    kind: str
    params: dict
    loop: LoopAnalysis
    damping_ratio: float
    candidates: tuple
    spec: LoopSpec

    @property
    def controller(self) -> control.StateSpace:
        """The continuous controller ([e, y] → u for IRC/PPF, e → u for PI)."""
        return self.loop.controller

    def summary(self) -> dict:
        """JSON-ready figures."""
        out = {"kind": self.kind, "params": self.params, "damping_ratio": self.damping_ratio,
               "candidates": len(self.candidates),
               "candidates_meeting_spec": sum(c.meets for c in self.candidates)}
        out.update(self.loop.summary())
        return out


# --------------------------------------------------------------------------------------------
# problem and loop


def _candidate(params: dict, la: LoopAnalysis) -> Candidate:
    return Candidate(dict(params), la.bandwidth_hz, la.margins.gain_margin_db, la.margins.phase_margin,
                     la.peak_db, la.meets)


def _fr(a, b, c, d, w, dt) -> np.ndarray:
    """SISO frequency response on ``w`` by one batched solve (small systems)."""
    return _ss.freqresp_batched(a, b, c, d, w, dt)[:, 0, 0]


class _Quick:
    """Grid-based screening of a candidate (the search's fast path).

    Margins and bandwidth from a 1200-point log grid (spacing 0.8 %, well inside the 8 % width
    of a ζ = 0.04 resonance); the chosen design is re-measured with :func:`analyze_tracking`
    (refined crossings, the step) and must meet the spec there too.
    """

    def __init__(self, G, spec: LoopSpec):
        self.spec = spec
        g = _siso(G)
        h = spec.sample_time
        gi = discretize(g, 1.0 / h, "zoh") if h else g
        self.dt = _ss.timebase(gi)
        self.g = _ss.abcd(gi, "G")
        self.p = _track_plant(self.g)
        self.w = _freq_grid(self.g[0], self.dt)
        self.w = np.logspace(0.0, math.log10(self.w[-1]), 1200)
        self.gw = _fr(*self.g, self.w, self.dt)

    def __call__(self, K):
        spec = self.spec
        ki = discretize(K, 1.0 / spec.sample_time, "tustin") if spec.sample_time else K
        ka, kb, kc, kd = _two_inputs(_ss.abcd(ki, "K"))
        clu = _ss.lft_lower(self.p, (ka, kb, kc, kd), 2, 1)
        cl = _rows(clu, 0)
        if not _ss.is_stable(cl[0], self.dt):
            return None
        t = np.abs(_fr(*cl, self.w, self.dt))
        dc = abs(_dc(*cl, self.dt))
        if dc < 1e-300:
            return None
        m = t / dc
        below = np.nonzero(m < _DB3)[0]
        bw = self.w[below[0]] / (2 * math.pi) if below.size else math.inf
        peak = 20 * math.log10(float(np.max(m)))
        g0 = abs(_dc(*self.g, self.dt))
        effort = 20 * math.log10(max(float(np.max(np.abs(_fr(*_rows(clu, 1), self.w, self.dt)))) * g0, 1e-300))
        loop = self.gw * _fr(ka, kb[:, :1] - kb[:, 1:], kc, kd[:, :1] - kd[:, 1:], self.w, self.dt)
        im = loop.imag
        gms = []
        for i in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
            f = im[i] / (im[i] - im[i + 1])
            re = loop[i].real + f * (loop[i + 1].real - loop[i].real)
            if re < 0:
                gms.append(-20 * math.log10(max(abs(re), 1e-300)))
        gm = min(gms, key=abs) if gms else math.inf
        mag = np.abs(loop) - 1.0
        pm = math.inf
        for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
            ph = (math.degrees(np.angle(loop[i])) + 180.0) % 360.0
            ph = ph - 360.0 if ph > 180 else ph
            pm = min(pm, ph)
        # screening keeps a small guard band: the refined re-measurement decides
        meets = (gm >= spec.gain_margin_db + 0.05 and pm >= spec.phase_margin_deg + 0.5
                 and peak <= spec.max_peak_db - 0.02 and effort <= spec.max_effort_db - 0.02
                 and math.isfinite(bw))
        return bw, peak, gm, pm, meets


def _search(G, make, names, grid, log_mask, spec: LoopSpec, refine: int, lower, upper):
    """Grid over ``grid`` (rows of parameter values), then Nelder-Mead from the best meeting
    point on −bandwidth with the spec as a barrier; the best screened candidates are then
    re-measured with :func:`analyze_tracking` until one meets the spec there.
    Returns (best params, loop, candidates)."""
    quick = _Quick(G, spec)
    cands: list[Candidate] = []

    def evaluate(p):
        params = dict(zip(names, (float(v) for v in p)))
        try:
            r = quick(make(params))
        except (ParameterError, np.linalg.LinAlgError, ValueError):
            return None
        if r is None:
            cands.append(Candidate(params, math.nan, math.nan, math.nan, math.nan, False))
            return None
        cands.append(Candidate(params, float(r[0]), float(r[2]), float(r[3]), float(r[1]), bool(r[4])))
        return r

    for p in grid:
        evaluate(p)

    def ranked():
        return sorted((c for c in cands if c.meets), key=lambda c: -c.bandwidth_hz)

    if not ranked():
        raise SynthesisError(f"no candidate of the {len(cands)} evaluated meets the spec "
                             f"(GM >= {spec.gain_margin_db} dB, PM >= {spec.phase_margin_deg} deg, "
                             f"peak <= {spec.max_peak_db} dB, stable)")
    if refine > 0:
        lo, hi = np.asarray(lower, float), np.asarray(upper, float)
        log = np.asarray(log_mask, bool)

        def to_x(p):
            return np.where(log, np.log(np.maximum(p, 1e-300)), p)

        def to_p(x):
            return np.clip(np.where(log, np.exp(x), x), lo, hi)

        def f(x):
            r = evaluate(to_p(x))
            if r is None or not r[4]:
                return 0.0
            return -r[0]

        x0 = to_x(np.array([ranked()[0].params[n] for n in names]))
        simplex = [x0] + [x0 + np.eye(len(names))[i] * (0.1 if log[i] else 0.1 * max(abs(x0[i]), 1e-3))
                          for i in range(len(names))]
        minimize(f, x0, method="Nelder-Mead",
                 options={"maxfev": refine, "initial_simplex": np.array(simplex), "xatol": 1e-4,
                          "fatol": 1e-3})
    for c in ranked()[:60]:
        la = analyze_tracking(G, make(c.params), spec)
        if la.meets:
            return c.params, la, tuple(cands)
    raise SynthesisError("the best screened candidates miss the spec when re-measured with refined "
                         "crossings (analyze_tracking)")


def _min_damping(a: np.ndarray, dt: float) -> float:
    ev = np.linalg.eigvals(a)
    if dt:
        ev = np.log(ev[np.abs(ev) > 0].astype(complex)) / dt
    cx = ev[np.abs(ev.imag) > 1e-9 * np.maximum(np.abs(ev), 1.0)]
    if cx.size == 0:
        return 1.0
    return float(np.min(-cx.real / np.abs(cx)))


def _dc_gain(g) -> float:
    return _dc(*_ss.abcd(g), 0.0)


def _positive_plant(G):
    """The SISO plant ``G`` and its DC gain, which the designs need positive."""
    g = _siso(G)
    g0 = _dc_gain(g)
    if not g0 > 0:
        raise ParameterError(f"G: expected a positive DC gain, got {g0:g}")
    return g, g0


def _inner_damping(inner, spec) -> float:
    """Least damping ratio of the inner (damping) loop, sampled at ``spec``'s rate if digital."""
    if spec.sample_time:
        inner = discretize(inner, 1.0 / spec.sample_time, "zoh")
    return _min_damping(np.asarray(inner.A, float), _ss.timebase(inner))


def pi_design(G, spec: LoopSpec = LoopSpec(), *, crossover_grid=None, ratio_grid=None,
              refine: int = 60) -> DampingDesign:
    """PI C(s) = k_p + k_i/s on e of the widest measured bandwidth meeting ``spec``.

    Search: k_i = ω_i / G(0) over ``crossover_grid`` (ω_i, rad/s: the crossover of the pure
    integral loop), k_p = ρ k_i over ``ratio_grid`` (ρ, s), then Nelder-Mead on log(k_p), log(k_i).

    Parameters
    ----------
    G : LTI
        SISO continuous plant with G(0) > 0.
    spec : LoopSpec
    crossover_grid : array, optional
        ω_i values, rad/s (default 40 points over 1 … 1e5).
    ratio_grid : array, optional
        ρ = k_p/k_i, s (default 0 and 1e-6 … 1e-2).
    refine : int
        Evaluations of the local refinement.

    Returns
    -------
    DampingDesign
    """
    g, g0 = _positive_plant(G)
    wi = np.logspace(0, 5, 40) if crossover_grid is None else np.asarray(crossover_grid, float)
    rho = np.concatenate([[0.0], np.logspace(-6, -2, 9)]) if ratio_grid is None else np.asarray(ratio_grid, float)
    s = control.tf("s")

    def make(p):
        return control.ss(p["kp"] + p["ki"] / s)

    grid = [(r * w / g0, w / g0) for w in wi for r in rho]
    params, la, cands = _search(g, make, ("kp", "ki"), grid, (False, True), spec, refine,
                                (0.0, wi.min() / g0 * 1e-3), (rho.max() * wi.max() / g0 * 10, wi.max() / g0 * 10))
    return DampingDesign("pi", params, la, _min_damping(np.asarray(la.T.A, float), _ss.timebase(la.T)),
                         cands, spec)


def _resonance(g) -> float:
    ev = np.linalg.eigvals(_ss.abcd(g)[0])
    cx = ev[ev.imag > 0]
    if cx.size == 0:
        raise ParameterError("G: no resonance (no complex pole pair) to damp")
    z = -cx.real / np.abs(cx)
    return float(np.abs(cx[int(np.argmin(z))]))


def irc_damping_loop(G, feedthrough: float, gain: float) -> control.StateSpace:
    """The damped plant r_d → y of IRC alone (tracking loop open), continuous time.

    u = −k x, ẋ = r_d − (y − d u) (:func:`~piezokit.design.structured.irc_controller` with
    k_t = k_pt = 0 and r_d the input).

    Parameters
    ----------
    G : LTI
        SISO plant.
    feedthrough, gain : float
        d and k.

    Returns
    -------
    control.StateSpace
    """
    g = _siso(G)
    d = V.positive("feedthrough", feedthrough)
    k = V.positive("gain", gain)
    a, b, c, dd = _ss.abcd(g)
    n = a.shape[0]
    # x' = r_d - C xg - Dg u + d u, u = -k x
    acl = np.block([[a, -k * b], [-c, np.array([[k * (dd[0, 0] - d)]])]])
    bcl = np.vstack([np.zeros((n, 1)), [[1.0]]])
    ccl = np.hstack([c, -k * dd])
    return _ss.make_ss(acl, bcl, ccl, np.zeros((1, 1)))


def irc_design(G, spec: LoopSpec = LoopSpec(), *, feedthrough_ratios=(1.1, 1.3, 1.6, 2.0, 3.0, 5.0),
               gain_grid=None, tracking_grid=None, proportional_grid=(0.0,),
               refine: int = 120) -> DampingDesign:
    """IRC + tracking integrator (or PI) of the widest measured bandwidth meeting ``spec``.

    Search over d = ρ_d G(0) (``feedthrough_ratios`` ρ_d > 1, so the damped plant has the
    DC gain G(0)/(G(0) − d) < 0 and the zeros of G − d lie below the resonance), k = κ ω_r /
    (d − G(0)) over ``gain_grid`` (κ: the damping-loop gain in units of the resonance ω_r),
    k_t = τ ω_r (d − G(0))/G(0) over ``tracking_grid`` (τ: the tracking crossover in units
    of ω_r) and the proportional tracking gain k_pt over ``proportional_grid`` (a PI tracking
    controller whose zero can cancel the low-frequency pole that IRC induces, Russell, Fleming
    & Aphale, IFAC 2014), then Nelder-Mead on log(d, k, k_t) and k_pt.

    Parameters
    ----------
    G : LTI
        SISO continuous plant with G(0) > 0 and a resonance.
    spec : LoopSpec
    feedthrough_ratios : sequence of float
        ρ_d values (> 1).
    gain_grid, tracking_grid : array, optional
        κ and τ values (default 12 points over 0.03 … 30 and 0.003 … 3).
    proportional_grid : sequence of float
        k_pt values (≥ 0; default 0 only: a pure tracking integrator, and k_pt stays 0).
    refine : int
        Evaluations of the local refinement.

    Returns
    -------
    DampingDesign
        ``params`` d, k, kt, kpt.
    """
    g, g0 = _positive_plant(G)
    ratios = np.asarray(feedthrough_ratios, float)
    if ratios.size == 0 or np.any(ratios <= 1.0):
        raise ParameterError(f"feedthrough_ratios: expected values > 1, got {tuple(ratios)}")
    wr = _resonance(g)
    kap = np.logspace(-1.5, 1.5, 12) if gain_grid is None else np.asarray(gain_grid, float)
    tau = np.logspace(-2.5, 0.5, 12) if tracking_grid is None else np.asarray(tracking_grid, float)

    kps = np.asarray(proportional_grid, float)
    if kps.size == 0 or np.any(kps < 0):
        raise ParameterError(f"proportional_grid: expected values >= 0, got {tuple(kps)}")
    with_p = bool(np.any(kps > 0))

    def make(p):
        return irc_controller(p["d"], p["k"], p["kt"], p.get("kpt", 0.0), -1.0)

    grid = [(r * g0, kk * wr / ((r - 1) * g0), t * wr * (r - 1)) + ((kp,) if with_p else ())
            for r in ratios for kk in kap for t in tau for kp in (kps if with_p else (0.0,))]
    lo = (1.0001 * g0, 1e-3 * wr / g0, 1e-6 * wr) + ((0.0,) if with_p else ())
    hi = (1e3 * g0, 1e6 * wr / g0, 1e3 * wr) + ((10.0,) if with_p else ())
    names = ("d", "k", "kt") + (("kpt",) if with_p else ())
    params, la, cands = _search(g, make, names, grid, (True, True, True, False)[:len(names)], spec,
                                refine, lo, hi)
    params = dict(params)
    params.setdefault("kpt", 0.0)
    inner = irc_damping_loop(g, params["d"], params["k"])
    zeta = _inner_damping(inner, spec)
    return DampingDesign("irc", params, la, zeta, cands, spec)


def ppf_design(G, spec: LoopSpec = LoopSpec(), *, damping_grid=(0.1, 0.2, 0.3, 0.5, 0.7),
               gain_grid=None, tracking_grid=None, refine: int = 120) -> DampingDesign:
    """PPF at the least damped resonance ω_r + tracking integrator, widest measured bandwidth
    meeting ``spec``.

    Search: ω_f = ω_r, ζ_f over ``damping_grid``, k = κ / G(0) over ``gain_grid`` (κ < 1
    keeps the damped DC gain G(0)/(1 − κ) finite and positive), k_t = τ ω_r / G(0) over
    ``tracking_grid``; then Nelder-Mead on (ω_f, ζ_f, k, k_t).

    Parameters
    ----------
    G : LTI
        SISO continuous plant with G(0) > 0 and a resonance.
    spec : LoopSpec
    damping_grid : sequence of float
        ζ_f values.
    gain_grid, tracking_grid : array, optional
        κ (default 0.05 … 0.95) and τ (default 0.003 … 1) values.
    refine : int
        Evaluations of the local refinement.

    Returns
    -------
    DampingDesign
        ``params`` k, wf, zf, kt.
    """
    g, g0 = _positive_plant(G)
    wr = _resonance(g)
    kap = np.linspace(0.05, 0.95, 10) if gain_grid is None else np.asarray(gain_grid, float)
    tau = np.logspace(-2.5, 0.0, 10) if tracking_grid is None else np.asarray(tracking_grid, float)

    def make(p):
        return ppf_controller(p["k"], p["wf"], p["zf"], p["kt"])

    grid = [(kk / g0, wr, z, t * wr / g0) for z in damping_grid for kk in kap for t in tau]
    lo = (1e-4 / g0, 0.2 * wr, 0.01, 1e-6 * wr / g0)
    hi = (0.999 / g0, 5.0 * wr, 3.0, 1e2 * wr / g0)
    params, la, cands = _search(g, make, ("k", "wf", "zf", "kt"), grid, (True, True, True, True), spec,
                                refine, lo, hi)
    a, b, c, d = _ss.abcd(g)
    pk = ppf_controller(params["k"], params["wf"], params["zf"], 0.0)
    pk = _ss.make_ss(*[np.asarray(m, float) for m in (pk.A[:2, :2], pk.B[:2, 1:], pk.C[:, :2], pk.D[:, 1:])])
    inner = control.feedback(g, pk, sign=1)
    zeta = _inner_damping(inner, spec)
    return DampingDesign("ppf", params, la, zeta, cands, spec)


# --------------------------------------------------------------------------------------------
# engine blocks


def add_tracking_controller(diagram, K, reference, measurement, actuator, name: str, *,
                            sample_time: float = 0.0):
    """Add a tracking controller u = K_e (r − y) + K_y y to a simulation diagram.

    Built from existing blocks: a ``Sum`` (e = r − y) and one ``LTI`` block for K (discretized
    by Tustin at ``sample_time`` when > 0, so it runs as a sampled system holding its output).

    Parameters
    ----------
    diagram : piezokit.sim.Diagram, or a bench's LoopWiring
        Anything with ``add`` and ``connect``.
    K : control.StateSpace
        Continuous controller e → u or [e, y] → u.
    reference, measurement : OutputPort
        r and y (scalar ports or elements).
    actuator : InputPort
        Where u goes.
    name : str
        Prefix of the block names (``{name}_e``, ``{name}_K``).
    sample_time : float
        Board period, s (0 keeps K continuous).

    Returns
    -------
    piezokit.sim.LTI
        The controller block (its output is u).
    """
    from piezokit import sim

    K = control.ss(K) if isinstance(K, control.TransferFunction) else K
    if not isinstance(K, control.StateSpace) or _ss.timebase(K) or K.noutputs != 1 or K.ninputs not in (1, 2):
        raise ParameterError("K: expected a continuous StateSpace e → u or [e, y] → u")
    h = V.nonnegative("sample_time", sample_time)
    kk = discretize(K, 1.0 / h, "tustin") if h else K
    err = diagram.add(sim.Sum("+-", f"{name}_e"))
    blk = diagram.add(sim.LTI(kk, f"{name}_K"))
    diagram.connect(reference, err.inputs[0])
    diagram.connect(measurement, err.inputs[1])
    if K.ninputs == 1:
        diagram.connect(err.output, blk.input)
    else:
        diagram.connect(err.output, blk.input[0])
        diagram.connect(measurement, blk.input[1])
    diagram.connect(blk.output, actuator)
    return blk
