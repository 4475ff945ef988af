"""A discrete-time linear system at its own sample period (a multiple of the plant step): at
each sample it reads its inputs, outputs y = C x + D u and updates x; its output is held in
between (a DAC). fp = A^T (n×n), B^T (m×n), C^T (n×p), D^T (m×p); ip = [n, m, p].
"""

from __future__ import annotations

from numba import njit

from piezokit.sim.kinds import _linear as _la

CODE = 3
NAME = "lti_sampled"


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """At a sample instant: output and state update; held otherwise."""
    ph = phase[b]
    phase[b] = ph + 1 if ph + 1 < period[b] else 0
    if ph == 0:
        n = ip[po]
        m = ip[po + 1]
        _la.gather(in_idx, io, ni, sig, su)
        _la.output(fp, fo + n * n + m * n, n, m, no, x, xo, su, sig, so)
        _la.update(fp, fo, n, m, x, xo, su, sx)
