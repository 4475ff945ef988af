"""Sample surfaces z_S(x, y) (m) as frozen, validated dataclasses.

Every surface has a vectorized ``height(x, y)`` that broadcasts its arguments like numpy and
returns float64 heights in metres. :func:`along_path` gives the height seen by the tip along
a :class:`~piezokit.scan.trajectories.ScanPath` — the z disturbance z_S(t) of the simulation.

Seed 000 gives its surface as a *temporal* sinusoid, 0.5 Å at ω = 1000 rad/s. A fixed
surface seen along a straight sweep at speed v has the time frequency ω = 2π v / λ, so
:meth:`Sinusoid.from_temporal` uses the wavelength λ = 2π v / ω (for the seed 000 raster,
v = 2 · 1 µm · 10 Hz = 20 µm/s gives λ ≈ 126 nm). The temporal form holds only where the
speed is that v (not in turn-arounds, not on a spiral or Lissajous path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piezokit import _validate as V
from piezokit.errors import ParameterError


#: Monatomic step heights (m) of :meth:`Terraces.monatomic` (sources in its docstring).
STEP_HEIGHTS = {"si111": 0.5431e-9 / math.sqrt(3), "au111": 0.4078e-9 / math.sqrt(3), "hopg": 0.335e-9}


def _xy(x, y) -> tuple[np.ndarray, np.ndarray]:
    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(y, dtype=np.float64)
    try:
        xa, ya = np.broadcast_arrays(xa, ya)
    except ValueError:
        raise ParameterError(f"x, y: shapes {xa.shape} and {ya.shape} do not broadcast") from None
    return xa, ya


def _along(x: np.ndarray, y: np.ndarray, angle: float) -> np.ndarray:
    """Coordinate u = x cos α + y sin α along the direction α."""
    return x * math.cos(angle) + y * math.sin(angle)


@dataclass(frozen=True)
class Plane:
    """Tilted plane z = offset + slope_x · x + slope_y · y (the usual sample tilt).

    Attributes
    ----------
    offset : float
        Height at the origin (m).
    slope_x, slope_y : float
        Slopes (m/m, dimensionless).
    """

    offset: float = 0.0
    slope_x: float = 0.0
    slope_y: float = 0.0

    def __post_init__(self) -> None:
        for n in ("offset", "slope_x", "slope_y"):
            V.real(n, getattr(self, n))

    def height(self, x, y) -> np.ndarray:
        """Height (m) at ``(x, y)`` (m)."""
        xa, ya = _xy(x, y)
        return self.offset + self.slope_x * xa + self.slope_y * ya


@dataclass(frozen=True)
class Sinusoid:
    """Plane sine wave :math:`z = A \\sin(2\\pi u/\\lambda + \\varphi)`,
    :math:`u = x\\cos\\alpha + y\\sin\\alpha`.

    Attributes
    ----------
    amplitude : float
        A (m, >= 0). Seed 000: 0.5 Å = 5e-11 m.
    wavelength : float
        λ (m, > 0).
    angle : float
        Direction α of the wave vector (rad); 0 varies along x.
    phase : float
        φ (rad).
    """

    amplitude: float = 0.5e-10
    wavelength: float = 2 * math.pi * 20e-6 / 1000.0
    angle: float = 0.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        V.nonnegative("amplitude", self.amplitude)
        V.positive("wavelength", self.wavelength)
        V.real("angle", self.angle)
        V.real("phase", self.phase)

    @classmethod
    def from_temporal(cls, amplitude: float, omega: float, speed: float, **kwargs) -> "Sinusoid":
        """Spatial sine seen as :math:`A\\sin(\\omega t)` by a tip moving at ``speed``.

        λ = 2π · speed / ω. ``omega`` in rad/s, ``speed`` in m/s.
        """
        w = V.positive("omega", omega)
        v = V.positive("speed", speed)
        return cls(amplitude=amplitude, wavelength=2 * math.pi * v / w, **kwargs)

    @classmethod
    def seed000(cls, speed: float = 20e-6) -> "Sinusoid":
        """Seed 000: 0.5 Å at 1000 rad/s, seen at ``speed`` (default: the seed 000 raster's
        20 µm/s sweep, λ ≈ 126 nm)."""
        return cls.from_temporal(0.5e-10, 1000.0, speed)

    def height(self, x, y) -> np.ndarray:
        """Height (m) at ``(x, y)`` (m)."""
        xa, ya = _xy(x, y)
        u = _along(xa, ya, self.angle)
        return self.amplitude * np.sin(2 * math.pi * u / self.wavelength + self.phase)


@dataclass(frozen=True)
class Terraces:
    """Monatomic steps: :math:`z = h \\lfloor (u - u_0)/w \\rfloor`, optionally with edges
    smoothed over ``edge_width`` (a raised-cosine ramp).

    Attributes
    ----------
    step_height : float
        h (m); e.g. 3.35e-10 for graphite, 2.36e-10 for Au(111).
    terrace_width : float
        w (m, > 0).
    angle : float
        Direction α (rad) across the steps; 0 steps up along x.
    offset : float
        u_0 (m): position of the step edge that rises to h.
    edge_width : float
        Width of each step edge (m, in [0, terrace_width)).
    """

    step_height: float
    terrace_width: float
    angle: float = 0.0
    offset: float = 0.0
    edge_width: float = 0.0

    def __post_init__(self) -> None:
        V.real("step_height", self.step_height)
        w = V.positive("terrace_width", self.terrace_width)
        V.real("angle", self.angle)
        V.real("offset", self.offset)
        e = V.nonnegative("edge_width", self.edge_width)
        if e >= w:
            raise ParameterError(f"edge_width: expected < terrace_width = {w}, got {e}")

    @classmethod
    def monatomic(cls, material: str, terrace_width: float, **kwargs) -> "Terraces":
        """Monatomic steps of ``material`` (one of :data:`STEP_HEIGHTS`), e.g. ``"si111"``.

        Step heights are the interplanar spacings of the crystal: Si(111) a/√3 = 0.5431/√3 =
        0.3136 nm (a double-layer step, the one seen on Si(111)); Au(111) a/√3 = 0.4078/√3 =
        0.2355 nm; graphite (HOPG) c/2 = 0.335 nm, the interlayer distance. Lattice constants
        of Si, Au and graphite: standard crystallographic values (e.g. Kittel, *Introduction
        to Solid State Physics*, Tables 1.3–1.4). ``kwargs`` go to the constructor.
        """
        if material not in STEP_HEIGHTS:
            raise ParameterError(f"material: expected one of {', '.join(STEP_HEIGHTS)}, got {material!r}")
        return cls(step_height=STEP_HEIGHTS[material], terrace_width=terrace_width, **kwargs)

    def index(self, x, y) -> np.ndarray:
        """Terrace number :math:`\\lfloor (u - u_0)/w \\rfloor` at ``(x, y)`` (float array)."""
        xa, ya = _xy(x, y)
        return np.floor((_along(xa, ya, self.angle) - self.offset) / self.terrace_width)

    def edge_distance(self, x, y) -> np.ndarray:
        """Distance (m) from ``(x, y)`` to the nearest step edge."""
        xa, ya = _xy(x, y)
        q = (_along(xa, ya, self.angle) - self.offset) / self.terrace_width
        return np.abs(q - np.round(q)) * self.terrace_width

    def height(self, x, y) -> np.ndarray:
        """Height (m) at ``(x, y)`` (m)."""
        xa, ya = _xy(x, y)
        q = (_along(xa, ya, self.angle) - self.offset) / self.terrace_width
        k = np.floor(q)
        if self.edge_width > 0:
            e = self.edge_width / self.terrace_width
            f = q - k  # in [0, 1); the ramp into step k+1 spans f in [1 - e/2, 1), out of step k in [0, e/2)
            ramp = np.where(f < e / 2, 0.5 * (1 - np.cos(math.pi * (f + e / 2) / e)) - 1,
                            np.where(f > 1 - e / 2, 0.5 * (1 - np.cos(math.pi * (f - 1 + e / 2) / e)), 0.0))
            k = k + ramp
        return self.step_height * k


@dataclass(frozen=True)
class StripeGrating:
    """Equidistant stripe grating (seed 004 §4.3): height ``depth`` on a fraction
    ``duty_cycle`` of each period, 0 elsewhere.

    .. math:: z = d \\; [\\,((u - u_0) \\bmod P) < D P\\,]

    Attributes
    ----------
    period : float
        P (m, > 0).
    depth : float
        d (m), the stripe height.
    duty_cycle : float
        D, share of the period that is raised, in (0, 1).
    angle : float
        Direction α (rad) across the stripes; 0 gives stripes parallel to y.
    offset : float
        u_0 (m): the rising edge of one stripe.
    """

    period: float
    depth: float
    duty_cycle: float = 0.5
    angle: float = 0.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        V.positive("period", self.period)
        V.real("depth", self.depth)
        d = V.real("duty_cycle", self.duty_cycle)
        if not 0.0 < d < 1.0:
            raise ParameterError(f"duty_cycle: expected a fraction in (0, 1), got {d}")
        V.real("angle", self.angle)
        V.real("offset", self.offset)

    @classmethod
    def seed004(cls, **kwargs) -> "StripeGrating":
        """The calibration grating of seed 004 §4.3 (Fig. 9): equidistant stripes.

        The paper prints neither period nor depth. Six stripe lines cross its 23.6 µm wide
        spiral image (r_max = 11.8 µm), so the period is about 23.6/6 ≈ 4 µm; the depth,
        100 nm, is a common calibration-grating height (e.g. the 3 µm-pitch, 20–500 nm
        TGZ series). Both are our choice; ``kwargs`` override them.
        """
        args = {"period": 4.0e-6, "depth": 100e-9, "duty_cycle": 0.5}
        args.update(kwargs)
        return cls(**args)

    def height(self, x, y) -> np.ndarray:
        """Height (m) at ``(x, y)`` (m)."""
        xa, ya = _xy(x, y)
        f = np.mod(_along(xa, ya, self.angle) - self.offset, self.period) / self.period
        return np.where(f < self.duty_cycle, self.depth, 0.0)


@dataclass(frozen=True)
class HexagonalLattice:
    """Triangular lattice of bumps seen by STM on graphite (constant a = 0.246 nm).

    .. math:: z = \\frac{c}{4.5}\\Big(\\tfrac32 + \\sum_{i=1}^{3}\\cos(\\mathbf k_i\\cdot
              (\\mathbf r - \\mathbf r_0))\\Big),\\quad |\\mathbf k_i| = \\frac{4\\pi}{\\sqrt3 a}

    with :math:`\\mathbf k_i` 120° apart, so z is periodic with the lattice vectors
    :math:`\\mathbf a_1 = a(\\cos\\beta, \\sin\\beta)`, :math:`\\mathbf a_2 = a(\\cos(\\beta+60°),
    \\sin(\\beta+60°))` and ranges over [0, c]; maxima sit at the lattice points.

    Attributes
    ----------
    constant : float
        Lattice constant a (m, > 0).
    corrugation : float
        Peak-to-valley height c (m).
    angle : float
        Orientation β of a_1 (rad).
    x0, y0 : float
        A lattice point r_0 (m).
    """

    constant: float = 0.246e-9
    corrugation: float = 0.5e-10
    angle: float = 0.0
    x0: float = 0.0
    y0: float = 0.0

    def __post_init__(self) -> None:
        V.positive("constant", self.constant)
        V.real("corrugation", self.corrugation)
        for n in ("angle", "x0", "y0"):
            V.real(n, getattr(self, n))

    @classmethod
    def hopg(cls, corrugation: float = 30e-12, **kwargs) -> "HexagonalLattice":
        """Graphite (HOPG) as STM sees it: the triangular lattice of a = 0.246 nm (the in-plane
        lattice constant of graphite; STM images one of the two sublattices, so the bumps sit
        on a triangular lattice of that constant) with a corrugation of a few tens of pm
        (reported values range from about 0.1 to 1 Å, depending on bias, tip and gap; 30 pm
        by default). ``kwargs``: ``angle``, ``x0``, ``y0``."""
        return cls(constant=0.246e-9, corrugation=corrugation, **kwargs)

    def lattice_vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """The primitive vectors a_1, a_2 (m)."""
        a, b = self.constant, self.angle
        return (a * np.array([math.cos(b), math.sin(b)]),
                a * np.array([math.cos(b + math.pi / 3), math.sin(b + math.pi / 3)]))

    def _wavevectors(self) -> np.ndarray:
        a1, a2 = self.lattice_vectors()
        m = 2 * math.pi * np.linalg.inv(np.array([a1, a2]))  # columns b_j with a_i · b_j = 2π δ_ij
        b1, b2 = m[:, 0], m[:, 1]
        return np.array([b1, b2, -(b1 + b2)])

    def height(self, x, y) -> np.ndarray:
        """Height (m) at ``(x, y)`` (m)."""
        xa, ya = _xy(x, y)
        dx, dy = xa - self.x0, ya - self.y0
        s = np.full(xa.shape, 1.5)
        for kx, ky in self._wavevectors():
            s += np.cos(kx * dx + ky * dy)
        return self.corrugation / 4.5 * s


@dataclass(frozen=True, eq=False)
class ImageSurface:
    """Surface given as an image (ny, nx) over a physical box, bilinear between pixel centres.

    Pixel (k, j) covers ``[x0 + j·dx, x0 + (j+1)·dx] × [y0 + k·dy, y0 + (k+1)·dy]`` with
    dx = xreal / nx, dy = yreal / ny (the Gwyddion convention; row 0 at y0). Outside the hull of
    the pixel centres the nearest edge value is held.

    Attributes
    ----------
    data : ndarray, shape (ny, nx)
        Heights (m), finite; stored as a read-only copy.
    xreal, yreal : float
        Physical size (m, > 0).
    x0, y0 : float
        Lower-left corner (m).
    """

    data: np.ndarray
    xreal: float
    yreal: float
    x0: float = 0.0
    y0: float = 0.0

    def __post_init__(self) -> None:
        d = V.finite_array("data", self.data, ndim=2, min_len=1)
        if d.shape[1] < 1:
            raise ParameterError(f"data: expected at least one column, got shape {d.shape}")
        d = d.copy()
        d.setflags(write=False)
        object.__setattr__(self, "data", d)
        V.positive("xreal", self.xreal)
        V.positive("yreal", self.yreal)
        V.real("x0", self.x0)
        V.real("y0", self.y0)

    @classmethod
    def from_image(cls, image) -> "ImageSurface":
        """Surface from a :class:`~piezokit.scan.imaging.ScanImage` (NaN cells rejected)."""
        return cls(data=image.data, xreal=image.xreal, yreal=image.yreal, x0=image.x0, y0=image.y0)

    def height(self, x, y) -> np.ndarray:
        """Height (m) at ``(x, y)`` (m), bilinear interpolation."""
        xa, ya = _xy(x, y)
        ny, nx = self.data.shape
        fx = np.clip((xa - self.x0) / (self.xreal / nx) - 0.5, 0.0, nx - 1)
        fy = np.clip((ya - self.y0) / (self.yreal / ny) - 0.5, 0.0, ny - 1)
        j = np.minimum(np.floor(fx).astype(np.int64), max(nx - 2, 0))
        k = np.minimum(np.floor(fy).astype(np.int64), max(ny - 2, 0))
        tx = fx - j
        ty = fy - k
        j1 = np.minimum(j + 1, nx - 1)
        k1 = np.minimum(k + 1, ny - 1)
        d = self.data
        return ((1 - ty) * ((1 - tx) * d[k, j] + tx * d[k, j1])
                + ty * ((1 - tx) * d[k1, j] + tx * d[k1, j1]))


@dataclass(frozen=True)
class SurfaceSum:
    """Sum of surfaces, e.g. a tilted plane + terraces + atomic lattice.

    Attributes
    ----------
    parts : tuple
        Surfaces (objects with a ``height(x, y)`` method); at least one.
    """

    parts: tuple

    def __post_init__(self) -> None:
        if not isinstance(self.parts, tuple) or len(self.parts) == 0:
            raise ParameterError(f"parts: expected a non-empty tuple of surfaces, got {self.parts!r}")
        for i, p in enumerate(self.parts):
            if not callable(getattr(p, "height", None)):
                raise ParameterError(f"parts[{i}]: expected a surface with height(x, y), got {type(p).__name__}")

    def height(self, x, y) -> np.ndarray:
        """Height (m) at ``(x, y)`` (m): the sum of the parts' heights."""
        xa, ya = _xy(x, y)
        z = np.zeros(xa.shape)
        for p in self.parts:
            z = z + p.height(xa, ya)
        return z


