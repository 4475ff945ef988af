"""Loading of measured input/output records from CSV, HDF5 and NI TDMS files.

Columns are chosen by name (CSV header, HDF5 dataset, TDMS channel) or by **0-based index**
(as in numpy: ``0`` is the first column), and converted to piezokit's units: time in s,
voltages in V, displacements in µm. A column given as a non-negative integer, or a string of
decimal digits such as ``"2"`` (what the command line passes), is always an index.

- **CSV** (``.csv``, ``.tsv``, ``.txt``): the separator (``,``, ``;``, tab, else blanks) is
  sniffed from the first line. When every field of that line is a number the file has no
  header and columns must be chosen by index. Duplicate header names are an error when
  columns are chosen by name. Lines starting with ``#`` and blank lines are skipped; a UTF-8
  byte-order mark is accepted. Parsed by :func:`numpy.loadtxt` (C parser, only the used
  columns kept): 5 million rows load in seconds and in about the memory of the result.
- **HDF5**: a name is a dataset path (``"group/name"``); a name that is unique in the file
  is also found without its group path. ``"name[J]"`` is column J of a 2-D dataset, and a
  bare index J is column J of the file's only 2-D dataset. A missing name lists the
  datasets of the file.
- **TDMS**: a name is a channel of ``group`` (the first group by default), an index is the
  channel's position in that group. A timestamp channel used as time is converted to
  seconds from its first sample.

Each column has a unit option; a unit outside the table below is refused, and ``"1"`` keeps
the numbers as they are (for signals already in model units).

========  ====================================================
kind      accepted units (factor to the canonical unit)
========  ====================================================
time      s, ms, us, ns (canonical s)
voltage   V, mV, kV (canonical V)
length    m, mm, um, µm, nm (canonical µm)
========  ====================================================

Every unreadable file (missing, a folder, binary or truncated, not UTF-8, strings where
numbers are expected) raises one :class:`~piezokit.errors.DataError` naming the file.
"""

from __future__ import annotations

import contextlib
import csv
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from piezokit import _validate as V
from piezokit.errors import DataError, ParameterError
from piezokit.io.files import BOM, check_file

UNIT_FACTORS = {
    "1": 1.0,
    "s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9,
    "V": 1.0, "mV": 1e-3, "kV": 1e3,
    "m": 1e6, "mm": 1e3, "um": 1.0, "µm": 1.0, "nm": 1e-3,
}

#: Names listed at most in a "missing column" message.
_MAX_LISTED = 12


def unit_factor(name: str, unit: str) -> float:
    """Factor that converts ``unit`` to the canonical unit of its kind (s, V or µm).

    Parameters
    ----------
    name : str
        Option name for the message (``"input_unit"``).
    unit : str
        Unit symbol, one of :data:`UNIT_FACTORS`.

    Returns
    -------
    float
    """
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


def _scaled(a: np.ndarray, factor: float) -> np.ndarray:
    return a if factor == 1.0 else a * factor  # no copy of a large record in canonical units


def _finish(path, t, u, y, time_unit, input_unit, output_unit) -> MeasuredData:
    u = _scaled(V.finite_array(f"input column of {path}", u), unit_factor("input_unit", input_unit))
    y = _scaled(V.finite_array(f"output column of {path}", y), unit_factor("output_unit", output_unit))
    arrays = {"input": u, "output": y}
    if t is not None:
        t = _scaled(V.time_vector(f"time column of {path}", t), unit_factor("time_unit", time_unit))
        arrays["time"] = t
    V.same_length(**arrays)
    return MeasuredData(time=t, input=u, output=y, source=str(path))


def column_spec(option: str, spec):
    """Normalize a column choice: ``None``, a 0-based index (int) or a name (str).

    Parameters
    ----------
    option : str
        Option name for the message (``"input_col"``).
    spec : None, int or str
        ``None`` (no such column), an int >= 0, a string of decimal digits (an index), or a
        name.

    Returns
    -------
    None, int or str
    """
    if spec is None:
        return None
    if isinstance(spec, bool):
        raise ParameterError(f"{option}: expected a column name or a 0-based index, got {spec!r}")
    if isinstance(spec, (int, np.integer)):
        if spec < 0:
            raise ParameterError(f"{option}: expected a 0-based column index >= 0, got {spec}")
        return int(spec)
    if not isinstance(spec, str):
        raise ParameterError(f"{option}: expected a column name or a 0-based index, got {type(spec).__name__}")
    s = spec.strip()
    if not s:
        raise ParameterError(f"{option}: empty column name")
    if s.isascii() and s.isdigit():
        return int(s)
    return s


