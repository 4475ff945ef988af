"""piezokit design: every printed verdict is the verified one, on the controller that is written.

The references are independent of piezokit's loop code: the sampled loop is rebuilt here from
the JSON matrices with scipy's ZOH and an explicit closed-loop matrix; norms come from the
Hamiltonian-bisection reference of tests/_ref_design.py on python-control's LFT.
"""

import json

import control
import numpy as np
import pytest
import scipy.signal as sig
from typer.testing import CliRunner

from _ref_design import hinf_norm_ref, lft_ref
from piezokit.cli.main import app
from piezokit.design import makeweight, mixed_sensitivity

runner = CliRunner()

# the mixed-sensitivity example of examples/design (lightly damped mode at 6000 rad/s)
PLANT_NUM, PLANT_DEN = [3.6e7], [1.0, 240.0, 3.6e7]
MIXED = """
[problem]
kind = "mixed_sensitivity"
plant = { num = [3.6e7], den = [1.0, 240.0, 3.6e7] }
w1 = { dc_gain = 1000.0, crossover = 300.0, hf_gain = 0.5 }
w2 = 0.05
w3 = { dc_gain = 0.5, crossover = 3000.0, hf_gain = 100.0 }
"""


def _run(tmp_path, text, *extra):
    f = tmp_path / "d.toml"
    f.write_text(text)
    return runner.invoke(app, ["design", str(f), *extra])


def _sampled_radius_ref(num, den, kd, fs):
    """Spectral radius of the loop u = K_d e, e = −G_d u with G_d the ZOH of num/den (scipy)."""
    ag, bg, cg, dg = sig.tf2ss(num, den)
    ag, bg, cg, dg, _ = sig.cont2discrete((ag, bg, cg, dg), 1.0 / fs, method="zoh")
    assert np.allclose(dg, 0)
    ak, bk, ck, dk = (np.atleast_2d(np.array(kd[k], dtype=float)) for k in "ABCD")
    acl = np.block([[ag - bg @ dk @ cg, bg @ ck], [-bk @ cg, ak]])
    return float(np.max(np.abs(np.linalg.eigvals(acl))))


def test_sampled_loop_unstable_is_said_and_exits_1(tmp_path):
    # round 1 printed "order 4, stable" here while discrete.loop_stable was false, GM −14 dB
    out = tmp_path / "k.json"
    res = _run(tmp_path, MIXED + "[discretize]\nsample_rate = 10\n", "--out", str(out))
    assert res.exit_code == 1, res.output
    lines = res.stdout.splitlines()
    sampled = [ln for ln in lines if ln.startswith("sampled closed loop at 10 Hz")]
    assert len(sampled) == 1 and "UNSTABLE" in sampled[0]
    assert "UNSTABLE" in res.stderr
    # the continuous loop is stable, and said so on its own line
    assert any(ln.startswith("continuous closed loop: stable") for ln in lines)
    d = json.loads(out.read_text())
    assert d["discrete"]["loop_stable"] is False and d["closed_loop_stable"] is True
    rho = _sampled_radius_ref(PLANT_NUM, PLANT_DEN, d["discrete"], 10.0)
    assert rho > 1.0 and d["discrete"]["spectral_radius"] == pytest.approx(rho, rel=1e-6)
    assert d["discrete"]["margins"]["gain_margin_db"] < 0
    assert len(d["unstable_loops"]) == 1


def test_allow_unstable_exits_0_but_still_says_unstable(tmp_path):
    res = _run(tmp_path, MIXED + "[discretize]\nsample_rate = 10\n", "--out",
               str(tmp_path / "k.json"), "--allow-unstable")
    assert res.exit_code == 0, res.output
    assert "UNSTABLE" in res.stdout and "UNSTABLE" in res.stderr


def test_json_on_stdout_carries_the_same_verdict(tmp_path):
    res = _run(tmp_path, MIXED + "[discretize]\nsample_rate = 10\n")
    assert res.exit_code == 1
    d = json.loads(res.stdout)  # stdout stays pure JSON; the verdict line goes to stderr
    assert d["discrete"]["loop_stable"] is False and d["closed_loop_stable"] is True
    assert "UNSTABLE" in res.stderr and d["unstable_loops"]


