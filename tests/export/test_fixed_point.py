"""Fixed point: scaling from worst-case bounds, no overflow at the range's edge, C bit-exact
against the Python reference model, bounds that hold, and word lengths that are refused."""

from pathlib import Path

import control
import numpy as np
import pytest

from piezokit.errors import ExportError
from piezokit.export import build, c_codegen, fixed_point as F
from piezokit.export import realization as R
from piezokit.export.bounds import l1_norms
from piezokit.export.controller import from_system, load_design

needs_cc = pytest.mark.skipif(build.find_compiler() is None, reason="no C compiler (cc) on PATH")
KY = Path(__file__).parents[2] / "examples" / "export" / "ky.json"


def _lead_lag():
    """A well-conditioned 3rd-order controller (realizable in Q15)."""
    s = control.tf("s")
    k = 2.0 * (s + 300) * (s**2 + 400 * s + 4e6) / ((s + 3000) * (s**2 + 2000 * s + 9e6))
    return from_system(k, rate=10_000, name="ll")


def _worst_input(r, row, urange, n):
    """Input at the range's edge driving signal ``row`` to its ℓ1 peak at the last step."""
    f = r.flat()
    h = np.zeros(n)
    x = f.b[:, 0].copy()
    h[0] = f.ds[row, 0]
    for k in range(1, n):
        h[k] = f.cs[row] @ x
        x = f.a @ x
    return urange * np.sign(h[::-1])[:, None] + 0.0 * h[:, None]


def test_l1_norm_matches_a_direct_sum():
    a = np.array([[0.9, 0.2], [-0.2, 0.9]])
    b = np.array([[1.0], [0.5]])
    c = np.array([[1.0, -1.0]])
    d = np.array([[0.3]])
    x, total = b.copy(), abs(0.3)
    for _ in range(5000):
        total += abs(float((c @ x)[0, 0]))
        x = a @ x
    assert l1_norms(a, b, c, d)[0, 0] == pytest.approx(total, rel=1e-9)


@pytest.mark.parametrize("fmt", ["q15", "q31"])
def test_range_edge_drives_states_close_to_full_scale_without_overflow(fmt):
    ctrl = _lead_lag()
    r = R.realize(ctrl, "modal")
    p = F.plan(r, fmt, 1.0)
    full = (1 << (p.word - 1)) - 1
    f = r.flat()
    for row in range(f.cs.shape[0] - 1):  # every state: worst-case input for it
        u = _worst_input(r, row, 1.0, 400)
        run = F.simulate_fixed(p, p.quantize_input(u))
        assert run.saturations == 0
        if row < r.order:
            # the state the input was built for reaches a good part of its word
            assert run.state_peak[row] >= 0.2 * full
    assert np.all(np.abs(p.quantize_input(np.array([[1.0], [-1.0]]))) <= full)


@needs_cc
@pytest.mark.parametrize("fmt,kind", [("q15", "modal"), ("q15", "sos"), ("q31", "ss"), ("q31", "modal")])
def test_c_is_bit_exact_against_the_reference_model(fmt, kind, tmp_path):
    ctrl = _lead_lag()
    r = R.realize(ctrl, kind)
    p = F.plan(r, fmt, 1.0)
    hdr, src = c_codegen.generate_fixed(p, "ll")
    cc = build.compile_controller(hdr, src, "ll", "int16_t" if fmt == "q15" else "int32_t", 1, 1,
                                  directory=tmp_path)
    rng = np.random.default_rng(4)
    u = np.concatenate([rng.uniform(-1, 1, size=(1500, 1)), _worst_input(r, r.order, 1.0, 300),
                        np.ones((200, 1)), -np.ones((200, 1))])
    ui = p.quantize_input(u)
    ref = F.simulate_fixed(p, ui)
    y, sat = cc.run(ui)
    assert np.array_equal(y.astype(np.int64), ref.y)
    assert sat == ref.saturations == 0
    # the bounds hold: rounding noise against the quantized-coefficient system, and in total
    uq = ui * 2.0 ** -p.input_frac[0]  # the input the integers represent
    yf = p.dequantize_output(ref.y)
    assert np.max(np.abs(yf - p.quantized.simulate(uq))) <= p.noise_bound[0]
    y_ideal = r.simulate(uq)
    assert np.max(np.abs(yf - y_ideal)) <= p.noise_bound[0] + p.coefficient_error_bound[0]


