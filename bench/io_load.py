"""Time and peak memory of loading a large CSV record with piezokit.io.data.load_csv.

    .venv/bin/python bench/io_load.py              # 5 million rows, 3 columns, 5 runs
    .venv/bin/python bench/io_load.py --rows 1000000 --runs 5 --legacy

Each load runs in a fresh child process so that its peak resident memory (``VmHWM``) is
its own (``/proc/self/clear_refs`` resets the peak after the imports). The baseline in the same run is a child that only imports numpy and piezokit.io.data
(the memory floor), and, with ``--legacy``, the csv-module reader piezokit used before (a list
of rows, then one float() per field). Runs are interleaved; medians are printed. The file is
written to a temporary folder and deleted afterwards.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, sys, time
mode, path = sys.argv[1], sys.argv[2]
import numpy as np
from piezokit.io.data import load_csv

def status(key):
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) for l in fh if l.startswith(key)) / 1024.0

try:  # reset the peak (VmHWM) to the current RSS, so the peak below is the load's own
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
except OSError:
    pass
before = status("VmRSS:")
t0 = time.perf_counter()
n = 0
if mode == "piezokit":
    d = load_csv(path)
    n, check = d.input.shape[0], float(d.output[-1])
elif mode == "legacy":
    import csv
    with open(path, newline="") as fh:
        names = [h.strip() for h in fh.readline().split(",")]
        rows = list(csv.reader(fh))
    cols = [np.array([float(r[j]) for r in rows]) for j in range(len(names))]
    n, check = cols[1].shape[0], float(cols[2][-1])
else:
    check = 0.0
elapsed = time.perf_counter() - t0
print(json.dumps({"mode": mode, "seconds": elapsed, "peak_rss_mib": status("VmHWM:"), "rss_before_mib": before,
                  "rows": n, "last": check}))
"""


def write_csv(path: Path, rows: int) -> float:
    """Write a time,input,output CSV of ``rows`` rows in chunks; return its last output value."""
    import numpy as np

    rng = np.random.default_rng(0)
    chunk = 500_000
    last = 0.0
    with path.open("w") as fh:
        fh.write("time,input,output\n")
        for start in range(0, rows, chunk):
            k = np.arange(start, min(rows, start + chunk))
            t = k * 1e-5
            u = 50 * np.sin(2 * np.pi * 10 * t)
            y = 0.2 * u + 0.01 * rng.standard_normal(k.size)
            y = np.round(y, 9)
            fh.write("\n".join(f"{a:.5f},{b:.9g},{c:.9g}" for a, b, c in zip(t, u, y)))
            fh.write("\n")
            last = float(y[-1])
    return last


def child(mode: str, path: Path) -> dict:
    """Run one load in a fresh interpreter; its JSON summary."""
    out = subprocess.run([sys.executable, "-c", CHILD, mode, str(path)], check=True, capture_output=True,
                         text=True)
    return json.loads(out.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=5_000_000)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--legacy", action="store_true", help="also time the old csv-module reader")
    args = ap.parse_args()
    modes = ["imports-only", "piezokit"] + (["legacy"] if args.legacy else [])
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "record.csv"
        last = write_csv(path, args.rows)
        size_mib = path.stat().st_size / 2**20
        res = {m: [] for m in modes}
        for _ in range(args.runs):
            for m in modes:
                r = child(m, path)
                if m != "imports-only" and (r["rows"] != args.rows or abs(r["last"] - last) > 1e-12):
                    raise SystemExit(f"{m}: wrong result {r}")
                res[m].append(r)
    result_mib = 3 * 8 * args.rows / 2**20
    print(f"{args.rows} rows x 3 columns, file {size_mib:.0f} MiB, result arrays {result_mib:.0f} MiB; "
          f"medians of {args.runs} interleaved runs")
    for m in modes:
        sec = statistics.median(r["seconds"] for r in res[m])
        rss = statistics.median(r["peak_rss_mib"] for r in res[m])
        grow = statistics.median(r["peak_rss_mib"] - r["rss_before_mib"] for r in res[m])
        print(f"  {m:13s} load {sec:7.2f} s   peak RSS {rss:7.0f} MiB   (peak - RSS before the load: "
              f"{grow:.0f} MiB)")
    if args.legacy:
        sp = statistics.median(r["seconds"] for r in res["legacy"]) / statistics.median(
            r["seconds"] for r in res["piezokit"])
        print(f"  piezokit is {sp:.1f}x faster than the legacy reader")


if __name__ == "__main__":
    main()
