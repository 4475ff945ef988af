"""A discrete-time linear system at its own sample period (a multiple of the plant step): at
each sample it outputs y = C x + D u from the inputs of that step, then updates x; its
output is held in between (a DAC). fp = A^T (n×n), B^T (m×n), C^T (n×p), D^T (m×p); ip = [n, m, p].

The output (phase 1) reads the inputs only through D: a system with D = 0 has no direct
feedthrough, so the scheduler may place it before the units that produce its inputs, and
it must not read them there. The state update x ← A x + B u_k runs in phase 2, after every
output of step k is final, so a system with D = 0 and one with D ≠ 0 both see the input
u_k of their sample instant (tests/sim/test_sampled_input_timing.py).
"""

from __future__ import annotations

from numba import njit

from piezokit.sim.kinds import _linear as _la

CODE = 3
NAME = "lti_sampled"


@njit(cache=True)
def output(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """At a sample instant: y = C x + D u (u enters only through D, so with D = 0 a stale u
    read before its producers ran contributes exact zeros); held otherwise."""
    if phase[b] == 0:
        n = ip[po]
        m = ip[po + 1]
        _la.gather(in_idx, io, ni, sig, su)
        _la.output(fp, fo + n * n + m * n, n, m, no, x, xo, su, sig, so)


@njit(cache=True)
def update(k, k0, dt, b, so, no, io, ni, fo, po, xo, sig, in_idx, fp, ip, x, su, sx,
           src_off, src_data, out_len, phase, period):
    """At a sample instant: x ← A x + B u_k, from the final inputs of step k. Advances the
    phase counter (every step)."""
    ph = phase[b]
    phase[b] = ph + 1 if ph + 1 < period[b] else 0
    if ph == 0:
        n = ip[po]
        m = ip[po + 1]
        _la.gather(in_idx, io, ni, sig, su)
        _la.update(fp, fo, n, m, x, xo, su, sx)