@dataclass(frozen=True, eq=False)
class RoughSurface:
    """Random Gaussian rough surface with RMS height σ and Gaussian autocorrelation

    .. math:: \\langle z(\\mathbf r) z(\\mathbf r + \\boldsymbol\\rho)\\rangle
              = \\sigma^2 e^{-\\rho^2/\\xi^2}

    (ξ the correlation length, the 1/e distance), synthesized by filtering seeded white noise
    with the square root of its spectral density :math:`\\propto e^{-k^2\\xi^2/4}` on a
    periodic tile of ``extent`` × ``extent`` sampled at ξ/8, scaled to exactly σ, and
    interpolated bilinearly (periodic outside the tile).

    Attributes
    ----------
    rms : float
        σ (m, >= 0).
    correlation_length : float
        ξ (m, > 0).
    extent : float
        Side of the periodic tile (m, >= 4 ξ); make it at least the scanned size.
    seed : int
        Seed of the noise (>= 0); the same seed gives the same surface.
    """

    rms: float
    correlation_length: float
    extent: float
    seed: int = 0

    def __post_init__(self) -> None:
        V.nonnegative("rms", self.rms)
        xi = V.positive("correlation_length", self.correlation_length)
        ext = V.positive("extent", self.extent)
        V.integer("seed", self.seed, minimum=0)
        if ext < 4 * xi:
            raise ParameterError(f"extent: expected >= 4 correlation lengths ({4 * xi} m), got {ext}")
        n = int(math.ceil(8 * ext / xi))
        if n > 4096:
            raise ParameterError(f"extent: {ext} m at correlation_length {xi} m needs a {n}² tile "
                                 "(> 4096²); use a longer correlation length or a smaller extent")
        white = np.random.default_rng(np.random.SeedSequence(self.seed)).standard_normal((n, n))
        k = 2 * math.pi * np.fft.fftfreq(n, d=ext / n)
        kk = k[:, None] ** 2 + k[None, :] ** 2
        z = np.fft.ifft2(np.fft.fft2(white) * np.exp(-kk * xi**2 / 8)).real
        z -= z.mean()
        s = z.std()
        z = z * (self.rms / s) if s > 0 else z
        z.setflags(write=False)
        object.__setattr__(self, "_tile", z)

    @property
    def tile(self) -> np.ndarray:
        """The periodic tile (n, n) of heights (m), read-only; row index along y."""
        return self._tile

    def height(self, x, y) -> np.ndarray:
        """Height (m) at ``(x, y)`` (m), bilinear on the periodic tile."""
        xa, ya = _xy(x, y)
        t = self._tile
        n = t.shape[0]
        fx = np.mod(xa / (self.extent / n), n)
        fy = np.mod(ya / (self.extent / n), n)
        j = np.floor(fx).astype(np.int64) % n
        k = np.floor(fy).astype(np.int64) % n
        tx, ty = fx - np.floor(fx), fy - np.floor(fy)
        j1, k1 = (j + 1) % n, (k + 1) % n
        return ((1 - ty) * ((1 - tx) * t[k, j] + tx * t[k, j1])
                + ty * ((1 - tx) * t[k1, j] + tx * t[k1, j1]))


