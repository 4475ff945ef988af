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


def _well_scaled(case):
    _i, gain, bw, mimo, _seed = case
    return 0.3 <= gain <= 3.0 and bw <= 1e3 and not mimo


# control.hinfsyn (SB10AD with its own γ search) returns on these in ~1-15 s on a loaded
# two-core machine; on badly scaled plants it can spin forever, hence the child process.
COMPARED = [c for c in cases() if _well_scaled(c)][:10]
HANG_GUARD_S = 600.0  # a guard against a hang, never a speed requirement


def _problem(gain, bw, mimo, seed):
    rng = np.random.default_rng(seed)
    n = 2 if mimo else 1
    G = random_plant(rng, gain, bw, n, n)
    w1 = makeweight(100.0, bw / 20, 0.5)
    # control weight scaled with the plant gain (u is ~1/gain): 0.05/gain at DC, 5/gain at HF
    w2 = (0.05 / gain) * control.tf([1 / (10 * bw), 1], [1 / (1000 * bw), 1])
    return mixed_sensitivity(G, w1=w1, w2=w2)


def _synthesize(prob):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no regularization or time-limit warning expected
        # time_limit far above the ~0.2 s a synthesis takes: the result never depends on load
        return hinf_synthesis(prob.P, prob.nmeas, prob.ncon, time_limit=1e4)


@pytest.mark.parametrize("i,gain,bw,mimo,seed", cases())
def test_random_plant_verified_gamma(i, gain, bw, mimo, seed):
    prob = _problem(gain, bw, mimo, seed)
    d = _synthesize(prob)
    assert d.stable and d.converged
    cl = lft_ref(prob.P, d.K, prob.nmeas, prob.ncon)
    ref = hinf_norm_ref(*(np.asarray(m, dtype=float) for m in (cl.A, cl.B, cl.C, cl.D)))
    assert d.gamma == pytest.approx(ref, rel=1e-2)
    assert d.level >= d.gamma * (1 - 1e-6)


@pytest.fixture(scope="module")
def guarded():
    g = GuardedHinfsyn(timeout=HANG_GUARD_S)
    yield g
    g.close()


@pytest.mark.slow
@pytest.mark.parametrize("i,gain,bw,mimo,seed", COMPARED)
def test_agrees_with_control_hinfsyn(i, gain, bw, mimo, seed, guarded):
    # every case of the fixed set is compared: nothing is counted against a clock
    prob = _problem(gain, bw, mimo, seed)
    d = _synthesize(prob)
    theirs = guarded(prob.P, prob.nmeas, prob.ncon)
    assert theirs is not None, (f"control.hinfsyn failed or did not return in {HANG_GUARD_S:g} s "
                                f"(hang guard) on case {i}")
    assert d.gamma == pytest.approx(theirs, rel=1e-2)


def test_enough_hinfsyn_comparisons():
    # the comparison set is fixed by the seed, not by how many calls finish in time
    assert len(COMPARED) == 10 and all(_well_scaled(c) for c in COMPARED)
