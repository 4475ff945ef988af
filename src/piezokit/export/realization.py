"""Realizations of a discrete controller, and the figures that choose between them.

A :class:`Realization` is a cascade of state-space sections: section i reads the output of
section i−1 (the first reads the controller input) and the last one's output is the
controller output. One section is a plain state space (``ss``, ``balanced``, ``modal``); a
cascade of second-order sections (``sos``, SISO only) has one section per biquad, written as
the two-state system

    A = [[−a1, 1], [−a2, 0]],  B = [[b1 − a1 b0], [b2 − a2 b0]],  C = [1, 0],  D = b0,

which is the transposed direct form II with its recursive coefficients a1, a2 stored as they
are (so their quantization moves the poles as in a biquad).

Figures (:func:`assess`), computed for each candidate:

* **coefficient sensitivity** — for each pole λ of a section, S = Σ_ij |w_i| |v_j| |a_ij| /
  |wᴴv| (v, w right and left eigenvectors; exact entries 0 and ±1 excluded): a relative
  perturbation ε of every coefficient moves λ by at most about S ε. The figure reported is
  ``stability_bits`` = max over poles of log2(S / (1 − |λ|)): the fractional coefficient bits
  below which a worst-case rounding may push a pole out of the unit circle;
* **round-off noise gain** (Mullis–Roberts) — with every state and section output scaled to
  its ℓ2 peak for a unit input (Gramian), G = Σ_j peak_j² Σ_y ‖h_{j→y}‖₂² / peak_y², summed
  over the rounding points j: the output noise power in units of the output's own quantum
  when every signal has the same word length. 1 is the floor (one rounding at the output).

``auto`` picks the candidate with the smallest noise gain among those whose stability bits
fit the format's coefficient bits (the most robust one if none does).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

from piezokit.errors import ExportError, ParameterError
from piezokit.export.controller import DiscreteController

KINDS = ("ss", "sos", "balanced", "modal")


@dataclass(frozen=True)
class Section:
    """One state-space section x' = A x + B v, y = C x + D v (float64 arrays)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray

    @property
    def order(self) -> int:
        """States of the section."""
        return self.a.shape[0]


@dataclass(frozen=True)
class Realization:
    """A controller as a cascade of sections.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    sections : tuple of Section
    dt : float
        Sample period, s.
    """

    kind: str
    sections: tuple
    dt: float

    @property
    def order(self) -> int:
        """Total number of states."""
        return sum(s.order for s in self.sections)

    @property
    def ninputs(self) -> int:
        """Controller inputs."""
        return self.sections[0].b.shape[1]

    @property
    def noutputs(self) -> int:
        """Controller outputs."""
        return self.sections[-1].c.shape[0]

    def flat(self) -> "Flat":
        """The cascade as one system with its rounding points as extra inputs (see :class:`Flat`)."""
        return flatten(self)

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """Float64 response to ``u`` (N, m) from zero state, shape (N, p)."""
        u = np.asarray(u, dtype=float).reshape(-1, self.ninputs)
        xs = [np.zeros(s.order) for s in self.sections]
        y = np.empty((u.shape[0], self.noutputs))
        for k in range(u.shape[0]):
            v = u[k]
            for i, s in enumerate(self.sections):
                w = s.c @ xs[i] + s.d @ v
                xs[i] = s.a @ xs[i] + s.b @ v
                v = w
            y[k] = v
        return y


@dataclass(frozen=True)
class Flat:
    """A realization unrolled: x' = A x + B u + Bw w, signals s = Cs x + Ds u + Dws w.

    ``x`` stacks the section states; the rounding points ``w`` are one per state (added to the
    stored next state) and one per section output (added to the stored output). ``signals``
    stacks every state then every section output; ``out_rows`` indexes the controller outputs
    among them.
    """

    a: np.ndarray
    b: np.ndarray
    bw: np.ndarray
    cs: np.ndarray
    ds: np.ndarray
    dws: np.ndarray
    out_rows: np.ndarray


