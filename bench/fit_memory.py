"""Peak memory and wall time of ``piezokit fit pi`` on a large synthetic record.

    .venv/bin/python bench/fit_memory.py --rows 5000000 [--out]

Writes a record (PI model of 15 plays driven by a 10 Hz sine sampled at 100 kHz, noise
seeded) as HDF5 into a temporary folder, runs the command in a child process and reports
its peak resident memory (``ru_maxrss`` of the child) and wall time. The record's own size
is printed beside it (3 float64 columns). ``--out`` also writes the model JSON and figure.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def write_record(path: Path, rows: int, seed: int = 0) -> None:
    """HDF5 datasets time, input, output of a PI model driven by a sine (float64)."""
    import h5py

    from piezokit.hysteresis import PIParams, simulate_pi

    t = np.arange(rows) * 1e-5
    u = 50.0 + 40.0 * np.sin(2 * np.pi * 10.0 * t + 2.2)
    pi = PIParams(np.arange(15) * 40.0 / 15, np.r_[0.45, np.full(14, 0.04)])
    y = simulate_pi(pi, u).output + 0.02 * np.random.default_rng(seed).standard_normal(rows)
    with h5py.File(path, "w") as f:
        f["time"], f["input"], f["output"] = t, u, y


def run_once(data: Path, out: Path | None) -> tuple[float, float, str]:
    """Wall time (s), peak RSS of the child (MB) and its stderr."""
    cmd = [sys.executable, "-m", "piezokit.cli.main", "fit", "pi", "--data", str(data), "--json"]
    if out is not None:
        cmd += ["--out", str(out)]
    t0 = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    proc = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ))
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if proc.returncode != 0:
        raise SystemExit(proc.stderr)
    return wall, max(peak, before) / 1024.0, proc.stderr


def main() -> None:
    """Parse the options, write the record, run the fit and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=5_000_000)
    ap.add_argument("--out", action="store_true", help="also write the model JSON and the figure")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "big.h5"
        write_record(data, args.rows)
        wall, peak, err = run_once(data, Path(tmp) / "out" if args.out else None)
        print(err, end="")
        print(f"rows {args.rows:,}: record {3 * 8 * args.rows / 1e6:.0f} MB, "
              f"peak RSS {peak:.0f} MB, wall {wall:.1f} s")


if __name__ == "__main__":
    main()