@dataclass(frozen=True, eq=False)
class PointDefects:
    """Point defects: Gaussian bumps (adatoms, h > 0) or pits (vacancies, h < 0)

    .. math:: z = \\sum_i h\\, e^{-|\\mathbf r - \\mathbf r_i|^2 / (2 w^2)}

    Attributes
    ----------
    positions : ndarray, shape (m, 2)
        Defect centres (x, y) (m); stored as a read-only copy.
    amplitude : float
        h (m); e.g. -30e-12 for a vacancy on HOPG seen by STM (a dark spot about one
        corrugation deep), +0.1e-9 for an adsorbate.
    width : float
        w (m, > 0), the Gaussian's standard deviation; about one lattice constant for a
        single-atom defect.
    """

    positions: np.ndarray
    amplitude: float
    width: float

    def __post_init__(self) -> None:
        p = V.finite_array("positions", self.positions, ndim=2, min_len=1)
        if p.shape[1] != 2:
            raise ParameterError(f"positions: expected shape (m, 2), got {p.shape}")
        p = p.copy()
        p.setflags(write=False)
        object.__setattr__(self, "positions", p)
        V.real("amplitude", self.amplitude)
        V.positive("width", self.width)

    @classmethod
    def random(cls, count: int, bounds, amplitude: float, width: float, seed: int = 0) -> "PointDefects":
        """``count`` defects uniformly at random in ``bounds = (xmin, xmax, ymin, ymax)`` (m)."""
        n = V.integer("count", count, minimum=1)
        V.integer("seed", seed, minimum=0)
        if len(bounds) != 4:
            raise ParameterError(f"bounds: expected (xmin, xmax, ymin, ymax), got {bounds!r}")
        xmin, xmax, ymin, ymax = (V.real("bounds", b) for b in bounds)
        if xmax <= xmin or ymax <= ymin:
            raise ParameterError(f"bounds: expected xmin < xmax and ymin < ymax, got {tuple(bounds)}")
        u = np.random.default_rng(np.random.SeedSequence(seed)).uniform(size=(n, 2))
        pos = np.column_stack([xmin + u[:, 0] * (xmax - xmin), ymin + u[:, 1] * (ymax - ymin)])
        return cls(positions=pos, amplitude=amplitude, width=width)

    def height(self, x, y) -> np.ndarray:
        """Height (m) at ``(x, y)`` (m)."""
        xa, ya = _xy(x, y)
        z = np.zeros(xa.shape)
        c = -0.5 / self.width**2
        for px, py in self.positions:
            z += np.exp(c * ((xa - px) ** 2 + (ya - py) ** 2))
        return self.amplitude * z


def along_path(surface, path) -> np.ndarray:
    """Height z_S(t) (m) of ``surface`` under the positions of ``path`` (a ScanPath)."""
    if not callable(getattr(surface, "height", None)):
        raise ParameterError(f"surface: expected a surface with height(x, y), got {type(surface).__name__}")
    return np.ascontiguousarray(surface.height(path.x, path.y), dtype=np.float64)
