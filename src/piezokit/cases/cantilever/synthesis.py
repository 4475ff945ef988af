"""Step 5 of seed 001: per-axis H∞ controllers on the *identified* decoupled models.

For each axis the generalized plant of Fig. 23 / eq 20 is built from the identified nominal
G = α·D(s) (step 4) and the identified uncertainty weight W_e, with the specification weights
W1, W2 of eq 23–24 (they encode the paper's specifications — settling, static error, overshoot,
disturbance rejection — not the plant, so they are reused as printed):

    y = G u + W2 b,   e = δ_R − y,   o1 = W1 e,   o2 = W_e y,   u = K e

which gives o1 = W1 S δ_R − W1 S W2 b and o2 = W_e T δ_R + W_e S W2 b, i.e. the entries
of eq 20 (W_e K S G = W_e T) and the four bounds of eq 21–22 (the printed sign of the last
entry differs; signs do not change H∞ norms). This is the ``uncertainty_output="measured"``
reading of :func:`piezokit.design.plants.cantilever_problem`, which hard-codes the paper's
model; here the same structure is assembled with
:func:`piezokit.design.plants.interconnect_plant` around the identified G.

Integral action (our reading, not printed): eq 23–24's W1 = (s + 75)/(s + 0.75) bounds
|S(0)| by γ/100, i.e. ≈ 1.5 % of static error, and the paper's own K_Y, K_Z (eq 25–26) on its
own D_YY, D_ZZ (eq 16) leave 2.3 % and 1.8 % 0.3 s after a step; its "static errors tend
towards zero" (Fig. 26) needs integral action. W1's pole is therefore moved from −0.75 to
−:data:`W1_POLE` (the standard ε-shifted integrator of H∞ mixed sensitivity: the generalized
plant stays stabilizable, K gets a pole at −ε). Numerator and high-frequency gain are kept, so
γ is unchanged (1.443 / 1.603 with either pole, a test checks it).

The full-order controllers are reduced by balanced truncation to orders 2 (K_Y) and 4 (K_Z)
as in §V-C, re-checked on the generalized plant, discretized (Tustin) at 5 kHz and the sampled
loop with the ZOH-sampled nominal model checked for stability and margins.
"""

from __future__ import annotations

import math
import warnings

import control
import numpy as np

from piezokit.cases.cantilever.characterize import SETTLING_BAND
from piezokit.cases.results import StepResult
from piezokit.design import (check_discrete_loop, discretize, hinf_synthesis, interconnect_plant,
                             reduce_design, step_metrics)
from piezokit.design.hinf import RegularizationWarning
from piezokit.design.plants import cantilever_weights
from piezokit.design.verify import plant_loop_stable
from piezokit.dynamics import lti
from piezokit.errors import ParameterError

#: Reduced orders of §V-C.
ORDERS = {"y": 2, "z": 4}
PAPER_GAMMA = {"y": 1.43, "z": 1.61}
PAPER_FULL_ORDER = {"y": 6, "z": 7}
#: rad/s: the pole of W1 as printed in eq 23–24.
PRINTED_W1_POLE = 0.75
#: rad/s: the pole of W1 used (ε-shifted integrator, see the module text).
W1_POLE = 1e-3


def weights(axis: str, w1_pole: float = W1_POLE) -> dict:
    """W1, W2, W_e of eq 23–24 with W1 = (s + 75)/(s + ``w1_pole``).

    Parameters
    ----------
    axis : {"y", "z"}
    w1_pole : float
        rad/s, > 0; :data:`PRINTED_W1_POLE` gives the printed W1.
    """
    if not (isinstance(w1_pole, (int, float)) and math.isfinite(w1_pole) and w1_pole > 0):
        raise ParameterError(f"w1_pole: expected a positive number of rad/s, got {w1_pole!r}")
    ws = cantilever_weights(axis)
    s = control.tf("s")
    return dict(ws, W1=(s + 75) / (s + w1_pole))


def _named(sys, name, inputs, outputs) -> control.StateSpace:
    s = control.ss(sys)
    return control.ss(s.A, s.B, s.C, s.D, name=name, inputs=inputs, outputs=outputs)


