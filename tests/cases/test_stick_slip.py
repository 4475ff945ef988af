"""Seed 002 case study on the virtual stick-slip axis: one run of the procedure, checked."""

import math

import numpy as np
import pytest

from piezokit import sim
from piezokit.cases.results import KINDS, ROW_KEYS
from piezokit.cases.stick_slip import reproduce
from piezokit.cases.stick_slip.plant import Bench, make_bench
from piezokit.errors import DiagramError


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
    # shortfall (reported): the stepping mode alone settles within the presliding range (< 0.5 µm),
    # not to the encoder resolution; the mixed controller does (next test)
    assert abs(x[-1] - 1000.0) < 0.5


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
