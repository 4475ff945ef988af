"""The imaging case's settings (no simulation; the CLI test runs a small frame end to end)."""

import math

import numpy as np
import pytest

from piezokit import scan
from piezokit.cases.stm import imaging as I
from piezokit.errors import ParameterError
from piezokit.scenarios import load


def test_default_scenario_file_matches_the_dataclass_defaults():
    _, sc = load("stm-imaging")
    assert sc == I.Scenario(title=sc.title)


def test_frame_scans_share_one_duration_and_the_raster_lines_sit_in_the_rows():
    f = I.Frame()
    assert f.duration == pytest.approx(128 / 50.0)
    for kind in ("spiral", "lissajous"):
        assert f.trajectory(kind).duration == pytest.approx(f.duration)
    assert f.trajectory("raster").duration == pytest.approx(f.duration + 1 / 50.0)  # + the lead-in line
    r = f.raster()
    _, yc = f.grid().centers()
    # one lead-in line below the frame, then one line per image row
    np.testing.assert_allclose(r.line_positions()[1:], yc, atol=1e-21)
    assert r.line_positions()[0] == pytest.approx(yc[0] - f.size / f.pixels)
    img = scan.ScanImage(np.arange(129 * 4.0).reshape(129, 4), xreal=f.size, yreal=f.size * 129 / 128,
                         x0=-f.size / 2, y0=-f.size / 2 - f.size / 128)
    out = I.drop_lead_in(img)
    assert out.data.shape == (128, 4) and out.y0 == pytest.approx(-f.size / 2) and out.yreal == pytest.approx(f.size)
    g = out.grid
    assert (g.nx, g.ny) == (4, 128) and g.x0 == f.grid().x0 and g.y0 == pytest.approx(f.grid().y0)
    # 128 px over 10 nm: at least two pixels per lattice row (0.213 nm), which 20 nm would not give
    assert 2 * f.size / f.pixels < math.sqrt(3) / 2 * 0.246e-9 < 2 * 20e-9 / f.pixels


def test_sample_is_lattice_steps_and_vacancies():
    s = I.Sample()
    surf = s.surface(10e-9)
    kinds = [type(p).__name__ for p in surf.parts]
    assert kinds == ["HexagonalLattice", "Terraces", "PointDefects"]
    assert surf.parts[1].step_height == pytest.approx(scan.STEP_HEIGHTS["hopg"])
    assert np.all(surf.parts[2].amplitude < 0)


@pytest.mark.parametrize("kwargs, match", [
    ({"cases": ["IV"]}, "cases"), ({"cases": ["II", "II"]}, "cases"), ({"cases": []}, "cases"),
    ({"trajectories": ["zigzag"]}, "trajectories"),
])
def test_scenario_errors_name_the_field(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        I.Scenario(**kwargs)


def test_frame_and_sample_errors():
    with pytest.raises(ParameterError, match="fill"):
        I.Frame(fill="none")
    with pytest.raises(ParameterError, match="step_material"):
        I.Sample(step_material="cu111")
    with pytest.raises(ParameterError, match="trajectory"):
        I.Frame().trajectory("zigzag")
