"""Block structures of complex uncertainty: full blocks and repeated scalar blocks.

Convention (the one of MATLAB's ``mussv`` block list): a block of size ``(rows, cols)`` is a
matrix Δ_i ∈ C^{rows×cols} mapping the ``cols`` outputs z_i of M to its ``rows`` inputs w_i
(w = Δ z, z = M w), so that for a structure of blocks Δ = diag(Δ_1, …, Δ_k) the matrix M is
(Σ cols_i) × (Σ rows_i). A repeated scalar block δ_i I_r is square, rows = cols = r.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit.errors import ParameterError

KINDS = ("full", "scalar")


@dataclass(frozen=True)
class UncertaintyBlock:
    """One complex uncertainty block.

    Attributes
    ----------
    kind : {"full", "scalar"}
        ``"full"``: an unstructured complex matrix Δ_i with σ̄(Δ_i) ≤ 1 (a multiplicative
        uncertainty of a MIMO channel, or the fictitious performance block); ``"scalar"``: a
        repeated complex scalar δ_i I_rows with |δ_i| ≤ 1 (one uncertain gain on several channels).
    rows, cols : int
        Size of Δ_i (rows = number of M inputs it drives, cols = number of M outputs it reads).
        A scalar block has rows = cols (the repetition).
    name : str
        Label used in reports (e.g. ``"gain/delay"``, ``"performance"``).
    """

    kind: str
    rows: int
    cols: int
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError(f"kind: expected 'full' or 'scalar', got {self.kind!r}")
        for f in ("rows", "cols"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ParameterError(f"{f}: expected a positive integer, got {v!r}")
        if self.kind == "scalar" and self.rows != self.cols:
            raise ParameterError(f"cols: a repeated scalar block is square, got {self.rows}x{self.cols}")


@dataclass(frozen=True)
class BlockStructure:
    """Block-diagonal structure Δ = diag(Δ_1, …, Δ_k) of complex uncertainty.

    Attributes
    ----------
    blocks : tuple of UncertaintyBlock
        In the order of M's inputs (rows) and outputs (cols).
    """

    blocks: tuple[UncertaintyBlock, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.blocks, tuple) or not self.blocks:
            raise ParameterError("blocks: expected a non-empty tuple of UncertaintyBlock")
        for b in self.blocks:
            if not isinstance(b, UncertaintyBlock):
                raise ParameterError(f"blocks: expected UncertaintyBlock items, got {type(b).__name__}")

    @classmethod
    def of(cls, *blocks) -> "BlockStructure":
        """Structure from blocks or ``(kind, rows, cols[, name])`` tuples.

        Parameters
        ----------
        *blocks : UncertaintyBlock or tuple
            e.g. ``BlockStructure.of(("scalar", 1, 1), ("full", 2, 1, "performance"))``.
        """
        return cls(tuple(b if isinstance(b, UncertaintyBlock) else UncertaintyBlock(*b) for b in blocks))

    @property
    def n_in(self) -> int:
        """Σ rows: number of inputs w of M (outputs of Δ)."""
        return sum(b.rows for b in self.blocks)

    @property
    def n_out(self) -> int:
        """Σ cols: number of outputs z of M (inputs of Δ)."""
        return sum(b.cols for b in self.blocks)

    def row_slices(self) -> list[slice]:
        """Slices of M's *inputs* (columns of M) per block."""
        return _slices([b.rows for b in self.blocks])

    def col_slices(self) -> list[slice]:
        """Slices of M's *outputs* (rows of M) per block."""
        return _slices([b.cols for b in self.blocks])

    def with_block(self, block: UncertaintyBlock) -> "BlockStructure":
        """This structure with ``block`` appended (e.g. the robust-performance full block)."""
        return BlockStructure(self.blocks + (block,))

    def check(self, m: np.ndarray, name: str = "M") -> None:
        """Raise :class:`ParameterError` unless ``m`` is (n_out × n_in) for this structure."""
        if m.shape[-2:] != (self.n_out, self.n_in):
            raise ParameterError(f"{name}: expected {self.n_out}x{self.n_in} for the block structure, "
                                 f"got {m.shape[-2]}x{m.shape[-1]}")

    def assemble(self, parts) -> np.ndarray:
        """Block-diagonal Δ (n_in × n_out) from one matrix (full) or number (scalar) per block."""
        delta = np.zeros((self.n_in, self.n_out), dtype=complex)
        for b, r, c, p in zip(self.blocks, self.row_slices(), self.col_slices(), parts):
            delta[r, c] = p * np.eye(b.rows) if b.kind == "scalar" else np.asarray(p).reshape(b.rows, b.cols)
        return delta


def _slices(sizes) -> list[slice]:
    out, k = [], 0
    for s in sizes:
        out.append(slice(k, k + s))
        k += s
    return out
