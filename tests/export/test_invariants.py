"""Invariants over random stable controllers (hypothesis, derandomized): the float64 C equals
the recursion, the Q31 C equals the integer model bit for bit, and no store saturates at the
range's edge."""

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from piezokit.errors import ExportError
from piezokit.export import build, c_codegen, fixed_point as F
from piezokit.export import realization as R
from piezokit.export.controller import from_system

needs_cc = pytest.mark.skipif(build.find_compiler() is None, reason="no C compiler (cc) on PATH")


def _controller(seed, n, m, p, radius):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    a *= radius / max(np.max(np.abs(np.linalg.eigvals(a))), 1e-9)
    return from_system(control.ss(a, rng.normal(size=(n, m)), rng.normal(size=(p, n)),
                                  rng.normal(size=(p, m)), 1e-4), name="rk")


@needs_cc
@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 6), m=st.integers(1, 3), p=st.integers(1, 3),
       radius=st.floats(0.3, 0.95))
def test_random_controllers_float64_and_q31(tmp_path_factory, seed, n, m, p, radius):
    ctrl = _controller(seed, n, m, p, radius)
    rng = np.random.default_rng(seed + 1)
    u = rng.uniform(-1, 1, size=(600, m))
    u[400:] = np.sign(u[400:])
    d = tmp_path_factory.mktemp("rk")
    r = R.realize(ctrl, "ss")
    hdr, src = c_codegen.generate_float(r, "float64", "rk")
    cc = build.compile_controller(hdr, src, "rk", "double", m, p, directory=d / "f")
    y, _ = cc.run(u)
    y0 = ctrl.simulate(u)
    assert np.max(np.abs(y - y0)) <= 1e-12 * max(np.max(np.abs(y0)), 1e-300)
    try:
        plan = F.plan(R.realize(ctrl, "modal"), "q31", 1.0)
    except ExportError:
        return  # a refused word length is an allowed outcome (its message is tested elsewhere)
    hdr, src = c_codegen.generate_fixed(plan, "rk")
    cq = build.compile_controller(hdr, src, "rk", "int32_t", m, p, directory=d / "q")
    ui = plan.quantize_input(u)
    ref = F.simulate_fixed(plan, ui)
    yq, sat = cq.run(ui)
    assert np.array_equal(yq.astype(np.int64), ref.y)
    assert sat == ref.saturations == 0
