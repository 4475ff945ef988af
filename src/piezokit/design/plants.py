"""Generalized plants for H∞ design: mixed sensitivity, block interconnections, seed problems.

Every builder returns an :class:`HinfProblem` — the generalized plant P (python-control
StateSpace with named signals, exogenous inputs first and controls last, performance outputs
first and measurements last) together with ``nmeas`` and ``ncon`` — ready for
:func:`piezokit.design.hinf.hinf_synthesis`.

Seed problems
-------------
* :func:`stm_siso_problem` / :func:`stm_mimo_problem`: the STM of seed 000 (Ahmad et al. 2021),
  Table 1 plant, weights eq 18–23, generalized plant eq 24.
* :func:`cantilever_problem`: the 2-DOF piezocantilever of seed 001 (Rakotondrabe et al. 2011),
  D_YY / D_ZZ of eq 16, α and W_e of eq 15, W1 / W2 of eq 23–24, scheme of eq 20.
* :func:`stick_slip_problem`: the four-weight problem of seed 002 eq 1 (Oubellil et al. 2019).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from piezokit import _validate as V
from piezokit.design import weights as W
from piezokit.dynamics import lti
from piezokit.errors import ParameterError


@dataclass(frozen=True)
class HinfProblem:
    """A generalized plant ready for synthesis.

    Attributes
    ----------
    P : control.StateSpace
        Inputs ``[w…, u…]``, outputs ``[z…, y…]`` (named).
    nmeas, ncon : int
        Number of measurements y and controls u.
    description : str
        Which paper / equation / reading it encodes.
    weights : dict
        The weights used, by name (python-control systems), for reports.
    plant : control.StateSpace or None
        The physical plant (controls to measured outputs) for loop analysis.
    """

    P: control.StateSpace
    nmeas: int
    ncon: int
    description: str
    weights: dict = field(default_factory=dict)
    plant: control.StateSpace | None = None


def _as_ss(sys, name: str) -> control.StateSpace:
    if isinstance(sys, (int, float, np.floating, np.integer)) and not isinstance(sys, bool):
        return control.ss([], [], [], [[float(sys)]])
    if isinstance(sys, control.TransferFunction):
        return control.ss(sys)
    if isinstance(sys, control.StateSpace):
        return sys
    raise ParameterError(f"{name}: expected a number, StateSpace or TransferFunction, "
                         f"got {type(sys).__name__}")


def _is_zero(sys) -> bool:
    """True when every Markov parameter D, CB, CAB, ... (up to A^(n-1)) is zero."""
    a, b, c, d = (np.asarray(x, dtype=float) for x in (sys.A, sys.B, sys.C, sys.D))
    if np.any(d != 0):
        return False
    n = a.shape[0] if a.size else 0
    scale_a = max(np.linalg.norm(a, 2), 1e-300) if n else 1.0
    v = b.reshape(n, -1) if n else np.zeros((0, d.shape[1]))
    cb = c.reshape(-1, n) if n else np.zeros((d.shape[0], 0))
    ref = max(np.linalg.norm(cb, 2) * np.linalg.norm(v, 2), 1e-300)
    for k in range(n):
        if np.linalg.norm(cb @ v, 2) > 1e-12 * ref * scale_a ** k:
            return False
        v = a @ v
    return True


def _plain(sys, inputs, outputs) -> control.StateSpace:
    """Strip an interconnection down to a plain StateSpace with signal names."""
    return control.ss(np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C), np.asarray(sys.D),
                      sys.dt, inputs=list(inputs), outputs=list(outputs))


def interconnect_plant(systems, exogenous: list[str], controls: list[str],
                       performance: list[str], measurements: list[str], *,
                       connections=None) -> HinfProblem:
    """Generalized plant from named blocks (a thin, checked wrapper of control.interconnect).

    Parameters
    ----------
    systems : list of control.StateSpace
        Blocks with named inputs/outputs; signals with equal names are connected. Use
        :func:`control.summing_junction` for sums (``inputs=["r", "-y"]``).
    exogenous, controls : list of str
        External input signal names w and control names u, in the order P should take them.
    performance, measurements : list of str
        Output signal names z and y.
    connections : list, optional
        Explicit connections passed to :func:`control.interconnect`.

    Returns
    -------
    HinfProblem
    """
    for label, lst in (("exogenous", exogenous), ("controls", controls),
                       ("performance", performance), ("measurements", measurements)):
        if not lst:
            raise ParameterError(f"{label}: expected at least one signal name")
    inputs = list(exogenous) + list(controls)
    outputs = list(performance) + list(measurements)
    kw = {} if connections is None else {"connections": connections}
    try:
        ic = control.interconnect(list(systems), inplist=inputs, outlist=outputs,
                                  inputs=inputs, outputs=outputs, check_unused=False, **kw)
    except (ValueError, TypeError) as exc:
        raise ParameterError(f"systems: cannot interconnect ({exc})") from None
    return HinfProblem(_plain(ic, inputs, outputs), len(measurements), len(controls),
                       "interconnection")


def mixed_sensitivity(G, w1=None, w2=None, w3=None) -> HinfProblem:
    """S / KS / T mixed-sensitivity plant.

    With e = w − G u (measurement y = e, controller u = K e):

    .. math:: z = \\begin{bmatrix} W_1 S \\\\ W_2 K S \\\\ W_3 T \\end{bmatrix} w

    Parameters
    ----------
    G : control.StateSpace or TransferFunction
        Plant, p outputs and m inputs.
    w1, w2, w3 : LTI, number or None
        Weights on S (p×p), KS (m×m) and T (p×p); a SISO weight is repeated on the diagonal.
        At least one must be given. Without w2, D12 is usually zero (strictly proper G) and
        synthesis needs ``regularize``.

    Returns
    -------
    HinfProblem
        Inputs ``[w…, u…]``, outputs ``[z1…, z2…, z3…, e…]``.
    """
    g = _as_ss(G, "G")
    p, m = g.noutputs, g.ninputs
    if _is_zero(g):
        raise ParameterError("G: the plant is zero (its transfer matrix is 0 at every "
                             "frequency); there is nothing to control")
    if w1 is None and w2 is None and w3 is None:
        raise ParameterError("w1, w2, w3: give at least one weight")

    def diag(w, k, label):
        if w is None:
            return None
        w = _as_ss(w, label)
        if w.ninputs == 1 and w.noutputs == 1 and k > 1:
            w = control.append(*([w] * k))
        if w.ninputs != k or w.noutputs != k:
            raise ParameterError(f"{label}: expected a {k}x{k} (or SISO) weight, got "
                                 f"{w.noutputs}x{w.ninputs}")
        return w

    w1s, w2s, w3s = diag(w1, p, "w1"), diag(w2, m, "w2"), diag(w3, p, "w3")
    ws = [f"w[{i}]" for i in range(p)]
    us = [f"u[{i}]" for i in range(m)]
    es = [f"e[{i}]" for i in range(p)]
    ys = [f"yg[{i}]" for i in range(p)]
    blocks = [control.ss(g.A, g.B, g.C, g.D, inputs=us, outputs=ys, name="G")]
    blocks += [control.summing_junction(inputs=[ws[i], "-" + ys[i]], output=es[i], name=f"sum{i}")
               for i in range(p)]
    perf = []
    for w, ins, tag, k in ((w1s, es, "z1", p), (w2s, us, "z2", m), (w3s, ys, "z3", p)):
        if w is None:
            continue
        outs = [f"{tag}[{i}]" for i in range(k)]
        blocks.append(control.ss(w.A, w.B, w.C, w.D, inputs=ins, outputs=outs, name=tag))
        perf += outs
    prob = interconnect_plant(blocks, ws, us, perf, es)
    return HinfProblem(prob.P, p, m, "mixed sensitivity S/KS/T",
                       {k: v for k, v in (("w1", w1s), ("w2", w2s), ("w3", w3s)) if v is not None},
                       g)


# --------------------------------------------------------------------------------------------
# seed 000: STM


@dataclass(frozen=True)
class StmParams:
    """Table 1 of seed 000 (values as printed; frequencies in the unit given by the caller).

    Attributes
    ----------
    amp_gain, amp_bw : float
        Voltage amplifiers: gain 15 (V/V), bandwidth 4 (kHz) on x, y, z.
    xy_gain, xy_bw, xy_zeta : float
        x/y piezo: 235 (nm/V), 630 (Hz), ζ 0.7.
    z_gain, z_bw, z_zeta : float
        z piezo: 1.2 (nm/V), 120 (kHz), ζ 0.7.
    sensor_gain, sensor_bw : float
        Capacitive sensors: 200 (V/mm), 8.5 (kHz).
    current_gain, current_bw : float
        Current sensor: 1e9 (V/A), 13 (kHz).
    k_tunnel : float
        Tunneling constant k: 1.65 (1/Å).
    i_p : float
        Operating current: 0.5 (nA).
    cc_gain, cc_bw : float
        Cross-coupling: 3 % (0.03), 10 (Hz).
    """

    amp_gain: float = 15.0
    amp_bw: float = 4e3
    xy_gain: float = 235.0
    xy_bw: float = 630.0
    xy_zeta: float = 0.7
    z_gain: float = 1.2
    z_bw: float = 120e3
    z_zeta: float = 0.7
    sensor_gain: float = 200.0
    sensor_bw: float = 8.5e3
    current_gain: float = 1e9
    current_bw: float = 13e3
    k_tunnel: float = 1.65
    i_p: float = 0.5
    cc_gain: float = 0.03
    cc_bw: float = 10.0

    def __post_init__(self) -> None:
        for f in ("amp_gain", "amp_bw", "xy_gain", "xy_bw", "z_gain", "z_bw", "sensor_gain",
                  "sensor_bw", "current_gain", "current_bw", "k_tunnel", "i_p", "cc_bw"):
            V.positive(f, getattr(self, f))
        V.nonnegative("xy_zeta", self.xy_zeta)
        V.nonnegative("z_zeta", self.z_zeta)
        V.nonnegative("cc_gain", self.cc_gain)


@dataclass(frozen=True)
class StmWeights:
    """Weight parameters of seed 000 eq 18–23 (dB and kHz/Hz as printed).

    Attributes
    ----------
    e_eps_db, e_n_db : float
        ε = −75 dB, N = 6 dB of the error weights W_xe, W_ye, W_ze.
    e_bw_xy, e_bw_z : float
        ω_xe = ω_ye = 1000 and ω_ze = 3800 (Hz in the "Hz" reading).
    t_n_db, t_eps_db : float
        N = 3.5 dB, ε = −45 dB of the output weights W_xt, W_yt, W_zt.
    t_bw_xy, t_bw_z : float
        ω_xt = ω_yt = 2000, ω_zt = 4000.
    """

    e_eps_db: float = -75.0
    e_n_db: float = 6.0
    e_bw_xy: float = 1000.0
    e_bw_z: float = 3800.0
    t_n_db: float = 3.5
    t_eps_db: float = -45.0
    t_bw_xy: float = 2000.0
    t_bw_z: float = 4000.0


_LENGTH = {"nm": 1.0, "m": 1e-9}


_CURRENT = {"A": 1e-9, "nA": 1.0}


def _stm_blocks(params: StmParams, frequency_unit: str, length_unit: str, coupling: str,
                current_unit: str = "A"):
    """Named blocks of seed 000 §II (eq 1–15, hysteresis compensated: v_p = v)."""
    if length_unit not in _LENGTH:
        raise ParameterError(f"length_unit: expected 'nm' or 'm', got {length_unit!r}")
    if coupling not in ("high_pass", "eq5"):
        raise ParameterError(f"coupling: expected 'high_pass' or 'eq5', got {coupling!r}")
    if current_unit not in _CURRENT:
        raise ParameterError(f"current_unit: expected 'A' or 'nA', got {current_unit!r}")
    f = (lambda x: W.to_rad_s(x, frequency_unit))
    A = _CURRENT[current_unit]  # amperes per nA if SI, 1 if nA
    L = _LENGTH[length_unit]  # metres per nm if SI, 1 if nm
    p = params
    blk = {}
    for ax in ("x", "y"):
        blk[f"D{ax}v"] = lti.first_order_lag(p.amp_gain, f(p.amp_bw), name=f"D{ax}v",
                                             input=f"u_{ax}", output=f"v_{ax}p")
        blk[f"D{ax}p"] = lti.second_order(p.xy_gain * L, f(p.xy_bw), p.xy_zeta, name=f"D{ax}p",
                                          input=f"v_{ax}p", output=f"z_{ax}p")
        # 200 V/mm = 2e-4 V/nm = 2e5 V/m
        blk[f"D{ax}c"] = lti.first_order_lag(p.sensor_gain * 1e-6 / L, f(p.sensor_bw),
                                             name=f"D{ax}c", input=f"z_{ax}s", output=f"v_{ax}")
    blk["Dzv"] = lti.first_order_lag(p.amp_gain, f(p.amp_bw), name="Dzv", input="u_z",
                                     output="v_zp")
    blk["Dzp"] = lti.second_order(p.z_gain * L, f(p.z_bw), p.z_zeta, name="Dzp", input="v_zp",
                                  output="z_zp")
    # i_t = -k i_p d; k = 1.65 /Å = 16.5 /nm; i_p = 0.5 nA
    k_ip = p.k_tunnel * 10.0 * p.i_p * A / L
    blk["Dzt"] = lti.static_gain(-k_ip, name="Dzt", input="d", output="i_t")
    # current sensor 1e9 V/A = 1 V/nA
    blk["Dzc"] = lti.first_order_lag(p.current_gain * 1e-9 / A, f(p.current_bw), name="Dzc",
                                     input="i_t", output="v_zc")
    cc = lti.high_pass if coupling == "high_pass" else lti.coupling_eq5
    wcc = f(p.cc_bw)
    blk["Cxy"] = cc(p.cc_gain, wcc, name="Cxy", input="z_yp", output="z_xy")
    blk["Cyx"] = cc(p.cc_gain, wcc, name="Cyx", input="z_xp", output="z_yx")
    blk["Czx"] = cc(p.cc_gain, wcc, name="Czx", input="z_xp", output="z_zx")
    blk["Czy"] = cc(p.cc_gain, wcc, name="Czy", input="z_yp", output="z_zy")
    return blk


def _stm_weights(w: StmWeights, frequency_unit: str, db: str):
    kw = {"frequency_unit": frequency_unit, "db": db}
    ws = {}
    for ax, be, bt in (("x", w.e_bw_xy, w.t_bw_xy), ("y", w.e_bw_xy, w.t_bw_xy),
                       ("z", w.e_bw_z, w.t_bw_z)):
        ws[f"W{ax}e"] = W.error_weight(w.e_eps_db, be, w.e_n_db, name=f"W{ax}e", **kw)
        ws[f"W{ax}t"] = W.output_weight(w.t_n_db, bt, w.t_eps_db, name=f"W{ax}t", **kw)
    return ws


def _rename(sys, name, inputs, outputs):
    return control.ss(sys.A, sys.B, sys.C, sys.D, name=name, inputs=inputs, outputs=outputs)


def stm_siso_problem(axis: str, *, frequency_unit: str = "Hz", db: str = "amplitude",
                     length_unit: str = "nm", current_unit: str = "A",
                     params: StmParams | None = None,
                     weights: StmWeights | None = None) -> HinfProblem:
    """Per-axis H∞ problem of seed 000 §V ("SISO H∞ … same performance weighting functions").

    x (and y, identical): inputs ``[v_xr, u_x]``, outputs ``[y_x1, y_x2, v_xe]`` with
    v_xe = v_xr − v_x, y_x1 = W_xe v_xe, y_x2 = W_xt v_x and v_x = D_xc D_xp D_xv u_x
    (6 states: amplifier 1, piezo 2, sensor 1, weights 2 — the paper's 6th-order controller).

    z: inputs ``[v_zr, z_S, n, u_z]``, outputs ``[y_z1, y_z2, v_ze]`` with
    i_t = −k i_p (z_S − z_zp) (eq 11, 13, couplings absent), v_z = D_zc i_t + n,
    v_ze = v_zr − v_z, y_z1 = W_ze v_ze, y_z2 = W_zt i_t (eq 23 weights the current).

    Readings (see docs/design.md): hysteresis is compensated (eq 16: v_p = v); lengths in nm
    (``length_unit="m"`` realizes x/y in metres — the same problem, scaled differently; on z
    it scales the z_S channel by 1e9) and the tunneling current i_t in A as Table 1 gives
    G_zc = 1e9 V/A (``current_unit="nA"`` makes the z_S → W_zt i_t feedthrough
    |W_zt(∞)|·k·i_p = 177.8·8.25 ≈ 1467 a lower bound of γ); Table 1 frequencies in
    ``frequency_unit``; dB per ``db``. D12 = 0 (no control weight), so synthesis needs
    ``regularize``.

    Parameters
    ----------
    axis : {"x", "y", "z"}
    frequency_unit : {"Hz", "rad/s"}
        Unit of the Table 1 and weight frequencies.
    db : {"amplitude", "power"}
        Reading of the weights' dB values.
    length_unit : {"nm", "m"}
        Unit of displacements (z_S, piezo outputs).
    current_unit : {"A", "nA"}
        Unit of the tunneling current i_t.
    params : StmParams, optional
    weights : StmWeights, optional

    Returns
    -------
    HinfProblem
    """
    if axis not in ("x", "y", "z"):
        raise ParameterError(f"axis: expected 'x', 'y' or 'z', got {axis!r}")
    params = params or StmParams()
    wp = weights or StmWeights()
    blk = _stm_blocks(params, frequency_unit, length_unit, "high_pass", current_unit)
    ws = _stm_weights(wp, frequency_unit, db)
    if axis in ("x", "y"):
        a = axis
        blocks = [blk[f"D{a}v"], blk[f"D{a}p"],
                  _rename(blk[f"D{a}c"], f"D{a}c", [f"z_{a}p"], [f"v_{a}"]),
                  control.summing_junction([f"v_{a}r", f"-v_{a}"], f"v_{a}e"),
                  _rename(ws[f"W{a}e"], f"W{a}e", [f"v_{a}e"], [f"y_{a}1"]),
                  _rename(ws[f"W{a}t"], f"W{a}t", [f"v_{a}"], [f"y_{a}2"])]
        prob = interconnect_plant(blocks, [f"v_{a}r"], [f"u_{a}"], [f"y_{a}1", f"y_{a}2"],
                                  [f"v_{a}e"])
        plant = control.series(blk[f"D{a}v"], blk[f"D{a}p"], blk[f"D{a}c"])
    else:
        blocks = [blk["Dzv"], blk["Dzp"],
                  control.summing_junction(["z_S", "-z_zp"], "d"),
                  blk["Dzt"], blk["Dzc"],
                  control.summing_junction(["v_zc", "n"], "v_z"),
                  control.summing_junction(["v_zr", "-v_z"], "v_ze"),
                  _rename(ws["Wze"], "Wze", ["v_ze"], ["y_z1"]),
                  _rename(ws["Wzt"], "Wzt", ["i_t"], ["y_z2"])]
        prob = interconnect_plant(blocks, ["v_zr", "z_S", "n"], ["u_z"], ["y_z1", "y_z2"],
                                  ["v_ze"])
        plant = control.series(blk["Dzv"], blk["Dzp"], -1 * blk["Dzt"], blk["Dzc"])
    desc = (f"seed 000 SISO {axis} axis (frequency_unit={frequency_unit}, db={db}, "
            f"length_unit={length_unit})")
    return HinfProblem(prob.P, 1, 1, desc,
                       {k: v for k, v in ws.items() if k[1] == axis}, plant)


def stm_mimo_problem(*, frequency_unit: str = "Hz", db: str = "amplitude",
                     length_unit: str = "nm", current_unit: str = "A",
                     coupling: str = "high_pass",
                     params: StmParams | None = None,
                     weights: StmWeights | None = None) -> HinfProblem:
    """MIMO generalized plant of seed 000 eq 24 (22 states).

    Inputs ``[v_xr, v_yr, v_zr, z_S, n, u_x, u_y, u_z]``; outputs
    ``[y_x1, y_x2, y_y1, y_y2, y_z1, y_z2, v_xe, v_ye, v_ze]``, with the cross-couplings of
    eq 5–8: z_xy = C_xy z_yp, z_yx = C_yx z_xp, z_zx = C_zx z_xp, z_zy = C_zy z_yp; sensed
    v_x = D_xc (z_xp + z_xy), v_y = D_yc (z_yp + z_yx); d = z_S + z_zx + z_zy − z_zp (eq 11);
    i_t = −k i_p d; v_z = D_zc i_t + n.

    ``coupling="high_pass"`` uses G s/(s + ω) (the text's "high-pass filter"),
    ``"eq5"`` the literal printed G (s + 2ω)/(s + ω). Other readings as in
    :func:`stm_siso_problem`.

    Returns
    -------
    HinfProblem
        nmeas = ncon = 3.
    """
    params = params or StmParams()
    wp = weights or StmWeights()
    blk = _stm_blocks(params, frequency_unit, length_unit, coupling, current_unit)
    ws = _stm_weights(wp, frequency_unit, db)
    blocks = [blk[k] for k in ("Dxv", "Dxp", "Dyv", "Dyp", "Dzv", "Dzp", "Dzt", "Dzc",
                               "Cxy", "Cyx", "Czx", "Czy")]
    blocks += [blk["Dxc"], blk["Dyc"],
               control.summing_junction(["z_xp", "z_xy"], "z_xs"),
               control.summing_junction(["z_yp", "z_yx"], "z_ys"),
               control.summing_junction(["z_S", "z_zx", "z_zy", "-z_zp"], "d"),
               control.summing_junction(["v_zc", "n"], "v_z")]
    for a in "xyz":
        blocks.append(control.summing_junction([f"v_{a}r", f"-v_{a}"], f"v_{a}e"))
        blocks.append(_rename(ws[f"W{a}e"], f"W{a}e", [f"v_{a}e"], [f"y_{a}1"]))
        tin = "i_t" if a == "z" else f"v_{a}"
        blocks.append(_rename(ws[f"W{a}t"], f"W{a}t", [tin], [f"y_{a}2"]))
    prob = interconnect_plant(blocks, ["v_xr", "v_yr", "v_zr", "z_S", "n"],
                              ["u_x", "u_y", "u_z"],
                              ["y_x1", "y_x2", "y_y1", "y_y2", "y_z1", "y_z2"],
                              ["v_xe", "v_ye", "v_ze"])
    desc = (f"seed 000 MIMO eq 24 (frequency_unit={frequency_unit}, db={db}, "
            f"length_unit={length_unit}, coupling={coupling})")
    return HinfProblem(prob.P, 3, 3, desc, ws)


# --------------------------------------------------------------------------------------------
# seed 001: piezocantilever


def cantilever_plant(axis: str) -> control.TransferFunction:
    """Nominal G = α·D(s) of seed 001 eq 15–16 (µm/µm after the feedforward stage).

    D_YY = −235 (s − 1.5e4)(s + 50.7) / ((s + 46.6)(s² + 3378 s + 4.5e6)), α_Y = 1.01;
    D_ZZ = 0.002 (s² + 1.43e4 s + 6.5e7)(s² − 5195 s + 6.9e7) /
    ((s + 2388)(s + 544)(s² + 49.6 s + 7.1e6)), α_Z = 0.99.
    """
    s = control.tf("s")
    if axis == "y":
        return 1.01 * (-235 * (s - 1.5e4) * (s + 50.7) / ((s + 46.6) * (s**2 + 3378 * s + 4.5e6)))
    if axis == "z":
        return 0.99 * (0.002 * (s**2 + 1.43e4 * s + 6.5e7) * (s**2 - 5195 * s + 6.9e7)
                       / ((s + 2388) * (s + 544) * (s**2 + 49.6 * s + 7.1e6)))
    raise ParameterError(f"axis: expected 'y' or 'z', got {axis!r}")


def cantilever_weights(axis: str) -> dict:
    """W1, W2 (eq 23 for y, eq 24 for z) and the static W_e (eq 15: 0.2 for y, 0.002 for z)."""
    s = control.tf("s")
    w1 = (s + 75) / (s + 0.75)
    if axis == "y":
        w2 = (s + 150) * (s + 0.75) / ((s + 75) * (s + 6))
        we = 0.2
    elif axis == "z":
        w2 = 1.25 * (s + 0.1765) * (s + 0.75) / ((s + 75) * (s + 0.005516))
        we = 0.002
    else:
        raise ParameterError(f"axis: expected 'y' or 'z', got {axis!r}")
    return {"W1": w1, "W2": w2, "We": we}


def cantilever_problem(axis: str, *, uncertainty_output: str = "measured") -> HinfProblem:
    """Per-axis problem of seed 001 §V (Fig. 23, eq 20–24).

    Inputs ``[delta_R, b, u]``, outputs ``[o1, o2, e]``, with y = G u + W2 b (disturbance
    shaped by W2), e = δ_R − y, o1 = W1 e and

    * ``uncertainty_output="measured"`` (default): o2 = W_e y — reproduces the printed
      entries W1 S, −W1 S W2 and W_e K S G (= W_e T) of eq 20 and the |S| < γ/|W_e W2| bound of
      eq 22 (the printed sign of −W_e S W2 differs; the sign of one entry is the only
      difference);
    * ``"plant"``: o2 = W_e G u — the textbook multiplicative-uncertainty output
      (W_e T, −W_e T W2).

    Orders: 3 (D_YY) or 4 (D_ZZ) + 1 (W1) + 2 (W2) = 6 / 7, the paper's K_Y / K_Z orders.
    D_YY is strictly proper, so D12 = 0 on y and synthesis needs ``regularize``.
    """
    if uncertainty_output not in ("measured", "plant"):
        raise ParameterError(f"uncertainty_output: expected 'measured' or 'plant', "
                             f"got {uncertainty_output!r}")
    g = control.ss(cantilever_plant(axis))
    ws = cantilever_weights(axis)
    G = control.ss(g.A, g.B, g.C, g.D, inputs=["u"], outputs=["yg"], name="G")
    W1 = _rename(control.ss(ws["W1"]), "W1", ["e"], ["o1"])
    W2 = _rename(control.ss(ws["W2"]), "W2", ["b"], ["bw"])
    src = "y" if uncertainty_output == "measured" else "yg"
    We = lti.static_gain(ws["We"], name="We", input=src, output="o2")
    blocks = [G, W1, W2, We, control.summing_junction(["yg", "bw"], "y"),
              control.summing_junction(["delta_R", "-y"], "e")]
    prob = interconnect_plant(blocks, ["delta_R", "b"], ["u"], ["o1", "o2"], ["e"])
    return HinfProblem(prob.P, 1, 1,
                       f"seed 001 axis {axis} (uncertainty_output={uncertainty_output})",
                       ws, g)


# --------------------------------------------------------------------------------------------
# seed 002: stick-slip


def stick_slip_problem(G, w1, w2, wd, wt) -> HinfProblem:
    """Four-weight problem of seed 002 eq 1 (Oubellil et al. 2019, Fig. 10).

    Inputs ``[x_r, d, n, v]``, outputs ``[e1, e2, e3, eps]`` with x_s = G (v + W_d d),
    ε = x_r − x_s − n (the controller input), e1 = W1 ε, e2 = W2 v, e3 = W_t x_s, giving

    .. math:: F_l = \\begin{bmatrix} W_1 S & -W_1 S G W_d & -W_1 S \\\\
              W_2 K S & -W_2 T W_d & -W_2 K S \\\\ W_t T & W_t S G W_d & -W_t T\\end{bmatrix}

    exactly the matrix printed as eq 1.

    Parameters
    ----------
    G : LTI
        Nominal SISO plant G_n (µm/V).
    w1, w2, wd, wt : LTI or number
        Tracking, control, input-disturbance and noise/robustness weights.
    """
    g = _as_ss(G, "G")
    if g.ninputs != 1 or g.noutputs != 1:
        raise ParameterError(f"G: expected a SISO plant, got {g.noutputs}x{g.ninputs}")
    blocks = [_rename(g, "G", ["vd"], ["x_s"])]
    for w, name, i, o in ((w1, "W1", "eps", "e1"), (w2, "W2", "v", "e2"),
                          (wd, "Wd", "d", "dw"), (wt, "Wt", "x_s", "e3")):
        ws = _as_ss(w, name)
        if ws.ninputs != 1 or ws.noutputs != 1:
            raise ParameterError(f"{name}: expected a SISO weight")
        blocks.append(_rename(ws, name, [i], [o]))
    blocks += [control.summing_junction(["v", "dw"], "vd"),
               control.summing_junction(["x_r", "-x_s", "-n"], "eps")]
    prob = interconnect_plant(blocks, ["x_r", "d", "n"], ["v"], ["e1", "e2", "e3"], ["eps"])
    return HinfProblem(prob.P, 1, 1, "seed 002 eq 1",
                       {"W1": w1, "W2": w2, "Wd": wd, "Wt": wt}, g)


def stick_slip_x_model(*, gain: float = 0.0253, zeta: float = 0.02,
                       resonances_hz: tuple[float, ...] = (2061.0, 3652.0, 6761.0)) -> control.StateSpace:
    """Presliding dynamics of the X stick-slip axis (seed 002 §3.1.1): resonances 2061, 3652,
    6761 Hz with static gain a0x = 0.0253 µm/V.

    The paper gives only the resonance frequencies (the ARMAX model is not printed); the
    model is a product of unit-DC-gain second-order modes with damping ``zeta`` (assumed),
    scaled to ``gain``.
    """
    V.positive("gain", gain)
    V.positive("zeta", zeta)
    sys = control.ss([], [], [], [[gain]])
    for f in resonances_hz:
        sys = control.series(sys, lti.second_order(1.0, 2 * math.pi * V.positive("resonance", f), zeta))
    return control.ss(sys.A, sys.B, sys.C, sys.D)
