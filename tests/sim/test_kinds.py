"""The registry of block kinds: generated kernel up to date, codes unique, docs complete."""

from pathlib import Path

import pytest

from piezokit.errors import DiagramError
from piezokit.sim import kinds
from piezokit.sim.kinds._codegen import kernel_path, kernel_source


def test_generated_kernel_is_up_to_date():
    """sim/_kernel.py is what `python -m piezokit.sim.kinds` writes from the registry."""
    assert kernel_path().read_text(encoding="utf-8") == kernel_source(kinds.REGISTRY)


def test_every_kind_has_a_code_a_name_and_an_output():
    codes = [m.CODE for m in kinds.REGISTRY]
    assert len(set(codes)) == len(codes)
    for m in kinds.REGISTRY:
        assert callable(m.output) and isinstance(m.NAME, str)
        assert kinds.NAMES[m.CODE] == m.NAME


def test_unregistered_code_is_refused():
    with pytest.raises(DiagramError, match="kind code 99, which is not a registered"):
        kinds.check_code(99, "x")


def test_architecture_doc_lists_every_kind():
    doc = (Path(__file__).parents[2] / "docs" / "architecture.md").read_text(encoding="utf-8")
    for m in kinds.REGISTRY:
        assert f"`{m.NAME}`" in doc, m.NAME