def flatten(r: Realization) -> Flat:
    """Unroll the cascade ``r`` (see :class:`Flat`)."""
    n, m = r.order, r.ninputs
    nw = n + sum(s.c.shape[0] for s in r.sections)
    a = np.zeros((n, n))
    b = np.zeros((n, m))
    bw = np.zeros((n, nw))
    cv, dv, dwv = np.zeros((m, n)), np.eye(m), np.zeros((m, nw))  # v = cv x + dv u + dwv w
    outs_c, outs_d, outs_w = [], [], []
    i0, w0 = 0, n
    for s in r.sections:
        k = s.order
        idx = slice(i0, i0 + k)
        a[idx] += s.b @ cv
        a[idx, idx] += s.a
        b[idx] = s.b @ dv
        bw[idx] = s.b @ dwv
        bw[idx, idx] += np.eye(k)
        p = s.c.shape[0]
        yc = s.d @ cv
        yc[:, idx] += s.c
        yd = s.d @ dv
        yw = s.d @ dwv
        yw[:, w0:w0 + p] += np.eye(p)
        outs_c.append(yc)
        outs_d.append(yd)
        outs_w.append(yw)
        cv, dv, dwv = yc, yd, yw
        i0 += k
        w0 += p
    cs = np.vstack([np.eye(n)] + outs_c)
    ds = np.vstack([np.zeros((n, m))] + outs_d)
    dws = np.vstack([np.zeros((n, nw))] + outs_w)
    p = r.noutputs
    rows = np.arange(cs.shape[0] - p, cs.shape[0])
    return Flat(a, b, bw, cs, ds, dws, rows)


# ------------------------------------------------------------------------------------------
# builders


def _check_equal(ctrl: DiscreteController, r: Realization, what: str) -> Realization:
    """Reject a realization whose frequency response differs from the controller's."""
    f = r.flat()
    w = np.concatenate([[0.0], np.geomspace(1e-4, 0.999, 40) * math.pi])
    z = np.exp(1j * w)
    n = ctrl.order
    worst = 0.0
    for zk in z:
        h0 = ctrl.c @ np.linalg.solve(zk * np.eye(n) - ctrl.a, ctrl.b) + ctrl.d if n else ctrl.d
        c, d = f.cs[f.out_rows], f.ds[f.out_rows]
        h1 = c @ np.linalg.solve(zk * np.eye(f.a.shape[0]) - f.a, f.b) + d if f.a.size else d
        worst = max(worst, float(np.max(np.abs(h1 - h0)) / max(np.max(np.abs(h0)), 1e-300)))
    if worst > 1e-6:
        raise ExportError(f"realization {what}: frequency response differs from the controller's by "
                          f"{worst:.2g} (relative); the controller is too ill-conditioned for this form")
    return r


def direct(ctrl: DiscreteController) -> Realization:
    """The controller's own matrices, one section."""
    return Realization("ss", (Section(ctrl.a, ctrl.b, ctrl.c, ctrl.d),), ctrl.dt)


def balanced(ctrl: DiscreteController) -> Realization:
    """Balanced realization (equal, diagonal Gramians), square-root method; one section."""
    a, b, c, d = ctrl.a, ctrl.b, ctrl.c, ctrl.d
    if ctrl.order == 0:
        return direct(ctrl)
    wc = sla.solve_discrete_lyapunov(a, b @ b.T)
    wo = sla.solve_discrete_lyapunov(a.T, c.T @ c)

    def sqrt_psd(m):
        ev, vec = np.linalg.eigh((m + m.T) / 2)
        return vec * np.sqrt(np.clip(ev, 0.0, None))

    lc, lo = sqrt_psd(wc), sqrt_psd(wo)
    u, hsv, vt = np.linalg.svd(lo.T @ lc)
    if hsv[-1] <= 1e-12 * hsv[0]:
        raise ExportError(f"realization balanced: the controller is not minimal (Hankel singular "
                          f"values down to {hsv[-1] / hsv[0]:.1e} of the largest); use modal or ss")
    s = np.diag(hsv ** -0.5)
    t = lc @ vt.T @ s
    ti = s @ u.T @ lo.T
    r = Realization("balanced", (Section(ti @ a @ t, ti @ b, c @ t, d.copy()),), ctrl.dt)
    return _check_equal(ctrl, r, "balanced")


def modal(ctrl: DiscreteController) -> Realization:
    """Real block-diagonal (modal) realization: one 1×1 block per real pole, one 2×2 block
    [[σ, ω], [−ω, σ]] per complex pair, each block's B and C rows balanced in norm."""
    a, b, c, d = ctrl.a, ctrl.b, ctrl.c, ctrl.d
    n = ctrl.order
    if n == 0:
        return direct(ctrl)
    lam, v = np.linalg.eig(a)
    order = np.lexsort((np.imag(lam), np.abs(lam)))
    lam, v = lam[order], v[:, order]
    if np.linalg.cond(v) > 1e10:
        raise ExportError("realization modal: the controller has (nearly) repeated poles "
                          f"(eigenvector condition {np.linalg.cond(v):.1e}); use balanced or ss")
    cols, blocks, k = [], [], 0
    while k < n:
        if abs(lam[k].imag) <= 1e-12 * max(1.0, abs(lam[k])):
            cols.append(np.real(v[:, k:k + 1]))
            blocks.append(np.array([[lam[k].real]]))
            k += 1
        else:
            j = k + 1
            if j >= n or abs(lam[j] - np.conj(lam[k])) > 1e-9 * abs(lam[k]):
                raise ExportError("realization modal: complex poles not in conjugate pairs")
            lk = lam[k] if lam[k].imag > 0 else lam[j]
            vk = v[:, k] if lam[k].imag > 0 else v[:, j]
            cols.append(np.column_stack([vk.real, vk.imag]))
            blocks.append(np.array([[lk.real, lk.imag], [-lk.imag, lk.real]]))
            k += 2
    t = np.hstack(cols)
    ti = np.linalg.inv(t)
    bm, cm = ti @ b, c @ t
    i0 = 0
    for blk in blocks:
        kk = blk.shape[0]
        nb, nc = np.linalg.norm(bm[i0:i0 + kk]), np.linalg.norm(cm[:, i0:i0 + kk])
        if nb > 0 and nc > 0:
            s = math.sqrt(nb / nc)
            bm[i0:i0 + kk] /= s
            cm[:, i0:i0 + kk] *= s
        i0 += kk
    am = sla.block_diag(*blocks)
    r = Realization("modal", (Section(am, bm, cm, d.copy()),), ctrl.dt)
    return _check_equal(ctrl, r, "modal")


