"""``reproduce stm`` cases II and III with the LMI controllers (no ρ penalty) beside the default.

    PYTHONPATH=src .venv/bin/python bench/stm_lmi_variant.py              # full scans
    PYTHONPATH=src .venv/bin/python bench/stm_lmi_variant.py --short 0.1  # first 0.1 s of each
    PYTHONPATH=src .venv/bin/python bench/stm_lmi_variant.py --siso-only  # case II only

The six runs of Tables 2–4 with feedback (case II: SISO per axis, case III: MIMO) are simulated
twice on the same scenarios: with the default controllers (Riccati, ρ = 1e-3) and with
``designs(..., synthesis="lmi")`` (LMI route with γ continuation, D12 = 0 as printed). Printed
per run: MAE x / y (eq 27, nm), current SD (eq 28, pA) and the time with the current in ±5 %
(%), then the verified γ of each design. ``--siso-only`` skips the MIMO LMI synthesis (minutes
on the 22-state plant, see docs/design.md) and runs case II only.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from piezokit import scenarios
from piezokit.cases.stm import designs as D
from piezokit.cases.stm import scenario as S
from piezokit.cases.stm.designs import designs
from piezokit.design.plants import stm_siso_problem
from piezokit.cases.stm.reproduce import PAPER, scenario_name


def main(argv):
    short = None
    if "--short" in argv:
        short = float(argv[argv.index("--short") + 1])
    _, sc0 = scenarios.load(scenario_name("raster", "III"))
    siso_only = "--siso-only" in argv
    c0 = time.process_time()
    ric = designs(sc0.plant.coupling, sc0.plant.frequency_unit)
    if siso_only:  # the SISO LMI designs; the MIMO entry keeps Riccati's and case III is skipped
        siso = {a: D._synth(stm_siso_problem(a, frequency_unit=sc0.plant.frequency_unit), "lmi")
                for a in "xyz"}
        lmi = D.StmDesigns(siso=siso, mimo=ric.mimo, coupling=ric.coupling,
                           frequency_unit=ric.frequency_unit)
    else:
        lmi = designs(sc0.plant.coupling, sc0.plant.frequency_unit, synthesis="lmi")
    print(f"designs: {time.process_time() - c0:.1f} s CPU (Riccati and LMI)")
    for (name, a), (_, b) in zip([(r["design"], r) for r in ric.summary()],
                                 [(r["design"], r) for r in lmi.summary()]):
        if siso_only and name == "MIMO":
            continue
        dsg = lmi.mimo if name == "MIMO" else lmi.siso[name[-1]]
        extra = ""
        if dsg.lmi is not None:
            extra = (f", certified {dsg.lmi.gamma_certified:.4f}, fastest pole "
                     f"{np.max(np.abs(dsg.K.poles())):.3g} rad/s, {dsg.lmi.cpu_seconds:.1f} s CPU")
        print(f"  {name:>7}: paper {a['paper_gamma']:.2f}  Riccati rho=1e-3 {a['gamma']:.4f}  "
              f"LMI {b['gamma']:.4f} (order {b['order']}, stable {b['stable']}{extra})")
    print(f"{'trajectory':>10} {'case':>4} {'design':>8} {'MAE x nm':>9} {'MAE y nm':>9} "
          f"{'SD pA':>8} {'in 5 %':>7}   paper (MAE x, MAE y, SD)")
    for traj in S.TRAJECTORIES:
        for case in (("II",) if siso_only else ("II", "III")):
            _, sc = scenarios.load(scenario_name(traj, case))
            for label, ds in (("Riccati", ric), ("LMI", lmi)):
                m = S.simulate(sc, duration=short, controllers=ds).metrics
                print(f"{traj:>10} {case:>4} {label:>8} {m['mae_x_nm']:>9.3f} {m['mae_y_nm']:>9.3f} "
                      f"{m['sd_z_pA']:>8.2f} {100 * m['in_band']:>7.2f}   {PAPER[(traj, case)]}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