def _specs(time_col, input_col, output_col) -> dict:
    specs = {"time_col": column_spec("time_col", time_col), "input_col": column_spec("input_col", input_col),
             "output_col": column_spec("output_col", output_col)}
    for k in ("input_col", "output_col"):
        if specs[k] is None:
            raise ParameterError(f"{k}: a column is required")
    return specs


def _listing(names, total: int | None = None) -> str:
    names = list(names)
    total = len(names) if total is None else total
    shown = ", ".join(names[:_MAX_LISTED])
    return shown + (f", ... ({total - _MAX_LISTED} more)" if total > _MAX_LISTED else "")


# --------------------------------------------------------------------------------------- CSV

def _is_number(field: str) -> bool:
    try:
        float(field)
    except ValueError:
        return False
    return True


def _first_line(path: Path) -> tuple[str, int]:
    """First line that is neither blank nor a ``#`` comment, and how many lines precede it."""
    skipped = 0
    try:
        with path.open("rb") as fh:
            for k, raw in enumerate(fh):
                if k == 0 and raw.startswith(BOM):
                    raw = raw[len(BOM):]
                if b"\x00" in raw:
                    raise DataError(f"{path}: not a text file (NUL byte on line {k + 1}); expected CSV text")
                try:
                    line = raw.decode("utf-8")
                except UnicodeDecodeError as exc:
                    raise DataError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} on line {k + 1}); "
                                    "save the file as UTF-8") from None
                if line.strip() and not line.lstrip().startswith("#"):
                    return line.rstrip("\r\n"), skipped
                skipped += 1
                if k > 10000:
                    break
    except OSError as exc:
        raise DataError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    raise DataError(f"{path}: no data rows (the file is empty or only comments)")


def _sniff(line: str, delimiter: str | None) -> tuple[str | None, list[str]]:
    if delimiter is None:
        delimiter = next((d for d in (",", ";", "\t") if d in line), None)
    if delimiter is None:
        return None, line.split()
    return delimiter, [f.strip() for f in next(csv.reader([line], delimiter=delimiter))]


def _resolve_csv(path, specs: dict, names: list[str] | None, ncols: int) -> dict:
    """Column index of each spec; names looked up in the header."""
    if names is not None:
        dup = sorted({n for n in names if n and names.count(n) > 1})
        if dup and any(isinstance(s, str) for s in specs.values()):
            raise DataError(f"{path}: duplicate column names in the header: {', '.join(map(repr, dup))}; "
                            "rename them or choose columns by 0-based index")
    out = {}
    for option, spec in specs.items():
        if spec is None:
            continue
        if isinstance(spec, int):
            if spec >= ncols:
                raise DataError(f"{path}: {option} {spec}: no such column (the file has {ncols} columns, "
                                f"indices 0 to {ncols - 1})")
            out[option] = spec
        elif names is None:
            raise DataError(f"{path}: no header row (the first row is numeric), so {option} {spec!r} cannot be "
                            f"found; choose columns by 0-based index (0 to {ncols - 1}), e.g. "
                            "--time-col 0 --input-col 1 --output-col 2")
        elif spec not in names:
            raise DataError(f"{path}: missing column {spec!r} for {option} (columns: {_listing(map(repr, names))})")
        else:
            out[option] = names.index(spec)
    return out