def test_sampled_loop_stable_matches_reference(tmp_path):
    out = tmp_path / "k.json"
    res = _run(tmp_path, MIXED + "[discretize]\nsample_rate = 20000\n", "--out", str(out))
    assert res.exit_code == 0, res.output
    assert "UNSTABLE" not in res.output
    d = json.loads(out.read_text())
    rho = _sampled_radius_ref(PLANT_NUM, PLANT_DEN, d["discrete"], 20000.0)
    assert rho < 1.0 and d["discrete"]["loop_stable"] is True
    line = [ln for ln in res.stdout.splitlines() if ln.startswith("sampled closed loop")][0]
    assert ": stable (" in line


def _p_of_mixed():
    g = control.tf(PLANT_NUM, PLANT_DEN)
    return mixed_sensitivity(g, makeweight(1000.0, 300.0, 0.5), 0.05,
                             makeweight(0.5, 3000.0, 100.0)).P


def test_headline_gamma_and_order_are_the_reduced_controllers(tmp_path):
    out = tmp_path / "k.json"
    res = _run(tmp_path, MIXED + "[reduce]\norder = 3\n", "--out", str(out))
    assert res.exit_code == 0, res.output
    d = json.loads(out.read_text())
    assert d["order_written"] == 3 and d["synthesis"]["order"] == 4
    k = control.ss(*(np.atleast_2d(np.array(d["continuous"][m])) for m in "ABCD"))
    cl = lft_ref(_p_of_mixed(), k, 1, 1)
    ref = hinf_norm_ref(*(np.asarray(m, dtype=float) for m in (cl.A, cl.B, cl.C, cl.D)))
    assert d["gamma_written"] == pytest.approx(ref, rel=1e-3)
    assert d["gamma_written"] != pytest.approx(d["synthesis"]["gamma"], rel=1e-4)
    first = res.stdout.splitlines()[0]
    assert f"gamma = {d['gamma_written']:.4g}" in first and "order 3" in first


def test_reduced_controller_that_destabilizes_is_unstable(tmp_path):
    # balanced truncation of this design to order 2 loses stability: say so, exit 1
    out = tmp_path / "k.json"
    res = _run(tmp_path, MIXED + "[reduce]\norder = 2\n", "--out", str(out))
    assert res.exit_code == 1, res.output
    assert any(ln.startswith("continuous closed loop: UNSTABLE") for ln in res.stdout.splitlines())
    d = json.loads(out.read_text())
    assert d["closed_loop_stable"] is False and d["gamma_written"] is None
    assert d["synthesis"]["stable"] is True  # the full-order design was stable
    k = control.ss(*(np.atleast_2d(np.array(d["continuous"][m])) for m in "ABCD"))
    cl = control.feedback(control.tf(PLANT_NUM, PLANT_DEN) * k, 1)
    assert np.max(np.real(cl.poles())) > 0


def test_reduce_to_the_same_order_says_no_reduction(tmp_path):
    res = _run(tmp_path, MIXED + "[reduce]\norder = 4\n", "--out", str(tmp_path / "k.json"))
    assert res.exit_code == 0, res.output
    assert "no reduction" in res.stdout
    d = json.loads((tmp_path / "k.json").read_text())
    assert d["reduced"]["order"] == 4 and d["order_written"] == 4


def test_gamma_above_one_warns(tmp_path):
    hard = """
[problem]
kind = "mixed_sensitivity"
plant = {num = [1.0], den = [1.0, 1.0]}
w1 = {dc_gain = 1000, crossover = 100.0, hf_gain = 0.5}
w2 = 1.0
"""
    res = _run(tmp_path, hard, "--out", str(tmp_path / "k.json"))
    assert res.exit_code == 0, res.output
    d = json.loads((tmp_path / "k.json").read_text())
    assert d["gamma_written"] > 1
    warn = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: γ = ")]
    assert len(warn) == 1 and warn[0].endswith("> 1: the weights are not met")
    easy = _run(tmp_path, MIXED, "--out", str(tmp_path / "k2.json"))
    assert easy.exit_code == 0 and "weights are not met" not in easy.stderr


def _toml_matrix(m):
    return "[" + ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]"
                           for row in np.atleast_2d(m)) + "]"


def _mimo_state_space_toml():
    g = control.tf([[[1.0], [0.2]], [[0.2], [2.0]]], [[[1.0, 1.0], [1.0, 1.0]],
                                                      [[1.0, 2.0], [1.0, 2.0]]])
    g = control.minreal(control.ss(g), verbose=False)
    P = mixed_sensitivity(g, makeweight(100.0, 1.0, 0.5), 0.1).P
    mats = {k: np.asarray(getattr(P, k), dtype=float) for k in "ABCD"}
    body = "\n".join(f"{k} = {_toml_matrix(v)}" for k, v in mats.items())
    return P, f'[problem]\nkind = "state_space"\n{body}\nnmeas = 2\nncon = 2\n'


