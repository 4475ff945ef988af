"""piezokit design: TOML → controller JSON + report; one-line errors on bad input."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from piezokit.cli.main import app

runner = CliRunner()


def _run(tmp_path, text, *extra):
    f = tmp_path / "d.toml"
    f.write_text(text)
    return runner.invoke(app, ["design", str(f), *extra])


def test_design_json_and_report(tmp_path):
    out = tmp_path / "k.json"
    png = tmp_path / "r.png"
    res = _run(tmp_path, """
[problem]
kind = "cantilever"
axis = "y"
[synthesis]
regularize = 1e-3
[reduce]
order = 2
[discretize]
sample_rate = 5000
method = "tustin"
""", "--out", str(out), "--report", str(png))
    assert res.exit_code == 0, res.output
    d = json.loads(out.read_text())
    assert d["order_written"] == 2 and d["sample_rate"] == 5000.0
    assert d["synthesis"]["order"] == 6 and d["synthesis"]["gamma"] == pytest.approx(1.43, rel=0.02)
    # the headline γ is the reduced controller's, not the full-order one
    assert d["gamma_written"] > d["synthesis"]["gamma"] and d["reduced"]["order"] == 2
    assert d["closed_loop_stable"] is True
    A = np.array(d["discrete"]["A"])
    assert A.shape == (2, 2) and np.max(np.abs(np.linalg.eigvals(A))) < 1
    assert np.array(d["continuous"]["B"]).shape == (2, 1)
    assert d["discrete"]["loop_stable"] is True
    assert any("control penalty" in w for w in d["warnings"])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_design_mixed_sensitivity_stdout(tmp_path):
    res = _run(tmp_path, """
[problem]
kind = "mixed_sensitivity"
plant = {num = [1.0], den = [1.0, 1.0]}
w1 = {dc_gain = 100, crossover = 1.0, hf_gain = 0.5}
w2 = 0.1
""")
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["closed_loop_stable"] and d["sample_rate"] is None and d["order_written"] == 2
    assert d["discrete"] is None and d["unstable_loops"] == []


@pytest.mark.parametrize("body,msg", [
    ('[problem]\nkind = "state_space"\nA = [[1.0, 0.0]]\nB = [[1.0]]\nC = [[1.0]]\nD = [[0.0]]\n',
     "A: expected a square matrix"),
    ('[problem]\nkind = "state_space"\nA = [[-1.0]]\nB = [[1.0, 1.0]]\nC = [[1.0], [1.0]]\nD = [[0.0]]\n',
     "D: expected shape"),
    ('[problem]\nkind = "state_space"\nA = [[-1.0]]\nB = [[1.0, 1.0]]\nC = [[1.0], [1.0]]\n'
     'D = [[0.0, 1.0], [1.0, 0.0]]\nnmeas = 2\n', "nmeas"),
    ('[problem]\nkind = "mixed_sensitivity"\nplant = {num = [1.0], den = [1.0, 1.0]}\n'
     'w1 = {dc_gain = 2.0, crossover = 1.0, hf_gain = 3.0}\n', "one gain above 1"),
    ('[problem]\nkind = "stm_siso"\naxis = "x"\n', "A2: D12"),
    ('[problem]\nkind = "nope"\n', "kind"),
])
def test_bad_input_one_line_error(tmp_path, body, msg):
    res = _run(tmp_path, body)
    assert res.exit_code == 2
    err = res.stderr.strip()
    assert err.startswith("error:") and msg in err and "\n" not in err
