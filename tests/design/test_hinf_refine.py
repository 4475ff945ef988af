"""Local refinement of a full-order controller on the exact closed-loop norm (hinf_refine)."""

import importlib.util
import math
from pathlib import Path

import control
import numpy as np
import pytest

from piezokit.design import _ss, hinf_synthesis
from piezokit.design.hinf_refine import RefineOptions, _augmented, _closed, _Objective, refine_controller
from piezokit.errors import ParameterError, SynthesisError

_spec = importlib.util.spec_from_file_location("_hinf_lmi_cases",
                                               Path(__file__).with_name("test_hinf_lmi.py"))
_lmi = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_lmi)
singular_problem, _ref_gamma = _lmi.singular_problem, _lmi._ref_gamma


def _theta(K):
    ak, bk, ck, dk = _ss.abcd(K)
    return np.block([[ak, bk], [ck, dk]])


@pytest.mark.parametrize("k", [2, 3, 9])
def test_closed_loop_of_theta_is_the_lft(k):
    """The static-Θ closed loop of the augmented plant equals F_l(P, K) (D22 ≠ 0 for k = 3, 9)."""
    P = singular_problem(k)
    K = hinf_synthesis(P, 1, 1, method="lmi").K
    p = _ss.abcd(P)
    nk = K.nstates
    acl, bcl, ccl, dcl, m1 = _closed(_augmented(*p, 1, 1, nk), _theta(K))
    ref = _ss.lft_lower(p, _ss.abcd(K), 1, 1)
    w = np.array([0.0, 0.3, 3.0, 30.0])
    h = _ss.freqresp_batched(acl, bcl[:, :m1], ccl[:2], dcl[:2, :m1], w)
    h_ref = _ss.freqresp_batched(*ref, w)
    assert np.allclose(h, h_ref, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("k", [2, 4, 10])
def test_peak_gradient_matches_finite_differences(k):
    P = singular_problem(k)
    K = hinf_synthesis(P, 1, 1, method="lmi").K
    rng = np.random.default_rng(k)
    x0 = _theta(K).ravel()
    x0 = x0 * (1.0 + 1e-3 * rng.standard_normal(x0.size))  # off the equalized optimum
    p = _ss.abcd(P)
    f = _Objective(p, 1, 1, K.nstates, 0.0, math.inf, np.logspace(-3, 3, 50))
    g0, w0, cl = f.norm(x0)
    assert math.isfinite(g0)
    vals, grads = f.peaks(cl, g0, w0, 1e-9)  # the peak alone
    assert vals.size >= 1 and vals.max() == pytest.approx(g0, rel=1e-6)
    gpk = grads[int(np.argmax(vals))]
    dx = rng.standard_normal(x0.size) * np.maximum(np.abs(x0), 1e-3)
    eps = 1e-6
    fd = (f.norm(x0 + eps * dx)[0] - f.norm(x0 - eps * dx)[0]) / (2 * eps)
    assert gpk @ dx == pytest.approx(fd, rel=1e-3, abs=1e-6 * abs(g0))


@pytest.mark.parametrize("k", [2, 10])
def test_refine_lowers_the_verified_norm(k):
    P = singular_problem(k)
    d = hinf_synthesis(P, 1, 1, method="lmi")
    r = refine_controller(P, 1, 1, d.K, options=RefineOptions(max_iter=40))
    assert r.gamma_start == pytest.approx(d.gamma, rel=1e-9)
    assert r.gamma < r.gamma_start
    # the reported γ is the norm of the returned loop, recomputed independently
    assert r.gamma == pytest.approx(_ref_gamma(P, r.K, 1, 1), rel=1e-6)
    assert r.gamma >= np.linalg.norm(np.asarray(P.D)[:2, :2], 2) * (1 - 1e-9)
    assert r.K.nstates == d.K.nstates and r.iterations >= 1


def test_refine_errors():
    P11 = singular_problem(11)
    assert max(np.linalg.eigvals(np.asarray(P11.A)).real) > 0  # the zero controller fails
    with pytest.raises(SynthesisError, match="does not stabilize"):
        refine_controller(P11, 1, 1, control.ss([], [], [], [[0.0]]))
    P = singular_problem(2)
    K = hinf_synthesis(P, 1, 1, method="lmi").K
    with pytest.raises(ParameterError, match="K:"):
        refine_controller(P, 1, 1, control.append(K, K))
    with pytest.raises(ParameterError, match="K: timebase"):
        refine_controller(P, 1, 1, control.c2d(K, 0.01))
    with pytest.raises(ParameterError, match="spread"):
        RefineOptions(spread=1.5)
    with pytest.raises(ParameterError, match="max_iter"):
        RefineOptions(max_iter=0)
    with pytest.raises(ParameterError, match="options"):
        refine_controller(P, 1, 1, K, options={"max_iter": 3})
