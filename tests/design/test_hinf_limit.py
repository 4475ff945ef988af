"""Singular problems by the Riccati route as ρ → 0 (hinf_limit.hinf_rho_sweep)."""

import importlib.util
import math
import warnings
from pathlib import Path

import control
import numpy as np
import pytest

from piezokit.design import hinf_synthesis, stm_siso_problem
from piezokit.design.hinf_limit import hinf_rho_sweep
from piezokit.errors import ParameterError, SynthesisError

_spec = importlib.util.spec_from_file_location("_hinf_lmi_cases",
                                               Path(__file__).with_name("test_hinf_lmi.py"))
_lmi = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_lmi)
singular_problem, _ref_gamma = _lmi.singular_problem, _lmi._ref_gamma


def test_sweep_on_seed000_x_is_verified_and_not_above_rho_1e3():
    prob = stm_siso_problem("x")
    sweep = hinf_rho_sweep(prob.P, prob.nmeas, prob.ncon)
    d = sweep.design
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ric = hinf_synthesis(prob.P, prob.nmeas, prob.ncon, regularize=(1e-3, 0.0))
    ok = [p for p in sweep.points if math.isfinite(p.gamma)]
    assert len(sweep.points) == 11 and ok
    # the ρ = 1e-3 point of the sweep is the default Riccati design's verified norm
    first = sweep.points[0]
    assert (first.realization, first.rho) == ("given", 1e-3)
    assert first.gamma == pytest.approx(ric.gamma, rel=1e-9)
    # the returned design is the lowest point, verified independently on the plant as given
    assert d.gamma == min(p.gamma for p in ok) <= ric.gamma
    # (σ̄ of this loop is flat within 1e-5 over decades: the two norm computations agree to that)
    assert d.gamma == pytest.approx(_ref_gamma(prob.P, d.K, prob.nmeas, prob.ncon), rel=1e-4)
    assert d.plant is prob.P and "rho sweep" in d.note


@pytest.mark.parametrize("k", [0, 4, 8])
def test_sweep_on_random_singular_problems(k):
    P = singular_problem(k)  # D12 = 0
    sweep = hinf_rho_sweep(P, 1, 1, rho_rescaled=(1e-6,))
    d = sweep.design
    assert d.gamma == pytest.approx(_ref_gamma(P, d.K, 1, 1), rel=1e-4)
    assert d.gamma >= np.linalg.norm(np.asarray(P.D)[:2, :2], 2) * (1 - 1e-9)
    for p in sweep.points:
        assert p.message == "" or math.isnan(p.gamma)


def test_sweep_errors():
    P = singular_problem(0)
    with pytest.raises(ParameterError, match="rho_given"):
        hinf_rho_sweep(P, 1, 1, rho_given=(1e-3, 0.0))
    with pytest.raises(ParameterError, match="at least one"):
        hinf_rho_sweep(P, 1, 1, rho_given=(), rho_rescaled=())
    with pytest.raises(ParameterError, match="continuous-time"):
        hinf_rho_sweep(control.c2d(P, 0.01), 1, 1)
    # an unstabilizable plant: every point fails, and the sweep says so
    a = np.diag([1.0, -1.0])
    bad = control.ss(a, np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([[1.0, 1.0], [1.0, 0.0]]),
                     np.zeros((2, 2)))
    with pytest.raises(SynthesisError):
        hinf_rho_sweep(bad, 1, 1, rho_given=(1e-3,), rho_rescaled=())
