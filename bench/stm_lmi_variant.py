"""``reproduce stm`` cases II and III with the LMI controllers (no ρ penalty) beside the default.

    PYTHONPATH=src .venv/bin/python bench/stm_lmi_variant.py              # full scans
    PYTHONPATH=src .venv/bin/python bench/stm_lmi_variant.py --short 0.1  # first 0.1 s of each

The six runs of Tables 2–4 with feedback (case II: SISO per axis, case III: MIMO) are simulated
twice on the same scenarios: with the default controllers (Riccati, ρ = 1e-3) and with
``designs(..., synthesis="lmi")`` (LMI route with γ continuation, D12 = 0 as printed). Printed
per run: MAE x / y (eq 27, nm), current SD (eq 28, pA) and the time with the current in ±5 %
(%), then the verified γ of each design. Case I (no feedback coupling compensation) uses the
SISO designs too but is not part of the comparison asked for.
"""

from __future__ import annotations

import sys
import time

from piezokit import scenarios
from piezokit.cases.stm import scenario as S
from piezokit.cases.stm.designs import designs
from piezokit.cases.stm.reproduce import PAPER, scenario_name


def main(argv):
    short = None
    if "--short" in argv:
        short = float(argv[argv.index("--short") + 1])
    _, sc0 = scenarios.load(scenario_name("raster", "III"))
    c0 = time.process_time()
    ric = designs(sc0.plant.coupling, sc0.plant.frequency_unit)
    lmi = designs(sc0.plant.coupling, sc0.plant.frequency_unit, synthesis="lmi")
    print(f"designs: Riccati {time.process_time() - c0:.1f} s CPU incl. LMI")
    for (name, a), (_, b) in zip([(r["design"], r) for r in ric.summary()],
                                 [(r["design"], r) for r in lmi.summary()]):
        print(f"  {name:>7}: paper {a['paper_gamma']:.2f}  Riccati rho=1e-3 {a['gamma']:.4f}  "
              f"LMI {b['gamma']:.4f} (order {b['order']}, stable {b['stable']})")
    print(f"{'trajectory':>10} {'case':>4} {'design':>8} {'MAE x nm':>9} {'MAE y nm':>9} "
          f"{'SD pA':>8} {'in 5 %':>7}   paper (MAE x, MAE y, SD)")
    for traj in S.TRAJECTORIES:
        for case in ("II", "III"):
            _, sc = scenarios.load(scenario_name(traj, case))
            for label, ds in (("Riccati", ric), ("LMI", lmi)):
                m = S.simulate(sc, duration=short, controllers=ds).metrics
                print(f"{traj:>10} {case:>4} {label:>8} {m['mae_x_nm']:>9.3f} {m['mae_y_nm']:>9.3f} "
                      f"{m['sd_z_pA']:>8.2f} {m['in_band']:>7.2f}   {PAPER[(traj, case)]}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