@pytest.mark.parametrize("fs,stable", [(0.05, False), (100.0, True)])
def test_mimo_state_space_sampled_loop_is_checked(tmp_path, fs, stable):
    P, text = _mimo_state_space_toml()
    out = tmp_path / "k.json"
    res = _run(tmp_path, text + f"[discretize]\nsample_rate = {fs}\n", "--out", str(out))
    assert res.exit_code == (0 if stable else 1), res.output
    d = json.loads(out.read_text())
    assert d["discrete"]["loop_stable"] is stable
    # reference: scipy ZOH of P, python-control LFT with the discrete controller from the JSON
    pa, pb, pc, pd, _ = sig.cont2discrete(tuple(np.asarray(getattr(P, k)) for k in "ABCD"),
                                          1.0 / fs, method="zoh")
    kd = control.ss(*(np.atleast_2d(np.array(d["discrete"][m])) for m in "ABCD"), 1.0 / fs)
    cl = control.ss(pa, pb, pc, pd, 1.0 / fs).lft(kd, ny=2, nu=2)
    rho = float(np.max(np.abs(np.linalg.eigvals(np.asarray(cl.A)))))
    assert (rho < 1.0) is stable
    assert ("UNSTABLE" in res.stdout) is (not stable)


BASE = '[problem]\nkind = "mixed_sensitivity"\n'
W12 = 'w1 = {dc_gain = 100, crossover = 1.0, hf_gain = 0.5}\nw2 = 0.1\n'
G1 = 'plant = {num = [1.0], den = [1.0, 1.0]}\n'


@pytest.mark.parametrize("body,msg", [
    (BASE + 'plant = {num = [0.0], den = [1.0, 1.0]}\n' + W12, "[problem] plant num: the plant is zero"),
    (BASE + 'plant = 0.0\n' + W12, "[problem] plant: the plant is zero"),
    (BASE + G1 + 'w1 = {dc_gain = -100, crossover = 1.0, hf_gain = 0.5}\n',
     "[problem] w1 dc_gain: expected a positive number"),
    (BASE + G1 + 'w1 = {dc_gain = 100, crossover = -1.0, hf_gain = 0.5}\n',
     "[problem] w1 crossover: expected a positive number"),
    (BASE + G1 + 'w1 = {dc_gain = 100, crossover = 1.0, hf_gain = 0.0}\n',
     "[problem] w1 hf_gain: expected a positive number"),
    (BASE + G1 + W12 + 'w3 = -0.1\n', "[problem] w3: expected a positive constant weight"),
    (BASE + G1 + 'w1 = {dc_gain = 100, crossover = 1.0, hf_gain = 0.5}\nw2 = 0\n',
     "[problem] w2: expected a positive constant weight"),
    (BASE + 'plant = {num = [1.0, 0.0, 0.0], den = [1.0, 1.0]}\n' + W12,
     "[problem] plant: improper transfer function (numerator degree 2 > denominator degree 1)"),
    (BASE + G1 + W12 + 'w3 = {num = [1.0, 0.0], den = [1.0]}\n', "[problem] w3: improper"),
    (BASE + 'plant = {num = [nan], den = [1.0, 1.0]}\n' + W12, "problem.plant.num[0]: expected a finite number, got nan"),
    (BASE + 'plant = {num = [1.0], den = [1.0, inf]}\n' + W12, "problem.plant.den[1]: expected a finite number, got inf"),
    (BASE + G1 + 'w1 = {dc_gain = nan, crossover = 1.0, hf_gain = 0.5}\n', "problem.w1.dc_gain: expected a finite number, got nan"),
    (BASE + G1 + 'w1 = {dc_gain = 100, crossover = 1.0, hf_gain = 0.5}\nw2 = inf\n', "problem.w2: expected a finite number, got inf"),
    (BASE + G1 + 'w1 = {dc_gain = 100, crossover = 1.0, hf_gain = 0.5, extra = 1}\n', "[problem] w1: expected keys"),
    ('[problem]\nkind = "state_space"\nA = [[nan]]\nB = [[1.0, 1.0]]\nC = [[1.0], [1.0]]\n'
     'D = [[0.0, 1.0], [1.0, 0.0]]\n', "problem.A[0][0]: expected a finite number, got nan"),
    (BASE + G1 + W12 + '[reduce]\norder = 3\n', "[reduce] order: 3 is above the order 2"),
    (BASE + G1 + W12 + '[reduce]\norder = -1\n', "[reduce] order: expected an integer >= 0"),
    (BASE + G1 + W12 + '[reduce]\n', "[reduce] order: required"),
    (BASE + G1 + W12 + '[reduction]\norder = 1\n', "unknown table(s) ['reduction']"),
    (BASE + G1 + W12 + '[discretize]\nsample_rate = 100\nmethod = "tustin"\nrate = 3\n',
     "[discretize]: unknown keys ['rate']"),
    (BASE + G1 + W12 + '[discretize]\nsample_rate = nan\n', "discretize.sample_rate: expected a finite number, got nan"),
    (BASE + G1 + W12 + '[discretize]\nsample_rate = -5\n',
     "[discretize] sample_rate: expected a positive number"),
    (BASE + G1 + W12 + '[discretize]\nsample_rate = 100\nmethod = "foh"\n', "[discretize] method"),
    (BASE + G1 + W12 + '[discretize]\nmethod = "zoh"\n', "[discretize] sample_rate: required"),
    (BASE + G1 + W12 + '[synthesis]\ntol = nan\n', "synthesis.tol: expected a finite number, got nan"),
    (BASE + G1 + W12 + 'axis = "x"\n', "[problem]: unknown keys ['axis']"),
    ('[problem]\nkind = "state_space"\nA = [[0.5]]\nB = [[1.0, 1.0]]\nC = [[1.0], [1.0]]\n'
     'D = [[0.0, 1.0], [1.0, 0.0]]\ndt = 0.1\n[discretize]\nsample_rate = 10\n',
     "[discretize]: the problem is already discrete-time"),
])
def test_bad_design_values_one_line_error(tmp_path, body, msg):
    # NaN/inf are refused when the file is read (piezokit.io.files), naming the key
    res = _run(tmp_path, body)
    assert res.exit_code == 2, res.output
    err = res.stderr.strip()
    assert err.startswith("error:") and msg in err and "\n" not in err, err


