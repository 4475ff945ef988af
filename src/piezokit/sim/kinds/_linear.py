"""Shared numba helpers of the linear kinds (``lti``, ``lti_view``, ``lti_sampled``).

Matrices are stored transposed, so that the inner loops run over contiguous memory (and
compile to SIMD code).
"""

from __future__ import annotations

from llvmlite import ir
import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

# The helpers index with unsigned integers: numba then omits the negative-index wrap-around
# check, and LLVM vectorizes the inner loops (measured: 3x faster than signed offsets, and
# 5x faster than slicing 2-D views, whose reference counting dominates small systems).

@njit(cache=True, nogil=True)
def output(fp, c0, n, m, p, x, xo, u, sig, so):
    """sig[so:so+p] = C x + D u, with C^T (n×p) at fp[c0:] followed by D^T (m×p)."""
    up = np.uint64(p)
    uc = np.uint64(c0)
    ux = np.uint64(xo)
    us = np.uint64(so)
    d0 = uc + np.uint64(n) * up
    for i in range(up):
        sig[us + i] = 0.0
    for j in range(np.uint64(n)):
        xj = x[ux + j]
        base = uc + j * up
        for i in range(up):
            sig[us + i] += fp[base + i] * xj
    for j in range(np.uint64(m)):
        uj = u[j]
        base = d0 + j * up
        for i in range(up):
            sig[us + i] += fp[base + i] * uj


@njit(cache=True, nogil=True)
def update(fp, fo, n, m, x, xo, u, xn):
    """x[xo:xo+n] = A x + B u, with A^T (n×n) at fp[fo:] followed by B^T (m×n); xn scratch."""
    update_aug(fp, fo, n, n, m, x, xo, u, xn)


@njit(cache=True, nogil=True)
def update_aug(fp, fo, n, na, m, x, xo, u, xn):
    """x[xo:xo+na] = [A; CA] x[xo:xo+n] + [B; CB] u, transposed blocks (n×na), (m×na) at fp[fo:]."""
    una = np.uint64(na)
    uf = np.uint64(fo)
    ux = np.uint64(xo)
    for i in range(una):
        xn[i] = 0.0
    for j in range(np.uint64(n)):
        xj = x[ux + j]
        base = uf + j * una
        for i in range(una):
            xn[i] += fp[base + i] * xj
    b0 = uf + np.uint64(n) * una
    for j in range(np.uint64(m)):
        uj = u[j]
        base = b0 + j * una
        for i in range(una):
            xn[i] += fp[base + i] * uj
    for i in range(una):
        x[ux + i] = xn[i]


@njit(cache=True, nogil=True)
def gather(in_idx, io, ni, sig, u):
    for j in range(ni):
        u[j] = sig[in_idx[io + j]]


@njit(cache=True, nogil=True)
def foh_increments(ip, po, nf, m, na, xo, x, u, src_off, src_data, out_len, row_next):
    """u[m + i] = δ of the i-th first-order-hold input: read ahead (a source's next sample)
    or predicted (w_k − w_{k−1}, zero on the first step of a run from rest). The previous
    inputs and a started flag live after the group's augmented state, at x[xo + na:]."""
    xp = xo + na
    started = x[xp + nf] != 0.0
    for i in range(nf):
        e = po + 4 + 4 * i
        uj = u[ip[e]]
        if ip[e + 1] == 2:
            sb = ip[e + 2]
            d = src_data[src_off[sb] + row_next * out_len[sb] + ip[e + 3]] - uj
        else:
            d = uj - x[xp + i] if started else 0.0
            x[xp + i] = uj
        u[m + i] = d
    x[xp + nf] = 1.0


# --------------------------------------------------------------------------- block product
#: Rows per block of the block-sparse layout of a linear group's update, one choice per group
#: (:func:`piezokit.sim.diagram._blocks`): two or four 4-wide vectors of float64 (AVX2).
BLOCK_ROWS = (8, 16)

