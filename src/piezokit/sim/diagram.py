"""Block diagrams: add blocks, wire typed ports, probe signals, build.

>>> from piezokit import sim
>>> d = sim.Diagram(dt=1e-6)
>>> r = d.add(sim.Step(1.0, "r"))
>>> e = d.add(sim.Sum("+-", "e"))
>>> ...
>>> d.connect(r.output, e.inputs[0])
>>> model = d.build()          # checks, merges linear parts, packs for the kernel
>>> res = model.simulate(0.05)

:meth:`Diagram.build` checks the diagram (unconnected inputs, width mismatches, algebraic
loops), merges every connected group of continuous linear blocks into one system discretized
exactly by ZOH at the plant step, orders the units so that each output is computed after the
outputs it depends on, and returns a :class:`~piezokit.sim.compile.CompiledDiagram`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from piezokit import _validate as V
from piezokit.errors import DiagramError
from piezokit.sim import kinds
from piezokit.sim.blocks import (
    LTI, Block, LinearBlock, NonlinearBlock, Packed, SourceBlock,
)
from piezokit.sim.kinds import _linear
from piezokit.sim.ports import InputPort, OutputPort


@dataclass(frozen=True)
class Probe:
    """A logged signal: ``name`` and ``unit`` in results, the output elements it reads."""

    name: str
    unit: str
    port: OutputPort


class Diagram:
    """A block diagram to be simulated at the fixed plant step ``dt`` (s).

    Parameters
    ----------
    dt : float
        Plant step (s, > 0). Continuous linear parts are discretized exactly (ZOH) at this
        step, nonlinear states are integrated over it, sampled systems run at whole multiples.
    """

    def __init__(self, dt: float) -> None:
        self.dt = V.positive("dt", dt)
        self._blocks: dict[str, Block] = {}
        # (block name, input port index, element) -> (OutputPort, element)
        self._wires: dict[tuple[str, int, int], tuple[OutputPort, int]] = {}
        self._probes: list[Probe] = []

    @property
    def blocks(self) -> tuple[Block, ...]:
        """The blocks, in the order they were added."""
        return tuple(self._blocks.values())

    def add(self, *blocks: Block):
        """Add one or more blocks; returns the block (or the tuple of blocks)."""
        for b in blocks:
            if not isinstance(b, Block):
                raise DiagramError(f"add: expected a Block, got {type(b).__name__}")
            if b.name in self._blocks:
                raise DiagramError(f"add: a block named {b.name!r} is already in the diagram")
            self._blocks[b.name] = b
        return blocks[0] if len(blocks) == 1 else blocks

    def _check_member(self, port, what: str) -> None:
        if self._blocks.get(port.block.name) is not port.block:
            raise DiagramError(f"connect: {what} {port} belongs to a block not added to this diagram")

    def connect(self, src: OutputPort, dst: InputPort) -> None:
        """Wire output ``src`` to input ``dst`` (same number of elements)."""
        if not isinstance(src, OutputPort):
            raise DiagramError(f"connect: source must be an output port, got {type(src).__name__} {src}")
        if not isinstance(dst, InputPort):
            raise DiagramError(f"connect: destination must be an input port, got {type(dst).__name__} {dst}")
        self._check_member(src, "source")
        self._check_member(dst, "destination")
        if len(src) != len(dst):
            raise DiagramError(f"connect: width mismatch, {src} has {len(src)} elements and {dst} has {len(dst)}")
        for se, de in zip(src.indices, dst.indices):
            key = (dst.block.name, dst.index, de)
            if key in self._wires:
                prev = self._wires[key]
                raise DiagramError(f"connect: {dst.block.name}.{dst.label}[{de}] is already driven by "
                                   f"{prev[0].block.name}.{prev[0].label}[{prev[1]}]")
            self._wires[key] = (src, se)

    def probe(self, port: OutputPort, name: str | None = None, unit: str | None = None) -> None:
        """Log the signal(s) of ``port`` under ``name`` (default: the port's text)."""
        if not isinstance(port, OutputPort):
            raise DiagramError(f"probe: expected an output port, got {type(port).__name__}")
        self._check_member(port, "probe")
        nm = name or str(port).replace(".y", "")
        if any(p.name == nm for p in self._probes):
            raise DiagramError(f"probe: a probe named {nm!r} exists already")
        self._probes.append(Probe(nm, port.block.unit if unit is None else unit, port))

    # ------------------------------------------------------------------ build
    def build(self, *, kernel: str | None = None):
        """Check, merge and order the diagram; return a :class:`CompiledDiagram`.

        Parameters
        ----------
        kernel : {"auto", "generic", "specialized"}, optional
            The kernel that runs it (:func:`piezokit.sim.compile.check_kernel`): the generic
            kernel of all diagrams, one generated for this diagram's structure, or ``"auto"``
            (the specialised one once it is cached or the runs are long enough to pay its
            compile). Default: the environment variable ``PIEZOKIT_KERNEL`` if set (so the
            command line and the case studies can be switched without code), else ``"auto"``.

        Returns
        -------
        CompiledDiagram
        """
        from piezokit.sim.compile import CompiledDiagram, Unit, check_kernel, default_kernel

        kernel = check_kernel(kernel) if kernel is not None else default_kernel()

        blocks = list(self._blocks.values())
        if not blocks:
            raise DiagramError("build: the diagram has no blocks")
        for b in blocks:
            for p in b.inputs:
                for e in range(p.width):
                    if (b.name, p.index, e) not in self._wires:
                        el = f"[{e}]" if p.width > 1 else ""
                        raise DiagramError(f"build: input {b.name}.{p.label}{el} is not connected")
        probes = self._probes or [Probe(str(p).replace(".y", ""), b.unit, p)
                                  for b in blocks for p in b.outputs]

        blocks, wires = _shadow_delays(blocks, dict(self._wires), _merged)
        by_name = {b.name: b for b in blocks}
        merged = _merged

        # union-find of linear continuous blocks wired to each other
        parent = {b.name: b.name for b in blocks}

        def find(a):
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        for (dname, _, _), (src, _) in wires.items():
            if merged(by_name[dname]) and merged(src.block):
                parent[find(dname)] = find(src.block.name)

        # which output elements are read from outside their unit (or probed)
        def unit_of(name):
            return find(name) if merged(by_name[name]) else name

        needed: set[tuple[str, int, int]] = set()
        for (dname, _, _), (src, se) in wires.items():
            if unit_of(dname) != unit_of(src.block.name) or not merged(src.block):
                needed.add((src.block.name, src.index, se))
        for pr in probes:
            for e in pr.port.indices:
                needed.add((pr.port.block.name, pr.port.index, e))

        held = _held_outputs(blocks, wires, merged, find)
        units: list[Unit] = []
        groups: dict[str, list[Block]] = {}
        for b in blocks:
            if merged(b):
                groups.setdefault(find(b.name), []).append(b)
            else:
                units.append(_single_unit(b, self.dt, wires))
        spans = {}
        for members in groups.values():
            start = len(units)
            units.extend(_merge_linear(members, wires, needed, self.dt, held))
            spans[members[0].name] = (tuple(b.name for b in members), start, len(units))
        from piezokit.sim.reparam import Recipe

        # the recipe holds what the units were made from: the blocks and wires after the delay
        # shadows (a shadow follows its original on with_parameters, see sim/reparam.py)
        recipe = Recipe(dt=self.dt, blocks=by_name, wires=dict(wires), needed=frozenset(needed),
                        held=frozenset(held), units=tuple(units), spans=spans, probes=tuple(probes))
        return dataclasses.replace(CompiledDiagram.from_units(self.dt, units, probes), recipe=recipe,
                                   kernel=kernel)


def _merged(b: Block) -> bool:
    """Whether ``b`` is merged into a linear group (a continuous linear block)."""
    return isinstance(b, LinearBlock) and not (isinstance(b, LTI) and b.is_sampled)


class _Shadow(LinearBlock):
    """A copy of a continuous linear block under another name (see :func:`_shadow_delays`)."""

    def __init__(self, of: LinearBlock, name: str) -> None:
        self.of = of
        super().__init__(name, [p.width for p in of.inputs], [p.width for p in of.outputs], unit=of.unit)

    def matrices(self):
        return self.of.matrices()


def _shadow_delays(blocks, wires, merged):
    """Move each delay that a continuous linear group drives to that group's inputs.

    A :class:`~piezokit.sim.blocks.Delay` fed by a merged linear group splits the group, and the
    group downstream then sees the delayed signal only through its samples at the plant step
    (held or as a ramp). A signal that varies within a step is then aliased: the seed-000 z
    controller has |K| ≈ 300 above 1 MHz (poles up to 1.2e9 rad/s), and a 1 µs delay at
    dt = 1 µs turned its stable loop (spectral radius 0.975 per µs, delay margin 4.03 µs)
    into a diverging one (1.12 per µs), whatever the hold (docs/architecture.md, "Delays fed by a linear group").

    For a linear time-invariant producer the delay commutes with it:
    y(t − T) = (the producer driven by its inputs delayed by T)(t). So the delay's consumers
    are fed instead by a **shadow copy** of the producer's linear cone (the merged blocks its
    output depends on, back to the group's external inputs), whose external inputs are each
    delayed by T. The shadow merges with the consumers' group and is discretized exactly with
    it; the delays now sit on signals the engine samples anyway (nonlinear outputs, sources,
    sampled systems), and each keeps the hold rule of the signal it delays; a predicted one
    starts with δ = 0 on its first delayed sample, as the undelayed input did on step 0
    (:mod:`piezokit.sim.kinds.lti`), so the shadow is the original shifted by N steps from
    the start. At rest the shadow outputs zero for the first T, as the delay does. The
    nonlinear blocks that only the cone drives and that drive the cone (a loop inside the
    controller side through a nonlinearity) are copied into the shadow
    (:func:`_inner_nonlinear`). Only the linear consumers are rewired;
    the delay block stays for its probes and its nonlinear consumers (which read samples
    anyway, exact at the steps). Not done when no linear group reads the delay, nor when the
    cone reads a delay's output (a loop through the delay inside one linear cone, a
    delay-differential equation, which the shadow cannot represent; or a chain of delays).

    Returns the new (blocks, wires); the diagram itself is not changed.
    """
    from piezokit.sim.kinds.delay import Delay

    by_name = {b.name: b for b in blocks}
    taken = set(by_name)
    inputs_of: dict[str, list] = {}
    for key, val in wires.items():
        inputs_of.setdefault(key[0], []).append((key, val))
    out_blocks = list(blocks)
    new_wires = dict(wires)

    def fresh(base):
        name, i = base, 1
        while name in taken:
            name, i = f"{base}_{i}", i + 1
        taken.add(name)
        return name

    for dl in [b for b in blocks if isinstance(b, Delay)]:
        srcs = [wires[(dl.name, 0, e)] for e in range(dl.inputs[0].width)]
        if not all(merged(src.block) for src, _ in srcs):
            continue
        if not any(src.block is dl and merged(by_name[key[0]]) for key, (src, _) in wires.items()):
            continue  # no linear group reads the delay: its samples are exact where they are read
        cone, todo = set(), [src.block.name for src, _ in srcs]
        while todo:
            n = todo.pop()
            if n in cone:
                continue
            cone.add(n)
            todo += [src.block.name for _, (src, _) in inputs_of.get(n, []) if merged(src.block)]
        copied = _inner_nonlinear(cone, inputs_of, merged, by_name)
        inside = cone | copied
        ext = sorted({(src.block.name, src.index, se) for n in inside for _, (src, se) in inputs_of.get(n, [])
                      if not merged(src.block) and src.block.name not in copied})
        if any(isinstance(by_name[b], Delay) for b, _, _ in ext):
            continue
        shadow = {n: _Shadow(by_name[n], fresh(f"{dl.name}__{n}")) for n in sorted(cone)}
        shadow.update({n: _copy_block(by_name[n], fresh(f"{dl.name}__{n}")) for n in sorted(copied)})
        delayed = {}
        for j, (b, pi, se) in enumerate(ext):
            blk = Delay(dl.time, fresh(f"{dl.name}__in{j}"), unit=by_name[b].unit, max_time=dl.max_time)
            blk.shadow_of = dl.name  # follows dl on with_parameters (sim/reparam.py)
            delayed[(b, pi, se)] = blk
            new_wires[(blk.name, 0, 0)] = (by_name[b].outputs[pi], se)
        out_blocks += list(shadow.values()) + list(delayed.values())
        for n in sorted(inside):
            for (_, pi, e), (src, se) in inputs_of.get(n, []):
                key = (shadow[n].name, pi, e)
                if src.block.name in shadow:
                    new_wires[key] = (shadow[src.block.name].outputs[src.index], se)
                else:
                    new_wires[key] = (delayed[(src.block.name, src.index, se)].output, 0)
        for key, (src, se) in list(new_wires.items()):
            if src.block is dl and merged(by_name[key[0]]):
                s_src, s_se = srcs[se]
                new_wires[key] = (shadow[s_src.block.name].outputs[s_src.index], s_se)
    return out_blocks, new_wires


def _inner_nonlinear(cone, inputs_of, merged, by_name) -> set[str]:
    """Nonlinear blocks that read only the cone (or each other) and that the cone reads.

    They close loops inside the controller side through a nonlinearity (the STM
    feedforward: u → amplifier model → Bouc-Wen model → x̂_h → u). The shadow copies them
    too, so that it is the delayed copy of that loop, closed as the original is. Left
    outside, they would be delayed inputs of an open linear cone, whose own loop can be
    marginal or unstable (the STM compensator's loop gain 1/(1 + s/b) under positive
    feedback: a pole at s = 0), in which a round-off difference between the shadow and the
    original does not decay. Only ``hold_rule = "pass"`` blocks are copied (memoryless or
    rate-independent: under the shadow's zero input of the first T they stay in their
    initial state, so the copy is the original shifted by T).
    """
    from piezokit.sim.kinds.delay import Delay

    copied: set[str] = set()
    changed = True
    while changed:
        changed = False
        inside = cone | copied
        ext = sorted({src.block.name for n in inside for _, (src, _) in inputs_of.get(n, [])
                      if not merged(src.block) and src.block.name not in inside})
        for e in ext:
            blk, ins = by_name[e], inputs_of.get(e, [])
            if (isinstance(blk, NonlinearBlock) and blk.hold_rule == "pass" and not isinstance(blk, Delay) and ins
                    and all(src.block.name in inside for _, (src, _) in ins)):
                copied.add(e)
                changed = True
    return copied


def _copy_block(b: NonlinearBlock, name: str) -> NonlinearBlock:
    """The nonlinear block ``b`` under another name (same parameters, new ports); it remembers
    ``copy_of`` so that it follows ``b`` on ``with_parameters`` (sim/reparam.py)."""
    import copy

    new = copy.copy(b)
    new.name = name
    new.inputs = tuple(dataclasses.replace(p, block=new) for p in b.inputs)
    new.outputs = tuple(dataclasses.replace(p, block=new) for p in b.outputs)
    new.copy_of = getattr(b, "copy_of", b.name)
    return new


def _held_outputs(blocks, wires, merged, find) -> set[str]:
    """Names of the blocks whose outputs are held (piecewise constant) between plant steps.

    The rule that decides how a merged linear group sees each of its external inputs
    between steps: a held input is held (ZOH: exact for a DAC), any other input is taken as a
    ramp (first-order hold; see :func:`_merge_linear`). Held are: ``zoh`` sources (steps,
    noise, arrays of samples, functions unless declared ``linear``), sampled linear systems
    (their output is a DAC's), blocks whose ``hold_rule`` is ``"hold"`` (quantizers), and
    blocks whose ``hold_rule`` is ``"pass"`` (memoryless or rate-independent: saturation,
    dead zone, delay, switch, product, tunneling, Bouc-Wen, the rate-independent hysteresis
    operators) and static linear groups, when all their inputs are held.
    """
    by_name = {b.name: b for b in blocks}
    held: set[str] = set()
    for b in blocks:
        if isinstance(b, SourceBlock):
            if b.hold == "zoh":
                held.add(b.name)
        elif isinstance(b, LTI) and b.is_sampled:
            held.add(b.name)
        elif isinstance(b, NonlinearBlock) and b.hold_rule == "hold":
            held.add(b.name)
    group_states: dict[str, int] = {}
    for b in blocks:
        if merged(b):
            g = find(b.name)
            group_states[g] = group_states.get(g, 0) + b.matrices()[0].shape[0]

    def ext_inputs(b):
        if merged(b):  # every input of the group that comes from outside it
            g = find(b.name)
            return [src.block.name for (dn, _, _), (src, _) in wires.items()
                    if merged(by_name[dn]) and find(dn) == g and not (merged(src.block) and find(src.block.name) == g)]
        return [src.block.name for (dn, _, _), (src, _) in wires.items() if dn == b.name]

    changed = True
    while changed:
        changed = False
        for b in blocks:
            if b.name in held:
                continue
            if merged(b):
                ok = group_states[find(b.name)] == 0
            else:
                ok = isinstance(b, NonlinearBlock) and b.hold_rule == "pass"
            srcs = ext_inputs(b) if ok else []
            if ok and srcs and all(s in held for s in srcs):
                held.add(b.name)
                changed = True
    return held


def _src_of(wires, b: Block):
    """Driving (block, port, element) of every input element of ``b``, in order."""
    out = []
    for p in b.inputs:
        for e in range(p.width):
            src, se = wires[(b.name, p.index, e)]
            out.append((src.block.name, src.index, se))
    return out


def _block_of(wires, key):
    """The block that produces the output element ``key`` = (block, port, element)."""
    for src, _ in wires.values():
        if src.block.name == key[0]:
            return src.block
    return None


def _all_outputs(b: Block):
    return [(b.name, p.index, e) for p in b.outputs for e in range(p.width)]


def _single_unit(b: Block, dt: float, wires):
    from piezokit.sim.compile import Unit

    if isinstance(b, SourceBlock):
        pk = Packed(kinds.SOURCE, np.zeros(0), np.zeros(0, np.int64), np.zeros(0), False)
    elif isinstance(b, LTI):  # sampled
        ts = b.sample_period
        n_per = round(ts / dt)
        if n_per < 1 or abs(n_per * dt - ts) > 1e-9 * ts:
            raise DiagramError(f"build: {b.name} has sample period {ts} s, which is not a whole "
                               f"multiple of the plant step dt = {dt} s")
        a, bb, c, d = b.matrices()
        pk = Packed(kinds.LTI_SAMPLED, _pack_lti(a, bb, c, d),
                    np.array([a.shape[0], bb.shape[1], c.shape[0]], np.int64),
                    np.zeros(a.shape[0]), bool(np.any(d != 0)), n_per)
    elif isinstance(b, NonlinearBlock):
        pk = b.pack(dt)
    else:  # pragma: no cover - every Block subclass is one of the above
        raise DiagramError(f"build: {b.name}: unsupported block type {type(b).__name__}")
    ft = np.full((b.n_out, b.n_in), pk.feedthrough, dtype=bool)
    return Unit(name=b.name, members=(b.name,), packed=pk, inputs=_src_of(wires, b),
                outputs=_all_outputs(b), feedthrough=ft, block=b)


def _pack_lti(a, b, c, d) -> np.ndarray:
    """Flat transposed layout read by the kernel: A^T, B^T, C^T, D^T (row-major)."""
    return np.concatenate([np.ascontiguousarray(m.T).ravel() for m in (a, b, c, d)]).astype(np.float64)


def foh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretization for an input that is a ramp over each step.

    With u(t_k + s) = u_k + (s/dt) δ_k on 0 <= s <= dt, x_{k+1} = Ad x_k + Bd u_k + G δ_k where
    Ad = e^{A dt}, Bd = ∫_0^dt e^{A (dt−s)} ds B (the ZOH input matrix) and
    G = ∫_0^dt e^{A (dt−s)} (s/dt) ds B (from one matrix exponential).
    """
    n, m = b.shape
    if n == 0:
        return a.copy(), b.copy(), b.copy()
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n] = a * dt
    big[:n, n:n + m] = b * dt
    big[n:n + m, n + m:] = np.eye(m)
    e = scipy.linalg.expm(big)
    return e[:n, :n], e[:n, n:n + m], e[:n, n + m:]


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization: Ad = e^{A dt}, Bd = ∫_0^dt e^{A s} ds B."""
    n, m = b.shape
    if n == 0:
        return a.copy(), b.copy()
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a * dt
    big[:n, n:] = b * dt
    e = scipy.linalg.expm(big)
    return e[:n, :n], e[:n, n:]


def _block_diag(mats: list[np.ndarray]) -> np.ndarray:
    """Block-diagonal matrix that keeps the shapes of empty blocks (0×m, p×0)."""
    rows = sum(m.shape[0] for m in mats)
    cols = sum(m.shape[1] for m in mats)
    out = np.zeros((rows, cols))
    r = c = 0
    for m in mats:
        out[r:r + m.shape[0], c:c + m.shape[1]] = m
        r += m.shape[0]
        c += m.shape[1]
    return out


def _group_rows(pattern: np.ndarray, rows: int) -> np.ndarray:
    """Order of the rows of a sparsity ``pattern`` (na × nc, bool) that groups rows with alike
    patterns into consecutive blocks of ``rows``: greedily, each block starts from the row
    with the most nonzeros left and adds the row that widens the block's union of columns
    least (ties: more nonzeros, then the lower index), so that few columns are kept per block."""
    na = pattern.shape[0]
    left = np.ones(na, bool)
    count = pattern.sum(axis=1)
    order: list[int] = []
    while left.any():
        cand = np.flatnonzero(left)
        seed = int(cand[np.argmax(count[cand])])
        left[seed] = False
        order.append(seed)
        union = pattern[seed].copy()
        for _ in range(rows - 1):
            cand = np.flatnonzero(left)
            if not len(cand):
                break
            width = np.count_nonzero(union | pattern[cand], axis=1)
            best = int(cand[np.lexsort((cand, -count[cand], width))[0]])
            left[best] = False
            order.append(best)
            union |= pattern[best]
    return np.array(order, np.int64)


def _block_layout(cols: np.ndarray, rows: int):
    """(values, kept columns per block, slot of each row) for blocks of ``rows`` rows."""
    na, nc = cols.shape
    order = _group_rows(cols != 0, rows)
    nb = -(-na // rows)
    pad = np.zeros((nb * rows, nc))
    pad[:na] = cols[order]
    vals, kept = [], []
    for blk in range(nb):
        sub = pad[blk * rows:(blk + 1) * rows]
        keep = np.flatnonzero(np.any(sub != 0, axis=0))
        vals.append(np.ascontiguousarray(sub[:, keep].T).ravel())
        kept.append(keep)
    slot = np.empty(na, np.int64)
    slot[order] = np.arange(na)
    return vals, kept, slot


def _blocks(cols: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """Block-sparse layout of ``cols`` (na rows, nc columns) for the vector product of
    :mod:`piezokit.sim.kinds._linear`: the rows grouped by their sparsity patterns
    (:func:`_group_rows`) into blocks of 8 or 16 (the last one zero-padded), and per block the
    columns that hold a nonzero in any of its rows. The block size is the one with the lower
    cost estimate Σ_blocks kept columns × (1 + rows/4) (one broadcast per column, one vector
    multiply-add per 4 rows). Returns the values (per block, per kept column, the block's
    rows' entries, contiguous) and the index list [rows, nb, ptr (nb + 1 entries, into the
    kept columns), column of each kept entry, slot of each row (its position in the blocked
    product)]. The skipped products are exact zeros, the kept zero products add ±0, and each
    row still sums its columns in ascending order, so the update equals the dense one."""
    best = None
    for rows in _linear.BLOCK_ROWS:
        vals, kept, slot = _block_layout(cols, rows)
        cost = sum(len(k) for k in kept) * (1 + rows // 4)
        if best is None or cost < best[0]:
            best = (cost, rows, vals, kept, slot)
    _, rows, vals, kept, slot = best
    ptr = np.concatenate([[0], np.cumsum([len(k) for k in kept])]).astype(int)
    idx = [int(c) for k in kept for c in k]
    return (np.concatenate(vals) if vals else np.zeros(0)), ([rows, len(kept)] + [int(p) for p in ptr] + idx
                                                             + [int(s) for s in slot])


def _merge_linear(members, wires, needed, dt, held=frozenset()):
    """Merge wired continuous linear blocks into one exactly discretized unit.

    Each external input w_j is seen between plant steps either as held (ZOH: its producer is
    in ``held``, see :func:`_held_outputs`) or as a ramp to its next value (first-order
    hold): x_{k+1} = Ad x_k + Bd w_k + G δ_k (:func:`foh`), with δ_k = w_{k+1} − w_k read ahead
    for a ``linear`` source, and predicted as δ_k = w_k − w_{k−1} for the output of a
    nonlinear block (its next value is not known yet; the prediction error is O(dt²), so the
    coupled loop is second-order in dt).

    With stacked member matrices (A, B, C, D), member inputs u = M y + E w (y: member outputs,
    w: external inputs), the outputs solve (I − D M) y = C x + D E w, so

        y = L C x + L D E w,  L = (I − D M)^{-1}
        ẋ = (A + B M L C) x + (B M L D E + B E) w.
    """
    from piezokit.sim.compile import Unit

    mats = [b.matrices() for b in members]
    a, bm, c, d = (_block_diag([m[i] for m in mats]) for i in range(4))
    nx = a.shape[0]
    y_keys = [k for b in members for k in _all_outputs(b)]
    y_index = {k: i for i, k in enumerate(y_keys)}
    u_src = [s for b in members for s in _src_of(wires, b)]
    nu, ny = len(u_src), len(y_keys)
    ext: list[tuple[str, int, int]] = []
    ext_index: dict[tuple[str, int, int], int] = {}
    mm = np.zeros((nu, ny))
    for i, s in enumerate(u_src):
        if s in y_index:
            mm[i, y_index[s]] = 1.0
        elif s not in ext_index:
            ext_index[s] = len(ext)
            ext.append(s)
    ee = np.zeros((nu, len(ext)))
    for i, s in enumerate(u_src):
        if s not in y_index:
            ee[i, ext_index[s]] = 1.0
    i_dm = np.eye(ny) - d @ mm
    names = ", ".join(b.name for b in members)
    if ny and np.linalg.cond(i_dm) > 1e12:
        raise DiagramError(f"build: algebraic loop through linear blocks {names} is singular "
                           "(I - D M is not invertible)")
    ell = np.linalg.solve(i_dm, np.eye(ny)) if ny else np.zeros((0, 0))
    cg = ell @ c
    dg = ell @ d @ ee
    ag = a + bm @ mm @ cg
    bg = bm @ mm @ dg + bm @ ee
    # structural feedthrough (boolean closure), so that round-off never invents a dependency
    dpat = d != 0
    reach = dpat @ (ee != 0)
    step = dpat @ (mm != 0)
    cur = reach.copy()
    for _ in range(ny):
        nxt = cur | (step @ cur)
        if (nxt == cur).all():
            break
        cur = nxt
    keep = [i for i, k in enumerate(y_keys) if k in needed]
    ad, bd, gd = foh(ag, bg, dt)
    label = members[0].name if len(members) == 1 else "+".join(b.name for b in members)
    mnames = tuple(b.name for b in members)
    # Outputs that depend on no input at this step are computed by the state-owning unit; each
    # output with direct feedthrough gets its own view unit, so that it is scheduled after
    # exactly the inputs it depends on (no false algebraic loop through the group).
    plain = [i for i in keep if not cur[i].any()]
    direct = [i for i in keep if cur[i].any()]
    m = len(ext)
    c_plain = cg[plain]
    # first-order-hold inputs: (input index, mode 1 predicted / 2 read ahead from a source)
    foh_in = [] if nx == 0 else [
        (j, 2 if isinstance(_block_of(wires, s), SourceBlock) else 1)
        for j, s in enumerate(ext) if s[0] not in held and np.any(bg[:, j] != 0)]
    a_aug = np.vstack([ad, c_plain @ ad])
    b_aug = np.vstack([bd, c_plain @ bd])
    g_aug = np.vstack([gd, c_plain @ gd])[:, [j for j, _ in foh_in]]
    nf = len(foh_in)
    # ip: [n, m, p, nf, then per FOH input (j, mode, producer unit, element) - the last two
    # are filled in by the compiler - then the block-sparse index of the update (_blocks)];
    # state: [x, y_plain, previous inputs (nf), steps done (predicted δ = 0 until a delayed input starts)]
    if nx:
        fp_main, blocks = _blocks(np.hstack([a_aug, b_aug, g_aug]))
    else:  # a static group: its outputs all have feedthrough, or it has none
        fp_main, blocks = np.zeros(0), [_linear.BLOCK_ROWS[0], 0, 0]
    ip = np.array([nx, m, len(plain), nf] + [v for j, mode in foh_in for v in (j, mode, -1, -1)]
                  + blocks, np.int64)
    main = Unit(name=label, members=mnames,
                packed=Packed(kinds.LTI, fp_main, ip, np.zeros(nx + len(plain) + (nf + 1 if nf else 0)), False),
                inputs=ext, outputs=[y_keys[i] for i in plain],
                feedthrough=np.zeros((len(plain), m), bool), continuous=(ag, bg, cg[keep], dg[keep]))
    units = [main]
    for i in direct:
        fp = np.concatenate([np.ascontiguousarray(cg[i:i + 1].T).ravel(),
                             np.ascontiguousarray(dg[i:i + 1].T).ravel()])
        units.append(Unit(name=f"{label}:{y_keys[i][0]}", members=mnames,
                          packed=Packed(kinds.LTI_VIEW, fp, np.array([nx, m, 1], np.int64), np.zeros(0), True),
                          inputs=ext, outputs=[y_keys[i]], feedthrough=cur[i:i + 1].copy(), state_of=label))
    return units