@pytest.mark.parametrize("fs", [10.0, 300.0, 2000.0, 20000.0])
def test_printed_word_is_the_reference_verdict(tmp_path, fs):
    out = tmp_path / "k.json"
    res = _run(tmp_path, MIXED + f"[discretize]\nsample_rate = {fs}\n", "--out", str(out),
               "--allow-unstable")
    assert res.exit_code == 0, res.output
    d = json.loads(out.read_text())
    ref_stable = _sampled_radius_ref(PLANT_NUM, PLANT_DEN, d["discrete"], fs) < 1.0
    line = [ln for ln in res.stdout.splitlines() if ln.startswith("sampled closed loop")][0]
    assert (": stable (" in line) is ref_stable and ("UNSTABLE" in line) is (not ref_stable)
    assert d["discrete"]["loop_stable"] is ref_stable


def test_design_file_method_lmi_matches_riccati(tmp_path):
    """``[synthesis] method`` reaches hinf_synthesis: both γ are verified closed-loop norms, the
    LMI one cannot beat the (near-optimal) Riccati one and is close to it — on this lightly damped
    example 4.6 % above it (the LMI's controller is taken slightly above its optimum and with
    bounded variables, see docs/design.md); an unknown method is a one-line error."""
    out = {}
    for m in ("riccati", "lmi"):
        res = _run(tmp_path, MIXED + f'[synthesis]\nmethod = "{m}"\n', "--out", str(tmp_path / f"{m}.json"))
        assert res.exit_code == 0, res.output
        out[m] = json.loads((tmp_path / f"{m}.json").read_text())
        assert out[m]["synthesis"]["method"] == m
    g_r, g_l = out["riccati"]["gamma_written"], out["lmi"]["gamma_written"]
    assert 0.99 * g_r <= g_l <= 1.10 * g_r, (g_r, g_l)
    res = _run(tmp_path, MIXED + '[synthesis]\nmethod = "newton"\n')
    assert res.exit_code == 2 and res.stderr.startswith("error:") and "method" in res.stderr
    assert res.stderr.count("\n") == 1, res.stderr