_F64 = ir.DoubleType()
_VEC = ir.VectorType(_F64, 4)
_I64 = ir.IntType(64)
_I32 = ir.IntType(32)


def _data(context, builder, ty, value):
    return context.make_array(ty)(context, builder, value).data


def _i64(context, builder, ty, value):
    return context.cast(builder, value, ty, types.int64)


def _block_product(rows: int):
    """The intrinsic ``block_product_<rows>(fp, fo, ip, e0, z, out)`` for blocks of ``rows`` rows."""
    nvec = rows // 4

    def typer(typingctx, fp, fo, ip, e0, z, out):
        sig = types.void(fp, fo, ip, e0, z, out)

        def codegen(context, builder, signature, args):
            a = signature.args
            fptr = _data(context, builder, a[0], args[0])
            fo_ = _i64(context, builder, a[1], args[1])
            iptr = _data(context, builder, a[2], args[2])
            e0_ = _i64(context, builder, a[3], args[3])
            zptr = _data(context, builder, a[4], args[4])
            optr = _data(context, builder, a[5], args[5])
            nb = builder.load(builder.gep(iptr, [builder.add(e0_, _I64(1))]))
            ptr0 = builder.add(e0_, _I64(2))
            cols = builder.add(builder.add(e0_, _I64(3)), nb)
            accs = [cgutils.alloca_once(builder, _VEC) for _ in range(nvec)]
            undef = ir.Constant(_VEC, ir.Undefined)
            zeros = ir.Constant(_VEC, [0.0] * 4)
            bcast = ir.Constant(ir.VectorType(_I32, 4), [0] * 4)
            with cgutils.for_range(builder, nb) as block:
                t0 = builder.load(builder.gep(iptr, [builder.add(ptr0, block.index)]))
                t1 = builder.load(builder.gep(iptr, [builder.add(ptr0, builder.add(block.index, _I64(1)))]))
                for v in range(nvec):
                    builder.store(zeros, accs[v])
                with cgutils.for_range_slice(builder, t0, t1, _I64(1)) as (t, _):
                    c = builder.load(builder.gep(iptr, [builder.add(cols, t)]))
                    zc = builder.insert_element(undef, builder.load(builder.gep(zptr, [c])), _I32(0))
                    zc = builder.shuffle_vector(zc, undef, bcast)
                    base = builder.add(fo_, builder.mul(t, _I64(rows)))
                    for v in range(nvec):
                        p = builder.bitcast(builder.gep(fptr, [builder.add(base, _I64(4 * v))]), _VEC.as_pointer())
                        prod = builder.fmul(builder.load(p, align=8), zc)
                        builder.store(builder.fadd(builder.load(accs[v]), prod), accs[v])
                row = builder.mul(block.index, _I64(rows))
                for v in range(nvec):
                    p = builder.bitcast(builder.gep(optr, [builder.add(row, _I64(4 * v))]), _VEC.as_pointer())
                    builder.store(builder.load(accs[v]), p, align=8)
            return context.get_dummy_value()

        return sig, codegen

    typer.__name__ = f"block_product_{rows}"
    typer.__doc__ = f"""``out[:nb·{rows}] = M z`` for the block-sparse M of one linear group, in blocks of {rows} rows.

    ``ip[e0:]`` = [{rows}, nb, ptr (nb + 1), kept columns, ...]; the values of block b are at
    ``fp[fo + {rows}·t ...]`` for its kept columns t = ptr[b] .. ptr[b+1] − 1, {rows} contiguous
    entries each (:func:`piezokit.sim.diagram._blocks`). Emitted as LLVM vector code (numba
    leaves the SLP vectorizer off, so scalar accumulators would stay scalar): per kept
    column one broadcast of z_c and, per 4 rows, one vector multiply and one vector add into
    a register accumulator. Each row sums its products in ascending column order with a
    separate multiply and add (no fused multiply-add), as a scalar loop would.
    """
    return intrinsic(typer)


block_product_8 = _block_product(8)
block_product_16 = _block_product(16)
