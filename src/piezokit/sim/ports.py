"""Typed ports: the only way to wire blocks (``diagram.connect(a.output, b.input)``).

A port is a vector of ``width`` scalar signals. Indexing a port (``p[0]``, ``p[1:3]``)
gives a view on some of its elements, so MIMO systems can be split and assembled without
extra mux/demux blocks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from piezokit.errors import DiagramError

if TYPE_CHECKING:  # pragma: no cover
    from piezokit.sim.blocks import Block


@dataclass(frozen=True, eq=False)
class _Port:
    block: "Block"
    index: int
    width: int
    label: str
    elements: tuple[int, ...] | None = None  # None: all elements

    @property
    def indices(self) -> tuple[int, ...]:
        """Element indices of this view within the port."""
        return tuple(range(self.width)) if self.elements is None else self.elements

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, key: int | slice) -> "_Port":
        idx = self.indices
        try:
            sel = idx[key] if isinstance(key, slice) else (idx[key],)
        except (IndexError, TypeError):
            raise DiagramError(
                f"{self}: element {key!r} out of range (port has {len(idx)} elements)"
            ) from None
        if not sel:
            raise DiagramError(f"{self}: empty selection {key!r}")
        return type(self)(self.block, self.index, self.width, self.label, tuple(sel))

    def __str__(self) -> str:
        sel = "" if self.elements is None else f"[{','.join(map(str, self.elements))}]"
        return f"{self.block.name}.{self.label}{sel}"


class OutputPort(_Port):
    """An output of a block (vector of ``width`` signals)."""


class InputPort(_Port):
    """An input of a block (vector of ``width`` signals); each element takes one connection."""
