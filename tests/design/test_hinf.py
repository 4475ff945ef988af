"""hinf_synthesis on the seed problems, assumption checks, regularization, limits, discrete time."""

import warnings

import control
import numpy as np
import pytest

from _ref_design import hinf_norm_ref
from piezokit.design import (RegularizationWarning, cantilever_problem, check_assumptions,
                             hinf_synthesis, makeweight, mixed_sensitivity, stm_mimo_problem,
                             stm_siso_problem)
from piezokit.design.discretize import discretize
from piezokit.errors import ParameterError, SynthesisError


def _ref(sys):
    return hinf_norm_ref(*(np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D)))


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_stm_siso_verified_stable(axis):
    prob = stm_siso_problem(axis)
    with pytest.warns(RegularizationWarning, match="control penalty"):
        # a limit far above the ~1 s it takes: `converged` must not depend on the machine's load
        d = hinf_synthesis(prob.P, 1, 1, regularize=True, time_limit=1e4)
    assert d.stable and d.order == 6 and d.converged
    assert d.gamma == pytest.approx(_ref(d.closed_loop), rel=1e-3)
    assert d.gamma <= d.gamma_regularized * (1 + 1e-9)


def test_stm_mimo_verified_stable():
    prob = stm_mimo_problem()
    with pytest.warns(RegularizationWarning):
        d = hinf_synthesis(prob.P, 3, 3, regularize=True)
    assert d.stable and d.order == 22
    assert d.gamma == pytest.approx(_ref(d.closed_loop), rel=1e-3)


def test_stm_without_regularization_names_A2():
    prob = stm_siso_problem("x")
    with pytest.raises(SynthesisError, match="A2: D12"):
        hinf_synthesis(prob.P, 1, 1)


def test_units_do_not_change_gamma():
    """x axis in SI (235e-9 m/V) and in nm: same problem, same verified γ (SB10AD gets SI wrong)."""
    g = []
    for unit in ("nm", "m"):
        prob = stm_siso_problem("x", length_unit=unit)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RegularizationWarning)
            g.append(hinf_synthesis(prob.P, 1, 1, regularize=True).gamma)
    assert g[0] == pytest.approx(g[1], rel=1e-3)


@pytest.mark.parametrize("axis,paper,order", [("y", 1.43, 6), ("z", 1.61, 7)])
def test_cantilever_gamma_beside_paper(axis, paper, order):
    prob = cantilever_problem(axis)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RegularizationWarning)
        d = hinf_synthesis(prob.P, 1, 1, regularize=True)
    assert d.stable and d.order == order
    assert d.gamma == pytest.approx(paper, rel=0.02)


def _simple_problem():
    G = control.tf([1.0], [1.0, 1.0])
    return mixed_sensitivity(G, w1=makeweight(100, 1.0, 0.5), w2=0.1)


def test_size_errors():
    prob = _simple_problem()
    with pytest.raises(ParameterError, match="nmeas"):
        hinf_synthesis(prob.P, 2, 1)
    with pytest.raises(ParameterError, match="ncon"):
        hinf_synthesis(prob.P, 1, 2)
    with pytest.raises(ParameterError, match="nmeas"):
        hinf_synthesis(prob.P, 0, 1)
    with pytest.raises(ParameterError, match="StateSpace"):
        hinf_synthesis(np.eye(2), 1, 1)


def test_A1_unstabilizable_is_named():
    prob = _simple_problem()
    P = prob.P
    # add an unstable state that neither input nor output sees
    A = np.block([[np.asarray(P.A), np.zeros((P.nstates, 1))], [np.zeros((1, P.nstates)), np.ones((1, 1))]])
    B = np.vstack([P.B, np.zeros((1, P.ninputs))])
    C = np.hstack([P.C, np.zeros((P.noutputs, 1))])
    P2 = control.ss(A, B, C, P.D)
    with pytest.raises(SynthesisError, match="A1"):
        hinf_synthesis(P2, 1, 1)
    assert any(m.startswith("A1") for m in check_assumptions(P2, 1, 1))


def test_A3_integrator_in_weight_is_named():
    G = control.tf([1.0], [1.0, 1.0])
    prob = mixed_sensitivity(G, w1=control.tf([1.0], [1.0, 0.0]), w2=0.1)
    with pytest.raises(SynthesisError, match="A1|A3"):
        hinf_synthesis(prob.P, 1, 1)


