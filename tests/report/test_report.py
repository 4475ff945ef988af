"""Figures and HTML a reader can use: legends in words, titles not cut off, metrics with a
description and a unit."""

import numpy as np
import pytest

from piezokit.errors import ParameterError
from piezokit.report.figures import signals_figure
from piezokit.report.html import Report, metric_table, write_html
from piezokit.scan.imaging import ScanImage
from piezokit.scan.render import image_figure
from piezokit.sim.result import SimulationResult


def _result(names, units):
    t = np.linspace(0, 1e-3, 11)
    return SimulationResult(time=t, signals={n: np.sin(t * (i + 1)) for i, n in enumerate(names)},
                            units=dict(zip(names, units)), final_state=None, dt=1e-4, log_every=1)


def _legend_texts(fig):
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


def test_single_axis_figures_name_every_probe_in_words():
    from piezokit.cases import single_axis as SA

    probes = list(SA.build(SA.Scenario()).build().probe_names)
    assert set(probes) <= set(SA.SIGNAL_LABELS)
    for name in probes:
        text = SA.SIGNAL_LABELS[name]
        assert "_" not in text and text != name and " " in text, (name, text)


def test_legends_use_the_labels_and_no_variable_names():
    res = _result(["z_ref", "z_p"], ["m", "m"])
    fig = signals_figure(res, [["z_ref", "z_p"]], labels={"z_ref": "reference position", "z_p": "piezo position"},
                         ylabels=("position",))
    assert _legend_texts(fig) == ["reference position", "piezo position"]
    assert fig.axes[0].get_ylabel() == "position (nm)"
    # without a label, a name is at least not shown with underscores
    fig = signals_figure(res, [["z_ref"]])
    assert _legend_texts(fig) == ["z ref"]


def _inside(inner, outer, tol=0.5):
    return (inner.x0 >= outer.x0 - tol and inner.y0 >= outer.y0 - tol
            and inner.x1 <= outer.x1 + tol and inner.y1 <= outer.y1 + tol)


@pytest.mark.parametrize("xreal, yreal, title", [
    (1e-6, 2e-6, "Topography, levelled (row lines / mean plane removed)"),  # the STM run's figure
    (1e-6, 1e-6, "raster, case III: z piezo displacement, levelled"),
    (1e-6, 1e-6, "a title much longer than the figure is wide, which must be wrapped onto more lines "
                 "rather than run past the edge"),
])
def test_image_title_is_not_clipped(xreal, yreal, title):
    img = ScanImage(data=np.random.default_rng(0).normal(size=(16, 16)) * 1e-9, xreal=xreal, yreal=yreal)
    fig = image_figure(img, title=title)
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    box = fig.bbox
    texts = [t for t in fig.texts + [ax.title for ax in fig.axes]
             if t.get_text().replace("\n", " ") == title]
    assert len(texts) == 1, "the title is drawn once"
    tb = texts[0].get_window_extent(r)
    assert _inside(tb, box), (tb, box)  # not cut by the figure's edge
    for ax in fig.axes:  # nor hidden by the image or its colour bar
        ab = ax.get_window_extent(r)
        overlap = min(tb.x1, ab.x1) - max(tb.x0, ab.x0) > 0.5 and min(tb.y1, ab.y1) - max(tb.y0, ab.y0) > 0.5
        assert not overlap, (tb, ab)


def test_metric_table_gives_description_and_unit():
    t = metric_table("Tracking", {"rms_error_nm": 1.5, "steps": 11},
                     {"rms_error_nm": ("RMS position error", "nm"), "steps": ("simulated steps", "")})
    assert t.header == ("quantity", "value", "unit", "key in metrics.json")
    assert t.rows == (("RMS position error", 1.5, "nm", "rms_error_nm"), ("simulated steps", 11, "", "steps"))


def test_metric_without_description_is_an_error():
    with pytest.raises(ParameterError, match=r"metrics: no description and unit for new_metric"):
        metric_table("Tracking", {"new_metric": 1.0}, {})


def test_report_html_shows_description_and_unit(tmp_path):
    t = metric_table("Tracking", {"rms_error_nm": 1.5}, {"rms_error_nm": ("RMS position error", "nm")})
    html = write_html(Report(title="x", tables=(t,)), tmp_path / "r.html").read_text()
    assert "<td>RMS position error</td><td>1.5</td><td>nm</td><td>rms_error_nm</td>" in html


def test_single_axis_report_describes_every_metric(tmp_path):
    """The written report has a description and unit for each metrics.json key."""
    import json
    from importlib import resources

    from typer.testing import CliRunner

    from piezokit.cases import single_axis as SA
    from piezokit.cli.main import app

    text = resources.files("piezokit.scenarios").joinpath("single-axis-raster.toml").read_text()
    sc = tmp_path / "s.toml"
    sc.write_text(text.replace("duration = 0.05 ", "duration = 0.002 "))
    out = tmp_path / "run"
    r = CliRunner().invoke(app, ["run", str(sc), "--out", str(out)])
    assert r.exit_code == 0, r.output
    metrics = json.loads((out / "metrics.json").read_text())
    html = (out / "report.html").read_text()
    for key in metrics:
        desc, unit = SA.METRICS[key]
        assert f">{desc}</td>" in html.replace("&#x27;", "'") and f"<td>{key}</td>" in html, key
        assert unit or key == "steps"
