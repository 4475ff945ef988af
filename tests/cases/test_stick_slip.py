"""Seed 002 case study on the virtual stick-slip axis: one run of the procedure, checked."""

import math

import numpy as np
import pytest

from piezokit import sim
from piezokit.cases.results import KINDS, ROW_KEYS
from piezokit.cases.stick_slip import reproduce, stepping
from piezokit.cases.stick_slip.plant import Bench, make_bench
from piezokit.errors import DiagramError, ParameterError, SynthesisError


@pytest.fixture(scope="module")
def case():
    steps, quantities = reproduce.run()
    return steps, {q.name: q for q in quantities}


def test_procedure_cannot_read_plant_internals():
    b = make_bench()
    assert isinstance(b, Bench)
    with pytest.raises(AttributeError):
        b.__dict__  # noqa: B018 - slots only: no plant object hangs off the bench
    public = {n for n in dir(b) if not n.startswith("_")}
    assert public == {"sample_rate", "plant_step", "resolution", "voltage_range", "amplifier_gain",
                      "sawtooth_max_amplitude", "sawtooth_max_frequency", "sawtooth_ramp", "experiments",
                      "dt", "measure", "run_loop"}

    def probe_internal(w):
        class FakePort:
            class block:
                name = "p_slider"
        w.probe(FakePort(), "x")

    with pytest.raises(DiagramError):
        b.run_loop(probe_internal, 1e-4)

    with pytest.raises(DiagramError):
        b.run_loop(lambda w: w.add(sim.Delay(4e-5, "d")), 1e-4)


@pytest.mark.slow
def test_identified_resonances_match_measured_frf(case):
    steps, _ = case
    d = steps["presliding"].data
    res = d["rational"].resonances_hz
    # each identified resonance is a peak of the measured H1 estimate (within one FRF bin + 2 %)
    peaks = d["frf_peaks"]
    df = d["frf"].frequency[1] - d["frf"].frequency[0]
    for f in (3652.0, 6761.0):
        near = res[np.argmin(np.abs(res - f))]
        assert abs(near - f) / f < 0.02
        assert np.min(np.abs(peaks - near)) < max(df, 0.02 * near)
    first = res[np.argmin(np.abs(res - 2061.0))]
    assert abs(first - 2061.0) / 2061.0 < 0.08   # the bristle mode softens with amplitude


@pytest.mark.slow
def test_hinf_design_is_robust(case):
    _, q = case
    assert q["robust stability ‖W_I T‖∞ (< 1: robust)"].ours < 1.0
    assert q["W_I coverage of the uncertainty set (≥ 1 covers)"].ours >= 0.99
    assert 1.0 < q["§3.2.3 γ_x of the H∞ design"].ours < 5.0
    assert q["25 kHz Tustin controller: sampled loop stable (1 = yes)"].ours == 1.0
    assert q["Fig 12 H∞ step 1 µm: static error"].ours < 2.0


@pytest.mark.slow
def test_stepping_reaches_1_mm(case):
    steps, q = case
    res = steps["stepping"].data["runs"][1000.0]
    x = res["x"].ravel()
    assert math.isfinite(q["Fig 20 f/u step 1 mm: response time (5 %)"].ours)
    # the searched gains settle the 1 mm step within the tuning criterion (< 50 nm over the last
    # 3 ms); the earlier 3 × 2 grid stopped at K_f = 2e4 Hz/µm and settled ~300 nm off
    assert q["Fig 20 f/u step 1 mm: max |error| over the last 3 ms"].ours < 50.0
    assert abs(x[-1] - 1000.0) < 0.05


