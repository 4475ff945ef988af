"""Typed simulation results, saved to and loaded from HDF5."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from piezokit.errors import DataError, ParameterError


@dataclass(frozen=True)
class SimulationState:
    """Everything a run needs to continue: step index, state vector, held signals.

    Attributes
    ----------
    step : int
        Index of the next step to compute (time = step·dt).
    x : ndarray
        All unit states, flat (linear states, hysteresis memories, delay buffers).
    sig : ndarray
        The signal vector (outputs of sampled systems are held in it between samples).
    """

    step: int
    x: np.ndarray
    sig: np.ndarray


@dataclass(frozen=True)
class SimulationResult:
    """Logged signals of a run.

    Attributes
    ----------
    time : ndarray, shape (n,)
        Time of each logged sample (s).
    signals : dict of str to ndarray
        Each probe: shape (n,) for a scalar signal, (n, width) for a vector.
    units : dict of str to str
        Unit of each probe.
    final_state : SimulationState
        State after the last step, to continue with ``simulate(..., state=...)``.
    dt : float
        Plant step (s).
    log_every : int
        Logging decimation (steps between logged samples).
    wall_time : float
        Wall-clock time of the run (s).
    """

    time: np.ndarray
    signals: dict
    units: dict
    final_state: SimulationState
    dt: float
    log_every: int = 1
    wall_time: float = 0.0
    meta: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise ParameterError(f"no signal named {name!r}; signals are {sorted(self.signals)}") from None

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the logged signals."""
        return tuple(self.signals)

    def save(self, path: str | Path) -> Path:
        """Write the result to an HDF5 file (``/time``, ``/signals/<name>`` with a ``unit`` attribute)."""
        import h5py

        path = Path(path)
        with h5py.File(path, "w") as f:
            f.attrs["format"] = "piezokit.SimulationResult/1"
            f.attrs["dt"] = self.dt
            f.attrs["log_every"] = self.log_every
            f.attrs["wall_time"] = self.wall_time
            f.create_dataset("time", data=self.time)
            g = f.create_group("signals")
            for name, v in self.signals.items():
                ds = g.create_dataset(name, data=v, compression="gzip", compression_opts=4, shuffle=True)
                ds.attrs["unit"] = self.units.get(name, "")
            s = f.create_group("final_state")
            s.attrs["step"] = self.final_state.step
            s.create_dataset("x", data=self.final_state.x)
            s.create_dataset("sig", data=self.final_state.sig)
            m = f.create_group("meta")
            for k, v in self.meta.items():
                m.attrs[k] = v
        return path

    @classmethod
    def load(cls, path: str | Path) -> "SimulationResult":
        """Read a result written by :meth:`save`."""
        import h5py

        path = Path(path)
        if not path.exists():
            raise DataError(f"{path}: no such file")
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != "piezokit.SimulationResult/1":
                raise DataError(f"{path}: not a piezokit simulation result")
            signals = {k: f["signals"][k][()] for k in f["signals"]}
            units = {k: str(f["signals"][k].attrs.get("unit", "")) for k in f["signals"]}
            st = SimulationState(step=int(f["final_state"].attrs["step"]), x=f["final_state/x"][()],
                                 sig=f["final_state/sig"][()])
            meta = dict(f["meta"].attrs) if "meta" in f else {}
            return cls(time=f["time"][()], signals=signals, units=units, final_state=st,
                       dt=float(f.attrs["dt"]), log_every=int(f.attrs["log_every"]),
                       wall_time=float(f.attrs["wall_time"]), meta=meta)


@dataclass(frozen=True)
class StreamedResult:
    """A run whose logged signals were written to an HDF5 file as it went.

    The file has the layout of :meth:`SimulationResult.save`, so
    :meth:`SimulationResult.load` (or :meth:`load`) reads it back.

    Attributes
    ----------
    path : Path
        The HDF5 file.
    n_rows : int
        Number of logged samples.
    names : tuple of str
        Names of the logged signals.
    units : dict of str to str
        Unit of each probe.
    final_state : SimulationState
        State after the last step.
    dt : float
        Plant step (s).
    log_every : int
        Logging decimation (steps between logged samples).
    wall_time : float
        Wall-clock time of the run (s).
    """

    path: Path
    n_rows: int
    names: tuple
    units: dict
    final_state: SimulationState
    dt: float
    log_every: int
    wall_time: float

    def load(self) -> SimulationResult:
        """Read the whole result into memory."""
        return SimulationResult.load(self.path)


class _Writer:
    """Appends logged chunks to an HDF5 file (resizable datasets, optional compression)."""

    def __init__(self, path, names, widths, units, dt, log_every, compression):
        import h5py

        self.path = Path(path)
        self.f = h5py.File(self.path, "w")
        self.f.attrs["format"] = "piezokit.SimulationResult/1"
        self.f.attrs["dt"] = dt
        self.f.attrs["log_every"] = log_every
        opts = dict(compression="gzip", compression_opts=4, shuffle=True) if compression == "gzip" else \
            (dict(compression="lzf", shuffle=True) if compression == "lzf" else {})
        self.time = self.f.create_dataset("time", shape=(0,), maxshape=(None,), chunks=(1 << 14,),
                                          dtype="f8", **opts)
        g = self.f.create_group("signals")
        self.sig = []
        for name, w in zip(names, widths):
            shape, maxs, ch = ((0,), (None,), (1 << 14,)) if w == 1 else ((0, w), (None, w), (1 << 14, w))
            ds = g.create_dataset(name, shape=shape, maxshape=maxs, chunks=ch, dtype="f8", **opts)
            ds.attrs["unit"] = units.get(name, "")
            self.sig.append(ds)
        self.n = 0

    def append(self, time, columns) -> None:
        n1 = self.n + len(time)
        self.time.resize((n1,))
        self.time[self.n:n1] = time
        for ds, v in zip(self.sig, columns):
            ds.resize((n1,) + ds.shape[1:])
            ds[self.n:n1] = v
        self.n = n1

    def close(self, final_state: SimulationState | None = None, wall_time: float = 0.0) -> None:
        if final_state is not None:
            self.f.attrs["wall_time"] = wall_time
            s = self.f.create_group("final_state")
            s.attrs["step"] = final_state.step
            s.create_dataset("x", data=final_state.x)
            s.create_dataset("sig", data=final_state.sig)
            self.f.create_group("meta")
        self.f.close()
