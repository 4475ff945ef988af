"""Emitters of the specialised kernel (:mod:`._specialize`) for the linear kinds.

- ``lti`` update (a merged group, :mod:`.lti`): ``[x; y]⁺ = M z``, z = [x; w; δ], unrolled
  on the group's block-sparse layout (``ip``): every index is a literal, the FOH increments
  are computed input by input, and the product is either

  - ``"vector"`` (the default, :func:`vector_product`): an LLVM intrinsic generated for this
    layout — per block of rows and kept column, one broadcast of z_c and, per 4 rows, one
    vector load of the column's entries from ``fp`` at a constant offset, a multiply and an
    add; a 4-row slice of a column whose entries are all exact zeros is skipped; or
  - ``"scalar"``: one multiply and add per nonzero entry, written as Python source.

  Both sum each row over its columns in ascending order, as the generic block product does
  (:func:`~piezokit.sim.kinds._linear.block_product_8`), starting from the first product
  instead of 0.0 (so a row of zero products may end as −0.0 instead of +0.0, equal values);
  the skipped products are exact zeros. So the values equal the generic kernel's.
- ``lti`` output: the copy of the held outputs, indices as literals.
- ``lti_view`` output: ``y = C x + D u`` over the nonzero entries, as Python source.

The structure the source depends on (:func:`structure`) is the unit's ``ip`` and the zero
pattern of its ``fp`` (per entry, or per 4-row slice for the vector product), not the values.
"""

from __future__ import annotations

import hashlib

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from piezokit.sim.kinds import lti, lti_view

_F64 = ir.DoubleType()
_VEC = ir.VectorType(_F64, 4)
_I32 = ir.IntType(32)
_I64 = ir.IntType(64)


# --------------------------------------------------------------------------- layout of a group
def _group(cd, b: int) -> dict:
    """The block-sparse layout of linear group ``b`` (see :func:`piezokit.sim.diagram._blocks`)."""
    ip, po = cd.ip, int(cd.ip_off[b])
    n, m, _, nf = (int(v) for v in ip[po:po + 4])
    foh = [tuple(int(v) for v in ip[po + 4 + 4 * i: po + 8 + 4 * i]) for i in range(nf)]
    e0 = po + 4 + 4 * nf
    rows, nb = int(ip[e0]), int(ip[e0 + 1])
    ptr = [int(v) for v in ip[e0 + 2: e0 + 3 + nb]]
    cols = [int(v) for v in ip[e0 + 3 + nb: e0 + 3 + nb + ptr[-1]]]
    na = n + int(cd.out_len[b])
    slot = [int(v) for v in ip[e0 + 3 + nb + ptr[-1]: e0 + 3 + nb + ptr[-1] + na]]
    fo = int(cd.fp_off[b])
    vals = cd.fp[fo: fo + rows * ptr[-1]]
    return dict(n=n, m=m, nf=nf, foh=foh, rows=rows, nb=nb, ptr=ptr, cols=cols, na=na, slot=slot, fo=fo,
                vals=vals, end=e0 + 3 + nb + ptr[-1] + na)


def _view_vals(cd, b: int) -> np.ndarray:
    ip, po = cd.ip, int(cd.ip_off[b])
    n, m = int(ip[po]), int(ip[po + 1])
    fo = int(cd.fp_off[b])
    return cd.fp[fo: fo + (n + m) * int(cd.out_len[b])]


def structure(cd, b: int) -> list:
    """What the emitted code of unit ``b`` depends on: its ``ip`` and its fp zero pattern."""
    kd = int(cd.kind[b])
    if kd == lti.CODE:
        g = _group(cd, b)
        ipu = cd.ip[int(cd.ip_off[b]): g["end"]] if g["n"] > 0 else cd.ip[int(cd.ip_off[b]): int(cd.ip_off[b]) + 4]
        vals = g["vals"] if g["n"] > 0 else np.zeros(0)
        mask = np.concatenate([vals != 0.0, np.abs(vals).reshape(-1, 4).sum(axis=1) != 0.0]) if vals.size else vals
    else:
        po = int(cd.ip_off[b])
        ipu = cd.ip[po: po + 2]
        mask = _view_vals(cd, b) != 0.0
    return [ipu.tolist(), hashlib.sha256(np.packbits(mask.astype(bool)).tobytes() + str(mask.size).encode())
            .hexdigest()[:16]]


