"""A direct-feedthrough output y = C x + D u of a merged linear group whose state lives in the
group's own unit (so outputs that need no input are computed first). fp = C^T (n×p), D^T (m×p).
"""

from __future__ import annotations

from numba import njit

from piezokit.sim.kinds import _linear as _la

CODE = 11
NAME = "lti_view"


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """y = C x + D u."""
    n = ip[po]
    m = ip[po + 1]
    _la.gather(in_idx, io, ni, sig, su)
    _la.output(fp, fo, n, m, no, x, xo, su, sig, so)
