"""Write ``pi_loop.csv`` and ``pi_loop_validate.csv``: records of a known PI hysteresis model.

Run from the repository root: ``python examples/data/make_sample.py``. The files are
committed; this script documents (and re-creates) them.

Model: a classical PI model (seed 001 eq 1) with 15 plays, thresholds spread over half the
input range, weights 0.45 µm/V (linear play) and 0.04 µm/V (the others), plus a 1.5 µm
offset. Excitation: a creep-free sine, 40 V amplitude about 50 V, 10 Hz, sampled at 5 kHz
for 0.5 s (5 cycles); measurement noise 0.02 µm (seeded). The fit record starts mid-cycle,
so its first cycle is the warm-up; the validation record is the same model at 7 Hz.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from piezokit.hysteresis import PIParams, simulate_pi

SEED = 20261218
FS = 5000.0                            # sample rate (Hz)
HERE = Path(__file__).resolve().parent


def model() -> tuple[PIParams, float]:
    """The PI model the sample records come from, and its output offset (µm)."""
    r = np.arange(15) * 20.0 / 15        # thresholds (V): half of the 80 V peak-to-peak, 15 plays
    return PIParams(r, np.r_[0.45, np.full(14, 0.04)]), 1.5


def record(freq_hz: float, duration: float, rng: np.random.Generator, phase: float = 0.0):
    """Time (s), input (V) and noisy output (µm) of the model driven by a sine."""
    t = np.arange(int(round(duration * FS))) / FS
    # a history of one cycle before the record sets the operator memory, then is cut off
    pre = np.arange(-int(round(FS / freq_hz)), 0) / FS
    tt = np.r_[pre, t]
    u = 50.0 + 40.0 * np.sin(2 * np.pi * freq_hz * tt + phase)
    pi, offset = model()
    y = simulate_pi(pi, u).output + offset
    k = pre.shape[0]
    return t, u[k:], y[k:] + 0.02 * rng.standard_normal(t.shape[0])


def write(path: Path, t, u, y) -> None:
    """CSV with header ``time,input,output`` (s, V, µm)."""
    np.savetxt(path, np.c_[t, u, y], delimiter=",", header="time,input,output", comments="",
               fmt=("%.4f", "%.5f", "%.5f"))


def main() -> None:
    """Write both records beside this script."""
    rng_fit, rng_val = (np.random.default_rng(s) for s in np.random.SeedSequence(SEED).spawn(2))
    write(HERE / "pi_loop.csv", *record(10.0, 0.5, rng_fit, phase=2.2))
    write(HERE / "pi_loop_validate.csv", *record(7.0, 0.5, rng_val, phase=2.0))


if __name__ == "__main__":
    main()
