"""``piezokit reproduce all``: the four cases in one document in the common schema, and
``--docs`` regenerating the tables of ``docs/cases/*.md`` (the cases are faked: the real runs
take minutes; ``tests/cases`` checks each case's own document)."""

import json

from typer.testing import CliRunner

from piezokit.cases import results as RS
from piezokit.cases.results import Quantity
from piezokit.cli.main import app
from piezokit.cli.reproduce import CASES, doc_page

runner = CliRunner()


def _fake(case, rows, calls):
    def reproduce(out_dir, *, as_json=False):
        calls.append(case)
        (out_dir / "report.html").write_text("<html></html>")
        return RS.write_results(out_dir, case=case, seed="00x", started=0.0, report=out_dir / "report.html",
                                quantities=rows, as_json=as_json)

    return reproduce


def _install(monkeypatch, calls):
    import importlib

    rows = {name: [Quantity(f"{name} row within 5 %", 1.05, 1.0, "µm"),
                   Quantity(f"{name} row off", 3.0, 1.0, "ms"),
                   Quantity(f"{name} calibrated", 2.0, 2.0, "%", kind="calibrated")] for name in CASES}
    for name, mod in CASES.items():
        monkeypatch.setattr(importlib.import_module(mod), "reproduce", _fake(name, rows[name], calls))
    return rows


def test_all_prints_one_document_in_the_common_schema(tmp_path, monkeypatch):
    calls = []
    _install(monkeypatch, calls)
    out = tmp_path / "rep"
    r = runner.invoke(app, ["reproduce", "all", "--json", "--out", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert calls == list(CASES) and [c["case"] for c in doc["cases"]] == list(CASES)
    for c in doc["cases"]:
        assert c["report"] == str(out / c["case"] / "report.html")
        assert (out / c["case"] / "results.json").is_file()
        assert all(tuple(q) == RS.ROW_KEYS for q in c["quantities"])
    # 4 cases × (2 predicted scored, 1 within 10 %, 1 calibrated)
    s = doc["summary"]
    assert (s["rows"], s["predicted"], s["calibrated"], s["predicted_within_10pct"],
            s["predicted_within_25pct"]) == (12, 8, 4, 4, 4)


def test_docs_tables_are_regenerated_and_the_prose_kept(tmp_path, monkeypatch):
    calls = []
    _install(monkeypatch, calls)
    docs = tmp_path / "docs"
    docs.mkdir()
    for name in CASES:
        doc_page(docs, name).write_text(f"# {name}\n\nprose\n\n{RS.DOC_BEGIN}\nold\n{RS.DOC_END}\n\nmore prose\n",
                                        encoding="utf-8")
    r = runner.invoke(app, ["reproduce", "all", "--out", str(tmp_path / "rep"), "--docs", str(docs)])
    assert r.exit_code == 0, r.output
    assert "all cases: 12 rows" in r.stdout
    text = (docs / "stick_slip.md").read_text(encoding="utf-8")
    assert "old" not in text and "prose" in text and text.endswith("more prose\n")
    assert "| stick-slip calibrated | 2 | 2 |" in text


def test_unknown_case_and_missing_doc_page_are_one_line_errors(tmp_path, monkeypatch):
    calls = []
    _install(monkeypatch, calls)
    r = runner.invoke(app, ["reproduce", "everything"])
    assert r.exit_code == 2 and "unknown case 'everything'" in r.stderr and "all" in r.stderr
    r = runner.invoke(app, ["reproduce", "afm", "--docs", str(tmp_path), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "afm.md is not a file" in r.stderr
    assert calls == []                   # checked before any case runs


def test_all_checks_every_case_folder_before_the_first_case(tmp_path, monkeypatch):
    calls = []
    _install(monkeypatch, calls)
    out = tmp_path / "rep"
    (out / "afm").mkdir(parents=True)
    (out / "afm" / "mine.txt").write_text("keep")
    r = runner.invoke(app, ["reproduce", "all", "--out", str(out)])
    assert r.exit_code == 2 and "afm" in r.stderr and "not empty" in r.stderr
    assert calls == [] and sorted(p.name for p in out.iterdir()) == ["afm"]
