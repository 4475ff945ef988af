"""Check of a case's ``reproduce --json`` document against the common row schema."""

from piezokit.cases import results as RS
from piezokit.cases.results import KINDS, ROW_KEYS


def check_case_document(doc: dict) -> None:
    """Every row of a case's ``--json`` document has the six fields and a valid kind (used by the case tests)."""
    assert doc["quantities"], "no rows"
    for row in doc["quantities"]:
        assert tuple(row) == ROW_KEYS, row
        assert row["kind"] in KINDS, row
        assert isinstance(row["name"], str) and row["name"]
        assert row["ours"] is None or isinstance(row["ours"], float)
        assert row["paper"] is None or isinstance(row["paper"], float)
    assert doc["summary"] == RS.summarize(RS.quantities_from_json(doc["quantities"]))