def load_csv(path, time_col: str | int | None = "time", input_col: str | int = "input",
             output_col: str | int = "output", time_unit: str = "s", input_unit: str = "V",
             output_unit: str = "um", delimiter: str | None = None) -> MeasuredData:
    """Load a CSV file; columns picked by header name or 0-based index.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    time_col, input_col, output_col : str, int or None
        Header names or 0-based indices (a string of digits is an index); ``time_col=None``
        when there is no time column. A file whose first row is numeric has no header and
        needs indices.
    time_unit, input_unit, output_unit : str
        Units of the columns (see the module table).
    delimiter : str, optional
        Field separator; sniffed from the first line (``,``, ``;``, tab, else blanks) by
        default.

    Returns
    -------
    MeasuredData
    """
    path = check_file(path, "data file", DataError)
    specs = _specs(time_col, input_col, output_col)
    line, skipped = _first_line(path)
    delimiter, fields = _sniff(line, delimiter)
    headerless = all(f and _is_number(f) for f in fields)
    names = None if headerless else fields
    cols = _resolve_csv(path, specs, names, len(fields))
    used = sorted(set(cols.values()))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data": checked below
            table = np.loadtxt(path, dtype=np.float64, delimiter=delimiter, comments="#",
                               skiprows=skipped + (0 if headerless else 1), usecols=used, ndmin=2,
                               encoding="utf-8-sig", quotechar='"')
    except UnicodeDecodeError as exc:
        raise DataError(f"{path}: not UTF-8 text (byte offset {exc.start} of a block); save the file as UTF-8") from None
    except ValueError as exc:
        raise DataError(f"{path}: bad data row ({' '.join(str(exc).split())[:200]})") from None
    if table.shape[0] == 0:
        raise DataError(f"{path}: no data rows" + ("" if headerless else " after the header"))
    pick = {option: table[:, used.index(j)] for option, j in cols.items()}
    return _finish(path, pick.get("time_col"), pick["input_col"], pick["output_col"],
                   time_unit, input_unit, output_unit)


# -------------------------------------------------------------------------------------- HDF5

_TABLE_COLUMN = re.compile(r"^(.*)\[(\d+)\]$")


def _h5_datasets(f, path) -> dict:
    """Every dataset of the open file: ``{path: dataset}`` in visiting order."""
    import h5py

    found = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            found[name] = obj

    try:
        f.visititems(visit)
    except (OSError, RuntimeError, KeyError, ValueError) as exc:
        raise DataError(f"{path}: damaged HDF5 file, cannot list its datasets ({exc})") from None
    return found


def _h5_find(path, datasets: dict, name: str):
    key = name.strip("/")
    if key in datasets:
        return key
    hits = [k for k in datasets if k.rsplit("/", 1)[-1] == key or k.endswith("/" + key)]
    if len(hits) == 1:
        return hits[0]
    if hits:
        raise DataError(f"{path}: dataset name {name!r} is ambiguous, give its group path: {_listing(hits)}")
    if not datasets:
        raise DataError(f"{path}: missing column (dataset) {name!r}; the file holds no dataset")
    listed = [f"{k} {tuple(d.shape)}" for k, d in datasets.items()]
    raise DataError(f"{path}: missing column (dataset) {name!r}; datasets in the file: {_listing(listed)}")


def _h5_numeric(path, key, ds):
    if ds.dtype.kind not in "iuf":
        what = "strings" if ds.dtype.kind in "SUO" else f"values of type {ds.dtype}"
        raise DataError(f"{path}: dataset {key!r} holds {what}, expected numbers")


def _h5_read(path, key, ds, column: int | None):
    _h5_numeric(path, key, ds)
    shape = tuple(ds.shape)
    try:
        if column is not None:
            if len(shape) != 2:
                raise DataError(f"{path}: dataset {key!r} has shape {shape}; a column index needs a 2-D dataset")
            if column >= shape[1]:
                raise DataError(f"{path}: dataset {key!r} has {shape[1]} columns, no column {column} (0-based)")
            return np.asarray(ds[:, column], dtype=np.float64)
        if len(shape) == 1 or (len(shape) == 2 and 1 in shape):
            return np.asarray(ds[()], dtype=np.float64).reshape(-1)
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as exc:
        raise DataError(f"{path}: cannot read dataset {key!r} (damaged or truncated file: {exc})") from None
    raise DataError(f"{path}: dataset {key!r} has shape {shape}, expected 1-D; choose a column of a table "
                    f"with {key}[J] (J 0-based)")


