"""Seed 000 case study: cases I/II/III on shortened scans, the image, the reproduction."""

import dataclasses as dc
import json

import numpy as np
import pytest

from piezokit import scenarios
from piezokit.cases.stm import reproduce as RP
from piezokit.cases.stm import scenario as S

from _schema import check_case_document


def _run(name, duration, **scan):
    _, sc = scenarios.load(name)
    if scan:
        sc = dc.replace(sc, scan=dc.replace(sc.scan, **scan))
    return S.simulate(sc, duration=duration).metrics


@pytest.mark.slow
@pytest.mark.parametrize("traj", ["raster", "lissajous"])
def test_mimo_keeps_the_current_in_band_and_beats_siso(traj):
    m1 = _run(f"stm-{traj}-siso-nocoupling", 0.25)
    m2 = _run(f"stm-{traj}-siso", 0.25)
    m3 = _run(f"stm-{traj}-mimo", 0.25)
    assert m1["in_band"] > 0.999                    # 7.18 pA of white noise: 5 % is 3.5 sigma
    assert m2["in_band"] < 0.95 and m2["max_dev_pct"] > 10.0  # case II leaves the ±5 % band
    assert m3["in_band"] > 0.9999                   # raster corners included (noise tails only)
    assert m3["sd_z_pA"] < 0.3 * m2["sd_z_pA"]      # full runs: 86 / 66 / 89 % improvement
    for m in (m1, m2, m3):
        assert m["mae_x_pct"] < 1.0 and m["mae_y_pct"] < 1.0
    for m in (m1, m3):  # case II: the SISO z loop trails the couplings' 2 G_cc DC tilt (eq 5)
        assert abs(m["mean_i_nA"] - 0.5) < 0.005, m["case"]


def test_topographic_image_correlates_with_the_surface(tmp_path):
    """Raster over a spatial sinusoid (λ = 2πv/ω), case I: the z piezo image reproduces it.
    (With cross-coupling the z piezo also follows z_zx + z_zy, nanometres against the 0.5 Å
    surface: the image then shows the coupling, which is what a real scanner would record.)"""
    _, sc = scenarios.load("stm-raster-siso-nocoupling")
    sc = dc.replace(sc, scan=dc.replace(sc.scan, lines=6, line_rate=40.0),
                    surface=dc.replace(sc.surface, kind="sinusoid"),
                    image=dc.replace(sc.image, pixels=32))
    summ = S.run(sc, tmp_path / "run")
    assert summ.metrics["image_correlation"] > 0.9
    for f in ("report.html", "metrics.json", "signals.h5", "scan.png", "topography.png", "topography.gwy"):
        assert (tmp_path / "run" / f).exists(), f
    from piezokit.io.gwy import load_gwy

    imgs = load_gwy(tmp_path / "run" / "topography.gwy")
    h = next(iter(imgs.values()))
    # raster images have one row per scan line, rows centred on the lines: 6 rows of 0.4 um
    assert h.units_z == "m" and h.xreal == pytest.approx(1e-6) and h.yreal == pytest.approx(6 * 2e-6 / 5)


@pytest.mark.slow
def test_reproduce_shortened_writes_report_and_json(tmp_path):
    res = RP.reproduce(tmp_path, as_json=True, scan_duration=0.05)
    check_case_document(res)
    rows = {q["name"]: q for q in res["quantities"]}
    for traj in ("raster", "spiral", "lissajous"):
        for case in ("I", "II", "III"):
            for label in ("MAE x (eq 27)", "MAE y (eq 27)", "current SD (eq 28)"):
                q = rows[f"{traj}, case {case}: {label} (Table {2 + ('raster', 'spiral', 'lissajous').index(traj)})"]
                assert q["paper"] == RP.PAPER[(traj, case)][("MAE x (eq 27)", "MAE y (eq 27)",
                                                              "current SD (eq 28)").index(label)]
        assert f"{traj}: current SD improvement, case III over II (§VI)" in rows
    assert rows["current step 0.25 → 0.5 nA, linear design loop (eq 13): overshoot (Fig 16)"]["ours"] < 5.0
    # the true current of the nonlinear engine: < 5 % overshoot, settled within 0.5 ms (paper 0.2 ms)
    assert rows["current step 0.25 → 0.5 nA, nonlinear engine, true i_t: overshoot (Fig 16)"]["ours"] < 5.0
    assert rows["current step 0.25 → 0.5 nA, nonlinear engine, true i_t: 2 % settling (Fig 16)"]["ours"] <= 0.5
    # the band row is the exact count, never a share rounded to 100 %
    for traj in ("raster", "spiral", "lissajous"):
        q = rows[f"{traj}, case III: time with the current outside ±5 %"]
        k, n = (int(w) for w in q["note"].split(" logged")[0].split(" of "))
        assert n > 0 and q["ours"] == pytest.approx(100 * k / n, abs=0, rel=1e-15)
        assert f"{traj}, case III: largest deviation of the current from 0.5 nA" in rows
        assert rows[f"{traj}, case III: MAE x, % of the x range"]["ours"] < 1.0
    assert rows["continuous MIMO loop: delay margin (one delay on every control)"]["ours"] > 1.0
    # the z loop crosses over at 60 kHz: no digital version at the paper-era 25/100 kHz, one from
    # several hundred kHz (the exact threshold moves with the controller's last digits)
    for delay in ("0 samples", "1 sample"):
        rate = rows[f"digital SISO z loop, K by tustin, {delay} of computation delay: lowest stable sample rate"]
        assert 200.0 <= rate["ours"] <= 2000.0
    assert json.loads((tmp_path / "results.json").read_text(encoding="utf-8"))["quantities"] == res["quantities"]
    html = (tmp_path / "report.html").read_text()
    for f in ("fig_raster_caseIII.png", "step.png", "topography_spiral.png"):
        assert (tmp_path / f).exists() and f in html
    assert (tmp_path / "topography_lissajous.gwy").exists()


@pytest.mark.slow
def test_noise_level_of_the_scenarios_is_the_case_one_calibration():
    """The scenarios' noise level is what bisection on raster case I (7.18 pA, Table 2) finds;
    the calibration is seeded, so it is reproducible, and a target outside the bracket is an
    error naming the argument."""
    from piezokit.cases.stm import calibrate as C
    from piezokit.errors import ParameterError

    _, sc = scenarios.load("stm-raster-siso-nocoupling")
    cal = C.calibrate_noise(duration=0.1, lower=1e-7, upper=1e-5, rtol=0.01)
    assert abs(cal.sd_pA / 7.18 - 1) <= 0.01
    assert abs(cal.noise_asd / sc.plant.noise_asd - 1) < 0.05
    assert sc.plant.noise_bandwidth == 0.0          # white, as eq 14 prints it
    with pytest.raises(ParameterError, match="target_sd_pA"):
        C.calibrate_noise(1e4, duration=0.02, lower=1e-7, upper=1e-6)
    with pytest.raises(ParameterError, match="trajectory"):
        C.case_one_sd(1e-6, trajectory="zigzag")


def test_a_run_gives_the_same_current_with_one_and_two_blas_threads():
    """Designs (pinned synthesis) and engine together: the logged current is bit-identical."""
    from threadpoolctl import threadpool_limits

    from piezokit.cases.stm.designs import designs

    _, sc = scenarios.load("stm-raster-mimo")
    out = []
    try:
        for n in (1, 2):
            designs.cache_clear()
            with threadpool_limits(limits=n):
                out.append(S.simulate(sc, duration=0.02).result["i_t"].copy())
    finally:
        designs.cache_clear()
    assert np.array_equal(out[0], out[1])
