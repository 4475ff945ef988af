"""A sampled LTI block reads its input at its own sample instant, with or without feedthrough.

Found by the STM sampled-controller study (docs/cases/stm.md, "Sampled controllers"): a
discrete block with D = 0 fed by a continuous linear group reads the group's output of the
previous plant step (3, 7, 11 … instead of 4, 8, 12 …); with any D ≠ 0, or fed by a source
directly, it read the current one. The block was scheduled as having no feedthrough (right)
but read its inputs and updated its state in its output phase (wrong); the state update now
runs in phase 2 (``kinds/lti_sampled.py``), after every output of the step is final.
"""

import control
import numpy as np
import pytest

from piezokit import sim

# every test here runs on the generic and on the specialised kernel (tests/sim/conftest.py)
pytestmark = pytest.mark.usefixtures("engine_kernel")


def _sampled_unit_delay(d_term: float, via_group: bool) -> np.ndarray:
    n = 20
    d = sim.Diagram(1.0)
    s = d.add(sim.Source(np.arange(n, dtype=float), "s"))
    k = d.add(sim.LTI(control.ss([[0.0]], [[1.0]], [[1.0]], [[d_term]], 4.0), "K"))
    if via_group:
        g = d.add(sim.LTI(control.ss([], [], [], [[1.0]]), "g"))
        d.connect(s.output, g.input)
        d.connect(g.output, k.input)
    else:
        d.connect(s.output, k.input)
    d.probe(k.output, "y")
    return np.asarray(d.build().simulate((n - 1) * 1.0)["y"]).ravel()


def test_sampled_block_with_feedthrough_reads_the_current_input():
    expected = np.repeat([0.0, 0.0, 4.0, 8.0, 12.0], 4)
    for via in (False, True):
        np.testing.assert_allclose(_sampled_unit_delay(1e-12, via), expected, atol=1e-9)
    np.testing.assert_allclose(_sampled_unit_delay(0.0, False), expected, atol=0)


def test_sampled_block_without_feedthrough_reads_the_current_input_of_a_group():
    np.testing.assert_allclose(_sampled_unit_delay(0.0, True), np.repeat([0.0, 0.0, 4.0, 8.0, 12.0], 4))


# ---------------------------------------------------------------------------------------------
# Reference: the discrete recurrence, run by hand on the logged input of the sampled block.

def _recurrence(sys: control.StateSpace, u: np.ndarray, period: int) -> np.ndarray:
    """y_k of a sampled system that samples u at k = 0, N, 2N, … and holds y in between:
    y_k = C x_j + D u_k at a sample instant, x_{j+1} = A x_j + B u_k."""
    a, b, c, d = (np.atleast_2d(np.asarray(m, float)) for m in (sys.A, sys.B, sys.C, sys.D))
    u = u.reshape(len(u), -1)
    x = np.zeros(a.shape[0])
    y = np.zeros((len(u), c.shape[0]))
    for k in range(len(u)):
        if k % period == 0:
            yk = c @ x + d @ u[k]
            x = a @ x + b @ u[k]
        y[k] = yk
    return y[:, 0] if y.shape[1] == 1 else y


K2 = control.ss([[0.5, 0.2], [-0.1, 0.8]], [[1.0], [0.3]], [[1.0, -0.4]], [[0.0]], 1.0)


def _producers(d: sim.Diagram, s):
    """Ways of producing the sampled block's input from a source: directly, through a static
    linear group (a view unit), a dynamic one without feedthrough (its state unit), and a
    nonlinear block after a dynamic group."""
    g_static = d.add(sim.Gain(2.0, "g_static"))
    d.connect(s.output, g_static.input)
    lag = d.add(sim.LTI(control.ss([[-0.3]], [[0.3]], [[1.0]], [[0.0]]), "lag"))
    d.connect(s.output, lag.input)
    sat = d.add(sim.Saturation(-0.5, 0.5, "sat"))
    lag2 = d.add(sim.LTI(control.ss([[-0.3]], [[0.3]], [[1.0]], [[0.0]]), "lag2"))
    d.connect(s.output, lag2.input)
    d.connect(lag2.output, sat.input)
    return {"source": s.output, "static_group": g_static.output, "dynamic_group": lag.output,
            "nonlinear": sat.output}


