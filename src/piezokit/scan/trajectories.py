"""Lateral scan trajectories: raster, Archimedean spiral and Lissajous (seeds 000 and 004).

Every trajectory is a frozen, validated dataclass in SI units (m, s, Hz) with

- :attr:`duration` (s), :meth:`bounds` (the nominal x/y box, m);
- :meth:`position`, :meth:`velocity`, :meth:`acceleration` at any time points (analytic);
- :meth:`sample` returning a typed :class:`ScanPath` (``t, x, y, segment, direction``);
- :meth:`reference` returning the plain contiguous float64 ``(x, y)`` arrays the simulation
  engine consumes, and :meth:`time_grid` building a fixed-step time grid.

Outside ``[0, duration]`` the scanner holds its start / end position (zero velocity), so a
simulation may add settling time before or after the scan.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError


@dataclass(frozen=True, eq=False)
class ScanPath:
    """Positions of a scan sampled on a time grid.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time points (s).
    x, y : ndarray, shape (n,)
        Nominal lateral position (m).
    segment : ndarray of int64, shape (n,)
        Nominal segment index: raster line (0 .. lines-1), spiral turn (0 .. turns-1),
        Lissajous x sweep (half period of the x sine).
    direction : ndarray of int8, shape (n,)
        +1 on a raster trace (x increasing), -1 on a retrace, 0 where not meaningful
        (spiral, Lissajous).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    segment: np.ndarray
    direction: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])


