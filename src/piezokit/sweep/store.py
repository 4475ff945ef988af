"""The results of a sweep: a folder of Parquet part files, one row per (sample, variant).

Rows are appended as results arrive: each flush writes one part file under a temporary name
and renames it into place, so a part is either complete or absent, whatever kills the
process. ``--resume`` reads every part, and the (sample, variant) keys already present are
not run again; nothing is ever rewritten, so a finished row is never lost.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

#: Columns of every row besides the parameter paths and the metrics.
KEY_COLUMNS = ("sample", "variant", "status", "reason")
TIME_COLUMN = "worker_wall_s"


def schema(param_paths, metrics):
    """The Arrow schema of a sweep's rows.

    Parameters
    ----------
    param_paths : sequence of str
        Parameter columns (float64; NaN where a sample failed before drawing).
    metrics : sequence of str
        Metric columns (float64; NaN for a failed sample).

    Returns
    -------
    pyarrow.Schema
    """
    import pyarrow as pa

    fields = [pa.field("sample", pa.int64()), pa.field("variant", pa.string()),
              pa.field("status", pa.string()), pa.field("reason", pa.string())]
    fields += [pa.field(p, pa.float64()) for p in param_paths]
    fields += [pa.field(m, pa.float64()) for m in metrics]
    fields.append(pa.field(TIME_COLUMN, pa.float64()))
    return pa.schema(fields)


class ResultStore:
    """The part files of one sweep folder.

    Parameters
    ----------
    folder : Path
        The sweep folder; parts go to ``folder/results/``.
    schema : pyarrow.Schema
        See :func:`schema`.
    """

    def __init__(self, folder: Path, schema) -> None:
        self.dir = Path(folder) / "results"
        self.schema = schema
        self.dir.mkdir(parents=True, exist_ok=True)
        for p in self.dir.glob(".part-*.tmp"):   # a flush cut short by a kill: never renamed in
            p.unlink()
        self._seq = max((int(p.stem.split("-")[1]) for p in self.parts()), default=0)

    def parts(self) -> list[Path]:
        """The complete part files, in write order."""
        return sorted(self.dir.glob("part-*.parquet"))

    def append(self, rows: list[dict]) -> Path | None:
        """Write ``rows`` as one new part file (atomically); None when ``rows`` is empty.

        Parameters
        ----------
        rows : list of dict
            Column -> value; every schema column present.

        Returns
        -------
        Path or None
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not rows:
            return None
        cols = {f.name: [r[f.name] for r in rows] for f in self.schema}
        table = pa.table(cols, schema=self.schema)
        self._seq += 1
        final = self.dir / f"part-{self._seq:06d}.parquet"
        tmp = self.dir / f".part-{self._seq:06d}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, final)
        return final

    def read(self):
        """Every row written so far, sorted by sample then variant.

        Returns
        -------
        pyarrow.Table
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        parts = [pq.read_table(p, schema=self.schema) for p in self.parts()]
        t = pa.concat_tables(parts) if parts else self.schema.empty_table()
        return t.sort_by([("sample", "ascending"), ("variant", "ascending")])

    def done(self) -> set:
        """The (sample, variant) keys already written."""
        t = self.read()
        return set(zip(t.column("sample").to_pylist(), t.column("variant").to_pylist()))


def to_columns(table) -> dict:
    """A pyarrow table as column -> numpy array (strings as object arrays).

    Parameters
    ----------
    table : pyarrow.Table

    Returns
    -------
    dict
    """
    return {n: np.asarray(table.column(n).to_pylist(), dtype=object if n in ("variant", "status", "reason")
                          else float if n != "sample" else np.int64) for n in table.column_names}
