"""Generalized plants with uncertainty channels: the P whose lower LFT with K is the N of N-Δ.

:func:`input_multiplicative_problem` builds, with :func:`control.interconnect`, the loop
G_p = G (I + W_I Δ) under u = K e, e = r − y (the convention of every piezokit case), with
optional performance weights. The seed models:

* seed 001 (Rakotondrabe et al. 2011, §IV, Fig. 19; models eq 10 and 13): the quadrilateral
  approximation gives G_p = α (1 + Δ W_e) D(s), Δ ∈ [−1, 1] real, W_e static
  (0.2 on y, 0.002 on z as printed; :func:`cantilever_uncertain_problem`). Treated here as a
  complex disc |Δ| ≤ 1, which contains the real interval (μ is then sufficient, not exact, for
  the real set). Performance channel of eq 20: [δ_R, b] → o1 = W1 e, y = G u + W2 b.
* seed 002 (Oubellil et al. 2019, §3.2.3): k e^{−θs} G_0, k ∈ [a_m, a_M], θ ∈ [0, T_r], covered
  by k̄ G_0 (1 + w_I Δ) with w_I of
  :func:`~piezokit.design.robust.multiplicative_uncertainty_weight`
  (:func:`stick_slip_uncertain_problem`). Performance channels of eq 1 without the noise input:
  [x_r, d] → [W1 ε, W2 v], input disturbance G W_d d.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from piezokit.design import _ss
from piezokit.design.mu.analysis import closed_loop
from piezokit.design.mu.structure import BlockStructure, UncertaintyBlock
from piezokit.design.plants import _as_ss, _rename, cantilever_plant, cantilever_weights, interconnect_plant
from piezokit.errors import ParameterError


@dataclass(frozen=True)
class UncertainProblem:
    """Generalized plant with uncertainty and performance channels.

    Attributes
    ----------
    P : control.StateSpace
        Inputs ``[w_Δ…, w_P…, u…]``, outputs ``[z_Δ…, z_P…, y…]`` (named).
    structure : BlockStructure
        Structure of Δ (w_Δ = Δ z_Δ).
    n_perf_in, n_perf_out : int
        Number of performance inputs w_P and outputs z_P (0 when there is no performance channel).
    nmeas, ncon : int
        Number of measurements y and controls u.
    description : str
        Which model / paper equation it encodes.
    """

    P: control.StateSpace
    structure: BlockStructure
    n_perf_in: int
    n_perf_out: int
    nmeas: int
    ncon: int
    description: str

    def closed_loop(self, K) -> control.StateSpace:
        """N = F_l(P, K) for a controller u = K y (y = e = r − y_plant for the builders here).

        Parameters
        ----------
        K : LTI
            Controller, ``ncon`` × ``nmeas``.
        """
        return closed_loop(self.P, K, self.nmeas, self.ncon)

    @property
    def performance_structure(self) -> BlockStructure:
        """diag(Δ, Δ_P) with the full performance block Δ_P (n_perf_in × n_perf_out)."""
        if self.n_perf_in < 1 or self.n_perf_out < 1:
            raise ParameterError("problem: has no performance channel")
        return self.structure.with_block(UncertaintyBlock("full", self.n_perf_in, self.n_perf_out,
                                                          "performance"))


def input_multiplicative_problem(G, w_i, *, w1=None, w2=None, w_in=None, w_out=None,
                                 independent: bool = False, description: str = "") -> UncertainProblem:
    """P for G_p = G (I + W_I Δ) under u = K e, e = r − y, with optional performance weights.

    Signals (m plant inputs, p outputs):

    .. math:: z_\\Delta = W_I u,\\quad u_p = u + w_\\Delta + W_{in} d_{in},\\quad
              y = G u_p + W_{out} d_{out},\\quad e = r - y,\\quad
              z_P = [W_1 e;\\ W_2 u]

    P inputs ``[w_Δ (m), r (p), d_in (m, with w_in), d_out (p, with w_out), u (m)]``, outputs
    ``[z_Δ (m), W1 e (p, with w1), W2 u (m, with w2), e (p)]``. Without w1 and w2 there is no
    performance channel (and no r, d inputs): N is then N_11 alone.

    Parameters
    ----------
    G : LTI
        Nominal plant (p × m).
    w_i : LTI or number
        Uncertainty weight (SISO, repeated on every input).
    w1, w2 : LTI or number, optional
        Weights on the error e and the control u (SISO, repeated).
    w_in, w_out : LTI or number, optional
        Input-disturbance and output-disturbance shaping weights (SISO, repeated).
    independent : bool
        MIMO only: one scalar block per input (independent actuator uncertainties) instead of
        one full m × m block.
    description : str
        Stored in the result.

    Returns
    -------
    UncertainProblem
    """
    g = _as_ss(G, "G")
    p, m = g.noutputs, g.ninputs

    def vec(tag, k):
        return [f"{tag}[{i}]" for i in range(k)]

    def rep(w, label, ins, outs):
        ws = _as_ss(w, label)
        if ws.ninputs != 1 or ws.noutputs != 1:
            raise ParameterError(f"{label}: expected a SISO weight (repeated on each channel)")
        return [_rename(ws, f"{label}{i}", [a], [b]) for i, (a, b) in enumerate(zip(ins, outs))]

    u, up, yg, y, e, r = vec("u", m), vec("up", m), vec("yg", p), vec("y", p), vec("e", p), vec("r", p)
    wd, zd = vec("w_delta", m), vec("z_delta", m)
    blocks = [_rename(g, "G", up, yg)]
    blocks += rep(w_i, "WI", u, zd)
    perf_in, perf_out = [], []
    has_perf = w1 is not None or w2 is not None
    if has_perf:
        perf_in += r
    din = []
    if w_in is not None:
        if not has_perf:
            raise ParameterError("w_in: a disturbance weight needs a performance weight w1 or w2")
        d_in, dwi = vec("d_in", m), vec("dw_in", m)
        blocks += rep(w_in, "Win", d_in, dwi)
        perf_in += d_in
        din = dwi
    for i in range(m):
        blocks.append(control.summing_junction([u[i], wd[i]] + ([din[i]] if din else []), up[i]))
    dout = []
    if w_out is not None:
        if not has_perf:
            raise ParameterError("w_out: a disturbance weight needs a performance weight w1 or w2")
        d_out, dwo = vec("d_out", p), vec("dw_out", p)
        blocks += rep(w_out, "Wout", d_out, dwo)
        perf_in += d_out
        dout = dwo
    for j in range(p):
        blocks.append(control.summing_junction([yg[j]] + ([dout[j]] if dout else []), y[j]))
        blocks.append(control.summing_junction(([r[j]] if has_perf else []) + ["-" + y[j]], e[j]))
    if w1 is not None:
        o1 = vec("o1", p)
        blocks += rep(w1, "W1", e, o1)
        perf_out += o1
    if w2 is not None:
        o2 = vec("o2", m)
        blocks += rep(w2, "W2", u, o2)
        perf_out += o2
    prob = interconnect_plant(blocks, wd + perf_in, u, zd + perf_out, e)
    if independent or m == 1:
        struct = BlockStructure(tuple(UncertaintyBlock("scalar", 1, 1, f"input {i}") for i in range(m)))
    else:
        struct = BlockStructure((UncertaintyBlock("full", m, m, "input"),))
    return UncertainProblem(prob.P, struct, len(perf_in), len(perf_out), p, m,
                            description or "input multiplicative uncertainty")


def cantilever_uncertain_problem(axis: str, *, G=None, w_e: float | None = None, w1=None,
                                 performance: bool = True) -> UncertainProblem:
    """Seed 001 axis with its uncertainty α(1 + Δ W_e) as an input multiplicative block.

    Parameters
    ----------
    axis : {"y", "z"}
    G : LTI, optional
        Nominal plant (default :func:`~piezokit.design.plants.cantilever_plant` — eq 15–16).
    w_e : float, optional
        Uncertainty weight (default the printed W_e: 0.2 on y, 0.002 on z).
    w1 : LTI, optional
        Error weight (default W1 of eq 23–24).
    performance : bool
        Add the eq 20 performance channel [δ_R, b] → W1 e (y = G u + W2 b).

    Returns
    -------
    UncertainProblem
    """
    ws = cantilever_weights(axis)
    g = cantilever_plant(axis) if G is None else G
    we = ws["We"] if w_e is None else float(w_e)
    if performance:
        return input_multiplicative_problem(g, we, w1=ws["W1"] if w1 is None else w1, w_out=ws["W2"],
                                            description=f"seed 001 axis {axis}: α(1 + Δ W_e), W_e = {we:g}; "
                                                        "performance [δ_R, b] → W1 e")
    return input_multiplicative_problem(g, we, description=f"seed 001 axis {axis}: α(1 + Δ W_e), W_e = {we:g}")


def stick_slip_uncertain_problem(G, w_i, w1=None, w2=None, wd=None) -> UncertainProblem:
    """Seed 002 scanning loop: G_p = G (1 + w_I Δ), performance [x_r, d] → [W1 ε, W2 v].

    Parameters
    ----------
    G : LTI
        Nominal plant k̄ G_0 (µm/V).
    w_i : LTI
        Gain/delay uncertainty weight (:func:`~piezokit.design.robust.multiplicative_uncertainty_weight`).
    w1, w2, wd : LTI, optional
        The eq 1 weights on ε and v and the input-disturbance shaping W_d (all three or none).

    Returns
    -------
    UncertainProblem
    """
    given = [w is not None for w in (w1, w2, wd)]
    if any(given) and not all(given):
        raise ParameterError("w1, w2, wd: give all three performance weights or none")
    if all(given):
        return input_multiplicative_problem(G, w_i, w1=w1, w2=w2, w_in=wd,
                                            description="seed 002: k̄ G0 (1 + w_I Δ); performance [x_r, d] → [W1 ε, W2 v]")
    return input_multiplicative_problem(G, w_i, description="seed 002: k̄ G0 (1 + w_I Δ)")


def scaled_plant(problem: UncertainProblem, d_systems) -> control.StateSpace:
    """D P D^{-1}: P with its uncertainty channels scaled by stable, minimum-phase d_i(s).

    z_Δ,i → d_i(s) z_Δ,i and w_Δ,i → d_i(s)^{-1} w_Δ,i (performance channels and y, u
    unscaled), so that F_l(D P D^{-1}, K) = D F_l(P, K) D^{-1}.

    Parameters
    ----------
    problem : UncertainProblem
    d_systems : list of LTI
        One SISO d_i(s) per uncertainty block (biproper, stable, minimum phase).

    Returns
    -------
    control.StateSpace
    """
    blocks = problem.structure.blocks
    if len(d_systems) != len(blocks):
        raise ParameterError(f"d_systems: expected {len(blocks)} scalings, got {len(d_systems)}")
    left, right = [], []
    for b, dsys in zip(blocks, d_systems):
        ds = _as_ss(dsys, "d_systems")
        if abs(np.linalg.det(np.atleast_2d(ds.D))) < 1e-14:
            raise ParameterError("d_systems: each d(s) must be biproper (D ≠ 0) to be inverted")
        a, bb, c, d = _ss.abcd(ds)
        dinv = 1.0 / d[0, 0]
        di = _ss.make_ss(a - bb @ c * dinv, bb * dinv, -c * dinv, [[dinv]])
        left += [ds] * b.cols
        right += [di] * b.rows
    P = problem.P
    n_w_other = P.ninputs - problem.structure.n_in
    n_z_other = P.noutputs - problem.structure.n_out
    eye_w = control.ss([], [], [], np.eye(n_w_other))
    eye_z = control.ss([], [], [], np.eye(n_z_other))
    dl = control.append(*left, eye_z)
    dr = control.append(*right, eye_w)
    plain = control.ss(P.A, P.B, P.C, P.D)
    out = control.series(dr, plain, dl)
    a, b, c, d = _ss.abcd(out)
    return _ss.make_ss(a, b, c, d, _ss.timebase(P))