def test_gamma_range_infeasible_upper_end():
    prob = _simple_problem()
    d = hinf_synthesis(prob.P, 1, 1)
    with pytest.raises(SynthesisError, match="gamma_max"):
        hinf_synthesis(prob.P, 1, 1, gamma_range=(0.0, 0.5 * d.gamma))
    d2 = hinf_synthesis(prob.P, 1, 1, gamma_range=(0.0, 2 * d.gamma))
    assert d2.gamma == pytest.approx(d.gamma, rel=2e-3)


def test_history_and_bracket():
    prob = _simple_problem()
    d = hinf_synthesis(prob.P, 1, 1, tol=1e-4)
    assert d.gamma_lower < d.gamma <= d.level * (1 + 1e-6)
    assert d.level / d.gamma_lower - 1 < 1e-4
    assert any(h.status == "infeasible" for h in d.history)
    assert d.iterations == len(d.history) > 5


class _FakeClock:
    """A monotonic clock that advances ``step`` seconds per reading (no real time involved)."""

    def __init__(self, step):
        self.now = 0.0
        self.step = step
        self.readings = 0

    def monotonic(self):
        self.readings += 1
        self.now += self.step
        return self.now


def test_time_limit_is_honoured(monkeypatch):
    # the limit is checked between fixed-γ calls: with a clock that advances 1 s per reading,
    # a 10 s limit stops the search after a few calls, whatever the machine's load
    from piezokit.design import hinf as hinf_module
    from piezokit.design.hinf import TimeLimitWarning

    prob = _simple_problem()
    full = hinf_synthesis(prob.P, 1, 1, tol=1e-6, time_limit=1e4)
    clock = _FakeClock(1.0)
    monkeypatch.setattr(hinf_module, "time", clock)
    with pytest.warns(TimeLimitWarning, match="time_limit = 10 s"):
        d = hinf_synthesis(prob.P, 1, 1, tol=1e-6, time_limit=10.0)
    assert not d.converged and full.converged
    assert d.iterations < full.iterations and d.iterations <= 10
    assert d.stable and d.gamma == pytest.approx(_ref(d.closed_loop), rel=1e-3)
    assert d.gamma >= full.gamma * (1 - 1e-6)


def test_time_limit_without_a_controller_is_an_error(monkeypatch):
    from piezokit.design import hinf as hinf_module

    # γ_opt ≈ 9.3: the first level γ = 1 is infeasible and the clock runs out before the
    # bracket search reaches a feasible one
    prob = mixed_sensitivity(control.tf([1.0], [1.0, 1.0]), w1=makeweight(1000, 100.0, 0.5), w2=1.0)
    assert hinf_synthesis(prob.P, 1, 1).gamma > 1
    monkeypatch.setattr(hinf_module, "time", _FakeClock(100.0))
    with pytest.raises(SynthesisError, match="time limit 50 s"):
        hinf_synthesis(prob.P, 1, 1, time_limit=50.0)


def test_discrete_synthesis_verified():
    prob = _simple_problem()
    Pd = discretize(prob.P, 100.0, "zoh")
    d = hinf_synthesis(Pd, 1, 1)
    assert d.dt == pytest.approx(0.01)
    assert d.stable and np.max(np.abs(d.closed_loop_poles)) < 1
    # verified on a dense unit-circle grid
    a, b, c, dd = (np.asarray(m, dtype=float) for m in (d.closed_loop.A, d.closed_loop.B,
                                                          d.closed_loop.C, d.closed_loop.D))
    z = np.exp(1j * np.linspace(0, np.pi, 20000))
    sv = [np.linalg.norm(c @ np.linalg.solve(zi * np.eye(a.shape[0]) - a, b) + dd, 2) for zi in z]
    assert d.gamma == pytest.approx(max(sv), rel=1e-3)
    dc = hinf_synthesis(prob.P, 1, 1)
    assert d.gamma == pytest.approx(dc.gamma, rel=0.05)


def test_summary_is_json_ready():
    import json

    prob = _simple_problem()
    s = hinf_synthesis(prob.P, 1, 1).summary()
    assert json.loads(json.dumps(s))["order"] == 2
