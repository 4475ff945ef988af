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


def test_reused_diagrams_give_the_rows_of_a_rebuild_sample_by_sample():
    """Every Table 1 field perturbed at once (so a Table 1 reading of build_diagram missing
    from stm_plant_blocks changes a sample), both controllers, with and without a loop delay:
    the kept diagram re-parameterized per sample equals the per-sample rebuild, bit for bit."""
    import dataclasses as dc

    import numpy as np
    from threadpoolctl import threadpool_limits

    from piezokit.sweep.targets import DIAGRAMS, StmCase

    sc = _sc()
    new, old = StmCase(), StmCase(reuse=False)
    base = new.base(sc)
    fields = [f.name for f in dc.fields(base.table1) if isinstance(getattr(base.table1, f.name), float)]
    assert len(fields) >= 16
    rng = np.random.default_rng(5)
    hits = DIAGRAMS.hits
    with threadpool_limits(1):
        for i in range(8):      # 4 structures (case x delay), each met twice
            t1 = dc.replace(base.table1, **{f: getattr(base.table1, f) * rng.uniform(0.9, 1.1) for f in fields})
            s = dc.replace(sc, case="II" if i % 2 else "III", sim=dc.replace(sc.sim, seed=i))
            t = dc.replace(base, scenario=s, table1=t1, delay=1e-6 if (i // 2) % 2 else 0.0)
            a, b = new.evaluate(t), old.evaluate(t)
            assert a.keys() == b.keys()
            assert all(a[k] == b[k] for k in a), (i, {k: (a[k], b[k]) for k in a if a[k] != b[k]})
    assert DIAGRAMS.hits - hits >= 4        # the re-parameterized path ran, not only rebuilds
