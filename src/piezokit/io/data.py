"""Loading of measured input/output records from CSV, HDF5 and NI TDMS files.

Columns are chosen explicitly by name (CSV header, HDF5 dataset path, TDMS channel) and
converted to piezokit's units: time in s, voltages in V, displacements in µm. Each column
has a unit option; a unit outside the table below is refused, and ``"1"`` keeps the
numbers as they are (for signals already in model units).

========  ====================================================
kind      accepted units (factor to the canonical unit)
========  ====================================================
time      s, ms, us, ns (canonical s)
voltage   V, mV, kV (canonical V)
length    m, mm, um, µm, nm (canonical µm)
========  ====================================================
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from piezokit import _validate as V
from piezokit.errors import DataError, ParameterError

UNIT_FACTORS = {
    "1": 1.0,
    "s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9,
    "V": 1.0, "mV": 1e-3, "kV": 1e3,
    "m": 1e6, "mm": 1e3, "um": 1.0, "µm": 1.0, "nm": 1e-3,
}


def unit_factor(name: str, unit: str) -> float:
    """Factor that converts ``unit`` to the canonical unit of its kind (s, V or µm)."""
    if unit not in UNIT_FACTORS:
        raise ParameterError(f"{name}: unknown unit {unit!r}; expected one of {', '.join(UNIT_FACTORS)}")
    return UNIT_FACTORS[unit]


@dataclass(frozen=True, eq=False)
class MeasuredData:
    """A measured record, in canonical units.

    Attributes
    ----------
    time : ndarray or None
        Time (s), strictly increasing; None if the file has no time column.
    input : ndarray
        Input (V unless the input unit was ``"1"``).
    output : ndarray
        Output (µm unless the output unit was ``"1"``).
    source : str
        File the data came from.
    """

    time: np.ndarray | None
    input: np.ndarray
    output: np.ndarray
    source: str

    @property
    def dt(self) -> float:
        """Mean sample period (s); DataError when there is no time column."""
        if self.time is None:
            raise DataError(f"{self.source}: no time column, the sample period is unknown")
        return float(np.mean(np.diff(self.time)))


def _finish(path, t, u, y, time_unit, input_unit, output_unit) -> MeasuredData:
    u = V.finite_array(f"input column of {path}", u) * unit_factor("input_unit", input_unit)
    y = V.finite_array(f"output column of {path}", y) * unit_factor("output_unit", output_unit)
    arrays = {"input": u, "output": y}
    if t is not None:
        t = V.time_vector(f"time column of {path}", t) * unit_factor("time_unit", time_unit)
        arrays["time"] = t
    V.same_length(**arrays)
    return MeasuredData(time=t, input=u, output=y, source=str(path))


def load_csv(path, time_col: str | None = "time", input_col: str = "input", output_col: str = "output",
             time_unit: str = "s", input_unit: str = "V", output_unit: str = "um",
             delimiter: str | None = None) -> MeasuredData:
    """Load a CSV file with a header row; columns picked by name.

    Parameters
    ----------
    path : str or Path
    time_col, input_col, output_col : str
        Header names; ``time_col=None`` when there is no time column.
    time_unit, input_unit, output_unit : str
        Units of the columns (see the module table).
    delimiter : str, optional
        Field separator; sniffed from the header (``,``, ``;``, tab) by default.

    Returns
    -------
    MeasuredData
    """
    path = Path(path)
    with path.open(newline="") as fh:
        head = fh.readline()
        if delimiter is None:
            delimiter = next((d for d in (",", ";", "\t") if d in head), ",")
        names = [h.strip() for h in next(csv.reader([head], delimiter=delimiter))]
        want = [c for c in (time_col, input_col, output_col) if c is not None]
        for c in want:
            if c not in names:
                raise DataError(f"{path}: missing column {c!r} (columns: {', '.join(names)})")
        rows = list(csv.reader(fh, delimiter=delimiter))
    rows = [r for r in rows if any(f.strip() for f in r)]
    if not rows:
        raise DataError(f"{path}: no data rows after the header")

    def column(name):
        j = names.index(name)
        try:
            return np.array([float(r[j]) for r in rows])
        except (ValueError, IndexError) as exc:
            raise DataError(f"{path}: column {name!r} holds a non-numeric or missing value ({exc})") from None

    t = column(time_col) if time_col is not None else None
    return _finish(path, t, column(input_col), column(output_col), time_unit, input_unit, output_unit)


def load_hdf5(path, time_col: str | None = "time", input_col: str = "input", output_col: str = "output",
              time_unit: str = "s", input_unit: str = "V", output_unit: str = "um") -> MeasuredData:
    """Load 1-D datasets from an HDF5 file; ``*_col`` are dataset paths (``"group/name"``).

    Parameters and return as in :func:`load_csv`.
    """
    import h5py

    path = Path(path)
    with h5py.File(path, "r") as f:
        def column(name):
            if name not in f:
                raise DataError(f"{path}: missing column (dataset) {name!r}")
            return np.asarray(f[name][()], dtype=np.float64).reshape(-1)

        t = column(time_col) if time_col is not None else None
        u, y = column(input_col), column(output_col)
    return _finish(path, t, u, y, time_unit, input_unit, output_unit)


def load_tdms(path, time_col: str | None = "time", input_col: str = "input", output_col: str = "output",
              group: str | None = None, time_unit: str = "s", input_unit: str = "V",
              output_unit: str = "um") -> MeasuredData:
    """Load channels of an NI TDMS file (``nptdms``).

    ``*_col`` are channel names in ``group`` (the first group by default). When
    ``time_col`` is not a channel, the time track from the input channel's ``wf_increment``
    property is used if present.
    """
    from nptdms import TdmsFile

    path = Path(path)
    f = TdmsFile.read(path)
    groups = f.groups()
    if not groups:
        raise DataError(f"{path}: the TDMS file has no group")
    g = groups[0] if group is None else next((x for x in groups if x.name == group), None)
    if g is None:
        raise DataError(f"{path}: missing group {group!r}")
    names = [c.name for c in g.channels()]

    def column(name):
        if name not in names:
            raise DataError(f"{path}: missing column (channel) {name!r} in group {g.name!r}")
        return np.asarray(g[name][:], dtype=np.float64)

    u, y = column(input_col), column(output_col)
    t = None
    if time_col is not None:
        if time_col in names:
            t = column(time_col)
        elif "wf_increment" in g[input_col].properties:
            props = g[input_col].properties
            t = float(props.get("wf_start_offset", 0.0)) + float(props["wf_increment"]) * np.arange(u.shape[0])
            time_unit = "s"
        else:
            raise DataError(f"{path}: missing column (channel) {time_col!r} and no waveform time track")
    return _finish(path, t, u, y, time_unit, input_unit, output_unit)


def load_data(path, **options) -> MeasuredData:
    """Load a record, choosing the reader from the suffix (.csv/.txt, .h5/.hdf5, .tdms)."""
    suffix = Path(path).suffix.lower()
    if suffix in (".csv", ".txt"):
        return load_csv(path, **options)
    if suffix in (".h5", ".hdf5"):
        return load_hdf5(path, **options)
    if suffix == ".tdms":
        return load_tdms(path, **options)
    raise ParameterError(f"{path}: unknown data format {suffix!r} (expected .csv, .h5/.hdf5 or .tdms)")
