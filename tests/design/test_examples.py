"""The design files shipped in examples/design run and give verified, stable controllers."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from piezokit.cli.main import app

EXAMPLES = sorted((Path(__file__).parents[2] / "examples" / "design").glob("*.toml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_design_file(path, tmp_path):
    out = tmp_path / "k.json"
    r = CliRunner().invoke(app, ["design", str(path), "--out", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert d["closed_loop_stable"] and d["unstable_loops"] == []
    assert d["gamma_written"] is not None and d["gamma_written"] > 0
    if d.get("sample_rate"):
        a = np.array(d["discrete"]["A"], dtype=float)
        assert a.shape == (d["order_written"], d["order_written"])
        assert d["discrete"]["loop_stable"] is True


def test_examples_exist():
    assert len(EXAMPLES) >= 3