# --------------------------------------------------------------------------- the vector product
def vector_product(xo: int, naccs: int, steps: tuple, zsrc: tuple, stores: tuple):
    """An intrinsic ``f(fp, x, sig, sx)`` that computes one group's update for a fixed layout.

    Parameters
    ----------
    xo : int
        Offset of the group's state in ``x``.
    naccs : int
        Number of 4-row accumulators (4-row slices of the blocks).
    steps : tuple of (int, tuple of (int, int))
        In order, per kept column of a block: its column c of z and the (accumulator, offset
        in ``fp`` of the 4 contiguous entries) it adds to. Each accumulator thus sums its
        terms in ascending column order; going block by block, column by column, only one
        broadcast and the block's accumulators are live (the 16 vector registers suffice).
    zsrc : tuple of (int, int, int)
        (column, array, index) of every column read: array 0 = ``x``, 1 = ``sig``, 2 = ``sx``.
    stores : tuple of (int, int, int)
        (accumulator, lane, row): ``x[xo + row]`` = lane of the accumulator; an accumulator
        without terms stores +0.0. The stores follow every load (they overwrite x).
    """
    where = {col: (arr, idx) for col, arr, idx in zsrc}

    def typer(typingctx, fp, x, sig, sx):
        def codegen(context, builder, signature, args):
            ptrs = [context.make_array(t)(context, builder, v).data for t, v in zip(signature.args, args)]
            fptr, arrs = ptrs[0], ptrs[1:]
            undef = ir.Constant(_VEC, ir.Undefined)
            bcast = ir.Constant(ir.VectorType(_I32, 4), [0] * 4)
            vals = [None] * naccs
            for col, terms in steps:
                arr, idx = where[col]
                z = builder.load(builder.gep(arrs[arr], [_I64(idx)]))
                zc = builder.shuffle_vector(builder.insert_element(undef, z, _I32(0)), undef, bcast)
                for a, off in terms:
                    p = builder.bitcast(builder.gep(fptr, [_I64(off)]), _VEC.as_pointer())
                    prod = builder.fmul(builder.load(p, align=8), zc)
                    vals[a] = prod if vals[a] is None else builder.fadd(vals[a], prod)
            for a, lane, row in stores:
                v = _F64(0.0) if vals[a] is None else builder.extract_element(vals[a], _I32(lane))
                builder.store(v, builder.gep(arrs[0], [_I64(xo + row)]))
            return context.get_dummy_value()

        return types.void(fp, x, sig, sx), codegen

    return intrinsic(typer)


def _plan(g: dict, zsrc_of) -> tuple:
    """(naccs, steps, zsrc, stores) of :func:`vector_product` for group layout ``g``."""
    rows, fo, vals = g["rows"], g["fo"], g["vals"]
    nvec = rows // 4
    steps, stores, used = [], [], set()
    row_of = {s: r for r, s in enumerate(g["slot"])}
    for blk in range(g["nb"]):
        for t in range(g["ptr"][blk], g["ptr"][blk + 1]):
            terms = tuple((blk * nvec + v, fo + rows * t + 4 * v) for v in range(nvec)
                          if np.any(vals[rows * t + 4 * v: rows * t + 4 * v + 4] != 0.0))
            if terms:
                steps.append((g["cols"][t], terms))
                used.add(g["cols"][t])
        for v in range(nvec):
            for lane in range(4):
                s = blk * rows + 4 * v + lane
                if s in row_of:
                    stores.append((blk * nvec + v, lane, row_of[s]))
    zsrc = tuple(zsrc_of(c) for c in sorted(used))
    return g["nb"] * nvec, tuple(steps), zsrc, tuple(stores)


# --------------------------------------------------------------------------- emitters
def _lti_output(cd, b, ind, product, defs) -> str:
    so, no, xo = int(cd.out_off[b]), int(cd.out_len[b]), int(cd.x_off[b])
    n = int(cd.ip[int(cd.ip_off[b])])
    return "".join(f"{ind}sig[{so + i}] = x[{xo + n + i}]\n" for i in range(no))


