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
