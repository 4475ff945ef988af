"""New parameters for a compiled diagram without a rebuild
(:meth:`piezokit.sim.compile.CompiledDiagram.with_parameters`).

A build keeps what it made the arrays from (:class:`Recipe`: the blocks, the wiring, the
units). Re-parameterizing replaces the named blocks by their
:meth:`~piezokit.sim.base.Block.with_parameters`, packs them again by the code path of
:meth:`Diagram.build <piezokit.sim.diagram.Diagram.build>` — a merged linear group that holds
one of them goes through :func:`~piezokit.sim.diagram._merge_linear` again (the same stacking,
the same algebraic-loop solve, the same exponential), any other block through its
``pack(dt)`` — checks that every new unit has the layout of the old one (name, inputs,
outputs, direct feedthrough, state size, sample period), and packs the units into flat
arrays by the build's own last step (:meth:`CompiledDiagram.from_units
<piezokit.sim.compile.CompiledDiagram.from_units>`, 0.15 ms on the STM loop). With the same
units in the same order the schedule, offsets and state layout come out unchanged (checked),
so the result is the one a build of the modified diagram gives, bit for bit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from piezokit.errors import DiagramError, ParameterError
from piezokit.sim import kinds
from piezokit.sim.base import Block, LinearBlock, SourceBlock


@dataclass(frozen=True)
class Recipe:
    """What a compiled diagram was packed from (kept by :meth:`Diagram.build`).

    Attributes
    ----------
    dt : float
        Plant step (s).
    blocks : dict
        Block name -> block, as in the diagram (after earlier overrides).
    wires : dict
        (block, input port, element) -> (output port, element), a copy of the diagram's.
    needed, held : frozenset
        Output elements read outside their group; blocks whose outputs are held (the hold rule).
    units : tuple of Unit
        The units in the order of the compiled arrays.
    spans : dict
        Per merged linear group (keyed by its first member): (member names, first unit, end).
    probes : tuple of Probe
        The logged signals.
    """

    dt: float
    blocks: dict
    wires: dict
    needed: frozenset
    held: frozenset
    units: tuple
    spans: dict
    probes: tuple
    group_of: dict = field(init=False, repr=False)
    unit_of: dict = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "group_of", {n: key for key, (names, _, _) in self.spans.items() for n in names})
        object.__setattr__(self, "unit_of", {u.block.name: i for i, u in enumerate(self.units) if u.block is not None})


def _widths(ports) -> list[int]:
    return [p.width for p in ports]


def _check_block(old: Block, new: Block) -> None:
    """Refuse a new block whose ports, states or sampling differ from the compiled one's."""
    name = old.name
    if type(new) is not type(old):  # pragma: no cover - with_parameters returns the same class
        raise ParameterError(f"{name}: expected a {type(old).__name__}, got {type(new).__name__}")
    wi, wo = _widths(old.inputs), _widths(old.outputs)
    ni, no = _widths(new.inputs), _widths(new.outputs)
    if (ni, no) != (wi, wo):
        raise ParameterError(f"{name}: the new value has input widths {ni} and output widths {no}, the block "
                             f"{wi} and {wo}; a compiled diagram keeps its wiring (rebuild the diagram)")
    if isinstance(old, LinearBlock):
        n0, n1 = old.matrices()[0].shape[0], new.matrices()[0].shape[0]
        if n0 != n1:
            raise ParameterError(f"{name}: the new system has {n1} states, the block {n0}; a compiled "
                                 "diagram keeps its state layout (rebuild the diagram)")
        s0, s1 = getattr(old, "sample_period", 0.0), getattr(new, "sample_period", 0.0)
        if s0 != s1:
            raise ParameterError(f"{name}: the new system has sample period {s1} s, the block {s0} s "
                                 "(0: continuous); a compiled diagram keeps its schedule (rebuild the diagram)")
    if isinstance(old, SourceBlock) and new.hold != old.hold:
        raise ParameterError(f"{name}: the new source holds {new.hold!r} between steps, the block {old.hold!r}; "
                             "the hold rule is part of the compiled diagram")


def _check_unit(old, new, label: str) -> None:
    """Refuse a re-packed unit whose layout differs from the compiled one's."""
    hint = " (rebuild the diagram)"
    if old.packed.kind == kinds.DELAY:
        hint = " (a Delay built with max_time= accepts any delay up to it)"
    pairs = (
        ("kind", kinds.NAMES.get(old.packed.kind), kinds.NAMES.get(new.packed.kind)),
        ("unit", old.name, new.name),
        ("inputs", old.inputs, new.inputs),
        ("outputs", old.outputs, new.outputs),
        ("state size", len(old.packed.x0), len(new.packed.x0)),
        ("sample period (steps)", old.packed.period, new.packed.period),
        ("state owner", old.state_of, new.state_of),
    )
    for what, a, b in pairs:
        if a != b:
            shown = f": {a} -> {b}" if what in ("state size", "sample period (steps)", "kind") else ""
            raise ParameterError(f"{label}: the new parameters change the {what} of unit {old.name}{shown}; "
                                 f"a compiled diagram keeps its schedule and state layout{hint}")
    if old.packed.feedthrough != new.packed.feedthrough or not np.array_equal(old.feedthrough, new.feedthrough):
        raise ParameterError(f"{label}: the new parameters change which outputs of unit {old.name} depend "
                             f"directly on its inputs (the schedule); rebuild the diagram")


