"""Measuring a tracking loop as it runs on the board: the weighted tracking problem and the
figures of a closed loop (split from :mod:`piezokit.design.damping`, whose designs are judged
with it).

A controller maps the measurements [e, y] (tracking error e = r − y, measured position y) to
the actuator command u; a PI reads e only. :func:`analyze_tracking` judges the loop it really
makes: with ``LoopSpec.sample_time > 0`` the plant is ZOH-sampled (the DAC) and the controller
discretized by Tustin. The figures are measured on that loop:

* the −3 dB bandwidth of T(jω) = y/r, the first frequency where |T| < 10^{−3/20} |T(0)|
  (located on a grid, refined by bisection);
* the 2 % settling time and overshoot of the unit step of T;
* gain and phase margins of the loop broken at the plant input, L = (K_e − K_y) G (both loops
  of a damping + tracking controller at once), which every design must meet (``LoopSpec``),
  together with a peak of |T| below ``max_peak_db`` and a command per unit reference |u/r|
  below ``max_effort_db`` relative to the static inverse 1/G(0).

:func:`tracking_problem` builds the weighted generalized plant of such a loop for
fixed-structure H∞ tuning (:mod:`piezokit.design.structured`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from piezokit import _validate as V
from piezokit.design import _ss
from piezokit.design.discretize import discretize
from piezokit.design.plants import HinfProblem, interconnect_plant
from piezokit.design.robust import Margins, loop_margins, step_metrics
from piezokit.errors import ParameterError

_DB3 = 10.0 ** (-3.0 / 20.0)


@dataclass(frozen=True)
class LoopSpec:
    """What every tracking loop must meet, and how it is evaluated.

    Attributes
    ----------
    gain_margin_db : float
        Minimum gain margin at the plant input, dB.
    phase_margin_deg : float
        Minimum phase margin at the plant input, degrees.
    max_peak_db : float
        Maximum of |T(jω)|/|T(0)|, dB (a resonant peak does not count as bandwidth).
    max_effort_db : float
        Maximum of |u/r (jω)| · |G(0)|, dB: the command per unit reference relative to the
        static inverse 1/G(0) (20 dB: at most 10 × the static command at any frequency), so
        bandwidth is not bought with unbounded voltage.
    sample_time : float
        Controller sample period, s (0: continuous loop). With h > 0 the plant is ZOH-sampled
        and the controller Tustin-discretized.
    step_duration : float
        Horizon of the step response, s.
    band : float
        Settling band, fraction of the final value (0.02: the 2 % settling time).
    """

    gain_margin_db: float = 6.0
    phase_margin_deg: float = 45.0
    max_peak_db: float = 1.0
    max_effort_db: float = 20.0
    sample_time: float = 0.0
    step_duration: float = 0.2
    band: float = 0.02

    def __post_init__(self) -> None:
        V.nonnegative("gain_margin_db", self.gain_margin_db)
        V.in_range("phase_margin_deg", self.phase_margin_deg, 0.0, 90.0)
        V.nonnegative("max_peak_db", self.max_peak_db)
        V.real("max_effort_db", self.max_effort_db)
        V.nonnegative("sample_time", self.sample_time)
        V.positive("step_duration", self.step_duration)
        V.in_range("band", self.band, 1e-6, 0.5)


@dataclass(frozen=True)
class LoopAnalysis:
    """A tracking loop as measured (:func:`analyze_tracking`).

    Attributes
    ----------
    controller : control.StateSpace
        The controller as designed ([e, y] → u, or e → u), continuous time.
    implemented : control.StateSpace
        The controller as run (Tustin-discretized when sampled; else ``controller``).
    T : control.StateSpace
        The closed loop r → y that was measured (discrete when sampled).
    stable : bool
        T internally stable (eigenvalues of its state matrix: plant and controller states).
    bandwidth_hz : float
        −3 dB bandwidth of T, Hz (NaN when unstable; inf when |T| never drops by 3 dB below
        the Nyquist frequency or 1e3 × the fastest plant pole).
    peak_db : float
        max |T(jω)| / |T(0)|, dB.
    settling_time : float
        2 % (``band``) settling time of the unit step, s (NaN when unstable; inf when not
        settled within ``step_duration``).
    overshoot : float
        Step overshoot, % of the final value.
    margins : Margins
        Margins of the loop broken at the plant input.
    meets : bool
        Stable, margins, peak and effort within the spec.
    effort_db : float
        max |u/r (jω)| · |G(0)|, dB.
    """

    controller: control.StateSpace
    implemented: control.StateSpace
    T: control.StateSpace
    stable: bool
    bandwidth_hz: float
    peak_db: float
    settling_time: float
    overshoot: float
    margins: Margins
    meets: bool
    effort_db: float

    def summary(self) -> dict:
        """JSON-ready figures."""
        return {"stable": self.stable, "effort_db": self.effort_db, "bandwidth_hz": self.bandwidth_hz, "peak_db": self.peak_db,
                "settling_time_s": self.settling_time, "overshoot_pct": self.overshoot,
                "gain_margin_db": self.margins.gain_margin_db,
                "phase_margin_deg": self.margins.phase_margin, "meets": self.meets}



def _siso(G, name: str = "G") -> control.StateSpace:
    if isinstance(G, control.TransferFunction):
        G = control.ss(G)
    if not isinstance(G, control.StateSpace):
        raise ParameterError(f"{name}: expected a python-control StateSpace or TransferFunction, "
                             f"got {type(G).__name__}")
    if G.ninputs != 1 or G.noutputs != 1:
        raise ParameterError(f"{name}: expected a SISO plant, got {G.noutputs}x{G.ninputs}")
    if _ss.timebase(G):
        raise ParameterError(f"{name}: expected a continuous-time plant")
    return G


def tracking_problem(G, w1, w2, w3=None, *, noise: float = 0.0, input_weight=None,
                     input_scale: float = 1.0) -> HinfProblem:
    """Weighted tracking problem whose controller reads [e, y] (damping + tracking structures).

    Inputs ``[r, (n), u]``; outputs ``[z1, z2, (z3), e, y_m]`` with y = G u, the measured
    position y_m = y + ν n (``noise`` ν > 0 adds the sensor-noise input n, which makes D21 of
    full row rank, as the full-order Riccati synthesis needs), e = r − y_m, z1 = W_1 e,
    z2 = W_2 u, z3 = W_3 y, so that for ν = 0

    .. math:: F_l(P, K) = \\begin{bmatrix} W_1 S_r \\\\ W_2 K S_r \\\\ W_3 T_r \\end{bmatrix}

    with S_r = 1 − T_r and T_r the closed loop r → y of the controller u = K_e e + K_y y.
    A one-degree-of-freedom controller (K_y = 0) gives the usual S / KS / T problem.

    Parameters
    ----------
    G : LTI
        SISO continuous plant (u → y).
    w1, w2 : LTI or number
        Weights on e and u.
    w3 : LTI or number, optional
        Weight on y.
    noise : float
        ν ≥ 0, sensor-noise gain (output units per unit of n).
    input_weight : LTI or number, optional
        W_i: adds an input disturbance d at the plant input (G sees u + σ d) and the output
        z_i = W_i u, so that the d → z_i entry is −σ W_i T_i with T_i the complementary
        sensitivity at the plant input. It bounds the loop broken at the actuator (both loops
        of a damping + tracking controller), which the r → z entries do not see.
    input_scale : float
        σ > 0 (e.g. 1/G(0) with W_i ∝ G(0), so that r → z_i and d → z_i have one scale).

    Returns
    -------
    HinfProblem
        nmeas = 2 (e, y_m), ncon = 1.
    """
    g = _siso(G)
    nu = V.nonnegative("noise", noise)
    sig = V.positive("input_scale", input_scale)
    blocks = [control.ss(g.A, g.B, g.C, g.D, inputs=["u_p"], outputs=["y"], name="G"),
              control.summing_junction(["u", "ds"] if input_weight is not None else ["u"], "u_p",
                                       name="sum_u"),
              control.ss([], [], [], [[sig]], inputs=["d"], outputs=["ds"], name="Sd"),
              control.summing_junction(["y", "nw"], "y_m", name="sum_y"),
              control.ss([], [], [], [[nu]], inputs=["n"], outputs=["nw"], name="N"),
              control.summing_junction(["r", "-y_m"], "e", name="sum_e")]
    perf = []
    for w, src, tag in ((w1, "e", "z1"), (w2, "u", "z2"), (w3, "y", "z3"), (input_weight, "u", "zi")):
        if w is None:
            continue
        ws = control.ss(w) if not isinstance(w, (int, float)) else control.ss([], [], [], [[float(w)]])
        if ws.ninputs != 1 or ws.noutputs != 1:
            raise ParameterError(f"w of {tag}: expected a SISO weight")
        blocks.append(control.ss(ws.A, ws.B, ws.C, ws.D, inputs=[src], outputs=[tag], name=f"W_{tag}"))
        perf.append(tag)
    if not perf or "z1" not in perf:
        raise ParameterError("w1: the tracking weight is required")
    exo = ["r"] + (["n"] if nu > 0 else []) + (["d"] if input_weight is not None else [])
    prob = interconnect_plant(blocks, exo, ["u"], perf, ["e", "y_m"])
    return HinfProblem(prob.P, 2, 1, "tracking problem, measurements [e, y_m]",
                       {k: v for k, v in (("w1", w1), ("w2", w2), ("w3", w3), ("wi", input_weight))
                        if v is not None}, g)


def _track_plant(g_abcd):
    """P: inputs [r, u], outputs [y, u, e, y] (perf y and u, measurements e, y)."""
    a, b, c, d = g_abcd
    n = a.shape[0]
    d0 = d[0, 0]
    return (a, np.hstack([np.zeros((n, 1)), b]), np.vstack([c, np.zeros((1, n)), -c, c]),
            np.array([[0.0, d0], [0.0, 1.0], [1.0, -d0], [0.0, d0]]))


def _rows(cl, i):
    a, b, c, d = cl
    return a, b, c[i:i + 1], d[i:i + 1]


def _two_inputs(k_abcd):
    ka, kb, kc, kd = k_abcd
    if kb.shape[1] == 2:
        return k_abcd
    if kb.shape[1] != 1 or kc.shape[0] != 1:
        raise ParameterError("K: expected a controller e → u or [e, y] → u")
    n = ka.shape[0]
    return ka, np.hstack([kb, np.zeros((n, 1))]), kc, np.hstack([kd, np.zeros((1, 1))])


def _freq_grid(a: np.ndarray, dt: float) -> np.ndarray:
    ev = np.linalg.eigvals(a) if a.size else np.array([-1.0])
    if dt:
        top = math.pi / dt * 0.999
    else:
        top = 1e3 * max(float(np.max(np.abs(ev))), 1.0)
    return np.logspace(0.0, math.log10(top), 1500)


def _bandwidth(a, b, c, d, dt) -> tuple[float, float]:
    w = _freq_grid(a, dt)
    h = np.abs(_ss.freqresp_abcd(a, b, c, d, w, dt)[:, 0, 0])
    dc = abs(_dc(a, b, c, d, dt))
    if dc < 1e-300:
        return math.nan, math.nan
    m = h / dc
    peak = 20.0 * math.log10(max(float(np.max(m)), 1e-300))
    below = np.nonzero(m < _DB3)[0]
    if below.size == 0:
        return math.inf, peak
    i = int(below[0])
    if i == 0:
        return w[0] / (2 * math.pi), peak
    lo, hi = w[i - 1], w[i]

    def mag(x):
        return abs(_ss.freqresp_abcd(a, b, c, d, np.array([x]), dt)[0, 0, 0]) / dc - _DB3

    for _ in range(50):
        mid = math.sqrt(lo * hi)
        if mag(mid) > 0:
            lo = mid
        else:
            hi = mid
    return math.sqrt(lo * hi) / (2 * math.pi), peak


def _effort(clu, g_abcd, dt) -> float:
    """max |u/r (jω)| · |G(0)| in dB, located on a grid and refined around its maximum."""
    a, b, c, d = _rows(clu, 1)
    w = _freq_grid(a, dt)
    m = np.abs(_ss.freqresp_abcd(a, b, c, d, w, dt)[:, 0, 0])
    i = int(np.argmax(m))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    ww = np.geomspace(lo, hi, 200)
    mm = np.abs(_ss.freqresp_abcd(a, b, c, d, ww, dt)[:, 0, 0])
    g0 = abs(_dc(*g_abcd, dt))
    return 20.0 * math.log10(max(float(max(np.max(mm), m[i])) * g0, 1e-300))


def _dc(a, b, c, d, dt):
    n = a.shape[0]
    if n == 0:
        return float(d[0, 0])
    m = (np.eye(n) - a) if dt else -a
    return float((c @ np.linalg.solve(m, b) + d)[0, 0])


def analyze_tracking(G, K, spec: LoopSpec = LoopSpec()) -> LoopAnalysis:
    """Close ``K`` around the plant ``G`` (u = K_e e + K_y y, e = r − y) and measure the loop.

    Parameters
    ----------
    G : LTI
        SISO continuous plant.
    K : control.StateSpace
        Controller e → u or [e, y] → u, continuous time.
    spec : LoopSpec
        Margins, peak and sample time (module docstring).

    Returns
    -------
    LoopAnalysis
    """
    g = _siso(G)
    if not isinstance(spec, LoopSpec):
        raise ParameterError(f"spec: expected a LoopSpec, got {type(spec).__name__}")
    K = control.ss(K) if isinstance(K, control.TransferFunction) else K
    if not isinstance(K, control.StateSpace) or _ss.timebase(K):
        raise ParameterError("K: expected a continuous-time python-control StateSpace")
    h = spec.sample_time
    if h:
        gi, ki = discretize(g, 1.0 / h, "zoh"), discretize(K, 1.0 / h, "tustin")
    else:
        gi, ki = g, K
    dt = _ss.timebase(gi)
    g_abcd = _ss.abcd(gi, "G")
    k_abcd = _two_inputs(_ss.abcd(ki, "K"))
    clu = _ss.lft_lower(_track_plant(g_abcd), k_abcd, 2, 1)
    cl = _rows(clu, 0)
    T = _ss.make_ss(*cl, dt)
    stable = _ss.is_stable(cl[0], dt)
    ka, kb, kc, kd = k_abcd
    k_in = _ss.make_ss(ka, kb[:, :1] - kb[:, 1:], kc, kd[:, :1] - kd[:, 1:], dt)
    margins = loop_margins(control.series(gi, k_in))
    if not stable:
        return LoopAnalysis(K, ki, T, False, math.nan, math.nan, math.nan, math.nan, margins, False,
                            math.nan)
    bw, peak = _bandwidth(*cl, dt)
    effort = _effort(clu, g_abcd, dt)
    sm = step_metrics(T, t_final=spec.step_duration, band=spec.band, n=20000)
    ts = sm.settling_time if sm.settling_time < 0.999 * spec.step_duration else math.inf
    meets = bool(margins.stable and margins.gain_margin_db >= spec.gain_margin_db
                 and margins.phase_margin >= spec.phase_margin_deg and peak <= spec.max_peak_db
                 and effort <= spec.max_effort_db and math.isfinite(bw))
    return LoopAnalysis(K, ki, T, True, float(bw), float(peak), float(ts), float(sm.overshoot),
                        margins, meets, float(effort))


# --------------------------------------------------------------------------------------------
# searches