@pytest.mark.parametrize("d_term", [0.0, 0.7])
@pytest.mark.parametrize("period", [1, 3, 4])
def test_sampled_block_follows_its_recurrence_whatever_drives_it(d_term, period):
    """With D = 0 or D ≠ 0, from any producer, the block samples the input of its own sample
    instant: the engine equals the recurrence run on the logged input, to round-off."""
    n = 41
    d = sim.Diagram(1.0)
    s = d.add(sim.Source(np.random.default_rng(7).standard_normal(n), "s"))
    prods = _producers(d, s)
    sys = control.ss(K2.A, K2.B, K2.C, [[d_term]], float(period))
    for name, port in prods.items():
        kb = d.add(sim.LTI(sys, f"K_{name}"))
        d.connect(port, kb.input)
        d.probe(kb.output, f"y_{name}")
        d.probe(port, f"u_{name}")
    res = d.build().simulate(n - 1.0)
    for name in prods:
        u = np.asarray(res[f"u_{name}"]).ravel()
        assert np.ptp(u) > 0.1, name  # the input moves: a late read would show
        np.testing.assert_allclose(np.asarray(res[f"y_{name}"]).ravel(), _recurrence(sys, u, period),
                                   rtol=0, atol=1e-12, err_msg=name)


def test_feedthrough_changes_only_the_direct_term():
    """D = 0 and D ≠ 0 sample at the same instants: y(D) − y(0) = D u held from each sample."""
    n, period, dterm = 30, 4, 0.7
    out = {}
    for dv in (0.0, dterm):
        d = sim.Diagram(1.0)
        s = d.add(sim.Source(np.random.default_rng(11).standard_normal(n), "s"))
        lag = d.add(sim.LTI(control.ss([[-0.3]], [[0.3]], [[1.0]], [[0.0]]), "lag"))
        kb = d.add(sim.LTI(control.ss(K2.A, K2.B, K2.C, [[dv]], float(period)), "K"))
        d.connect(s.output, lag.input)
        d.connect(lag.output, kb.input)
        d.probe(kb.output, "y")
        d.probe(lag.output, "u")
        out[dv] = d.build().simulate(n - 1.0)
    u = np.asarray(out[0.0]["u"]).ravel()
    held = np.repeat(u[::period], period)[:n]
    diff = np.asarray(out[dterm]["y"]).ravel() - np.asarray(out[0.0]["y"]).ravel()
    np.testing.assert_allclose(diff, dterm * held, rtol=0, atol=1e-13)
    assert np.abs(np.diff(held)).max() > 0.05