def sos(ctrl: DiscreteController) -> Realization:
    """Cascade of second-order sections (SISO only), from the poles, zeros and gain
    (``scipy.signal.zpk2sos``: poles nearest the unit circle last)."""
    if ctrl.ninputs != 1 or ctrl.noutputs != 1:
        raise ExportError(f"realization sos: needs a SISO controller, got {ctrl.noutputs}x{ctrl.ninputs}; "
                          f"use balanced or modal")
    if ctrl.order == 0:
        return Realization("sos", (Section(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                                           ctrl.d.copy()),), ctrl.dt)
    with warnings.catch_warnings():  # conditioning is checked below, on the frequency response
        warnings.simplefilter("ignore", sig.BadCoefficients)
        z, p, k = sig.ss2zpk(ctrl.a, ctrl.b, ctrl.c, ctrl.d)
    z = z[np.isfinite(z)]
    if z.size > p.size:
        raise ExportError("realization sos: more zeros than poles (non-causal)")
    # zpk2sos reads the zeros and poles in z^-1 form, which drops the relative degree
    # dly = #poles - #zeros (its result is z^dly H): put those delays back by shifting the
    # numerators of sections that have a free trailing coefficient.
    tab = np.array(sig.zpk2sos(z, p, k), dtype=float)
    dly = p.size - z.size
    for row in tab:
        while dly > 0 and row[2] == 0.0 and (row[0] != 0.0 or row[1] != 0.0):
            row[0], row[1], row[2] = 0.0, row[0], row[1]
            dly -= 1
    if dly:
        raise ExportError("realization sos: cannot place the controller's delays in the sections; use ss or modal")
    secs = []
    for b0, b1, b2, _a0, a1, a2 in tab:
        if a2 == 0.0 and b2 == 0.0:
            secs.append(Section(np.array([[-a1]]), np.array([[b1 - a1 * b0]]), np.array([[1.0]]),
                                np.array([[b0]])))
        else:
            secs.append(Section(np.array([[-a1, 1.0], [-a2, 0.0]]),
                                np.array([[b1 - a1 * b0], [b2 - a2 * b0]]),
                                np.array([[1.0, 0.0]]), np.array([[b0]])))
    r = Realization("sos", tuple(secs), ctrl.dt)
    if r.order not in (ctrl.order, ctrl.order + 1):  # + 1: a padded pole at the origin (a delay state)
        raise ExportError(f"realization sos: {r.order} states from the zeros and poles, controller has "
                          f"{ctrl.order}")
    return _check_equal(ctrl, r, "sos")


BUILDERS = {"ss": direct, "sos": sos, "balanced": balanced, "modal": modal}


def realize(ctrl: DiscreteController, kind: str) -> Realization:
    """Build the realization ``kind`` (one of :data:`KINDS`) of ``ctrl``.

    Parameters
    ----------
    ctrl : DiscreteController
    kind : str

    Returns
    -------
    Realization
    """
    if kind not in BUILDERS:
        raise ParameterError(f"realization: expected one of {', '.join(KINDS)} or auto, got {kind!r}")
    return BUILDERS[kind](ctrl)


# ------------------------------------------------------------------------------------------
# figures


@dataclass(frozen=True)
class Assessment:
    """Figures of one candidate realization.

    Attributes
    ----------
    kind : str
    stability_bits : float
        Fractional coefficient bits below which a pole may leave the unit circle (log2).
    pole_sensitivity : float
        Largest S of any pole (see the module docstring).
    noise_gain : float
        Round-off noise gain with ℓ2 scaling (≥ 1).
    nonzero_coefficients : int
        Coefficients the step multiplies by (not 0 or ±1).
    error : str or None
        Why the candidate could not be built (then the other figures are nan).
    """

    kind: str
    stability_bits: float
    pole_sensitivity: float
    noise_gain: float
    nonzero_coefficients: int
    error: str | None = None

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in self.__dict__.items()}


