"""SISO (per axis) and MIMO H∞ controllers of seed 000 through :func:`piezokit.design.hinf_synthesis`.

Both use the generalized plants of :mod:`piezokit.design.plants` (Table 1, weights eq 18–23,
eq 24 for the MIMO plant): lengths in nm, the tunneling current in A (G_zc = 1e9 V/A as in
Table 1), frequencies in Hz, dB as amplitude (20 log10). The printed weights put no weight on
the control signals (D12 = 0), so the synthesis adds the reported control penalty ρ = 1e-3
(``regularize=True``); γ is the verified norm on the plant as given. The paper's orders are
reproduced: 6 for each SISO axis, 22 for the MIMO controller.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache

import control
from piezokit.design import hinf_synthesis
from piezokit.design.hinf import HinfDesign
from piezokit.design.hinf_lmi import LmiOptions
from piezokit.errors import ParameterError
from piezokit.design.plants import HinfProblem, stm_mimo_problem, stm_siso_problem

#: Paper's values (§IV-C, §V): order and γ.
PAPER = {"siso_xy": (6, 0.89), "siso_z": (6, 0.72), "mimo": (22, 0.99)}


@dataclass(frozen=True)
class StmDesigns:
    """Controllers of the three cases.

    Attributes
    ----------
    siso : dict
        ``{"x": HinfDesign, "y": ..., "z": ...}``.
    mimo : HinfDesign
    coupling : str
        Coupling reading of the MIMO plant (``"high_pass"`` or ``"eq5"``).
    frequency_unit : str
    """

    siso: dict
    mimo: HinfDesign
    coupling: str
    frequency_unit: str

    def controller(self, kind: str) -> control.StateSpace:
        """3×3 controller from [v_xe, v_ye, v_ze] to [u_xb, u_yb, u_z]: block-diagonal for
        ``"siso"``, the MIMO design for ``"mimo"``."""
        if kind == "mimo":
            return control.ss(self.mimo.K)
        if kind == "siso":
            return block_diag([self.siso[a].K for a in "xyz"])
        raise ValueError(f"kind: expected 'siso' or 'mimo', got {kind!r}")

    def summary(self) -> list[dict]:
        """Order and verified γ of each design beside the paper's."""
        rows = []
        for name, dsg, key in (("SISO x", self.siso["x"], "siso_xy"), ("SISO y", self.siso["y"], "siso_xy"),
                               ("SISO z", self.siso["z"], "siso_z"), ("MIMO", self.mimo, "mimo")):
            rows.append({"design": name, "order": dsg.order, "gamma": dsg.gamma,
                         "paper_order": PAPER[key][0], "paper_gamma": PAPER[key][1],
                         "stable": dsg.stable})
        return rows


def block_diag(systems) -> control.StateSpace:
    """Block-diagonal (append) of SISO systems as one StateSpace."""
    out = control.ss(systems[0])
    for s in systems[1:]:
        out = control.append(out, control.ss(s))
    return control.ss(out.A, out.B, out.C, out.D)


def _synth(prob: HinfProblem, synthesis: str = "riccati") -> HinfDesign:
    """Verified synthesis of ``prob`` with the BLAS pool pinned to one thread.

    ``synthesis="riccati"``: regularized Riccati (the default); ``"lmi"``: no penalty, the
    singular problem as printed (docs/design.md). Another number of BLAS threads sums in
    another order; the γ bisection amplifies the difference (MIMO: γ 1.0789 with one OpenBLAS
    thread, 1.0831 with two), so a run, a ``reproduce`` and a sweep worker would each get a
    different controller. With one thread the controllers are the same whatever the machine's
    thread count (tests/cases/test_stm_model.py).
    """
    from threadpoolctl import threadpool_limits

    with warnings.catch_warnings(), threadpool_limits(limits=1):
        if synthesis == "lmi":
            return hinf_synthesis(prob.P, prob.nmeas, prob.ncon, method="lmi",
                                  lmi_options=LmiOptions(continuation=True))
        warnings.simplefilter("ignore")  # the RegularizationWarning is reported via .regularization
        return hinf_synthesis(prob.P, prob.nmeas, prob.ncon, regularize=True)


@lru_cache(maxsize=4)
def designs(coupling: str = "eq5", frequency_unit: str = "Hz",
            synthesis: str = "riccati") -> StmDesigns:
    """Synthesize the SISO x, y, z and MIMO controllers (≈ 3 s; cached per process).

    Parameters
    ----------
    coupling : {"eq5", "high_pass"}
        Cross-coupling reading used in the MIMO plant (eq 24): the printed eq 5–8 (default)
        or the text's high-pass.
    frequency_unit : {"Hz", "rad/s"}
        Reading of Table 1 and the weight bandwidths.
    synthesis : {"riccati", "lmi"}
        ``"riccati"`` (default): γ bisection with the control penalty ρ = 1e-3.
        ``"lmi"``: the LMI route without any penalty (``method="lmi"`` with γ continuation,
        :mod:`piezokit.design.hinf_lmi`); tens of seconds, and its γ is higher than Riccati's
        on these problems (docs/design.md, "Seed 000 without the ρ penalty").
    """
    if synthesis not in ("riccati", "lmi"):
        raise ParameterError(f"synthesis: expected 'riccati' or 'lmi', got {synthesis!r}")
    siso = {a: _synth(stm_siso_problem(a, frequency_unit=frequency_unit), synthesis) for a in "xyz"}
    mimo = _synth(stm_mimo_problem(frequency_unit=frequency_unit, coupling=coupling), synthesis)
    return StmDesigns(siso=siso, mimo=mimo, coupling=coupling, frequency_unit=frequency_unit)


def loop_plant(coupling: str = "eq5", frequency_unit: str = "Hz") -> control.StateSpace:
    """The design's linear 3×3 plant [u_x, u_y, u_z] → [v_x, v_y, v_z] (eq 24's P22 with the sign
    of the errors removed), in volts, for comparisons with the linearized simulation."""
    prob = stm_mimo_problem(frequency_unit=frequency_unit, coupling=coupling)
    P = prob.P
    n_in = P.ninputs
    sub = control.ss(P.A, P.B[:, n_in - 3:], -P.C[-3:, :], -P.D[-3:, n_in - 3:])
    return sub