def test_digital_controller_closed_loop_matches_the_discrete_loop():
    """A digital controller with D = 0 (ZOH-discretized, strictly proper) around a continuous
    plant, sampled every 5 plant steps. At the sample instants the engine equals the discrete
    closed loop of the ZOH plant at the controller period and the discrete K, by hand."""
    dt, n_per = 1e-6, 5
    ts = n_per * dt
    plant = control.ss(control.tf([4e8], [1, 2e3, 4e8]))            # 3.2 kHz, lightly damped
    kc = control.ss(control.tf([2e3], [1, 0]) * control.tf([1.0], [2e-5, 1]))  # I + roll-off
    kd = control.c2d(kc, ts, "zoh")
    assert np.all(np.asarray(kd.D) == 0)
    n_samples = 2000
    d = sim.Diagram(dt)
    r = d.add(sim.Step(1.0, "r"))
    e = d.add(sim.Sum("+-", "e"))
    kb = d.add(sim.LTI(kd, "K"))
    p = d.add(sim.LTI(plant, "P"))
    d.connect(r.output, e.inputs[0])
    d.connect(p.output, e.inputs[1])
    d.connect(e.output, kb.input)
    d.connect(kb.output, p.input)
    d.probe(p.output, "y")
    d.probe(kb.output, "u")
    res = d.build().simulate((n_samples - 1) * ts)
    # the discrete loop by hand: y_j = Cp xp_j, e_j = 1 - y_j, u_j = Ck xk_j, then both advance
    pd = control.c2d(plant, ts, "zoh")
    ap, bp, cp = (np.asarray(m, float) for m in (pd.A, pd.B, pd.C))
    ak, bk, ck = (np.asarray(m, float) for m in (kd.A, kd.B, kd.C))
    xp, xk = np.zeros(ap.shape[0]), np.zeros(ak.shape[0])
    y_ref, u_ref = np.zeros(n_samples), np.zeros(n_samples)
    for j in range(n_samples):
        y_ref[j] = (cp @ xp)[0]
        u_ref[j] = (ck @ xk)[0]
        ej = 1.0 - y_ref[j]
        xp = ap @ xp + bp[:, 0] * u_ref[j]
        xk = ak @ xk + bk[:, 0] * ej
    y = np.asarray(res["y"]).ravel()[::n_per]
    u = np.asarray(res["u"]).ravel()[::n_per]
    assert np.abs(y_ref - 1.0)[-50:].max() < 0.05 and np.ptp(y_ref) > 0.5  # a real transient
    np.testing.assert_allclose(y, y_ref, rtol=0, atol=1e-10)
    np.testing.assert_allclose(u, u_ref, rtol=0, atol=1e-10)


def test_multi_rate_chain_of_sampled_blocks():
    """Two sampled blocks with D = 0 at 4 and 5 plant steps, the second fed by the first and
    both by a continuous group: each follows its own recurrence at its own instants, across a
    restart from a saved state at a step that is a multiple of neither period."""
    n = 63
    d = sim.Diagram(1.0)
    v = np.random.default_rng(5).standard_normal(n)
    s = d.add(sim.Source(lambda t: v[np.rint(t).astype(int)], "s"))  # of absolute time: restarts go on
    lag = d.add(sim.LTI(control.ss([[-0.3]], [[0.3]], [[1.0]], [[0.0]]), "lag"))
    k4 = d.add(sim.LTI(control.ss(K2.A, K2.B, K2.C, K2.D, 4.0), "K4"))
    k5 = d.add(sim.LTI(control.ss([[0.6]], [[1.0]], [[1.0]], [[0.0]], 5.0), "K5"))
    k5b = d.add(sim.LTI(control.ss([[0.6]], [[1.0]], [[1.0]], [[0.0]], 5.0), "K5b"))
    d.connect(s.output, lag.input)
    d.connect(lag.output, k4.input)
    d.connect(k4.output, k5.input)
    d.connect(lag.output, k5b.input)
    for name, blk in (("u", lag), ("y4", k4), ("y5", k5), ("y5b", k5b)):
        d.probe(blk.output, name)
    model = d.build()
    whole = model.simulate(n - 1.0)
    first = model.simulate(22.0)                                          # steps 0..22
    rest = model.simulate(n - 1.0 - 23.0, state=first.final_state)        # steps 23..n-1
    u = np.asarray(whole["u"]).ravel()
    y4 = _recurrence(k4.sys, u, 4)
    np.testing.assert_allclose(np.asarray(whole["y4"]).ravel(), y4, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(whole["y5"]).ravel(), _recurrence(k5.sys, y4, 5), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(whole["y5b"]).ravel(), _recurrence(k5b.sys, u, 5), rtol=0, atol=1e-12)
    for name in ("y4", "y5", "y5b"):
        joined = np.concatenate([np.asarray(first[name]).ravel(), np.asarray(rest[name]).ravel()])
        np.testing.assert_array_equal(joined, np.asarray(whole[name]).ravel())
