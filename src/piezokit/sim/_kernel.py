"""The compiled closed loop: one numba kernel over the closed set of block kinds.

Private and pure: every argument is a flat array built by :mod:`piezokit.sim.compile`; the
kernel allocates nothing per step and calls no Python. One step k (time k·dt) has two phases:

1. outputs, in topological order: each unit reads its inputs from the signal vector ``sig``
   and writes its outputs there (operator-like blocks also advance their memory here, and
   sampled systems sample and update at their sample instants);
2. state updates of the units that have them at the plant step (linear systems, delays),
   with the inputs of step k held over [k dt, (k+1) dt) (ZOH).

Layouts in ``fp`` (n states, m inputs, p outputs), stored transposed so that the inner loops
run over contiguous memory (and compile to SIMD code):

- ``LTI`` (a merged continuous group; its outputs never depend on the current input): the
  augmented update ``[x; y]⁺ = [A_d; C A_d] x + [B_d; C B_d] u`` as ``[A_d; C A_d]^T`` (n×(n+p))
  and ``[B_d; C B_d]^T`` (m×(n+p)); the state holds ``[x; y]``, so the output phase is a copy.
- ``LTI_VIEW`` (an output of a group with direct feedthrough): ``C^T`` (n×p), ``D^T`` (m×p),
  reading the state of its group.
- ``LTI_SAMPLED``: ``A^T`` (n×n), ``B^T`` (m×n), ``C^T`` (n×p), ``D^T`` (m×p).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from piezokit.dynamics import _friction_kernel as _fr
from piezokit.hysteresis import _bouc_wen_kernel as _bw
from piezokit.hysteresis import _play_kernel as _pk
from piezokit.hysteresis import _preisach_kernel as _prk
from piezokit.sim import kinds as K

_SOURCE = K.SOURCE
_LTI = K.LTI
_LTI_SAMPLED = K.LTI_SAMPLED
_SATURATION = K.SATURATION
_DEAD_ZONE = K.DEAD_ZONE
_QUANTIZER = K.QUANTIZER
_TUNNELING = K.TUNNELING
_DELAY = K.DELAY
_BOUC_WEN = K.BOUC_WEN
_LTI_VIEW = K.LTI_VIEW
_OPERATOR = K.OPERATOR
_STICK_SLIP = K.STICK_SLIP
_SAWTOOTH = K.SAWTOOTH
_SWITCH = K.SWITCH
_PRODUCT = K.PRODUCT


@njit(cache=True)
def _operator(sub, fp, ip, state, u, dt):
    """Dispatch to the operator models of piezokit.hysteresis (codes of sim.blocks.OPERATOR_CODES)."""
    if sub == 1:
        return _pk.pi_step(fp, ip, state, u, dt)
    elif sub == 2:
        return _pk.mpi_step(fp, ip, state, u, dt)
    elif sub == 3:
        return _pk.mpi_inverse_step(fp, ip, state, u, dt)
    elif sub == 4:
        return _pk.rdpi_step(fp, ip, state, u, dt)
    elif sub == 5:
        return _pk.rdpi_inverse_step(fp, ip, state, u, dt)
    elif sub == 6:
        return _prk.preisach_step(fp, ip, state, u, dt)
    elif sub == 7:
        return _prk.creep_step(fp, ip, state, u, dt)
    elif sub == 8:
        return _bw.compensator_step(fp, ip, state, u, dt)
    return np.nan


# The helpers index with unsigned integers: numba then omits the negative-index wrap-around
# check, and LLVM vectorizes the inner loops (measured: 3x faster than signed offsets, and
# 5x faster than slicing 2-D views, whose reference counting dominates small systems).

@njit(cache=True)
def _lti_output(fp, c0, n, m, p, x, xo, u, sig, so):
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


@njit(cache=True)
def _lti_update(fp, fo, n, m, x, xo, u, xn):
    """x[xo:xo+n] = A x + B u, with A^T (n×n) at fp[fo:] followed by B^T (m×n); xn scratch."""
    _lti_update_aug(fp, fo, n, n, m, x, xo, u, xn)


@njit(cache=True)
def _lti_update_aug(fp, fo, n, na, m, x, xo, u, xn):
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


@njit(cache=True)
def _gather(in_idx, io, ni, sig, u):
    for j in range(ni):
        u[j] = sig[in_idx[io + j]]


@njit(cache=True)
def _foh_increments(ip, po, nf, m, na, xo, x, u, src_off, src_data, out_len, row_next):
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


@njit(cache=True)
def run(k0, k1, dt, order, kind, in_off, in_len, in_idx, out_off, out_len,
        fp_off, fp, ip_off, ip, x_off, x, period, src_off, src_data, src_len,
        sig, probe_idx, log_every, log, scratch_u, scratch_x):
    """Run steps k0 <= k < k1. Returns (status, step, unit): status 0 ok, 1 non-finite output.

    Logged rows: every step with k % log_every == 0 writes ``log[k // log_every - row0]``
    where row0 = ceil(k0 / log_every) is implied by the caller's slicing (log is the slice).
    """
    nu = order.shape[0]
    npr = probe_idx.shape[0]
    row = 0
    # phase counters instead of a modulo per step (an integer division costs ~30 ns)
    phase = np.empty(nu, np.int64)
    for b in range(nu):
        phase[b] = k0 % period[b]
    log_phase = k0 % log_every
    for k in range(k0, k1):
        # ---- phase 1: outputs in topological order
        for q in range(nu):
            b = order[q]
            kd = kind[b]
            so = out_off[b]
            no = out_len[b]
            io = in_off[b]
            ni = in_len[b]
            fo = fp_off[b]
            po = ip_off[b]
            xo = x_off[b]
            if kd == _SOURCE:
                base = src_off[b] + (k - k0) * no
                for i in range(no):
                    sig[so + i] = src_data[base + i]
            elif kd == _LTI:
                n = ip[po]
                for i in range(no):
                    sig[so + i] = x[xo + n + i]
            elif kd == _LTI_VIEW:
                n = ip[po]
                m = ip[po + 1]
                _gather(in_idx, io, ni, sig, scratch_u)
                _lti_output(fp, fo, n, m, no, x, xo, scratch_u, sig, so)
            elif kd == _LTI_SAMPLED:
                ph = phase[b]
                phase[b] = ph + 1 if ph + 1 < period[b] else 0
                if ph == 0:
                    n = ip[po]
                    m = ip[po + 1]
                    _gather(in_idx, io, ni, sig, scratch_u)
                    _lti_output(fp, fo + n * n + m * n, n, m, no, x, xo, scratch_u, sig, so)
                    _lti_update(fp, fo, n, m, x, xo, scratch_u, scratch_x)
            elif kd == _SATURATION:
                lo = fp[fo]
                hi = fp[fo + 1]
                for i in range(no):
                    v = sig[in_idx[io + i]]
                    sig[so + i] = lo if v < lo else (hi if v > hi else v)
            elif kd == _DEAD_ZONE:
                lo = fp[fo]
                hi = fp[fo + 1]
                for i in range(no):
                    v = sig[in_idx[io + i]]
                    sig[so + i] = v - hi if v > hi else (v - lo if v < lo else 0.0)
            elif kd == _QUANTIZER:
                qs = fp[fo]
                for i in range(no):
                    sig[so + i] = qs * np.floor(sig[in_idx[io + i]] / qs + 0.5)
            elif kd == _TUNNELING:
                d = sig[in_idx[io]]
                if d > fp[fo + 2]:
                    sig[so] = 0.0
                else:
                    if d < 0.0:
                        d = 0.0
                    sig[so] = fp[fo] * math.exp(-fp[fo + 1] * d)
            elif kd == _DELAY:
                nd = ip[po]
                pos = int(x[xo])
                for i in range(no):
                    sig[so + i] = x[xo + 1 + pos * no + i]
            elif kd == _BOUC_WEN:
                v = sig[in_idx[io]]
                xh = _bw.advance(fp, fo, x[xo], x[xo + 1], v)
                x[xo] = xh
                x[xo + 1] = v
                sig[so] = _bw.output(fp, fo, xh, v)
            elif kd == _OPERATOR:
                nfp = ip[po + 1]
                nip = ip[po + 2]
                ns = ip[po + 3]
                sig[so] = _operator(ip[po], fp[fo:fo + nfp], ip[po + 4:po + 4 + nip],
                                    x[xo:xo + ns], sig[in_idx[io]], dt)
            elif kd == _STICK_SLIP:
                xp = sig[in_idx[io]]
                _fr.advance(fp, fo, x, xo, x[xo + 3], xp, dt, ip[po])
                x[xo + 3] = xp
                sig[so] = x[xo]
            elif kd == _SAWTOOTH:
                amp = sig[in_idx[io]]
                amp = 0.0 if amp < 0.0 else (fp[fo + 1] if amp > fp[fo + 1] else amp)
                fr = sig[in_idx[io + 1]]
                fr = 0.0 if fr < 0.0 else (fp[fo + 2] if fr > fp[fo + 2] else fr)
                ph = x[xo]
                rp = fp[fo]
                v = amp * ph / rp if ph < rp else amp * (1.0 - ph) / (1.0 - rp)
                sig[so] = v if sig[in_idx[io + 2]] >= 0.0 else amp - v
                ph += fr * dt
                if ph >= 1.0:
                    ph -= 1.0
                x[xo] = ph
            elif kd == _SWITCH:
                for i in range(no):
                    if sig[in_idx[io + i]] > fp[fo]:
                        sig[so + i] = sig[in_idx[io + no + i]]
                    else:
                        sig[so + i] = sig[in_idx[io + 2 * no + i]]
            elif kd == _PRODUCT:
                for i in range(no):
                    sig[so + i] = sig[in_idx[io + i]] * sig[in_idx[io + no + i]]
            # divergence check of this unit's outputs
            for i in range(no):
                if not math.isfinite(sig[so + i]):
                    return 1, k, b
        # ---- logging
        if log_phase == 0:
            for i in range(npr):
                log[row, i] = sig[probe_idx[i]]
            row += 1
        log_phase += 1
        if log_phase == log_every:
            log_phase = 0
        # ---- phase 2: state updates at the plant step
        for q in range(nu):
            b = order[q]
            kd = kind[b]
            if kd == _LTI:
                po = ip_off[b]
                n = ip[po]
                if n > 0:
                    m = ip[po + 1]
                    nf = ip[po + 3]
                    xo = x_off[b]
                    _gather(in_idx, in_off[b], in_len[b], sig, scratch_u)
                    if nf > 0:
                        _foh_increments(ip, po, nf, m, n + out_len[b], xo, x, scratch_u,
                                        src_off, src_data, out_len, k + 1 - k0)
                    _lti_update_aug(fp, fp_off[b], n, n + out_len[b], m + nf, x, xo, scratch_u, scratch_x)
            elif kd == _DELAY:
                xo = x_off[b]
                no = out_len[b]
                nd = ip[ip_off[b]]
                pos = int(x[xo])
                io = in_off[b]
                for i in range(no):
                    x[xo + 1 + pos * no + i] = sig[in_idx[io + i]]
                pos += 1
                if pos == nd:
                    pos = 0
                x[xo] = pos
    return 0, k1, -1