class _Trajectory(ABC):
    """Shared sampling logic; subclasses implement ``_pva(t, order)`` on clipped times."""

    duration: float

    def _times(self, timepts) -> np.ndarray:
        return V.finite_array("timepts", timepts, ndim=1, min_len=1)

    def _clip(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        inside = (t >= 0.0) & (t <= self.duration)
        return np.clip(t, 0.0, self.duration), inside

    def position(self, timepts) -> tuple[np.ndarray, np.ndarray]:
        """Nominal position ``(x, y)`` (m) at ``timepts`` (s)."""
        t, _ = self._clip(self._times(timepts))
        return self._pva(t, 0)

    def velocity(self, timepts) -> tuple[np.ndarray, np.ndarray]:
        """Nominal velocity ``(vx, vy)`` (m/s); zero outside ``[0, duration]``."""
        t, inside = self._clip(self._times(timepts))
        vx, vy = self._pva(t, 1)
        return np.where(inside, vx, 0.0), np.where(inside, vy, 0.0)

    def acceleration(self, timepts) -> tuple[np.ndarray, np.ndarray]:
        """Nominal acceleration ``(ax, ay)`` (m/s²); zero outside ``[0, duration]``."""
        t, inside = self._clip(self._times(timepts))
        ax, ay = self._pva(t, 2)
        return np.where(inside, ax, 0.0), np.where(inside, ay, 0.0)

    def reference(self, timepts) -> tuple[np.ndarray, np.ndarray]:
        """x and y references (m) as contiguous float64 arrays, the engine's input format."""
        x, y = self.position(timepts)
        return np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(y, dtype=np.float64)

    def time_grid(self, dt: float) -> np.ndarray:
        """Fixed-step grid ``0, dt, 2 dt, ...`` covering ``[0, duration]`` (s)."""
        step = V.positive("dt", dt)
        n = int(math.ceil(self.duration / step - 1e-9))
        if n > 200_000_000:
            raise ParameterError(f"dt: {step} s gives {n} steps for a {self.duration} s scan (limit 2e8)")
        return np.arange(n + 1, dtype=np.float64) * step

    def sample(self, timepts) -> ScanPath:
        """Sample the trajectory at ``timepts`` (s); see :class:`ScanPath`."""
        t = self._times(timepts)
        tc, _ = self._clip(t)
        x, y = self._pva(tc, 0)
        seg, direction = self._segments(tc)
        return ScanPath(t=t, x=x, y=y, segment=seg, direction=direction)

    @abstractmethod
    def _pva(self, t, order):
        """Position (order 0), velocity (1) or acceleration (2) at the clipped times ``t``."""

    @abstractmethod
    def _segments(self, t):
        """Segment index and direction of each sample at the clipped times ``t``."""


# --------------------------------------------------------------------------------------------
# Raster
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=True)
class Raster(_Trajectory):
    """Raster scan: triangle wave on x, smooth staircase on y (seed 000 §V-A).

    One x period (trace, x increasing, then retrace) scans one line; y then steps by
    :math:`\\Delta y = h/(L-1)` with a raised-cosine step

    .. math:: y = y_0 + \\Delta y \\left[k - 1 + \\tfrac12\\left(1 - \\cos \\pi\\,
              \\frac{t - kT + \\sigma/2}{\\sigma}\\right)\\right], \\quad |t - kT| < \\sigma/2

    centred on the line boundary :math:`t = kT` (where x is at its minimum), with
    :math:`T = 1/f_\\text{line}` and :math:`\\sigma` = ``step_fraction`` · T.

    With ``turnaround`` = f > 0 the x velocity reverses along a half sine over
    :math:`\\tau = fT` centred on each extreme: :math:`v(s) = v \\sin(\\pi s/\\tau)`, s the time
    from the extreme, so x is C² (acceleration continuous, peak :math:`\\pi v/\\tau`) and the
    extremes stay exactly at ``x0`` and ``x0 + width`` with the constant sweep speed
    :math:`v = w / (T/2 - \\tau + 2\\tau/\\pi)`.

    Attributes
    ----------
    width : float
        Scan length along x (m, > 0).
    height : float
        Distance between the first and the last line (m, > 0).
    lines : int
        Number of lines (>= 2).
    line_rate : float
        Frequency of the x triangle (Hz, > 0): trace + retrace of one line per period.
    turnaround : float
        Fraction of the line period spent in each smoothed turn-around, in [0, 0.5); 0 gives a
        sharp triangle.
    step_fraction : float
        Duration of a y step as a fraction of the line period, in [0, 1]; 0 gives sharp steps.
    x0, y0 : float
        Lower-left corner of the scanned box (m).
    """

    width: float = 1e-6
    height: float = 2e-6
    lines: int = 10
    line_rate: float = 10.0
    turnaround: float = 0.0
    step_fraction: float = 0.1
    x0: float = 0.0
    y0: float = 0.0

    def __post_init__(self) -> None:
        V.positive("width", self.width)
        V.positive("height", self.height)
        V.integer("lines", self.lines, minimum=2)
        V.positive("line_rate", self.line_rate)
        f = V.real("turnaround", self.turnaround)
        if not 0.0 <= f < 0.5:
            raise ParameterError(f"turnaround: expected a fraction in [0, 0.5), got {f}")
        V.in_range("step_fraction", self.step_fraction, 0.0, 1.0)
        V.real("x0", self.x0)
        V.real("y0", self.y0)

    @classmethod
    def seed000(cls) -> "Raster":
        """Seed 000 §V-A: 1 µm × 2 µm in about 1 s (10 lines at 10 Hz; line count not given)."""
        return cls(width=1e-6, height=2e-6, lines=10, line_rate=10.0)

    @classmethod
    def for_duration(cls, width: float, height: float, lines: int, duration: float,
                     **kwargs) -> "Raster":
        """Raster whose ``lines`` lines take ``duration`` seconds (line_rate = lines/duration)."""
        d = V.positive("duration", duration)
        n = V.integer("lines", lines, minimum=2)
        return cls(width=width, height=height, lines=n, line_rate=n / d, **kwargs)

    @property
    def duration(self) -> float:
        """Scan time lines / line_rate (s)."""
        return self.lines / self.line_rate

    @property
    def period(self) -> float:
        """Line period T = 1/line_rate (s)."""
        return 1.0 / self.line_rate

    @property
    def line_spacing(self) -> float:
        """Δy = height / (lines - 1) (m)."""
        return self.height / (self.lines - 1)

    @property
    def sweep_speed(self) -> float:
        """Constant |dx/dt| outside the turn-arounds (m/s)."""
        tp = self.period
        tau = self.turnaround * tp
        return self.width / (tp / 2 - tau + 2 * tau / math.pi)

    def line_positions(self) -> np.ndarray:
        """Nominal y of every line (m)."""
        return self.y0 + self.line_spacing * np.arange(self.lines)

    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of the scanned box (m)."""
        return (self.x0, self.x0 + self.width, self.y0, self.y0 + self.height)

    def _x(self, t: np.ndarray, order: int) -> np.ndarray:
        tp = self.period
        tau = self.turnaround * tp
        v = self.sweep_speed
        c = t * self.line_rate
        ph = np.where(c >= self.lines, tp, (c - np.floor(c)) * tp)  # the end is on the last retrace
        rising = ph <= tp / 2
        s = np.where(rising, ph, tp - ph)  # time from the last trough, mirrored on the fall
        sign = np.where(rising, 1.0, -1.0)  # d s / d t
        if tau == 0.0:
            xs = v * s
            dxs = np.full_like(s, v)
            ddxs = np.zeros_like(s)
        else:
            h = tau / 2
            lin = (s > h) & (s < tp / 2 - h)
            low = s <= h
            r = tp / 2 - s
            xs = np.where(low, v * tau / math.pi * (1 - np.cos(math.pi * s / tau)),
                          np.where(lin, v * tau / math.pi + v * (s - h),
                                   self.width - v * tau / math.pi * (1 - np.cos(math.pi * r / tau))))
            dxs = np.where(low, v * np.sin(math.pi * s / tau),
                           np.where(lin, v, v * np.sin(math.pi * r / tau)))
            ddxs = np.where(low, v * math.pi / tau * np.cos(math.pi * s / tau),
                            np.where(lin, 0.0, -v * math.pi / tau * np.cos(math.pi * r / tau)))
        if order == 0:
            return self.x0 + xs
        if order == 1:
            return sign * dxs
        return ddxs  # sign**2 == 1

    def _y(self, t: np.ndarray, order: int) -> np.ndarray:
        tp = self.period
        sig = self.step_fraction * tp
        dy = self.line_spacing
        c = t * self.line_rate
        line = np.clip(np.floor(c), 0, self.lines - 1)
        b = np.rint(c)
        u = t - b * tp
        in_step = (b >= 1) & (b <= self.lines - 1) & (np.abs(u) < sig / 2) if sig > 0 else np.zeros(t.shape, bool)
        if sig > 0:
            # only samples inside a step (|u| < sig/2) use arg: clip so the others cannot overflow
            arg = math.pi * (np.clip(u, -0.5 * sig, 0.5 * sig) / sig + 0.5)
        else:
            arg = np.zeros_like(t)
        if order == 0:
            frac = 0.5 * (1 - np.cos(arg))
            return self.y0 + dy * np.where(in_step, b - 1 + frac, line)
        if order == 1:
            return np.where(in_step, dy * math.pi / (2 * sig) * np.sin(arg) if sig > 0 else 0.0, 0.0)
        return np.where(in_step, dy * (math.pi / sig) ** 2 / 2 * np.cos(arg) if sig > 0 else 0.0, 0.0)

    def _pva(self, t, order):
        return self._x(t, order), self._y(t, order)

    def _segments(self, t):
        c = t * self.line_rate
        k = np.floor(c)
        seg = np.clip(k, 0, self.lines - 1).astype(np.int64)
        # the end point t = duration belongs to the last line's retrace
        direction = np.where((c - k < 0.5) & (k < self.lines), 1, -1).astype(np.int8)
        return seg, direction


# --------------------------------------------------------------------------------------------
# Spiral
# --------------------------------------------------------------------------------------------


def _arc_length(theta: np.ndarray, a: float) -> np.ndarray:
    """Length of the Archimedean spiral r = aθ from 0 to θ: (a/2)(θ√(1+θ²) + asinh θ)."""
    return 0.5 * a * (theta * np.sqrt(1 + theta * theta) + np.arcsinh(theta))


def _theta_of_length(s: np.ndarray, a: float) -> np.ndarray:
    """Invert :func:`_arc_length` by Newton's method from the right (monotone convergence)."""
    th = np.sqrt(2 * s / a)  # s(θ) >= aθ²/2, so this is an upper bound of the root
    for _ in range(60):
        f = _arc_length(th, a) - s
        step = f / (a * np.sqrt(1 + th * th))
        th = th - step
        if np.all(np.abs(step) <= 1e-13 * (1 + th)):
            break
    return np.maximum(th, 0.0)


