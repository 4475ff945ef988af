"""Write ``error_record.txt``: the error e = δ_R − δ of the cantilever Y loop of seed 001
(K_Y of ``ky.json`` at 5 kHz, nominal plant of eq 15, a 20 µm step at 10 ms then −10 µm at
120 ms), simulated by the piezokit engine, 1200 samples, one per line.

``ky.json`` itself is ``piezokit design examples/design/cantilever-y.toml --out
examples/export/ky.json``.

Run from the repository root: ``python examples/export/make_record.py``.
"""

from pathlib import Path

import numpy as np

from piezokit.design.plants import cantilever_plant
from piezokit.export.controller import load_design
from piezokit.export.verify import engine_loop

HERE = Path(__file__).parent


def main() -> None:
    """Simulate the loop and write the record."""
    k = load_design(HERE / "ky.json")
    n = 1200
    r = np.zeros((n, 1))
    r[50:600] = 20.0
    r[600:] = -10.0
    loop = engine_loop(cantilever_plant("y"), k.to_statespace(), r, k.sample_rate)
    np.savetxt(HERE / "error_record.txt", loop.e[:, 0], fmt="%.17g")


if __name__ == "__main__":
    main()