def _foh_code(cd, b, g, ind, dst) -> list[str]:
    """The FOH increments δ_i of group ``b``, each assigned by ``dst(i, expr)``."""
    xo, n = int(cd.x_off[b]), g["n"]
    io = int(cd.in_off[b])
    xp = xo + g["na"]
    nf = g["nf"]
    lines = []
    if any(mode != 2 for _, mode, _, _ in g["foh"]):
        # steps done, for kinds.lti.foh_increment (the start-up rule of both kernels); the
        # delay's N is read from ip (a delay's length is a parameter)
        lines.append(f"{ind}done_{b} = x[{xp + nf}]\n")
    po = int(cd.ip_off[b])
    for i, (inp, mode, sb, el) in enumerate(g["foh"]):
        w = f"sig[{int(cd.in_idx[io + inp])}]"
        if mode == 2:
            width = int(cd.out_len[sb])
            expr = f"src_data[np.uint64(src_off[{sb}] + (k + 1 - k0) * {width} + {el})] - {w}"
            lines.append(dst(i, expr))
        else:
            lines.append(f"{ind}w_{b}_{i} = {w}\n")
            lines.append(dst(i, f"_lti.foh_increment(w_{b}_{i}, x[{xp + i}], done_{b}, ip[{po + 4 + 4 * i + 3}])"))
            lines.append(f"{ind}x[{xp + i}] = w_{b}_{i}\n")
    if nf:
        lines.append(f"{ind}if done_{b} < 4.0e15:\n{ind}    x[{xp + nf}] = done_{b} + 1.0\n"
                     if any(mode != 2 for _, mode, _, _ in g["foh"]) else
                     f"{ind}if x[{xp + nf}] < 4.0e15:\n{ind}    x[{xp + nf}] += 1.0\n")
    return lines


def _lti_update(cd, b, ind, product, defs) -> str:
    g = _group(cd, b)
    n, m = g["n"], g["m"]
    if n == 0:  # pragma: no cover - static groups are not in order_upd
        return f"{ind}pass\n"
    xo, io = int(cd.x_off[b]), int(cd.in_off[b])

    def zsrc_of(c):
        if c < n:
            return (c, 0, xo + c)
        if c < n + m:
            return (c, 1, int(cd.in_idx[io + c - n]))
        return (c, 2, c - n - m)

    if product == "vector":
        lines = _foh_code(cd, b, g, ind, lambda i, e: f"{ind}sx[{i}] = {e}\n")
        naccs, steps, zsrc, stores = _plan(g, zsrc_of)
        defs.append(f"_P{b} = _sl.vector_product({xo}, {naccs}, {steps!r}, {zsrc!r}, {stores!r})")
        lines.append(f"{ind}_P{b}(fp, x, sig, sx)\n")
        return "".join(lines)
    lines = _foh_code(cd, b, g, ind, lambda i, e: f"{ind}d_{b}_{i} = {e}\n")
    zname = {}
    for c in range(n + m + g["nf"]):
        _, arr, idx = zsrc_of(c)
        zname[c] = f"z_{b}_{c}"
        src = (f"x[{idx}]", f"sig[{idx}]", None)[arr] or f"d_{b}_{idx}"
        lines.append(f"{ind}{zname[c]} = {src}\n")
    rows, fo, vals = g["rows"], g["fo"], g["vals"]
    for r, s in enumerate(g["slot"]):
        blk, lane = divmod(s, rows)
        terms = [f"fp[{fo + rows * t + lane}] * {zname[g['cols'][t]]}"
                 for t in range(g["ptr"][blk], g["ptr"][blk + 1]) if vals[rows * t + lane] != 0.0]
        lines.append(f"{ind}x[{xo + r}] = {' + '.join(terms) or '0.0'}\n")
    return "".join(lines)


def _view_output(cd, b, ind, product, defs) -> str:
    ip, po = cd.ip, int(cd.ip_off[b])
    n, m = int(ip[po]), int(ip[po + 1])
    so, no, xo, io, fo = (int(a[b]) for a in (cd.out_off, cd.out_len, cd.x_off, cd.in_off, cd.fp_off))
    vals = _view_vals(cd, b)
    lines = []
    for i in range(no):
        terms = [f"fp[{fo + j * no + i}] * x[{xo + j}]" for j in range(n) if vals[j * no + i] != 0.0]
        terms += [f"fp[{fo + (n + j) * no + i}] * sig[{int(cd.in_idx[io + j])}]" for j in range(m)
                  if vals[(n + j) * no + i] != 0.0]
        lines.append(f"{ind}sig[{so + i}] = {' + '.join(terms) or '0.0'}\n")
    return "".join(lines)


#: Kind code -> {"output"/"update": emitter(cd, unit, indent, product, defs) -> source}.
EMITTERS = {lti.CODE: {"output": _lti_output, "update": _lti_update}, lti_view.CODE: {"output": _view_output}}