@pytest.mark.slow
def test_gain_search_keeps_a_feasible_trial(case):
    steps, q = case
    tu = steps["stepping"].data["tuning"]
    assert tu.best.feasible
    assert tu.best.final_error == min(t.final_error for t in tu.trials if t.feasible)
    stages = {t.stage for t in tu.trials}
    assert stages == {"coarse", "refine"}
    for t in tu.trials:   # every trial inside the derived box
        assert tu.ku_range[0] * (1 - 1e-9) <= t.ku <= tu.ku_range[1] * (1 + 1e-9)
        assert tu.kf_range[0] * (1 - 1e-9) <= t.kf <= tu.kf_range[1] * (1 + 1e-9)
    # no gains can beat the bench's full stepping speed on 1 mm
    assert (q["Fig 20 f/u step 1 mm: response time (5 %)"].ours
            >= q["1 mm response-time bound from the stepping speed"].ours)


def test_gain_ranges_follow_the_law_and_the_bench():
    b = make_bench()
    (ku_lo, ku_hi), (kf_lo, kf_hi) = stepping.gain_ranges(b, 0.025)
    assert ku_lo == pytest.approx(0.2) and ku_hi == pytest.approx(20.0)   # 1/(20 a0) = 2 V/µm
    assert kf_lo == pytest.approx(200.0) and kf_hi == pytest.approx(4e6)  # 20 kHz / 100 µm, / 5 nm
    with pytest.raises(ParameterError, match="a0"):
        stepping.gain_ranges(b, -1.0)


@pytest.mark.slow
def test_gain_search_raises_when_nothing_meets_the_criterion():
    # a0 = 2.5 µm/V (100× the real slope) puts the K_u box at [0.002, 0.2] V/µm: amplitudes too
    # small to step the last micrometres, so no trial settles within 50 nm
    with pytest.raises(SynthesisError, match="tune_gains: no"):
        stepping.tune_gains(make_bench(), 2.5, coarse=2, max_refine=0)


@pytest.mark.slow
def test_armax_finds_the_three_resonances(case):
    _, q = case
    for i, f0 in enumerate((2061.0, 3652.0, 6761.0)):
        assert abs(q[f"Fig 3b resonance {i + 1} (ARMAX poles)"].ours - f0) / f0 < 0.05


@pytest.mark.slow
def test_scanning_after_switch_reaches_encoder_resolution(case):
    _, q = case
    assert q["Fig 26 resolution with scanning (mixed, RMS error after switch)"].ours < 5.0
    assert (q["Fig 26 resolution stepping only (RMS error, same window)"].ours
            > 5 * q["Fig 26 resolution with scanning (mixed, RMS error after switch)"].ours)


@pytest.mark.slow
def test_internal_model_switch_has_smaller_transient(case):
    _, q = case
    assert (q["Fig 25 vibration (I) at the switch, with internal model"].ours
            < q["vibration (I) without internal model (K starts cold)"].ours)
    # what the switch itself adds beyond the stepping error it inherits: below the paper's 80 nm
    # with the internal model, and less than a cold start adds
    added = q["vibration (I) added by the switch, with internal model"].ours
    assert added < 80.0
    assert added < q["vibration (I) added by the switch, K starts cold"].ours


@pytest.mark.slow
def test_stepping_only_resolution_within_twice_the_paper(case):
    _, q = case
    assert q["Fig 26 resolution stepping only (RMS error, same window)"].ours <= 2 * 25.0


@pytest.mark.slow
def test_json_has_every_quantity(tmp_path, case):
    import json

    from piezokit.cases.results import Quantity  # noqa: F401

    _, q = case
    names = {"Fig 3b resonance 1 (ARMAX poles)", "§3.1.3 mean slope a0", "§3.2.3 γ_x of the H∞ design",
             "Fig 20 f/u step 1 mm: response time (5 %)", "Fig 20 f/u step 100 µm: response time (5 %)",
             "Fig 20 f/u step 50 µm: response time (5 %)", "Fig 20 f/u step 5 µm: response time (5 %)",
             "Fig 25 vibration (I) at the switch, with internal model",
             "Fig 26 resolution with scanning (mixed, RMS error after switch)",
             "Fig 26 resolution stepping only (RMS error, same window)"}
    assert names <= set(q)
    for v in q.values():
        d = v.to_dict()
        assert tuple(d) == ROW_KEYS and d["kind"] in KINDS
        json.dumps(d)
    assert q["Fig 3b resonance 1 (ARMAX poles)"].kind == "calibrated"
    assert q["Fig 20 f/u step 1 mm: response time (5 %)"].kind == "predicted"


