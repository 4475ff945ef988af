"""``piezokit reproduce stick-slip``: seed 002 end to end on the virtual stick-slip axis.

Builds the bench (:func:`piezokit.cases.stick_slip.plant.make_bench`) — the only place the
virtual plant is touched — and hands it to the procedure, which sees nothing but the bench's
measurements. Prints every reported quantity beside the paper's, writes ``report.html`` with
its figures and ``results.json`` into ``out_dir``.
"""

from __future__ import annotations

import dataclasses as dc
import time
from pathlib import Path

from piezokit.cases.results import write_results
from piezokit.cases.stick_slip import mixed, procedure, stepping
from piezokit.cases.stick_slip.plant import make_bench


#: Row name prefix → why it is ``calibrated`` (the virtual axis was set to measure as the paper).
CALIBRATED = {
    "Fig 3b resonance": "the bench's modes were set at the paper's 2061 / 3652 / 6761 Hz",
    "§3.1.3 mean slope a0": "the piezo stroke was set at about 2.5 µm for 100 V",
}


def classify(quantities) -> list:
    """The rows with their kind: those of :data:`CALIBRATED` become ``calibrated`` (reason in the
    note); the rest stay ``predicted``. γ_x is predicted, not design-fixed: the paper does not
    print its weights, so ours are built from the identified uncertainty."""
    out = []
    for q in quantities:
        why = next((w for p, w in CALIBRATED.items() if q.name.startswith(p)), None)
        if why is not None:
            q = dc.replace(q, kind="calibrated", note=f"{q.note}; {why}" if q.note else why)
        out.append(q)
    return out


def run(*, duration: float = 4.5) -> tuple[dict, list]:
    """Run the whole procedure on a fresh bench; return (steps by name, all quantities)."""
    bench = make_bench()
    s = {}
    s["presliding"] = procedure.identify_presliding(bench)
    s["hysteresis"] = procedure.identify_hysteresis(bench)
    s["design"] = procedure.design_scanning(bench, s["presliding"], s["hysteresis"])
    s["scanning"] = procedure.scanning_steps(bench, s["design"])
    s["stepping"] = stepping.stepping_experiments(bench, s["hysteresis"].data["a0"])
    s["mixed"] = mixed.mixed_experiments(bench, s["design"], s["hysteresis"], s["stepping"], duration=duration)
    return s, classify([q for st in s.values() for q in st.quantities])


def reproduce(out_dir: Path, *, as_json: bool = False) -> dict:
    """Run the case, write the report into ``out_dir``, print the table unless ``as_json``."""
    from piezokit.cases.stick_slip.report import write_report

    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    steps, quantities = run()
    wall = time.perf_counter() - t0
    path = write_report(steps, quantities, out_dir, wall)
    return write_results(out_dir, case="stick-slip", seed="002", started=t0, report=path, quantities=quantities,
                         as_json=as_json)
