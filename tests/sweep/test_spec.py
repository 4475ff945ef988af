"""Sweep files: distributions drawn from the documented streams, grids, validation errors."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from piezokit.errors import ScenarioError
from piezokit.sweep import spec as S


def _spec(params: dict, **top) -> S.SweepSpec:
    data = {"scenario": "stm-raster-mimo", "samples": 400, "seed": 7, "metrics": ["max_dev_pct"],
            "parameters": params}
    data.update(top)
    return S.from_dict(data)


def _streams(seed: int, n: int):
    """The generators the docs promise: child i of SeedSequence(seed).spawn(n)."""
    return [np.random.default_rng(c) for c in np.random.SeedSequence(seed).spawn(n)]


def test_each_distribution_draws_from_its_own_stream_in_file_order():
    sp = _spec({"a": {"dist": "uniform", "low": 2.0, "high": 3.0},
                "b": {"dist": "normal", "mean": 1.0, "sd": 0.5},
                "c": {"dist": "lognormal", "median": 2.0, "sigma": 0.1},
                "d": {"dist": "integers", "low": 1, "high": 3},
                "e": {"dist": "seed"}})
    vals = S.sample_values(sp)
    for v, rng in zip(vals, _streams(7, 400)):   # independent re-draw, in file order
        assert v["a"] == rng.uniform(2.0, 3.0)
        assert v["b"] == rng.normal(1.0, 0.5)
        assert v["c"] == pytest.approx(2.0 * math.exp(0.1 * rng.standard_normal()), rel=1e-15)
        assert v["d"] == rng.integers(1, 4)
        assert v["e"] == rng.integers(0, 2**31 - 1)
    a = np.array([v["a"] for v in vals])
    assert a.min() >= 2.0 and a.max() <= 3.0
    assert set(v["d"] for v in vals) == {1, 2, 3}
    c = np.log(np.array([v["c"] for v in vals]) / 2.0)
    assert abs(np.median(c)) < 0.03 and 0.08 < c.std() < 0.12


def test_more_samples_keep_the_first_ones():
    p = {"a": {"dist": "uniform", "low": 0.0, "high": 1.0}, "s": {"dist": "seed"}}
    short = S.sample_values(_spec(p, samples=5))
    long = S.sample_values(_spec(p, samples=50))
    assert long[:5] == short
    assert S.sample_values(_spec(p, samples=50), [3, 7]) == [long[3], long[7]]


def test_grid_is_a_full_factorial_cycled_over_the_samples():
    sp = _spec({"g": {"dist": "grid", "values": [1.0, 2.0]}, "h": {"dist": "grid", "values": [10, 20, 30]},
                "u": {"dist": "uniform", "low": 0.0, "high": 1.0}}, samples=12)
    vals = S.sample_values(sp)
    pts = list(itertools.product([1.0, 2.0], [10.0, 20.0, 30.0]))
    assert [(v["g"], v["h"]) for v in vals] == pts + pts
    assert len({v["u"] for v in vals}) == 12


def test_weight_samples_the_set_the_weight_covers():
    from piezokit.design.robust import multiplicative_uncertainty_weight, uncertainty_coverage

    sp = _spec({"table1.amp_gain": {"dist": "weight", "gain_min": 0.8, "gain_max": 1.2, "delay_max": 2e-6,
                                    "delay": "delay"}})
    assert sp.param_paths() == ("table1.amp_gain", "delay")
    assert sp.relative_paths() == frozenset({"table1.amp_gain"})   # the delay is absolute (s)
    vals = S.sample_values(sp)
    k = np.array([v["table1.amp_gain"] for v in vals])
    th = np.array([v["delay"] for v in vals])
    assert k.min() >= 0.8 and k.max() <= 1.2 and th.min() >= 0 and th.max() <= 2e-6
    assert k.std() > 0.1 and th.std() > 4e-7
    w, kbar = multiplicative_uncertainty_weight(0.8, 1.2, 2e-6)
    omega = np.logspace(2, 8, 300)
    mag = np.abs(np.asarray(__import__("control").frequency_response(w, omega).frdata)).reshape(-1)
    rel = np.abs(k[:, None] * np.exp(-1j * omega[None, :] * th[:, None]) / kbar - 1)
    assert (rel <= mag[None, :] * (1 + 1e-9)).all()   # every sampled plant lies inside |w_I|
    assert uncertainty_coverage(w, 0.8, 1.2, 2e-6) >= 1.0


@pytest.mark.parametrize("params, top, fragment", [
    ({"a": {"dist": "gauss", "mean": 0, "sd": 1}}, {}, "parameters.a.dist: expected one of"),
    ({"a": {"dist": "uniform", "low": 1.0}}, {}, "parameters.a: missing key 'high'"),
    ({"a": {"dist": "uniform", "low": 1.0, "high": 1.0}}, {}, "parameters.a.high: expected > low"),
    ({"a": {"dist": "uniform", "low": 0, "high": 1, "mean": 2}}, {}, "parameters.a: unknown key 'mean'"),
    ({"a": {"dist": "normal", "mean": "x", "sd": 1}}, {}, "parameters.a.mean: expected a number"),
    ({"a": {"dist": "grid", "values": []}}, {}, "parameters.a.values: expected a non-empty list"),
    ({"a": {"dist": "weight", "gain_min": 1.2, "gain_max": 0.8}}, {}, "parameters.a.gain_max"),
    ({"a": {"dist": "weight", "gain_min": 0.8, "gain_max": 1.2, "delay_max": 1e-6}}, {}, "parameters.a.delay"),
    ({"a b": {"dist": "seed"}}, {}, "parameters: expected a dotted path"),
    ({"a": {"dist": "seed"}}, {"samples": 0}, "samples: expected an integer from 1 to 10000000"),
    ({"a": {"dist": "seed"}}, {"worst_by": "sd_z_pA"}, "worst_by: expected one of the metrics"),
    ({"a": {"dist": "seed"}}, {"limits": {"sd_z_pA": {"max": 1}}}, "limits.sd_z_pA: expected one of the metrics"),
    ({"a": {"dist": "seed"}}, {"sample": 3}, "unknown key 'sample'"),
    ({"a": {"dist": "seed"}}, {"set": {"a": 1.0}}, "path 'a' is set twice"),
])
def test_bad_sweep_files_name_the_key(params, top, fragment):
    with pytest.raises(ScenarioError, match=None) as exc:
        _spec(params, **top)
    msg = str(exc.value)
    assert fragment in msg and "\n" not in msg


@pytest.mark.parametrize("params, fragment", [
    ({"table1.xy_gainn": {"dist": "seed"}}, "parameters.table1.xy_gainn: unknown field 'xy_gainn' of StmParams"),
    ({"scenario.sim": {"dist": "seed"}}, "parameters.scenario.sim: 'sim' is a section"),
    ({"scenario.case": {"dist": "uniform", "low": 0, "high": 1}}, "parameters.scenario.case: expected a string"),
    ({"scenario.sim.lines": {"dist": "seed"}}, "unknown field 'lines' of SimSettings"),
])
def test_bad_paths_are_reported_before_anything_runs(params, fragment):
    from piezokit.sweep.run import prepare

    with pytest.raises(ScenarioError) as exc:
        prepare(_spec(params))
    assert fragment in str(exc.value)


def test_unknown_metric_is_reported_before_anything_runs():
    from piezokit.sweep.run import prepare

    with pytest.raises(ScenarioError, match="metrics: 'rms_nm' is not a metric of the stm case"):
        prepare(_spec({"scenario.sim.seed": {"dist": "seed"}}, metrics=["rms_nm"]))