def load_hdf5(path, time_col: str | int | None = "time", input_col: str | int = "input",
              output_col: str | int = "output", time_unit: str = "s", input_unit: str = "V",
              output_unit: str = "um") -> MeasuredData:
    """Load numeric datasets from an HDF5 file.

    Parameters
    ----------
    path : str or Path
        The HDF5 file.
    time_col, input_col, output_col : str, int or None
        Dataset paths (``"group/name"``), or a name unique in the file without its group
        path, or ``"name[J]"`` for column J of a 2-D dataset, or an index J for column J of
        the only 2-D dataset of the file; ``time_col=None`` when there is no time column.
    time_unit, input_unit, output_unit : str
        Units of the columns (see the module table).

    Returns
    -------
    MeasuredData
    """
    import h5py

    path = check_file(path, "data file", DataError)
    specs = _specs(time_col, input_col, output_col)
    try:
        f = h5py.File(path, "r")
    except (OSError, RuntimeError, ValueError) as exc:
        raise DataError(f"{path}: not a readable HDF5 file ({' '.join(str(exc).split())})") from None
    with f:
        datasets = _h5_datasets(f, path)

        def column(option, spec):
            if isinstance(spec, int):
                tables = [k for k, d in datasets.items() if len(d.shape) == 2 and min(d.shape) > 1]
                if len(tables) != 1:
                    raise DataError(f"{path}: {option} {spec}: an index needs exactly one 2-D dataset in the file, "
                                    f"found {len(tables)}; name the dataset, e.g. 'data[{spec}]'")
                return _h5_read(path, tables[0], datasets[tables[0]], spec)
            m = _TABLE_COLUMN.match(spec)
            if m and spec.strip("/") not in datasets:
                key = _h5_find(path, datasets, m.group(1))
                return _h5_read(path, key, datasets[key], int(m.group(2)))
            key = _h5_find(path, datasets, spec)
            return _h5_read(path, key, datasets[key], None)

        t = column("time_col", specs["time_col"]) if specs["time_col"] is not None else None
        u, y = column("input_col", specs["input_col"]), column("output_col", specs["output_col"])
    return _finish(path, t, u, y, time_unit, input_unit, output_unit)


# -------------------------------------------------------------------------------------- TDMS

def _tdms_values(path, channel, as_time: bool) -> np.ndarray:
    try:
        raw = np.asarray(channel[:])
    except Exception as exc:  # nptdms reads untrusted bytes; any failure means a bad file
        raise DataError(f"{path}: cannot read channel {channel.name!r} ({type(exc).__name__}: {exc})") from None
    if as_time and raw.dtype.kind == "M":
        return (raw - raw[0]) / np.timedelta64(1, "s") if raw.size else raw.astype(np.float64)
    if raw.dtype.kind not in "iuf":
        what = "strings" if raw.dtype.kind in "SUO" else f"values of type {raw.dtype}"
        raise DataError(f"{path}: channel {channel.name!r} holds {what}, expected numbers")
    return raw.astype(np.float64)


@contextlib.contextmanager
def _nptdms_log():
    """Collect nptdms's log warnings instead of printing them on stderr."""
    import logging

    from nptdms.log import log_manager

    messages: list[str] = []

    class Collect(logging.Handler):
        def emit(self, record):
            messages.append(record.getMessage())

    handler, level = Collect(logging.WARNING), log_manager.console_handler.level
    log_manager.console_handler.setLevel(logging.CRITICAL + 1)
    loggers = [logging.getLogger("nptdms"), *log_manager.loggers.values()]
    for log in loggers:
        log.addHandler(handler)
    try:
        yield messages
    finally:
        for log in loggers:
            log.removeHandler(handler)
        log_manager.console_handler.setLevel(level)


