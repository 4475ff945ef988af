"""The compiled closed loop: one numba kernel over the registered block kinds.

Private and pure: every argument is a flat array built by :mod:`piezokit.sim.compile`; the
kernel allocates nothing per step and calls no Python. One step k (time k·dt) has two phases:

1. outputs, in topological order: each unit reads its inputs from the signal vector ``sig``
   and writes its outputs there (operator-like blocks also advance their memory here, and
   sampled systems sample and update at their sample instants);
2. state updates of the units that have them at the plant step (linear groups, delays), from
   the inputs of step k (a linear group sees each input held or as a ramp, see
   :mod:`piezokit.sim.kinds.lti`).

The per-kind code is in the modules of :mod:`piezokit.sim.kinds`; ``numba.literal_unroll``
over :data:`~piezokit.sim.kinds.OUTPUTS` / :data:`~piezokit.sim.kinds.UPDATES` inlines each
kind's functions into one if-chain on the kind code at compile time, so there is one kernel
(compiled once, cached on disk) for every diagram.
"""

from __future__ import annotations

import math

import numpy as np
from numba import literal_unroll, njit

from piezokit.sim import kinds as K

_OUTPUTS = K.OUTPUTS
_UPDATES = K.UPDATES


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
    su = scratch_u
    sx = scratch_x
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
            for e in literal_unroll(_OUTPUTS):
                if kd == e[0]:
                    e[1](k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
                         src_off, src_data, out_len, phase, period)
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
            for e in literal_unroll(_UPDATES):
                if kd == e[0]:
                    e[1](k, k0, dt, b, out_off[b], out_len[b], in_off[b], in_len[b], fp_off[b], ip_off[b],
                         x_off[b], sig, in_idx, fp, ip, x, su, sx, src_off, src_data, out_len, phase, period)
    return 0, k1, -1
