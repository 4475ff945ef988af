"""Sweep targets: dotted-path overrides, and the STM sample that reduces to a plain run."""

from __future__ import annotations

from dataclasses import replace

import pytest

from piezokit import scenarios
from piezokit.errors import ScenarioError
from piezokit.sweep.targets import CASES, override


def _sc():
    _, sc = scenarios.load("stm-raster-mimo")
    return replace(sc, sim=replace(sc.sim, settle=0.0005, duration=0.001))


def test_override_sets_nested_fields_and_relative_factors():
    t = CASES["stm"].base(_sc())
    t2 = override(t, "table1.xy_gain", 1.1, "p", relative=True)
    assert t2.table1.xy_gain == pytest.approx(235.0 * 1.1, rel=1e-15) and t.table1.xy_gain == 235.0
    assert override(t, "scenario.sim.seed", 17.0, "p").scenario.sim.seed == 17     # a float column back to int
    with pytest.raises(ScenarioError, match="p: relative = true needs a number field, 'case' is a string"):
        override(t, "scenario.case", 1.1, "p", relative=True)
    with pytest.raises(ScenarioError, match="p: scenario.plant.gap|gap: expected a positive number"):
        override(t, "scenario.plant.gap", -1e-9, "p")
    assert override(t, "scenario.plant.gap", -1e-9, "p", validate=False) is t


def test_nominal_sample_is_the_plain_run_and_delays_are_whole_steps():
    from piezokit.cases.stm.scenario import simulate
    from threadpoolctl import threadpool_limits

    ad = CASES["stm"]
    sc = _sc()
    t = ad.base(sc)
    with threadpool_limits(1):
        plain = simulate(sc).metrics
        swept = ad.evaluate(t)
    for k in ("mae_x_pct", "sd_z_pA", "max_dev_pct", "in_band"):
        assert swept[k] == plain[k], k
    assert swept["loop_delay_s"] == 0.0
    _, d = ad._plant(replace(t, delay=2.6e-6))
    assert d == pytest.approx(3e-6, rel=1e-12)
    with threadpool_limits(1):
        late = ad.evaluate(replace(t, delay=2.6e-6))
    assert late["loop_delay_s"] == pytest.approx(3e-6) and late["max_dev_pct"] != plain["max_dev_pct"]
