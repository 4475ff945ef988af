"""The full nonlinear 3-axis STM of seed 000 (Ahmad et al., IEEE Access 2021, eq 1–15).

Loop simulated by :mod:`piezokit.sim` (SI units: m, A, V, s)::

    v_r ─►(+)─► K ─► u_b ─► FF comp (eq 16/17) ─► u ─► amp (eq 1, 9) ─► Bouc-Wen (eq 2, x/y)
           ▲(−)                                                          │
           │           ┌──────────── couplings C_xy, C_yx, C_zx, C_zy (eq 5–8) ◄┤
           │           ▼                                                  ▼
        v_x, v_y ◄─ sensors (eq 4) ◄─ z_xp + z_xy            piezo (eq 3, 10) ─► z_xp, z_yp, z_zp
        v_z = x_18 + n ◄─ current sensor (eq 14) ◄─ i_t = i_0 e^{-k d} (eq 12) ◄─ d (eq 11)

* Table 1 frequencies are read as **Hz** (ω = 2π·value): "4 kHz", "630 Hz" are printed with
  those units, and the rad/s reading would put the x/y piezo resonance at 100 Hz, below the
  10 Hz raster's fifth harmonic; ``frequency_unit="rad/s"`` is kept for comparison.
* Cross-couplings (eq 5–8): the printed output equation ``z = G ω x + G u`` — which is also
  what the eq 15 rows x_5, x_10, x_18 expand, i.e. what the paper simulated — gives
  G (s + 2ω)/(s + ω), a lead-lag with DC gain 2 G_cc. ``coupling="eq5"`` (default) uses that
  printed form (:func:`piezokit.dynamics.coupling_eq5`); ``"high_pass"`` the text's "commonly
  used high-pass filter" G s/(s + ω) (:func:`piezokit.dynamics.high_pass`), kept as a variant;
  ``"none"`` removes them (case I).
* Eq 11 ``d = d_0 + z_S + z_zx + z_zy − z_zp``: a positive z piezo displacement moves the tip
  towards the sample (this is also the sign of the x_16 term of the eq 15 x_18 row, so eq 11
  and eq 15 agree); z_S is counted positive *away* from the tip, the paper's sign.
* Eq 12 exactly: i_t = i_0 e^{−k d} for 0 ≤ d ≤ 1 nm, 0 beyond (``Tunneling`` block); i_0 is
  not printed; we fix the operating gap d_p (0.5 nm, inside the 0.1–1 nm tunneling region
  of §I) and i_0 = i_p e^{k d_p}, so that i_t(d_p) = i_p = 0.5 nA. The exponential is
  shift-invariant: d_p changes nothing but the distance to the 1 nm cut-off.
* Eq 16–17 feedforward ``u = (x_h + u_b)/G_h``: x_h is the Bouc-Wen state of eq 2, driven by
  the piezo voltage, i.e. the amplifier *output* v = G_v u (eq 15 drives x_2 by ẋ_1). Taken
  literally (u, the amplifier *input*, on the left) the compensator cancels the hysteresis
  only for a unit-gain amplifier; with G_v = 15 it adds 14 x_h. The physically consistent
  reading (``compensator="amplifier"``, default) writes eq 16 at the amplifier output and
  drives the compensator's own Bouc-Wen model through a copy of the amplifier model, as the
  plant's hysteresis is driven: v̂ = D_v u, x̂_h = G_h v̂ − BW(v̂), u = (x̂_h + G_v u_b)/(G_h G_v).
  With D_v = G_v ℓ (ℓ the unit-gain 4 kHz lag) and x̂_h = x_h (same model, same input), the
  plant sees v_p = G_h v − x_h = D_v u_b − (1 − ℓ) x_h: the design plant D_v u_b up to the
  part of x_h faster than the amplifier. There is no algebraic loop. Linearized where
  x_h ≈ Γ v, that residual makes the compensated plant D_v (G_h − Γ)(s + a)/(G_h s + (G_h − Γ) a):
  a lag-lead with its pole at 1.5 kHz, right at the x/y crossover (1.35 kHz), and at the
  raster's sharp reversals, where ẋ_h jumps, a transient that the cross-couplings carry into
  the current (raster case III 6.4 % peak deviation with the noise off). ``compensator_lead``
  (default b/a = 10) passes x̂_h through the lead (1 + s/a)/(1 + s/b), which inverts the
  *linear* amplifier model up to b = 40 kHz (no inverse of the hysteresis is needed): the
  residual becomes s/(s + b) x_h and the lag-lead moves to 15 kHz / 40 kHz (raster case III
  peak 1.3 % with the noise off). ``"unfiltered"`` is the previous reading, the eq 16 model driven by the
  unfiltered command v_c (:class:`BoucWenCompensator`, u = v_c/G_v): the controller's fast
  swings then reach the model but not the plant (behind the 4 kHz amplifier), the two
  Bouc-Wen states part and the small-signal loop no longer matches the design (19 % against
  56 % of a 1 nm x step at 0.1 ms). ``"literal"`` feeds the plant's own x_h = G_h v − v_p into
  u = (x_h + u_b)/G_h; ``"none"`` drives the amplifier with u_b directly.
* Current reference path (``reference_filter``): the designs (eq 24) see the current only
  through the 13 kHz current sensor, and the weight W_zt acts on i_t in A (≈1e-9 of the volt
  signals), so nothing in the synthesis limits the *true* current: to make the sensed current
  rise in 6 µs the controller over-drives the tip, and the true current of the linear design
  loop itself overshoots a reference step by 421 % (the engine: 483–570 %, a 1.7–1.9 nA peak).
  ``"sensor"`` (default) passes the current reference through a unit-gain copy of the
  current-sensor model, a reference pre-filter (two-degree-of-freedom control): the error
  v_zr' − v_z is then D_zc (i_ref − i_t), so the true current follows the reference with the
  loop's own complementary sensitivity (no overshoot). The paper prints no pre-filter;
  ``"none"`` compares v_zr directly. The filter does not act on disturbances (surface,
  couplings, noise), so the scan results do not change with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from piezokit import _validate as V
from piezokit import dynamics as dyn
from piezokit import sim
from piezokit.design import weights as W
from piezokit.design.plants import StmParams
from piezokit.errors import ParameterError
from piezokit.hysteresis.bouc_wen import BoucWenCompensator, BoucWenParams

COUPLINGS = ("eq5", "high_pass", "none")
COMPENSATORS = ("amplifier", "unfiltered", "literal", "none")
REFERENCE_FILTERS = ("sensor", "none")


@dataclass(frozen=True)
class StmModel:
    """Physical settings of the simulated STM (Table 1 lives in :class:`StmParams`).

    Attributes
    ----------
    table1 : StmParams
        Table 1 as printed (units as in :class:`piezokit.design.plants.StmParams`).
    frequency_unit : str
        ``"Hz"`` or ``"rad/s"``: how Table 1 bandwidths are read.
    coupling : str
        ``"eq5"``, ``"high_pass"`` or ``"none"`` (see module docstring).
    compensator : str
        ``"amplifier"``, ``"unfiltered"``, ``"literal"`` or ``"none"`` (eq 16–17 reading).
    compensator_lead : float
        b/a of the lead (1 + s/a)/(1 + s/b) on the compensation term x̂_h of the
        ``"amplifier"`` reading (a the amplifier bandwidth): it advances x̂_h through the
        amplifier lag up to b = 10 a = 40 kHz; 0 removes it (see module docstring).
    reference_filter : str
        ``"sensor"`` (the current reference through a unit-gain copy of the current-sensor
        model) or ``"none"`` (see module docstring).
    hysteresis : BoucWenParams
        Bouc-Wen set of §IV-B (Γ 0.7091, Φ 2.0476, Ψ 0.1949, G_h 1.143).
    gap : float
        Operating tip–sample distance d_p (m), where i_t = i_p.
    d_max : float
        Distance beyond which no current flows (m; eq 12: 1 nm).
    noise_asd : float
        One-sided ASD of the current-sensor output noise n (V/√Hz; §V prints 10 mV/√Hz, see
        ``docs/cases/stm.md``: the scenarios use the level calibrated on case I by
        :func:`piezokit.cases.stm.calibrate.calibrate_noise`).
    noise_bandwidth : float
        Corner (Hz) of a first-order low-pass shaping n; 0 keeps it white up to the Nyquist
        frequency 1/(2 dt) of the simulation (eq 14 literally, n added after the sensor).
    """

    table1: StmParams = StmParams()
    frequency_unit: str = "Hz"
    coupling: str = "eq5"
    compensator: str = "amplifier"
    reference_filter: str = "sensor"
    compensator_lead: float = 10.0
    hysteresis: BoucWenParams = BoucWenParams(gamma=0.7091, phi=2.0476, psi=0.1949, gain=1.143)
    gap: float = 0.5e-9
    d_max: float = 1e-9
    noise_asd: float = 10e-3
    noise_bandwidth: float = 0.0

    def __post_init__(self) -> None:
        if self.frequency_unit not in ("Hz", "rad/s"):
            raise ParameterError(f"frequency_unit: expected 'Hz' or 'rad/s', got {self.frequency_unit!r}")
        if self.coupling not in COUPLINGS:
            raise ParameterError(f"coupling: expected one of {', '.join(COUPLINGS)}, got {self.coupling!r}")
        if self.compensator not in COMPENSATORS:
            raise ParameterError(f"compensator: expected one of {', '.join(COMPENSATORS)}, "
                                 f"got {self.compensator!r}")
        if self.reference_filter not in REFERENCE_FILTERS:
            raise ParameterError(f"reference_filter: expected one of {', '.join(REFERENCE_FILTERS)}, "
                                 f"got {self.reference_filter!r}")
        V.nonnegative("compensator_lead", self.compensator_lead)
        if 0 < self.compensator_lead <= 1:
            raise ParameterError(f"compensator_lead: expected 0 (off) or a ratio b/a above 1, "
                                 f"got {self.compensator_lead!r}")
        V.positive("gap", self.gap)
        V.positive("d_max", self.d_max)
        if self.gap >= self.d_max:
            raise ParameterError(f"gap: the operating gap {self.gap} m must be below d_max {self.d_max} m")
        V.nonnegative("noise_asd", self.noise_asd)
        V.nonnegative("noise_bandwidth", self.noise_bandwidth)

    # ------------------------------------------------------------------ SI values
    def w(self, value: float) -> float:
        """A Table 1 frequency in rad/s."""
        return W.to_rad_s(value, self.frequency_unit)

    @property
    def k(self) -> float:
        """Tunneling constant k (1/m): 1.65 Å⁻¹."""
        return self.table1.k_tunnel * 1e10

    @property
    def i_p(self) -> float:
        """Operating current (A): 0.5 nA."""
        return self.table1.i_p * 1e-9

    @property
    def i0(self) -> float:
        """i_0 of eq 12 (A) such that i_t(d_p) = i_p."""
        return self.i_p * math.exp(self.k * self.gap)

    @property
    def sensor_gain(self) -> float:
        """Capacitive sensor gain (V/m): 200 V/mm."""
        return self.table1.sensor_gain * 1e3

    @property
    def current_gain(self) -> float:
        """Current sensor gain (V/A): 1e9."""
        return self.table1.current_gain

    # ------------------------------------------------------------------ LTI blocks (SI)
    def amplifier(self) -> control.StateSpace:
        """Eq 1 / eq 9: G_v ω_v/(s + ω_v), V/V."""
        return dyn.first_order_lag(self.table1.amp_gain, self.w(self.table1.amp_bw))

    def xy_piezo(self) -> control.StateSpace:
        """Eq 3: 235 nm/V, 630 Hz, ζ 0.7 (m/V)."""
        p = self.table1
        return dyn.second_order(p.xy_gain * 1e-9, self.w(p.xy_bw), p.xy_zeta)

    def z_piezo(self) -> control.StateSpace:
        """Eq 10: 1.2 nm/V, 120 kHz, ζ 0.7 (m/V)."""
        p = self.table1
        return dyn.second_order(p.z_gain * 1e-9, self.w(p.z_bw), p.z_zeta)

    def position_sensor(self) -> control.StateSpace:
        """Eq 4: 200 V/mm, 8.5 kHz (V/m)."""
        return dyn.first_order_lag(self.sensor_gain, self.w(self.table1.sensor_bw))

    def current_sensor(self) -> control.StateSpace:
        """Eq 14 without the noise: 1e9 V/A, 13 kHz."""
        return dyn.first_order_lag(self.current_gain, self.w(self.table1.current_bw))

    def cross_coupling(self) -> control.StateSpace | None:
        """One coupling of eq 5–8 (m/m) in the chosen reading; None for ``"none"``."""
        if self.coupling == "none":
            return None
        f = dyn.high_pass if self.coupling == "high_pass" else dyn.coupling_eq5
        return f(self.table1.cc_gain, self.w(self.table1.cc_bw))


def build_diagram(model: StmModel, K: control.StateSpace, dt: float, *, surface=0.0,
                  pos_ref=None, current_ref=None, delay: float = 0.0,
                  controller_model: StmModel | None = None) -> sim.Diagram:
    """The closed-loop STM as a :class:`piezokit.sim.Diagram`.

    Parameters
    ----------
    model : StmModel
    K : control.StateSpace
        3×3 controller from the errors [v_xe, v_ye, v_ze] to [u_xb, u_yb, u_z] (V/V), the
        LFT's positive convention u = K e with e = v_r − v (a SISO design is block-diagonal).
    dt : float
        Plant step (s).
    surface : float, callable or array
        z_S(t) (m), any :class:`piezokit.sim.Source` value.
    pos_ref : callable or array, optional
        (n, 2) reference positions x_ref, y_ref (m); zero by default. The voltage references
        are v_r = G_c · position.
    current_ref : callable, float or array, optional
        Reference current (A); i_p by default. v_zr = G_zc · current.
    delay : float
        Loop delay (s) between the amplifier inputs u and the amplifiers (DAC, electronics),
        on the three axes; a whole number of plant steps; 0 (default) = none.
    controller_model : StmModel, optional
        The model the controller side believes in: the reference scalings G_c, G_zc and i_p,
        the feedforward's G_v and its Bouc-Wen model. Default: ``model`` itself. A robustness
        sweep passes the nominal model here and the perturbed one as ``model``.

    Returns
    -------
    sim.Diagram
        Probes: ``x_ref``, ``y_ref`` (m), ``x`` and ``y`` (tip position z_ap + z_ab, m),
        ``z_xp``, ``z_yp``, ``z_zp`` (m), ``v_x``, ``v_y``, ``v_z`` (V), ``i_t`` (A),
        ``d`` (m), ``u`` (3, V), ``u_b`` (3, V), ``z_S`` (m).
    """
    K = control.ss(K)
    if K.ninputs != 3 or K.noutputs != 3:
        raise ParameterError(f"K: expected a 3x3 controller, got {K.noutputs}x{K.ninputs}")
    m = model
    mc = model if controller_model is None else controller_model
    d = sim.Diagram(dt)
    gc, gz = mc.sensor_gain, mc.current_gain
    if pos_ref is None:
        pos_ref = np.zeros(2)
    if current_ref is None:
        current_ref = mc.i_p
    pref = d.add(sim.Source(pos_ref, "pos_ref", width=2, unit="m"))
    iref = d.add(sim.Source(current_ref, "i_ref", unit="A"))
    zs = d.add(sim.Source(surface, "z_S", unit="m"))
    noise = d.add(sim.WhiteNoise(m.noise_asd, "noise", unit="V"))
    gap = d.add(sim.Source(m.gap, "d0", unit="m"))
    refv = d.add(sim.Gain(np.diag([gc, gc]), "v_xyr", unit="V"))
    refz = d.add(sim.Gain(gz, "v_zr", unit="V"))
    d.connect(pref.output, refv.input)
    d.connect(iref.output, refz.input)
    err = d.add(sim.Sum("+-", "err", width=3, unit="V"))
    d.connect(refv.output, err.inputs[0][0:2])
    if m.reference_filter == "sensor":  # unit-gain copy of the current sensor (in volts)
        rf = d.add(sim.LTI(dyn.first_order_lag(1.0, m.w(m.table1.current_bw)), "v_zr_filter", unit="V"))
        d.connect(refz.output, rf.input)
        d.connect(rf.output, err.inputs[0][2])
    else:
        d.connect(refz.output, err.inputs[0][2])
    kb = d.add(sim.LTI(K, "K", unit="V"))
    d.connect(err.output, kb.input)
    u_all = d.add(sim.Gain(np.eye(3), "u", unit="V"))  # probe point of the amplifier inputs
    u_out = u_all.output
    if delay > 0:
        lag = d.add(sim.Delay(delay, "loop_delay", width=3, unit="V"))
        d.connect(u_all.output, lag.input)
        u_out = lag.output
    pos = {}
    for i, a in enumerate("xy"):
        amp = d.add(sim.LTI(m.amplifier(), f"amp_{a}", unit="V"))
        gv, gh = mc.table1.amp_gain, mc.hysteresis.gain
        if m.compensator == "amplifier":
            # eq 16 at the amplifier output, its Bouc-Wen model driven by a copy of the amplifier
            # (the controller side's nominal model mc: a swept plant does not change the compensator)
            amp_m = d.add(sim.LTI(mc.amplifier(), f"ff_amp_{a}", unit="V"))
            bw_m = d.add(sim.BoucWen(mc.hysteresis, f"ff_bw_{a}", unit="V"))
            xh_m = d.add(sim.Sum("+-", f"ff_xh_{a}", unit="V"))       # x̂_h = G_h v̂ − BW(v̂)
            ghv_m = d.add(sim.Gain(gh, f"ff_ghv_{a}", unit="V"))
            ffs = d.add(sim.Sum("++", f"ff_sum_{a}", unit="V"))
            gub = d.add(sim.Gain(gv, f"ff_in_{a}", unit="V"))
            post = d.add(sim.Gain(1.0 / (gh * gv), f"ff_out_{a}", unit="V"))
            d.connect(u_all.output[i], amp_m.input)
            d.connect(amp_m.output, bw_m.input)
            d.connect(amp_m.output, ghv_m.input)
            d.connect(ghv_m.output, xh_m.inputs[0])
            d.connect(bw_m.output, xh_m.inputs[1])
            d.connect(kb.output[i], gub.input)
            if m.compensator_lead > 0:   # (s + a)/(a (1 + s/b)): undoes the amplifier lag up to b
                aa = mc.w(mc.table1.amp_bw)
                bb = m.compensator_lead * aa
                lead = d.add(sim.LTI(control.tf([1.0 / aa, 1.0], [1.0 / bb, 1.0]), f"ff_lead_{a}", unit="V"))
                d.connect(xh_m.output, lead.input)
                d.connect(lead.output, ffs.inputs[0])
            else:
                d.connect(xh_m.output, ffs.inputs[0])
            d.connect(gub.output, ffs.inputs[1])
            d.connect(ffs.output, post.input)
            d.connect(post.output, u_all.input[i])
        elif m.compensator == "unfiltered":
            pre = d.add(sim.Gain(gv, f"ff_in_{a}", unit="V"))
            ff = d.add(sim.Hysteresis(BoucWenCompensator(mc.hysteresis), f"ff_{a}", unit="V"))
            post = d.add(sim.Gain(1.0 / gv, f"ff_out_{a}", unit="V"))
            d.connect(kb.output[i], pre.input)
            d.connect(pre.output, ff.input)
            d.connect(ff.output, post.input)
            d.connect(post.output, u_all.input[i])
        d.connect(u_out[i], amp.input)
        bw = d.add(sim.BoucWen(m.hysteresis, f"bw_{a}", unit="V"))
        d.connect(amp.output, bw.input)
        if m.compensator == "literal":
            xh = d.add(sim.Sum("+-", f"xh_{a}", unit="V"))      # x_h = G_h v − v_p
            ghv = d.add(sim.Gain(gh, f"ghv_{a}", unit="V"))
            d.connect(amp.output, ghv.input)
            d.connect(ghv.output, xh.inputs[0])
            d.connect(bw.output, xh.inputs[1])
            s = d.add(sim.Sum("++", f"ffs_{a}", unit="V"))
            d.connect(xh.output, s.inputs[0])
            d.connect(kb.output[i], s.inputs[1])
            g = d.add(sim.Gain(1.0 / gh, f"ff_{a}", unit="V"))
            d.connect(s.output, g.input)
            d.connect(g.output, u_all.input[i])
        elif m.compensator == "none":
            d.connect(kb.output[i], u_all.input[i])
        pz = d.add(sim.LTI(m.xy_piezo(), f"piezo_{a}", unit="m"))
        d.connect(bw.output, pz.input)
        pos[a] = pz
        d.probe(pz.output, f"z_{a}p")
    ampz = d.add(sim.LTI(m.amplifier(), "amp_z", unit="V"))
    d.connect(kb.output[2], u_all.input[2])
    d.connect(u_out[2], ampz.input)
    pzz = d.add(sim.LTI(m.z_piezo(), "piezo_z", unit="m"))
    d.connect(ampz.output, pzz.input)
    cc = m.cross_coupling()
    # sensed positions z_ap + z_ab (eq 4) and the distance of eq 11
    dist = d.add(sim.Sum("++++-" if cc is not None else "++-", "d", unit="m"))
    d.connect(gap.output, dist.inputs[0])
    d.connect(zs.output, dist.inputs[1])
    tips = {}
    for i, (a, b) in enumerate((("x", "y"), ("y", "x"))):
        tip = d.add(sim.Sum("++" if cc is not None else "+", a, unit="m"))
        d.connect(pos[a].output, tip.inputs[0])
        if cc is not None:
            c_ab = d.add(sim.LTI(cc, f"C{a}{b}", unit="m"))     # z_ab from z_bp (eq 5, 6)
            d.connect(pos[b].output, c_ab.input)
            d.connect(c_ab.output, tip.inputs[1])
            c_za = d.add(sim.LTI(cc, f"Cz{a}", unit="m"))      # z_za from z_ap (eq 7, 8)
            d.connect(pos[a].output, c_za.input)
            d.connect(c_za.output, dist.inputs[2 + i])
        tips[a] = tip
        sen = d.add(sim.LTI(m.position_sensor(), f"sensor_{a}", unit="V"))
        d.connect(tip.output, sen.input)
        d.connect(sen.output, err.inputs[1][i])
        d.probe(tip.output, a)
        d.probe(sen.output, f"v_{a}")
    d.connect(pzz.output, dist.inputs[len(dist.inputs) - 1])
    tun = d.add(sim.Tunneling(m.i0, m.k, "tunneling", d_max=m.d_max))
    d.connect(dist.output, tun.input)
    cs = d.add(sim.LTI(m.current_sensor(), "current_sensor", unit="V"))
    d.connect(tun.output, cs.input)
    vz = d.add(sim.Sum("++", "v_z", unit="V"))
    d.connect(cs.output, vz.inputs[0])
    if m.noise_bandwidth > 0:
        nf = d.add(sim.LTI(dyn.first_order_lag(1.0, dyn.hz(m.noise_bandwidth)), "noise_filter", unit="V"))
        d.connect(noise.output, nf.input)
        d.connect(nf.output, vz.inputs[1])
    else:
        d.connect(noise.output, vz.inputs[1])
    d.connect(vz.output, err.inputs[1][2])
    d.probe(pref.output[0], "x_ref", "m")
    d.probe(pref.output[1], "y_ref", "m")
    d.probe(pzz.output, "z_zp")
    d.probe(vz.output, "v_z")
    d.probe(tun.output, "i_t")
    d.probe(dist.output, "d")
    d.probe(u_all.output, "u")
    d.probe(kb.output, "u_b")
    d.probe(zs.output, "z_S")
    return d