def load_tdms(path, time_col: str | int | None = "time", input_col: str | int = "input",
              output_col: str | int = "output", group: str | None = None, time_unit: str = "s",
              input_unit: str = "V", output_unit: str = "um") -> MeasuredData:
    """Load channels of an NI TDMS file (``nptdms``).

    Parameters
    ----------
    path : str or Path
        The TDMS file.
    time_col, input_col, output_col : str, int or None
        Channel names in ``group``, or 0-based channel positions. When ``time_col`` is not
        a channel, the time track from the input channel's ``wf_increment`` property is
        used if present; ``time_col=None`` when there is no time column.
    group : str, optional
        Group name (the first group by default).
    time_unit, input_unit, output_unit : str
        Units of the columns (see the module table).

    Returns
    -------
    MeasuredData
    """
    from nptdms import TdmsFile

    path = check_file(path, "data file", DataError)
    specs = _specs(time_col, input_col, output_col)
    try:
        with path.open("rb") as fh:
            lead = fh.read(4)
    except OSError as exc:
        raise DataError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if lead != b"TDSm":
        raise DataError(f"{path}: not a TDMS file (it does not start with the 'TDSm' tag)")
    with _nptdms_log() as messages:
        try:
            f = TdmsFile.read(path)
            groups = f.groups()
        except Exception as exc:  # nptdms parses untrusted bytes and raises many types; all mean a bad file
            raise DataError(f"{path}: not a readable TDMS file ({type(exc).__name__}: "
                            f"{' '.join(str(exc).split())[:200]})") from None
    if messages:  # nptdms logs (and reads on) when a segment is damaged or cut short
        raise DataError(f"{path}: damaged or truncated TDMS file (nptdms: {messages[0][:200]})")
    if not groups:
        raise DataError(f"{path}: the TDMS file has no group")
    g = groups[0] if group is None else next((x for x in groups if x.name == group), None)
    if g is None:
        raise DataError(f"{path}: missing group {group!r} (groups: {_listing(repr(x.name) for x in groups)})")
    channels = g.channels()
    names = [c.name for c in channels]

    def channel(option, spec):
        if isinstance(spec, int):
            if spec >= len(channels):
                raise DataError(f"{path}: {option} {spec}: group {g.name!r} has {len(channels)} channels "
                                "(0-based index)")
            return channels[spec]
        if spec not in names:
            raise DataError(f"{path}: missing column (channel) {spec!r} in group {g.name!r} "
                            f"(channels: {_listing(map(repr, names))})")
        return channels[names.index(spec)]

    cin = channel("input_col", specs["input_col"])
    u = _tdms_values(path, cin, False)
    y = _tdms_values(path, channel("output_col", specs["output_col"]), False)
    t = None
    tspec = specs["time_col"]
    if tspec is not None:
        if isinstance(tspec, int) or tspec in names:
            t = _tdms_values(path, channel("time_col", tspec), True)
        elif "wf_increment" in cin.properties:
            props = cin.properties
            try:
                t0, dt = float(props.get("wf_start_offset", 0.0)), float(props["wf_increment"])
            except (TypeError, ValueError) as exc:
                raise DataError(f"{path}: channel {cin.name!r}: bad waveform time properties ({exc})") from None
            t = t0 + dt * np.arange(u.shape[0])
            time_unit = "s"
        else:
            raise DataError(f"{path}: missing column (channel) {tspec!r} and no waveform time track")
    return _finish(path, t, u, y, time_unit, input_unit, output_unit)


# ---------------------------------------------------------------------------------- dispatch

#: File suffix -> loader.
LOADERS = {".csv": load_csv, ".tsv": load_csv, ".txt": load_csv,
           ".h5": load_hdf5, ".hdf5": load_hdf5, ".tdms": load_tdms}


def load_data(path, **options) -> MeasuredData:
    """Load a record, choosing the reader from the suffix (.csv/.tsv/.txt, .h5/.hdf5, .tdms).

    Parameters
    ----------
    path : str or Path
        The record.
    **options
        Passed to :func:`load_csv`, :func:`load_hdf5` or :func:`load_tdms`.

    Returns
    -------
    MeasuredData
    """
    suffix = Path(path).suffix.lower()
    if suffix not in LOADERS:
        raise ParameterError(f"{path}: unknown data format {suffix!r} (expected .csv, .tsv, .txt, .h5/.hdf5 "
                             "or .tdms)")
    return LOADERS[suffix](path, **options)