def _check_finite(u, label: str) -> None:
    if not (np.all(np.isfinite(u.packed.fp)) and np.all(np.isfinite(u.packed.x0))):
        raise ParameterError(f"{label}: the new parameters pack to NaN or inf (unit {u.name})")


def _new_blocks(rc: Recipe, overrides) -> dict[str, Block]:
    """Each override as a block (its ``with_parameters``), checked against the compiled one."""
    if not isinstance(overrides, Mapping):
        raise ParameterError(f"overrides: expected a mapping of block name -> new value, got {type(overrides).__name__}")
    from piezokit.sim.diagram import _Shadow, _copy_block

    derived = {n for n, b in rc.blocks.items()
               if isinstance(b, _Shadow) or hasattr(b, "shadow_of") or hasattr(b, "copy_of")}
    out: dict[str, Block] = {}
    for name, value in overrides.items():
        old = rc.blocks.get(name) if isinstance(name, str) and name not in derived else None
        if old is None:
            own = ", ".join(n for n in rc.blocks if n not in derived)
            raise ParameterError(f"overrides: no block named {name!r}; the blocks are {own}")
        new = old.with_parameters(value)
        _check_block(old, new)
        out[name] = new
    # the build's copies (delay shadows, diagram._shadow_delays) follow their originals
    for name in derived:
        blk = rc.blocks[name]
        if isinstance(blk, _Shadow) and blk.of.name in out:
            out[name] = _Shadow(out[blk.of.name], name)
        elif getattr(blk, "copy_of", None) in out:
            out[name] = _copy_block(out[blk.copy_of], name)
        elif getattr(blk, "shadow_of", None) in out:
            new = blk.with_parameters(overrides[blk.shadow_of])
            _check_block(blk, new)
            new.shadow_of = blk.shadow_of
            out[name] = new
    return out


def _repacked_groups(rc: Recipe, new_blocks: dict) -> dict[int, object]:
    """Unit index -> new unit, for the merged linear groups that hold a new block (merged and
    discretized again by the build's :func:`~piezokit.sim.diagram._merge_linear`)."""
    from piezokit.sim.diagram import _merge_linear

    changed = {}
    for key in dict.fromkeys(rc.group_of[n] for n in new_blocks if n in rc.group_of):
        names, start, stop = rc.spans[key]
        label = ", ".join(n for n in names if n in new_blocks)
        try:
            fresh = _merge_linear([new_blocks.get(n, rc.blocks[n]) for n in names], rc.wires, rc.needed,
                                  rc.dt, rc.held)
        except DiagramError as exc:
            raise ParameterError(f"{label}: {exc}") from None
        if len(fresh) != stop - start:
            raise ParameterError(f"{label}: the new parameters change which outputs of the linear group "
                                 f"{rc.units[start].name} depend directly on its inputs (the schedule); "
                                 "rebuild the diagram")
        for i, u in zip(range(start, stop), fresh):
            _check_unit(rc.units[i], u, label)
            _check_finite(u, label)
            changed[i] = u
    return changed


def _repacked_singles(rc: Recipe, new_blocks: dict) -> dict[int, object]:
    """Unit index -> new unit, for the new blocks that are units of their own (``pack(dt)``)."""
    from piezokit.sim.diagram import _single_unit

    changed = {}
    for name, blk in new_blocks.items():
        if name in rc.group_of:
            continue
        i = rc.unit_of[name]
        try:
            u = _single_unit(blk, rc.dt, rc.wires)
        except DiagramError as exc:
            raise ParameterError(str(exc).removeprefix("build: ")) from None
        _check_unit(rc.units[i], u, name)
        _check_finite(u, name)
        changed[i] = u
    return changed


def with_parameters(cd, overrides):
    """See :meth:`piezokit.sim.compile.CompiledDiagram.with_parameters`."""
    rc = cd.recipe
    if rc is None:
        raise ParameterError("with_parameters: this CompiledDiagram was not made by Diagram.build "
                             "(it has no recipe to re-pack from)")
    new_blocks = _new_blocks(rc, overrides)
    changed = {**_repacked_groups(rc, new_blocks), **_repacked_singles(rc, new_blocks)}
    units = [changed.get(i, u) for i, u in enumerate(rc.units)]
    recipe = dataclasses.replace(rc, blocks={**rc.blocks, **new_blocks}, units=tuple(units))
    if not changed:
        return dataclasses.replace(cd, recipe=recipe)
    from piezokit.sim.compile import CompiledDiagram

    out = CompiledDiagram.from_units(rc.dt, units, rc.probes)
    for f in _LAYOUT:   # same units, same order: the packing cannot move anything
        if not np.array_equal(getattr(out, f), getattr(cd, f)):  # pragma: no cover - a packing bug
            raise DiagramError(f"with_parameters: internal error, the re-packed diagram moved {f}")
    return dataclasses.replace(out, recipe=recipe, kernel=cd.kernel)


#: Arrays of the schedule and the signal/state layout, equal before and after a re-pack.
_LAYOUT = ("kind", "order", "order_upd", "in_off", "in_len", "in_idx", "out_off", "out_len",
           "x_off", "x_len", "period", "probe_idx")