@pytest.mark.slow
def test_short_step_response_times_are_set_by_the_coast(case):
    _, q = case
    # 100 and 50 µm: the travel into the 5 % band is within 30 % of the paper's response time;
    # the rest of ours is the way back from an overshoot wider than the band (reported shortfall)
    for lab, step, paper in (("100 µm", 100.0, 3.8), ("50 µm", 50.0, 2.5)):
        first = q[f"Fig 20 f/u step {lab}: first entry into the 5 % band"].ours
        assert abs(first - paper) / paper < 0.3
        assert q[f"Fig 20 f/u step {lab}: overshoot"].ours > 0.05 * step
        assert q[f"Fig 20 f/u step {lab}: response time (5 %)"].ours > first
    # 5 µm: the travel is faster than the paper's response (0.7 against 2.4 ms) and the slider
    # overshoots by half the step, so the response time is again the way back (3.9 ms with the
    # second-order engine; 2.4 ms with the first-order one: this step is sensitive to where the
    # last slip lands, see docs/cases/stick_slip.md)
    first5 = q["Fig 20 f/u step 5 µm: first entry into the 5 % band"].ours
    assert first5 < 2.4
    assert q["Fig 20 f/u step 5 µm: overshoot"].ours > 0.05 * 5.0
    assert q["Fig 20 f/u step 5 µm: response time (5 %)"].ours > first5


@pytest.mark.slow
def test_precision_and_no_overshoot_exclude_each_other_on_this_bench(case):
    """Why the 100 µm and 50 µm response times are long: the slider coasts further than their
    5 % band after a full-speed drive stops, every precise trial of the search overshoots by more
    than that band, and every trial that does not leaves more than 50 nm."""
    _, q = case
    coast = q["open-loop coasting after a full-speed drive stops"].ours
    assert coast > 0.05 * 100.0
    assert q["f/u gain search: least 1 mm overshoot of the trials within 50 nm"].ours > 0.05 * 100.0
    assert q["f/u gain search: least final error of the trials overshooting < 5 µm"].ours > 50.0
    for lab in ("100 µm", "50 µm"):
        assert q[f"Fig 20 f/u step {lab}: overshoot"].ours > 0.9 * coast


def test_coasting_checks_its_times():
    with pytest.raises(ParameterError, match="t_stop"):
        stepping.coasting(make_bench(), t_stop=0.02, duration=0.01)


@pytest.mark.slow
def test_scanning_response_time_follows_the_local_slope(case):
    """The same K_d is slower on the minimal slope a_m than on a0 and a_M (linear model): the
    bench's 500 nm step, taken after a reversal, lies between a0 and a_m; on a0 the design is
    already slower than the paper's 1.2 ms (our weights, the paper does not print its own)."""
    _, q = case
    name = "Fig 12 H∞ step on the linear model, {}: response time (5 %)"
    t_m, t_0, t_M = (q[name.format(k)].ours for k in ("minimal slope a_m", "mean slope a0", "maximal slope a_M"))
    assert t_M < t_0 < t_m
    assert t_0 > 1.3 * 1.2
    t500 = q["Fig 12 H∞ step 500 nm: response time (5 %)"].ours
    assert t_0 < t500 < t_m


@pytest.mark.slow
def test_switch_transient_is_the_inherited_stepping_error(case):
    """Vibration (I) is the error the stepping loop hands over: the peak after the switch exceeds
    the error at the switching sample by less than two encoder counts, and the scanning loop
    removes it within a few ms."""
    _, q = case
    peak = q["Fig 25 vibration (I) at the switch, with internal model"].ours
    start = q["tracking error at the switching sample, with internal model"].ours
    assert 0.0 <= peak - start < 10.0
    assert q["time for the scanning loop to bring |x_s − x_r| within 20 nm after the switch"].ours < 10.0
