"""The common row schema of every case study and its one renderer (text, HTML, JSON, docs)."""

import json
import math

import pytest

from piezokit.cases import results as RS
from piezokit.cases.results import KINDS, ROW_KEYS, Quantity, StepResult
from piezokit.errors import ParameterError
from piezokit.report.html import Report, write_html


def _rows():
    return [Quantity("a within 5 %", 1.05, 1.0, "µm"),
            Quantity("b within 20 %", 0.8, 1.0, "ms", "note | with a pipe"),
            Quantity("c off by 2x", 2.0, 1.0, "%"),
            Quantity("d no paper", 3.0, None, ""),
            Quantity("e paper zero", 0.1, 0.0, "%"),
            Quantity("f calibrated", 17.0, 17.0, "%", kind="calibrated"),
            Quantity("g design-fixed", 1.44, 1.43, "", kind="design-fixed"),
            Quantity("h not finite", math.nan, 4.0, ""),
            Quantity("i not identifiable", 5.0, 1.0, "", kind="not-identifiable")]


def test_row_has_the_six_fields_in_order():
    d = Quantity("x", 1, 2, "µm", "why", kind="calibrated").to_dict()
    assert tuple(d) == ROW_KEYS == ("name", "ours", "paper", "unit", "kind", "note")
    assert d == {"name": "x", "ours": 1.0, "paper": 2.0, "unit": "µm", "kind": "calibrated", "note": "why"}
    assert Quantity("x", math.inf, None, "").to_dict()["ours"] is None      # JSON has no inf


@pytest.mark.parametrize("kw, field", [
    (dict(name="", ours=1.0, paper=None, unit=""), "name"),
    (dict(name="x", ours="a lot", paper=None, unit=""), "ours"),
    (dict(name="x", ours=1.0, paper=math.nan, unit=""), "paper"),
    (dict(name="x", ours=1.0, paper=None, unit=3), "unit"),
    (dict(name="x", ours=1.0, paper=None, unit="", kind="measured"), "kind"),
])
def test_bad_rows_are_refused_naming_the_field(kw, field):
    with pytest.raises(ParameterError, match=field):
        Quantity(**kw)


def test_step_result_add_passes_the_kind():
    s = StepResult()
    s.add("x", 1.0, 1.0, "", kind="design-fixed")
    s.add("y", 1.0, None, "")
    assert [q.kind for q in s.quantities] == ["design-fixed", "predicted"]


def test_summary_counts_only_predicted_rows_with_a_paper_number():
    s = RS.summarize(_rows())
    # independent count: deviations 0.05, 0.2, 1.0 are scored; d (no paper), e (paper 0), h (nan),
    # i (not identifiable) are not
    assert s == {"rows": 9, "predicted": 6, "calibrated": 1, "design-fixed": 1, "not-identifiable": 1,
                 "predicted_with_paper": 3,
                 "predicted_within_10pct": 1, "predicted_within_25pct": 2, "predicted_paper_zero": 1}
    assert "1 within 10 %" in RS.summary_text(s) and "2 within 25 %" in RS.summary_text(s)


def test_text_table_shows_the_kinds_apart():
    text = RS.text_table(_rows())
    lines = text.splitlines()
    heads = [i for i, line in enumerate(lines) if line.split(":")[0] in KINDS]
    assert [lines[i].split(":")[0] for i in heads] == list(KINDS)
    i_cal, i_fix = heads[1], heads[2]
    assert any("f calibrated" in line for line in lines[i_cal:i_fix])
    assert not any("f calibrated" in line for line in lines[:i_cal])
    assert any("g design-fixed" in line for line in lines[i_fix:heads[3]])
    assert any("i not identifiable" in line for line in lines[heads[3]:])
    assert lines[-1] == RS.summary_text(RS.summarize(_rows()))


def test_html_tables_one_per_kind_and_the_summary(tmp_path):
    tables = RS.quantity_tables(_rows())
    assert [t.title.split(" ")[0] for t in tables] == ["Predicted", "Calibrated", "Design-fixed", "Not-identifiable",
                                                       "Summary"]
    assert len(tables[0].rows) == 6 and tables[1].rows[0][0] == "f calibrated"
    html = write_html(Report("t", tables=tables), tmp_path / "r.html").read_text(encoding="utf-8")
    assert "g design-fixed" in html and "predicted_within_25pct" in html


def test_markdown_escapes_pipes_and_update_doc_keeps_the_prose(tmp_path):
    md = RS.markdown_tables(_rows())
    assert "note \\| with a pipe" in md
    for line in md.splitlines():
        if line.startswith("| b within"):
            assert line.replace("\\|", "").count("|") == 7      # six cells
    page = tmp_path / "case.md"
    page.write_text(f"# Title\n\nprose before\n\n{RS.DOC_BEGIN}\nold table\n{RS.DOC_END}\n\nprose after\n",
                    encoding="utf-8")
    doc = RS.case_result(case="c", seed="009", quantities=_rows(), wall_time_s=1.0, report="report.html")
    RS.update_doc(page, json.loads(json.dumps(doc)))
    text = page.read_text(encoding="utf-8")
    assert "old table" not in text and "prose before" in text and text.endswith("prose after\n")
    assert "| f calibrated | 17 | 17 |" in text
    RS.update_doc(page, doc)                                   # idempotent: markers kept
    assert page.read_text(encoding="utf-8") == text


def test_update_doc_refuses_a_page_without_markers(tmp_path):
    page = tmp_path / "case.md"
    page.write_text("# no markers\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="expected one"):
        RS.update_doc(page, RS.case_result(case="c", seed="0", quantities=[], wall_time_s=0.0, report=""))


def test_json_round_trip_and_schema_check():
    doc = RS.case_result(case="c", seed="009", quantities=_rows(), wall_time_s=1.0, report="report.html")
    back = RS.quantities_from_json(json.loads(json.dumps(doc))["quantities"])
    assert [q.to_dict() for q in back] == doc["quantities"]
    assert doc["summary"] == RS.summarize(_rows())
    with pytest.raises(ParameterError, match=r"quantities\[0\]"):
        RS.quantities_from_json([{"name": "x", "ours": 1.0}])
    with pytest.raises(ParameterError, match="kind"):
        RS.quantities_from_json([dict(doc["quantities"][0], kind="guessed")])
    with pytest.raises(ParameterError, match="Quantity rows"):
        RS.case_result(case="c", seed="0", quantities=[{"name": "x"}], wall_time_s=0.0, report="")

