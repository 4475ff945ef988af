"""Rate-dependent PI and the improved direct-inverse rate-dependent PI of seed 004.

Seed 004 ("Improved direct inverse tracking control of a piezoelectric tube scanner for
high-speed AFM imaging"), eq 1-5.

Rate-dependent PI (eq 3 used as a forward model): the play weights are affine in the rate,

.. math::  y(t) = \\sum_{i=1}^{n} (k_i \\dot u(t) + b_i)\\, F_{r_i}[u](t).

Direct-inverse rate-dependent PI with saturation polynomial S and polynomial module G
(eq 2, 3, 4, 5 and the cost of eq 8): it maps the scanner's output y (µm) directly to the
input u (V) that produces it, so no inversion is computed,

.. math::

    \\hat u_G(t) = G\\Big(\\sum_{i=1}^{n} (k_i \\dot y(t) + b_i)\\, F_{r_i}[S(y)](t)\\Big),
    \\quad S(y) = \\sum_{j=1}^{m} c_j y^j, \\quad G(x) = \\sum_{l=1}^{q} g_l x^l.

Eq 5 prints ``G(w_h^T H_r[S(y)])``; eq 8 and the parameter list (k, b, c, g) show that the
rate-dependent weights of eq 3 are meant, which is what is implemented. Rates are backward
differences over the sample period ``dt`` (the seed samples at 50 µs); the first sample has
zero rate. The exact inverse of the forward rate-dependent PI is not provided: its weights
depend on the rate of the unknown input, and seed 004's answer to that is precisely the
direct-inverse model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError
from piezokit.hysteresis import _checks as C
from piezokit.hysteresis import _play_kernel as _k
from piezokit.hysteresis.response import OperatorResponse

# Table 1 of seed 004 (n = 10 plays, m = 5 saturation coefficients, 3 G coefficients).
_SEED004_K = np.array([1.8278, -0.8834, -0.8037, -0.2165, 0.3884, 0.3737, -2.0665, -1.2596,
                       6.9434, 8.7888]) * 1e-4
_SEED004_B = np.array([28.9617, -7.8865, -1.5569, -2.4188, -0.5172, -1.0034, -1.7155, 0.4559,
                       -1.1909, 2.7476])
_SEED004_C = np.array([0.9577, 0.0859, -0.0055, -0.0033, -0.0001])
_SEED004_G = np.array([3.5203, -0.0170, 0.0002])


def seed004_thresholds(n: int, y_max: float) -> np.ndarray:
    """Thresholds r_i = (i - 1) · y_max / n, i = 1..n (our reading of seed 004 after eq 1).

    The extracted text reads ``r_i = (i-1)/max{|y(t)|}``, which is not homogeneous in units
    and would make the thresholds shrink when the range grows; we read it as the usual uniform
    spread ``(i-1)/n · max|y(t)|`` over the output amplitude.
    """
    n = V.integer("n", n, minimum=1)
    return np.arange(n) * V.positive("y_max", y_max) / n


@dataclass(frozen=True, eq=False)
class RDPIParams:
    """Rate-dependent PI y = sum_i (k_i u' + b_i) F_{r_i}[u] (seed 004 eq 3).

    Attributes
    ----------
    thresholds : array_like, shape (n,)
        Play thresholds r_i, input units, strictly increasing, >= 0.
    slopes : array_like, shape (n,)
        k_i, output units per input unit per (input unit / s), i.e. weight change per unit rate.
    offsets : array_like, shape (n,)
        b_i, output units per input unit (the rate-independent weights).
    """

    thresholds: np.ndarray
    slopes: np.ndarray
    offsets: np.ndarray

    def __post_init__(self) -> None:
        r = C.thresholds("thresholds", self.thresholds, first_zero=False)
        k = C.vector("slopes", self.slopes)
        b = C.vector("offsets", self.offsets)
        C.same_size(thresholds=r, slopes=k, offsets=b)
        for name, a in (("thresholds", r), ("slopes", k), ("offsets", b)):
            object.__setattr__(self, name, a)

    @property
    def n(self) -> int:
        return int(self.thresholds.shape[0])

    def pack(self) -> tuple[np.ndarray, np.ndarray]:
        """Kernel vectors ``(fp, ip)`` for :func:`._play_kernel.rdpi_step`."""
        fp = np.concatenate([self.thresholds, self.slopes, self.offsets]).astype(np.float64)
        return fp, np.array([self.n], dtype=np.int64)

    def engine_spec(self, u0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(fp, ip, state0)`` for :func:`._play_kernel.rdpi_step`; state = [plays, u_prev]."""
        u0 = V.real("u0", u0)
        fp, ip = self.pack()
        z = np.clip(0.0, u0 - self.thresholds, u0 + self.thresholds)
        return fp, ip, np.concatenate([z, [u0]])

    def to_dict(self) -> dict:
        """JSON-ready description; ``kind`` from :mod:`piezokit.hysteresis.registry`."""
        return {"kind": C.kind_of(self), "thresholds": self.thresholds.tolist(), "slopes": self.slopes.tolist(),
                "offsets": self.offsets.tolist()}


@dataclass(frozen=True, eq=False)
class RDPIInverseParams:
    """Improved direct-inverse rate-dependent PI u = G(sum (k_i y' + b_i) F_{r_i}[S(y)]).

    Seed 004 eq 1-5. The input of this operator is the output y of the scanner (µm); its
    output is the voltage u (V).

    Attributes
    ----------
    thresholds : array_like, shape (n,)
        Play thresholds r_i in units of S(y) (≈ µm), strictly increasing, >= 0.
    slopes : array_like, shape (n,)
        k_i, V/µm per (µm/s).
    offsets : array_like, shape (n,)
        b_i, V/µm.
    saturation : array_like, shape (m,)
        c_1..c_m of S(y) = c_1 y + ... + c_m y^m (c_j in µm^(1-j)).
    polynomial : array_like, shape (q,)
        g_1..g_q of G(x) = g_1 x + ... + g_q x^q (g_l in V^(1-l)).
    """

    thresholds: np.ndarray
    slopes: np.ndarray
    offsets: np.ndarray
    saturation: np.ndarray
    polynomial: np.ndarray

    def __post_init__(self) -> None:
        RDPIParams.__post_init__(self)
        c = C.vector("saturation", self.saturation)
        g = C.vector("polynomial", self.polynomial)
        object.__setattr__(self, "saturation", c)
        object.__setattr__(self, "polynomial", g)

    @property
    def n(self) -> int:
        return int(self.thresholds.shape[0])

    @classmethod
    def seed004(cls, y_max: float = 4.0) -> "RDPIInverseParams":
        """Table 1 of seed 004 (n = 10, m = 5, G cubic), with thresholds r_i = (i-1)·y_max/n.

        The paper does not print the thresholds nor the output amplitude, only the rule after
        eq 1 (see :func:`seed004_thresholds` for the reading chosen). ``y_max`` defaults to
        4 µm: with Table 1, S(y) is increasing only for |y| below about 4.5 µm, and the 150 V
        p-p identification sine with sum(b)·g_1 ≈ 56 V/µm spans about ±1.3 µm of S, so 4 µm
        keeps every threshold inside the range where the model is meaningful. k is ×1e-4 as
        printed in the table header.
        """
        return cls(thresholds=seed004_thresholds(10, y_max), slopes=_SEED004_K.copy(),
                   offsets=_SEED004_B.copy(), saturation=_SEED004_C.copy(), polynomial=_SEED004_G.copy())

    def saturation_of(self, y) -> np.ndarray:
        """S(y) = sum_j c_j y^j (seed 004 eq 2)."""
        y = np.asarray(y, dtype=np.float64)
        return sum(c * y ** (j + 1) for j, c in enumerate(self.saturation))

    def pack(self) -> tuple[np.ndarray, np.ndarray]:
        """Kernel vectors ``(fp, ip)`` for :func:`._play_kernel.rdpi_inverse_step`."""
        fp = np.concatenate([self.thresholds, self.slopes, self.offsets, self.saturation, self.polynomial])
        ip = np.array([self.n, self.saturation.shape[0], self.polynomial.shape[0]], dtype=np.int64)
        return fp.astype(np.float64), ip

    def engine_spec(self, u0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(fp, ip, state0)`` for :func:`._play_kernel.rdpi_inverse_step`; ``u0`` is the first
        desired output y; state = [plays on S(y), y_prev]."""
        y0 = V.real("u0", u0)
        fp, ip = self.pack()
        s0 = float(self.saturation_of(y0))
        z = np.clip(0.0, s0 - self.thresholds, s0 + self.thresholds)
        return fp, ip, np.concatenate([z, [y0]])

    def to_dict(self) -> dict:
        """JSON-ready description; ``kind`` from :mod:`piezokit.hysteresis.registry`."""
        d = RDPIParams.to_dict(self)
        d.update(saturation=self.saturation.tolist(), polynomial=self.polynomial.tolist())
        return d


def simulate(params: RDPIParams | RDPIInverseParams, u, dt: float, state0=None) -> OperatorResponse:
    """Response of a rate-dependent PI operator to samples ``u`` taken every ``dt`` seconds.

    Parameters
    ----------
    params : RDPIParams or RDPIInverseParams
        Forward model (seed 004 eq 3) or direct-inverse model (eq 1-5; then ``u`` is the
        output trajectory y in µm and the response is the input voltage û_G).
    u : array_like, shape (N,)
        Input samples.
    dt : float
        Sample period (s), > 0; rates are (u[i] - u[i-1]) / dt.
    state0 : array_like, shape (n + 1,), optional
        Play memory followed by the previous input; by default ``engine_spec(u[0])[2]``
        (memory from zero after a loading to u[0], zero initial rate).

    Returns
    -------
    OperatorResponse
    """
    if not isinstance(params, (RDPIParams, RDPIInverseParams)):
        raise ParameterError(f"params: expected RDPIParams or RDPIInverseParams, got {type(params).__name__}")
    u = C.signal("u", u)
    dt = V.positive("dt", dt)
    fp, ip = params.pack()
    if state0 is None:
        state = params.engine_spec(0.0)[2]
        state[-1] = u[0]
    else:
        state = C.state_vector("state0", state0, params.n + 1)
    out = np.empty_like(u)
    if isinstance(params, RDPIParams):
        _k.rdpi_simulate(fp, ip, state, u, dt, out)
    else:
        _k.rdpi_inverse_simulate(fp, ip, state, u, dt, out)
    return OperatorResponse(input=u, output=out, state=state)