def axis_problem(G, w_e: float, axis: str, w1_pole: float = W1_POLE):
    """Generalized plant of eq 20 for one axis (inputs [δ_R, b, u], outputs [o1, o2, e]), with
    W1's pole at −``w1_pole`` (see :func:`weights`)."""
    ws = weights(axis, w1_pole)
    blocks = [_named(G, "G", ["u"], ["yg"]),
              _named(ws["W1"], "W1", ["e"], ["o1"]),
              _named(ws["W2"], "W2", ["b"], ["bw"]),
              lti.static_gain(float(w_e), name="We", input="y", output="o2"),
              control.summing_junction(["yg", "bw"], "y"),
              control.summing_junction(["delta_R", "-y"], "e")]
    prob = interconnect_plant(blocks, ["delta_R", "b"], ["u"], ["o1", "o2"], ["e"])
    return prob, ws


def full_order_design(G, w_e: float, axis: str, w1_pole: float = W1_POLE):
    """The full-order verified H∞ design of eq 19–24 for one axis (a :class:`HinfDesign`)."""
    prob, _ = axis_problem(G, w_e, axis, w1_pole)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RegularizationWarning)
        return hinf_synthesis(prob.P, prob.nmeas, prob.ncon, regularize=True, time_limit=20.0)


def design_axis(G, w_e: float, axis: str, fs: float) -> dict:
    """Synthesis, reduction, discretization and checks for one axis."""
    prob, ws = axis_problem(G, w_e, axis)
    full = full_order_design(G, w_e, axis)
    red = reduce_design(full, ORDERS[axis], sample_rate=fs)
    kd = discretize(red.K, fs, "tustin")
    chk = check_discrete_loop(G, kd, fs)
    L = control.ss(G) * red.K
    T = control.feedback(L, 1)
    # step metrics only of a loop verified stable: T itself (G identified, K reduced)
    stable = plant_loop_stable(G, red.K)
    sm = step_metrics(T, t_final=0.3, band=SETTLING_BAND) if stable else None
    sm2 = step_metrics(T, t_final=0.3, band=0.02) if stable else None
    return {"full": full, "reduced": red, "K": red.K, "Kd": kd, "check": chk, "T": T,
            "nominal_step": sm, "nominal_step_2pct": sm2, "weights": ws, "problem": prob}


def design_controllers(s4: StepResult, fs: float) -> StepResult:
    """Step 5 for both axes from step 4's identified models."""
    out = StepResult()
    for axis in ("y", "z"):
        G = s4.data["G"][axis]
        w_e = s4.data["quad"][axis].w_e
        r = design_axis(G, w_e, axis, fs)
        out.data[axis] = r
        A = axis.upper()
        out.add(f"K_{A} full order (§V-C)", r["full"].order, PAPER_FULL_ORDER[axis], "",
                f"plant order {control.ss(G).nstates} + W1 (1) + W2 (2)")
        printed = full_order_design(G, w_e, axis, PRINTED_W1_POLE).gamma
        out.add(f"γ_{A}, full-order controller (eq 25–26)", r["full"].gamma, PAPER_GAMMA[axis], "",
                f"set by W1·W2 whatever the plant (the same for 0.5× and 2× the plant, tested); with the "
                f"printed W1 pole 0.75: {printed:.3f}", kind="design-fixed")
        out.add(f"γ_{A}, controller reduced to order {ORDERS[axis]} (eq 25–26)", r["reduced"].gamma,
                PAPER_GAMMA[axis], "", "verified ‖F_l(P, K_r)‖∞ on the generalized plant; depends on the "
                "reduction of the identified model")
        out.add(f"K_{A} reduced, 5 kHz Tustin: sampled nominal loop stable", float(r["check"].stable),
                None, "bool", "1 = stable; the paper's loop is stable (a verdict, not scored)")
        mg = r["check"].margins
        if mg is not None:
            out.add(f"K_{A} sampled nominal loop: phase margin", mg.phase_margin, None, "deg")
            out.add(f"K_{A} sampled nominal loop: gain margin", mg.gain_margin_db, None, "dB")
        sm = r["nominal_step"]
        if sm is not None:
            out.add(f"K_{A} nominal (model) step: overshoot", sm.overshoot, 0.0, "%", "specification: 0 %")
            out.add(f"K_{A} nominal (model) step: 5 % settling", 1e3 * sm.settling_time, 40.0, "ms",
                    f"specification: 40 ms (5 % band, the W1 corner 75 rad/s = 3/40 ms); 2 % band: "
                    f"{1e3 * r['nominal_step_2pct'].settling_time:.1f} ms")
        dc = float(np.squeeze(control.dcgain(r["K"])))
        out.add(f"K_{A} reduced: static gain", dc if math.isfinite(dc) else math.inf, None, "",
                f"K has a pole at −{W1_POLE:g} rad/s (near-integrator W1); eq 25–26 have −0.75 and −6 / −0.0055")
    return out