@dataclass(frozen=True, eq=True)
class Spiral(_Trajectory):
    """Archimedean spiral :math:`r = a\\theta`, :math:`a = p / 2\\pi`, from the centre outwards.

    .. math:: x = x_c + a\\theta\\cos\\theta, \\qquad y = y_c + a\\theta\\sin\\theta,
              \\qquad \\theta \\in [0, 2\\pi N]

    with the pitch :math:`p = R / N` (radial distance between turns). Two timings:

    - ``"cav"`` constant angular velocity (seed 000 §V-B: sine and cosine of one frequency
      with growing amplitude): :math:`\\theta = 2\\pi N t / T_s`, the radius grows linearly
      in time and the linear speed grows with r;
    - ``"clv"`` constant linear velocity (seed 004 §4.3): :math:`s(\\theta) = v t` with the
      exact arc length :math:`s(\\theta) = \\tfrac{a}{2}(\\theta\\sqrt{1+\\theta^2} +
      \\operatorname{asinh}\\theta)`, so the speed is exactly :math:`v = s(2\\pi N)/T_s` and the
      angular rate :math:`v / (a\\sqrt{1+\\theta^2})` stays finite at the centre.

    Attributes
    ----------
    radius : float
        Outer radius R (m, > 0).
    turns : float
        Number of turns N (> 0). Seed 004's ``num_curves`` (crossings of the line y = 0)
        is 2N.
    duration : float
        Scan time T_s (s, > 0).
    timing : str
        ``"cav"`` or ``"clv"``.
    xc, yc : float
        Centre (m).
    """

    radius: float = 0.25e-6
    turns: float = 10.0
    duration: float = 1.0
    timing: str = "cav"
    xc: float = 0.0
    yc: float = 0.0

    def __post_init__(self) -> None:
        V.positive("radius", self.radius)
        V.positive("turns", self.turns)
        V.positive("duration", self.duration)
        if self.timing not in ("cav", "clv"):
            raise ParameterError(f"timing: expected 'cav' or 'clv', got {self.timing!r}")
        V.real("xc", self.xc)
        V.real("yc", self.yc)

    @classmethod
    def seed000(cls) -> "Spiral":
        """Seed 000 §V-B: 0.5 µm × 0.5 µm (R = 0.25 µm) in 1 s; turns not given (10 here)."""
        return cls(radius=0.25e-6, turns=10.0, duration=1.0, timing="cav")

    @classmethod
    def seed004(cls) -> "Spiral":
        """Seed 004 §4.3: num_curves = 400, r_max = 160 k V, v = 50 000 k V/s, constant speed.

        With k = 2.36/160 · 75/15 µm/V = 0.07375 µm/V: R = 11.8 µm, N = 200 turns,
        v = 3.6875 mm/s, so the spiral takes s(2πN)/v ≈ 2.0 s. (The paper reports 23 s for the
        whole imaging process, which we cannot reconcile with these parameters.)
        """
        k = 2.36e-6 / 160 * 75 / 15
        return cls.for_speed(radius=160 * k, turns=200.0, speed=50_000 * k, timing="clv")

    @classmethod
    def from_pitch(cls, radius: float, pitch: float, duration: float, **kwargs) -> "Spiral":
        """Spiral with a given pitch p (m, radial distance between turns): N = R / p."""
        r = V.positive("radius", radius)
        p = V.positive("pitch", pitch)
        return cls(radius=r, turns=r / p, duration=duration, **kwargs)

    @classmethod
    def for_speed(cls, radius: float, turns: float, speed: float, **kwargs) -> "Spiral":
        """Spiral whose mean linear speed (exact for ``"clv"``) is ``speed`` (m/s)."""
        r = V.positive("radius", radius)
        n = V.positive("turns", turns)
        v = V.positive("speed", speed)
        a = r / n / (2 * math.pi)
        length = float(_arc_length(np.array(2 * math.pi * n), a))
        return cls(radius=r, turns=n, duration=length / v, **kwargs)

    @property
    def pitch(self) -> float:
        """Radial distance between turns p = R / N (m)."""
        return self.radius / self.turns

    @property
    def length(self) -> float:
        """Path length s(2πN) (m)."""
        return float(_arc_length(np.array(2 * math.pi * self.turns), self.pitch / (2 * math.pi)))

    @property
    def speed(self) -> float:
        """Mean linear speed length / duration (m/s); the constant speed of ``"clv"``."""
        return self.length / self.duration

    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of the disc's bounding box (m)."""
        r = self.radius
        return (self.xc - r, self.xc + r, self.yc - r, self.yc + r)

    def angle(self, timepts) -> np.ndarray:
        """Polar angle θ(t) (rad), clipped to the scan."""
        t, _ = self._clip(self._times(timepts))
        return self._theta(t)[0]

    def _theta(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = self.pitch / (2 * math.pi)
        if self.timing == "cav":
            w = 2 * math.pi * self.turns / self.duration
            return w * t, np.full_like(t, w), np.zeros_like(t)
        v = self.speed
        th = _theta_of_length(v * t, a)
        q = np.sqrt(1 + th * th)
        dth = v / (a * q)
        ddth = -v / a * th / q**3 * dth
        return th, dth, ddth

    def _pva(self, t, order):
        a = self.pitch / (2 * math.pi)
        th, dth, ddth = self._theta(t)
        c, s = np.cos(th), np.sin(th)
        r = a * th
        if order == 0:
            return self.xc + r * c, self.yc + r * s
        dr = a * dth
        if order == 1:
            return dr * c - r * s * dth, dr * s + r * c * dth
        ddr = a * ddth
        ax = ddr * c - 2 * dr * dth * s - r * dth**2 * c - r * ddth * s
        ay = ddr * s + 2 * dr * dth * c - r * dth**2 * s + r * ddth * c
        return ax, ay

    def _segments(self, t):
        th = self._theta(t)[0]
        seg = np.clip(np.floor(th / (2 * math.pi)), 0, max(math.ceil(self.turns) - 1, 0)).astype(np.int64)
        return seg, np.zeros(t.shape, dtype=np.int8)


# --------------------------------------------------------------------------------------------
# Lissajous
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=True)
class Lissajous(_Trajectory):
    """Lissajous scan: two sines of slightly different frequencies (seed 000 §V-C).

    .. math:: x = x_c + A_x \\sin(2\\pi f_x t + \\varphi_x), \\qquad
              y = y_c + A_y \\sin(2\\pi f_y t + \\varphi_y)

    With :math:`f_x = n/T_s`, :math:`f_y = (n-1)/T_s` (see :meth:`for_coverage`) the curve
    closes exactly after the scan time :math:`T_s`.

    Attributes
    ----------
    fx, fy : float
        Frequencies (Hz, > 0).
    duration : float
        Scan time (s, > 0).
    ax, ay : float
        Amplitudes (m, > 0): the scanned box is 2·ax × 2·ay.
    phase_x, phase_y : float
        Phases (rad). The default π/2 on y avoids degenerate (retracing) curves.
    xc, yc : float
        Centre (m).
    """

    fx: float = 10.0
    fy: float = 9.0
    duration: float = 1.0
    ax: float = 0.5e-6
    ay: float = 0.5e-6
    phase_x: float = 0.0
    phase_y: float = math.pi / 2
    xc: float = 0.0
    yc: float = 0.0

    def __post_init__(self) -> None:
        V.positive("fx", self.fx)
        V.positive("fy", self.fy)
        V.positive("duration", self.duration)
        V.positive("ax", self.ax)
        V.positive("ay", self.ay)
        for name in ("phase_x", "phase_y", "xc", "yc"):
            V.real(name, getattr(self, name))

    @classmethod
    def seed000(cls) -> "Lissajous":
        """Seed 000 §V-C: 1 µm × 1 µm in 1 s; frequencies "slightly different" (10 and 9 Hz)."""
        return cls(fx=10.0, fy=9.0, duration=1.0, ax=0.5e-6, ay=0.5e-6)

    @classmethod
    def for_coverage(cls, width: float, height: float, duration: float, pixels: int,
                     coverage: float = 0.95, max_cycles: int = 100_000, **kwargs) -> "Lissajous":
        """Smallest ``n`` with :math:`f_x = n/T_s`, :math:`f_y = (n-1)/T_s` that visits at least
        ``coverage`` of the cells of a ``pixels`` × ``pixels`` grid over the box.

        Coverage is measured by :func:`path_coverage` on a path sampled finely enough
        (at least 4 samples per cell crossed); the search doubles n, then bisects.
        """
        w = V.positive("width", width)
        h = V.positive("height", height)
        d = V.positive("duration", duration)
        npx = V.integer("pixels", pixels, minimum=2)
        target = V.in_range("coverage", coverage, 0.0, 1.0)
        nmax = V.integer("max_cycles", max_cycles, minimum=2)

        def make(n: int) -> "Lissajous":
            return cls(fx=n / d, fy=(n - 1) / d, duration=d, ax=w / 2, ay=h / 2, **kwargs)

        def cov(n: int) -> float:
            traj = make(n)
            nsamp = int(4 * npx * 2 * (2 * n - 1) * 1.6) + 16
            x, y = traj.position(np.linspace(0.0, d, nsamp))
            return path_coverage(x, y, traj.bounds(), (npx, npx))

        lo, hi = 1, 2
        while cov(hi) < target:
            lo, hi = hi, hi * 2
            if hi > nmax:
                raise ParameterError(
                    f"coverage: {target} of a {npx}x{npx} grid not reached with n <= max_cycles={nmax}")
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if cov(mid) >= target:
                hi = mid
            else:
                lo = mid
        return make(hi)

    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of the scanned box (m)."""
        return (self.xc - self.ax, self.xc + self.ax, self.yc - self.ay, self.yc + self.ay)

    def _pva(self, t, order):
        wx, wy = 2 * math.pi * self.fx, 2 * math.pi * self.fy
        px, py = wx * t + self.phase_x, wy * t + self.phase_y
        if order == 0:
            return self.xc + self.ax * np.sin(px), self.yc + self.ay * np.sin(py)
        if order == 1:
            return self.ax * wx * np.cos(px), self.ay * wy * np.cos(py)
        return -self.ax * wx**2 * np.sin(px), -self.ay * wy**2 * np.sin(py)

    def _segments(self, t):
        seg = np.floor((2 * math.pi * self.fx * t + self.phase_x + math.pi / 2) / math.pi)
        seg = seg - math.floor((self.phase_x + math.pi / 2) / math.pi)
        return seg.astype(np.int64), np.zeros(t.shape, dtype=np.int8)


def path_coverage(x, y, bounds, shape) -> float:
    """Share of the cells of a regular grid over ``bounds`` that hold at least one sample.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Sample positions (m).
    bounds : tuple of 4 floats
        ``(xmin, xmax, ymin, ymax)`` (m).
    shape : tuple of 2 ints
        ``(nx, ny)`` number of cells along x and y.
    """
    xa = V.finite_array("x", x)
    ya = V.finite_array("y", y)
    V.same_length(x=xa, y=ya)
    xmin, xmax, ymin, ymax = (V.real(n, b) for n, b in zip(("xmin", "xmax", "ymin", "ymax"), bounds))
    if xmax <= xmin or ymax <= ymin:
        raise ParameterError(f"bounds: expected xmin < xmax and ymin < ymax, got {tuple(bounds)}")
    nx = V.integer("shape[0]", shape[0], minimum=1)
    ny = V.integer("shape[1]", shape[1], minimum=1)
    j = np.floor((xa - xmin) / (xmax - xmin) * nx).astype(np.int64)
    k = np.floor((ya - ymin) / (ymax - ymin) * ny).astype(np.int64)
    j = np.where(j == nx, nx - 1, j)
    k = np.where(k == ny, ny - 1, k)
    ok = (j >= 0) & (j < nx) & (k >= 0) & (k < ny)
    hit = np.zeros(nx * ny, dtype=bool)
    hit[k[ok] * nx + j[ok]] = True
    return float(hit.mean())
