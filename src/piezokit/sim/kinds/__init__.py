"""The registry of block kinds: one module per kind, one tuple that lists them.

Each kind module holds its block class(es), its integer ``CODE``, its ``NAME``, and the
``@njit`` functions whose bodies the compiled kernel runs for a unit of that kind (spliced
into it by :mod:`._codegen`), all with one signature (see :mod:`piezokit.sim._kernel`):

- ``output(...)`` (required): phase 1 of a step, in topological order — write the unit's
  outputs into ``sig`` (operator-like kinds also advance their memory here);
- ``update(...)`` (optional): phase 2, after all outputs — advance the state over the plant
  step from the inputs of step k.

:data:`REGISTRY` drives the kernel's dispatch (``sim/_kernel.py`` is generated from it by
``python -m piezokit.sim.kinds``, see :mod:`._codegen`: one cached kernel for all diagrams),
the build-time check of packed kinds (:func:`check_code`) and the list of kinds in the docs
(:func:`table`). Adding a kind is one module here, one line in :data:`REGISTRY`, and the
regeneration command (``docs/develop.md``).
"""

from __future__ import annotations

from piezokit.errors import DiagramError
from piezokit.sim.kinds import (
    bouc_wen, dead_zone, delay, lti, lti_sampled, lti_view, operator, product, quantizer, saturation,
    sawtooth, source, stick_slip, switch, tunneling,
)

#: Every kind the kernel runs, most frequent first (the dispatch tests codes in this order).
REGISTRY = (
    lti, lti_view, source, bouc_wen, lti_sampled, saturation, operator, dead_zone, quantizer,
    tunneling, delay, product, switch, sawtooth, stick_slip,
)

SOURCE = source.CODE
LTI = lti.CODE
LTI_SAMPLED = lti_sampled.CODE
SATURATION = saturation.CODE
DEAD_ZONE = dead_zone.CODE
QUANTIZER = quantizer.CODE
TUNNELING = tunneling.CODE
DELAY = delay.CODE
BOUC_WEN = bouc_wen.CODE
OPERATOR = operator.CODE
LTI_VIEW = lti_view.CODE
STICK_SLIP = stick_slip.CODE
SAWTOOTH = sawtooth.CODE
SWITCH = switch.CODE
PRODUCT = product.CODE

#: Name of each kind, by code.
NAMES = {m.CODE: m.NAME for m in REGISTRY}

if len(NAMES) != len(REGISTRY):  # pragma: no cover - a registry edit gone wrong
    raise RuntimeError("piezokit.sim.kinds: two kinds share a code")


def check_code(code: int, name: str) -> None:
    """Raise :class:`DiagramError` if ``code`` (packed by block ``name``) is not a registered kind."""
    if code not in NAMES:
        raise DiagramError(f"build: {name} packs kind code {code}, which is not a registered block kind "
                           f"(codes: {sorted(NAMES)})")


def table() -> str:
    """Markdown table of the registered kinds (code, name, first line of the module's doc)."""
    rows = ["| code | kind | what it computes |", "|---|---|---|"]
    for m in sorted(REGISTRY, key=lambda m: m.CODE):
        text = " ".join((m.__doc__ or "").strip().split("\n\n")[0].split())
        first = text.split(". ")[0].rstrip(".").replace(":class:", "").replace(":mod:", "").replace(":func:", "")
        rows.append(f"| {m.CODE} | `{m.NAME}` | {first} |")
    return "\n".join(rows)
