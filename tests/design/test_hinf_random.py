"""≥ 50 random plants: reported γ equals the recomputed LFT norm; agrees with control.hinfsyn."""

import warnings

import control
import numpy as np
import pytest

from _ref_design import GuardedHinfsyn, hinf_norm_ref, lft_ref
from piezokit.design import hinf_synthesis, makeweight, mixed_sensitivity


def random_plant(rng, gain, bw, nout=1, nin=1):
    """Stable plant: per channel a lag and a lightly/moderately damped mode at bandwidth bw."""
    chans = []
    for _ in range(nout * nin):
        wn = bw * 10 ** rng.uniform(0.3, 1.0)
        z = rng.uniform(0.05, 0.8)
        g = gain * rng.uniform(0.5, 2.0) * control.tf([bw], [1, bw]) * control.tf([wn**2], [1, 2 * z * wn, wn**2])
        chans.append(g)
    if nout == nin == 1:
        return control.ss(chans[0])
    rows = [[chans[i * nin + j] * (1.0 if i == j else 0.2) for j in range(nin)] for i in range(nout)]
    return control.minreal(control.ss(control.tf(
        [[r.num[0][0] for r in row] for row in rows], [[r.den[0][0] for r in row] for row in rows])), verbose=False)


def cases():
    rng = np.random.default_rng(20240613)
    out = []
    for i in range(56):
        gain = 10 ** rng.uniform(-9, 2) if i % 3 else 10 ** rng.uniform(-0.5, 0.5)
        bw = 10 ** rng.uniform(0, 5) if i % 3 else 10 ** rng.uniform(0.5, 2.5)
        mimo = i % 7 == 0
        out.append((i, gain, bw, mimo, int(rng.integers(1 << 30))))
    return out


@pytest.fixture(scope="module")
def guarded():
    g = GuardedHinfsyn(timeout=4.0)
    yield g
    g.close()


RESULTS = []


@pytest.mark.parametrize("i,gain,bw,mimo,seed", cases())
def test_random_plant_verified_gamma(i, gain, bw, mimo, seed, guarded):
    rng = np.random.default_rng(seed)
    n = 2 if mimo else 1
    G = random_plant(rng, gain, bw, n, n)
    w1 = makeweight(100.0, bw / 20, 0.5)
    # control weight scaled with the plant gain (u is ~1/gain): 0.05/gain at DC, 5/gain at HF
    w2 = (0.05 / gain) * control.tf([1 / (10 * bw), 1], [1 / (1000 * bw), 1])
    prob = mixed_sensitivity(G, w1=w1, w2=w2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no regularization or time-limit warning expected
        d = hinf_synthesis(prob.P, prob.nmeas, prob.ncon, time_limit=10.0)
    assert d.stable and d.converged
    cl = lft_ref(prob.P, d.K, prob.nmeas, prob.ncon)
    ref = hinf_norm_ref(*(np.asarray(m, dtype=float) for m in (cl.A, cl.B, cl.C, cl.D)))
    assert d.gamma == pytest.approx(ref, rel=1e-2)
    assert d.level >= d.gamma * (1 - 1e-6)
    well_scaled = 0.3 <= gain <= 3.0 and bw <= 1e3 and not mimo
    if well_scaled and len(RESULTS) + guarded.timeouts < 14:
        theirs = guarded(prob.P, prob.nmeas, prob.ncon)
        if theirs is not None:
            RESULTS.append((i, d.gamma, theirs))
            assert d.gamma == pytest.approx(theirs, rel=1e-2)


def test_enough_hinfsyn_comparisons():
    # runs after the parametrized test in file order
    assert len(RESULTS) >= 10, RESULTS