def _trivial(x: np.ndarray) -> np.ndarray:
    return (x == 0.0) | (np.abs(x) == 1.0)


def coefficient_count(r: Realization) -> int:
    """Number of coefficients that are not exactly 0 or ±1."""
    return int(sum(np.count_nonzero(~_trivial(m)) for s in r.sections for m in (s.a, s.b, s.c, s.d)))


def pole_sensitivity(r: Realization) -> tuple[float, float]:
    """(max S, stability bits) over the poles of every section (module docstring)."""
    smax, bits = 0.0, -math.inf
    for s in r.sections:
        if s.order == 0:
            continue
        lam, vl, vr = sla.eig(s.a, left=True, right=True)
        mag = np.where(_trivial(s.a), 0.0, np.abs(s.a))
        for k in range(lam.size):
            v, w = vr[:, k], vl[:, k]
            sk = float(np.abs(w) @ mag @ np.abs(v) / abs(np.vdot(w, v)))
            smax = max(smax, sk)
            margin = 1.0 - abs(lam[k])
            if sk > 0:
                bits = max(bits, math.log2(sk / margin) if margin > 0 else math.inf)
    return smax, bits


def l2_peaks_and_noise_gain(r: Realization) -> tuple[np.ndarray, float]:
    """ℓ2 norm of the response of every signal to a unit impulse on each input (root of
    the sum over inputs), and the round-off noise gain G with that scaling."""
    f = r.flat()
    n = f.a.shape[0]
    if n:
        wc = sla.solve_discrete_lyapunov(f.a, f.b @ f.b.T)
        var = np.einsum("ij,jk,ik->i", f.cs, wc, f.cs) + np.sum(f.ds ** 2, axis=1)
    else:
        var = np.sum(f.ds ** 2, axis=1)
    peaks = np.sqrt(np.maximum(var, 0.0))
    g = 0.0
    for row in f.out_rows:
        py = peaks[row]
        if py == 0:
            continue
        c = f.cs[row:row + 1]
        if n:
            wo = sla.solve_discrete_lyapunov(f.a.T, c.T @ c)
            h2 = np.einsum("ji,jk,ki->i", f.bw, wo, f.bw) + f.dws[row] ** 2
        else:
            h2 = f.dws[row] ** 2
        g += float(np.sum(peaks ** 2 * h2)) / py ** 2
    return peaks, g


def assess(r: Realization) -> Assessment:
    """The figures of ``r`` (module docstring)."""
    smax, bits = pole_sensitivity(r)
    _, g = l2_peaks_and_noise_gain(r)
    return Assessment(r.kind, float(bits), float(smax), float(g), coefficient_count(r))


def candidates(ctrl: DiscreteController) -> list[str]:
    """Realization kinds that apply to ``ctrl`` (``sos`` only for SISO)."""
    siso = ctrl.ninputs == 1 and ctrl.noutputs == 1
    return [k for k in KINDS if siso or k != "sos"]


def choose(ctrl: DiscreteController, kind: str = "auto", coefficient_bits: int = 52,
           one_section: bool = False) -> tuple[Realization, list[Assessment]]:
    """Build the requested realization (or choose one) and assess every candidate.

    Parameters
    ----------
    ctrl : DiscreteController
    kind : str
        ``auto`` or one of :data:`KINDS`.
    coefficient_bits : int
        Fractional bits of the target's coefficients (52 float64, 23 float32, 15/31 fixed).
    one_section : bool
        ``auto`` only: leave out ``sos`` (anti-windup needs a one-section realization).

    Returns
    -------
    (Realization, list of Assessment)
        The realization used and the figures of every candidate (failed ones with ``error``).
    """
    built, table = {}, []
    kinds = [k for k in candidates(ctrl) if not (one_section and k == "sos")] if kind == "auto" else [kind]
    if kind != "auto" and kind not in BUILDERS:
        raise ParameterError(f"realization: expected auto or one of {', '.join(KINDS)}, got {kind!r}")
    for k in kinds:
        try:
            r = BUILDERS[k](ctrl)
        except ExportError as exc:
            if kind != "auto":
                raise
            table.append(Assessment(k, math.nan, math.nan, math.nan, 0, str(exc)))
            continue
        built[k] = r
        table.append(assess(r))
    ok = [a for a in table if a.error is None]
    if kind != "auto":
        return built[kind], table
    fits = [a for a in ok if a.stability_bits <= coefficient_bits]
    best = min(fits, key=lambda a: a.noise_gain) if fits else min(ok, key=lambda a: a.stability_bits)
    return built[best.kind], table