@needs_cc
def test_saturating_stores_count_and_clamp_like_the_model(tmp_path):
    """A plan altered to store one state 16x too large overflows: C and model clamp and count
    identically (the guard works; the real plans never reach it)."""
    from dataclasses import replace

    r = R.realize(_lead_lag(), "ss")
    p = F.plan(r, "q15", 1.0)
    sec = p.sections[0]
    bad = replace(sec.state_rows[0], shift=sec.state_rows[0].shift - 4)
    p2 = replace(p, sections=(replace(sec, state_rows=(bad,) + sec.state_rows[1:]),))
    hdr, src = c_codegen.generate_fixed(p2, "ll", c_codegen.COptions(feedforward=True))
    cc = build.compile_controller(hdr, src, "ll", "int16_t", 1, 1, feedforward=True, directory=tmp_path)
    rng = np.random.default_rng(5)
    ui = p2.quantize_input(rng.uniform(-1, 1, size=(800, 1)))
    ff = np.full((800, 1), 30000, dtype=np.int64)
    ref = F.simulate_fixed(p2, ui, ff_int=ff)
    y, sat = cc.run(ui, ff)
    assert ref.saturations > 0
    assert sat == ref.saturations
    assert np.array_equal(y.astype(np.int64), ref.y)


def test_unrealizable_word_length_states_the_needed_bits():
    ctrl = load_design(KY)
    r = R.realize(ctrl, "ss")
    with pytest.raises(ExportError, match=r"format q15: 16-bit words are not enough .*needs (\d+) bits") as ei:
        F.plan(r, "q15", 25.0)
    import re
    bits = int(re.search(r"needs (\d+) bits", str(ei.value)).group(1))
    F.plan(r, bits, 25.0)  # the stated length works
    with pytest.raises(ExportError):
        F.plan(r, bits - 1, 25.0)  # and is the shortest


def test_unstable_quantization_is_refused():
    """A pole at 1 - 2e-5: its Q15 coefficient rounds to 1 (the pole onto the unit circle)."""
    ctrl = from_system(control.ss([[1 - 2e-5]], [[2e-5]], [[1.0]], [[0.0]], 1e-4))
    with pytest.raises(ExportError, match=r"format q15: .*needs \d+ bits; at 16 bits the quantized controller unstable"):
        F.plan(R.realize(ctrl, "ss"), "q15", 1.0)


@needs_cc
def test_stm_mimo_q31_at_25khz_is_bit_exact_and_within_its_bounds(tmp_path):
    """The 22-state 3x3 controller of seed 000: Q31 plan, C bit-exact, errors inside the bounds."""
    from piezokit.cases.stm.designs import designs

    ctrl = from_system(designs().mimo.K, rate=25_000, name="stm")
    r = R.realize(ctrl, "modal")
    p = F.plan(r, "q31", 1.0)
    hdr, src = c_codegen.generate_fixed(p, "stm")
    cc = build.compile_controller(hdr, src, "stm", "int32_t", 3, 3, directory=tmp_path)
    u = np.random.default_rng(6).uniform(-1, 1, size=(1500, 3))
    u[1000:] = np.sign(u[1000:])  # at the range's edge
    ui = p.quantize_input(u)
    ref = F.simulate_fixed(p, ui)
    y, sat = cc.run(ui)
    assert np.array_equal(y.astype(np.int64), ref.y) and sat == ref.saturations == 0
    uq = ui * 2.0 ** -np.asarray(p.input_frac, dtype=float)
    err = np.max(np.abs(p.dequantize_output(ref.y) - r.simulate(uq)), axis=0)
    assert np.all(err <= p.noise_bound + p.coefficient_error_bound)


@needs_cc
def test_fixed_point_output_saturation_matches_the_model(tmp_path):
    from piezokit.export.targets import export

    ctrl = load_design(KY, name="ky")
    res = export(ctrl, tmp_path, fmt="q31", input_range=25.0, saturation=(-10.0, 10.0), timing_steps=0)
    chk = res.report["check"]
    assert chk["bit_exact"] and chk["passed"]
    assert chk["saturations"] == chk["reference_saturations"] > 0
    lo, hi = res.plan.output_limits((-10.0, 10.0))[0]
    assert res.plan.dequantize_output(np.array([[hi]]))[0, 0] == pytest.approx(10.0, abs=1e-6)
