"""Fixed-point plan (Q15 / Q31) and the reference model of its integer arithmetic.

Every signal s — each input, each state, each section output — is stored as a W-bit integer
S = round(s·2^f_s) with its own fractional bits f_s, the largest with

    bound_s ≤ (2^(W−1) − 1)·2^(−f_s),
    bound_s = Σ_j U_j ‖h_{u_j→s}‖₁ + Σ_r 2^(−f_r−1) ‖h_{w_r→s}‖₁,

the worst case over inputs |u_j| ≤ U_j (ℓ1 norms, :mod:`piezokit.export.bounds`) plus the worst
case of every rounding r upstream, computed on the *quantized* coefficients (the plan is
iterated until the formats no longer change). So no signal can overflow for inputs within
the range; the saturating stores are a guard that the tests show is never reached.

Each row (one stored signal) is a sum Σ_j c_j s_j over the section's states and inputs. With
the row's accumulator fractional bits F (the largest that keeps every |c_j|·2^(F−f_j) below
2^(W−1), and F − f_dst ≤ 62 − W so the sum fits 64 bits), the integer coefficients are
Q_j = round(c_j·2^(F−f_j)); the products Q_j·S_j (< 2^62) are summed exactly in a 64-bit
accumulator (wrapping arithmetic: the final sum fits, so a wrapped partial sum does not
matter), then rounded to the destination: S_dst = sat_W((acc + 2^(sh−1)) >> sh), sh = F − f_dst
(arithmetic shift; a left shift when sh < 0). The rounding error of a store is at most
2^(−f_dst−1): the quantization-noise bound at output y is Σ_r 2^(−f_r−1)‖h_{w_r→y}‖₁. The
coefficient error (quantized against ideal system) is bounded by Σ_j U_j ‖h_ideal − h_quant‖₁.

A word length is *realizable* when the quantized controller is stable and the two bounds
together stay below ``tolerance`` (default 1 %) of the output's worst-case range; otherwise
:func:`plan` raises :class:`~piezokit.errors.ExportError` naming the bits that would do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piezokit.errors import ExportError, ParameterError
from piezokit.export.bounds import l1_norms
from piezokit.export.realization import Realization, Section

#: Formats: name -> word bits.
FORMATS = {"q15": 16, "q31": 32}
#: Longest word: products of two words and their sums must fit the 64-bit accumulator.
_MAX_WORD = 32
_MASK = (1 << 64) - 1


def _wrap64(v: int) -> int:
    v &= _MASK
    return v - (1 << 64) if v >> 63 else v


@dataclass(frozen=True)
class Row:
    """One stored signal: Σ_j coef_j · src_j, rounded by ``shift``.

    ``terms`` are (source, index, integer coefficient) with source ``"x"`` (the section's
    state) or ``"v"`` (the section's input); ``dst_frac`` the destination's fractional bits.
    """

    terms: tuple
    shift: int
    acc_frac: int
    dst_frac: int


@dataclass(frozen=True)
class SectionPlan:
    """Integer rows of one section: outputs first (from the current state), then states."""

    out_rows: tuple
    state_rows: tuple
    state_frac: tuple
    out_frac: tuple


@dataclass(frozen=True)
class FixedPlan:
    """A complete fixed-point program and its figures.

    Attributes
    ----------
    word : int
        Word bits W (16 or 32 for C; the model accepts 8–32).
    input_frac : tuple of int
    sections : tuple of SectionPlan
    input_range : tuple of float
        U_j, the bound of each input's magnitude (controller units).
    signal_bounds : numpy.ndarray
        bound_s of every state then section output.
    noise_bound : numpy.ndarray
        Worst-case rounding error at each output (controller units).
    coefficient_error_bound : numpy.ndarray
        Worst-case |y_ideal − y_quantized-coefficients| at each output, inputs within range.
    output_range : numpy.ndarray
        Worst-case |y| of the ideal controller.
    quantized : Realization
        The realization with the coefficients the integers represent.
    """

    word: int
    input_frac: tuple
    sections: tuple
    input_range: tuple
    signal_bounds: np.ndarray
    noise_bound: np.ndarray
    coefficient_error_bound: np.ndarray
    output_range: np.ndarray
    quantized: Realization

    def output_limits(self, saturation: tuple) -> list:
        """(lo, hi) in controller units → integer limits per output, in each output's format."""
        lim = (1 << (self.word - 1)) - 1
        return [(max(-lim - 1, int(math.ceil(saturation[0] * 2.0 ** f))),
                 min(lim, int(math.floor(saturation[1] * 2.0 ** f)))) for f in self.output_frac]

    @property
    def output_frac(self) -> tuple:
        """Fractional bits of the controller outputs."""
        return self.sections[-1].out_frac

    def quantize_input(self, u: np.ndarray) -> np.ndarray:
        """Inputs (N, m) in controller units → integers (rounded, saturated), dtype int64."""
        u = np.asarray(u, dtype=float).reshape(-1, len(self.input_frac))
        lim = (1 << (self.word - 1)) - 1
        q = np.rint(u * np.exp2(np.asarray(self.input_frac, dtype=float)))
        return np.clip(q, -lim - 1, lim).astype(np.int64)

    def dequantize_output(self, y: np.ndarray) -> np.ndarray:
        """Output integers → controller units."""
        return np.asarray(y, dtype=float) * np.exp2(-np.asarray(self.output_frac, dtype=float))

    def to_dict(self) -> dict:
        """JSON-ready summary (formats and bounds)."""
        return {"word_bits": self.word, "input_frac_bits": list(self.input_frac),
                "state_frac_bits": [list(s.state_frac) for s in self.sections],
                "output_frac_bits": [list(s.out_frac) for s in self.sections],
                "input_range": list(self.input_range),
                "noise_bound": self.noise_bound.tolist(),
                "coefficient_error_bound": self.coefficient_error_bound.tolist(),
                "output_range": self.output_range.tolist()}


def _frac_for(bound: float, word: int) -> int:
    lim = (1 << (word - 1)) - 1
    if bound <= 0.0:
        return word - 1
    return int(math.floor(math.log2(lim / bound)))


def _row(coefs: np.ndarray, fracs: list, srcs: list, dst_frac: int, word: int) -> tuple[Row, np.ndarray]:
    """Integer row for real coefficients ``coefs`` over sources of fractional bits ``fracs``;
    returns the row and the coefficients it represents."""
    lim = (1 << (word - 1)) - 1
    cands = [math.floor(math.log2(lim / abs(c))) + f for c, f in zip(coefs, fracs) if c != 0.0]
    acc = min(cands) if cands else dst_frac
    acc = min(acc, dst_frac + 62 - word)
    terms, eff = [], np.zeros(len(coefs))
    for k, (c, f, src) in enumerate(zip(coefs, fracs, srcs)):
        if c == 0.0:
            continue
        q = int(round(c * 2.0 ** (acc - f)))
        q = max(-lim, min(lim, q))
        if q == 0:
            continue
        terms.append((src[0], src[1], q))
        eff[k] = q * 2.0 ** (f - acc)
    return Row(tuple(terms), acc - dst_frac, acc, dst_frac), eff


def _build(r: Realization, word: int, fin: list, fx: list, fy: list) -> tuple[tuple, Realization]:
    """Integer program and quantized realization for the formats (per section lists)."""
    plans, secs = [], []
    fv = fin
    for s, sfx, sfy in zip(r.sections, fx, fy):
        n, m = s.b.shape
        fr = list(sfx) + list(fv)
        srcs = [("x", j) for j in range(n)] + [("v", j) for j in range(m)]
        outs, states = [], []
        ce, de = np.zeros_like(s.c), np.zeros_like(s.d)
        ae, be = np.zeros_like(s.a), np.zeros_like(s.b)
        for i in range(s.c.shape[0]):
            row, eff = _row(np.concatenate([s.c[i], s.d[i]]), fr, srcs, sfy[i], word)
            outs.append(row)
            ce[i], de[i] = eff[:n], eff[n:]
        for i in range(n):
            row, eff = _row(np.concatenate([s.a[i], s.b[i]]), fr, srcs, sfx[i], word)
            states.append(row)
            ae[i], be[i] = eff[:n], eff[n:]
        plans.append(SectionPlan(tuple(outs), tuple(states), tuple(sfx), tuple(sfy)))
        secs.append(Section(ae, be, ce, de))
        fv = sfy
    return tuple(plans), Realization(r.kind, tuple(secs), r.dt)


def _split(r: Realization, vec) -> tuple[list, list]:
    """Per-section (state, output) lists from a flat vector ordered like Flat signals."""
    n = r.order
    xs, ys, i, j = [], [], 0, n
    for s in r.sections:
        xs.append(list(vec[i:i + s.order]))
        ys.append(list(vec[j:j + s.c.shape[0]]))
        i += s.order
        j += s.c.shape[0]
    return xs, ys


def _noise_steps(r: Realization, fx: list, fy: list) -> np.ndarray:
    return np.exp2(-np.array([f for sec in fx for f in sec] + [f for sec in fy for f in sec],
                             dtype=float) - 1.0)


def _attempt(r: Realization, word: int, urange: np.ndarray, tolerance: float, max_iter: int = 8):
    """Iterate the formats to a fixed point; returns (plan, ok, reason)."""
    f = r.flat()
    ideal = l1_norms(f.a, f.b, f.cs, f.ds) @ urange
    out_range = ideal[f.out_rows]
    fin = [_frac_for(u, word) for u in urange]
    bounds = ideal.copy()
    for _ in range(max_iter):
        fx, fy = _split(r, [_frac_for(b * (1 + 1e-9), word) for b in bounds])
        plans, q = _build(r, word, fin, fx, fy)
        fq = q.flat()
        rho = float(np.max(np.abs(np.linalg.eigvals(fq.a)))) if fq.a.size else 0.0
        if rho >= 1.0:
            return None, False, f"quantized controller unstable (spectral radius {rho:.6g})"
        g = l1_norms(fq.a, np.hstack([fq.b, fq.bw]), fq.cs, np.hstack([fq.ds, fq.dws]))
        m = fq.b.shape[1]
        noise_w = _noise_steps(r, fx, fy)
        new = g[:, :m] @ urange + g[:, m:] @ noise_w
        fx2, fy2 = _split(r, [_frac_for(b * (1 + 1e-9), word) for b in new])
        if fx2 == fx and fy2 == fy:
            bounds = new
            break
        bounds = np.maximum(bounds, new)
    else:
        return None, False, "formats did not settle"
    noise = (g[:, m:] @ noise_w)[f.out_rows]
    # coefficient error: ideal minus quantized, in parallel
    nq = fq.a.shape[0]
    da = np.block([[f.a, np.zeros((f.a.shape[0], nq))], [np.zeros((nq, f.a.shape[0])), fq.a]])
    db = np.vstack([f.b, fq.b])
    dc = np.hstack([f.cs[f.out_rows], -fq.cs[fq.out_rows]])
    dd = f.ds[f.out_rows] - fq.ds[fq.out_rows]
    cerr = l1_norms(da, db, dc, dd) @ urange
    plan = FixedPlan(word, tuple(fin), plans, tuple(float(u) for u in urange), bounds, noise, cerr,
                     out_range, q)
    worst = float(np.max((noise + cerr) / np.maximum(out_range, 1e-300)))
    if worst > tolerance:
        return plan, False, (f"rounding-noise + coefficient-error bound is {100 * worst:.3g} % of the "
                             f"output range (tolerance {100 * tolerance:g} %)")
    return plan, True, ""


def plan(r: Realization, fmt: str, input_range, *, tolerance: float = 0.01) -> FixedPlan:
    """Fixed-point program for ``r`` in format ``fmt`` (module docstring).

    Parameters
    ----------
    r : Realization
    fmt : {"q15", "q31"} or int
        Format name, or a word length in bits (8–32, for the model only).
    input_range : float or sequence of float
        U_j > 0: the largest |u_j| the controller will see, per input (one value: all inputs).
    tolerance : float
        Largest accepted (noise + coefficient error) bound as a fraction of the output range.

    Returns
    -------
    FixedPlan

    Raises
    ------
    ExportError
        When the word length is not realizable; the message states the bits needed.
    """
    word = FORMATS.get(fmt, fmt) if isinstance(fmt, str) else int(fmt)
    if not isinstance(word, int) or not 8 <= word <= _MAX_WORD:
        raise ParameterError(f"format: expected q15, q31 or a word length 8..{_MAX_WORD}, got {fmt!r}")
    urange = np.broadcast_to(np.asarray(input_range, dtype=float), (r.ninputs,)).copy()
    if urange.size != r.ninputs or not np.all(np.isfinite(urange)) or np.any(urange <= 0):
        raise ParameterError(f"input_range: expected {r.ninputs} positive finite value(s), got {input_range!r}")
    p, ok, why = _attempt(r, word, urange, tolerance)
    if ok:
        return p
    needed = None
    if word < _MAX_WORD and _attempt(r, _MAX_WORD, urange, tolerance)[1]:
        lo, hi = word, _MAX_WORD  # lo fails, hi passes: bisect (the figures improve with the word length)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if _attempt(r, mid, urange, tolerance)[1] else (mid, hi)
        needed = hi
    name = fmt if isinstance(fmt, str) else f"{word}-bit"
    more = (f"needs {needed} bits" if needed else
            f"not realizable in {_MAX_WORD}-bit words with a 64-bit accumulator either")
    raise ExportError(f"format {name}: {word}-bit words are not enough for this controller ({more}; "
                      f"at {word} bits the {why})")


# ------------------------------------------------------------------------------------------
# reference model of the integer arithmetic (the generated C is bit-exact against it)


def _store(acc: int, row: Row, word: int) -> tuple[int, bool]:
    acc = _wrap64(acc)
    if row.shift > 0:
        v = _wrap64(acc + (1 << (row.shift - 1))) >> row.shift
    else:
        v = _wrap64(acc << -row.shift)
    hi = (1 << (word - 1)) - 1
    if v > hi:
        return hi, True
    if v < -hi - 1:
        return -hi - 1, True
    return v, False


@dataclass(frozen=True)
class FixedRun:
    """Output of :func:`simulate_fixed`: integer outputs (N, p), the count of saturated stores,
    and the largest |integer| each state reached (for headroom checks)."""

    y: np.ndarray
    saturations: int
    state_peak: np.ndarray


def fixed_step(p: FixedPlan, xs: list, v: list, ff: list | None = None,
               out_limits: list | None = None) -> tuple[list, int]:
    """One step of the integer program: updates the section states ``xs`` (lists of int) in
    place and returns (integer outputs, saturations of this step).

    Parameters
    ----------
    p : FixedPlan
    xs : list of list of int
        State of each section (zeros initially: ``[[0] * n_i for each section]``).
    v : list of int
        Inputs in their formats.
    ff : list of int, optional
        Feedforward in the output formats.
    out_limits : list of (int, int), optional
        Output clamps (see :meth:`FixedPlan.output_limits`).

    Returns
    -------
    (list of int, int)
    """
    w = p.word
    hi = (1 << (w - 1)) - 1
    sats = 0
    for si, s in enumerate(p.sections):
        x = xs[si]
        outs = []
        for row in s.out_rows:
            val, sat = _store(sum(q * (x[j] if src == "x" else v[j]) for src, j, q in row.terms), row, w)
            sats += sat
            outs.append(val)
        new = []
        for row in s.state_rows:
            val, sat = _store(sum(q * (x[j] if src == "x" else v[j]) for src, j, q in row.terms), row, w)
            sats += sat
            new.append(val)
        xs[si] = new
        v = outs
    if ff is not None:
        out = []
        for j, val in enumerate(v):
            t = val + int(ff[j])
            t2 = max(-hi - 1, min(hi, t))
            sats += t2 != t
            out.append(t2)
        v = out
    if out_limits is not None:
        out = []
        for j, val in enumerate(v):
            t = max(out_limits[j][0], min(out_limits[j][1], val))
            sats += t != val
            out.append(t)
        v = out
    return v, sats


class FixedModelStepper:
    """The reference integer model stepped one sample at a time (for closed loops without a
    C compiler): ``step(u_int) -> y_int``, saturations counted in ``saturations``."""

    def __init__(self, p: FixedPlan, out_limits: list | None = None) -> None:
        self.plan, self.out_limits = p, out_limits
        self.xs = [[0] * len(s.state_rows) for s in p.sections]
        self.saturations = 0

    def step(self, u_int) -> np.ndarray:
        """One step on integer inputs; returns the integer outputs."""
        y, sat = fixed_step(self.plan, self.xs, [int(q) for q in u_int], out_limits=self.out_limits)
        self.saturations += sat
        return np.array(y, dtype=np.int64)


def simulate_fixed(p: FixedPlan, u_int: np.ndarray, *, ff_int: np.ndarray | None = None,
                   out_limits: list | None = None) -> FixedRun:
    """Run the integer program on integer inputs (N, m) from zero state.

    Parameters
    ----------
    p : FixedPlan
    u_int : numpy.ndarray
        Inputs in their formats (see :meth:`FixedPlan.quantize_input`).
    ff_int : numpy.ndarray, optional
        Feedforward (N, p) in the output format, added to the output with saturation.
    out_limits : list of (lo, hi) of int, optional
        Output clamp per output, in the output's format (clamps are counted with the
        saturations, as in the C).

    Returns
    -------
    FixedRun
    """
    u_int = np.asarray(u_int, dtype=np.int64).reshape(-1, len(p.input_frac))
    xs = [[0] * len(s.state_rows) for s in p.sections]
    npk = sum(len(s.state_rows) for s in p.sections)
    peak = np.zeros(npk, dtype=np.int64)
    nout = len(p.sections[-1].out_rows)
    y = np.zeros((u_int.shape[0], nout), dtype=np.int64)
    sats = 0
    for k in range(u_int.shape[0]):
        ff = None if ff_int is None else ff_int[k]
        yk, sat = fixed_step(p, xs, [int(q) for q in u_int[k]], ff, out_limits)
        sats += sat
        y[k] = yk
        flat = [abs(v) for sec in xs for v in sec]
        if flat:
            peak = np.maximum(peak, np.array(flat, dtype=np.int64))
    return FixedRun(y, int(sats), peak)
