"""The kernel specialised per diagram structure (sim/kinds/_specialize.py) against the generic one.

Identity: the specialised kernel computes the same operations in the same order (each row of a
linear group's update summed over its columns in ascending order; the skipped products are
exact zeros), so every logged signal and the final state are equal to the generic kernel's
(``np.array_equal``: bit for bit up to the sign of a zero).
"""

import dataclasses
import importlib.util
from pathlib import Path

import control
import numpy as np
import pytest

from piezokit import hysteresis as H
from piezokit import sim
from piezokit.cases import single_axis
from piezokit.dynamics import LuGreParams
from piezokit.errors import ParameterError, SimulationError
from piezokit.sim import compile as C
from piezokit.sim.kinds import _specialize as S

ROOT = Path(__file__).resolve().parents[2]


def _bench_engine():
    spec = importlib.util.spec_from_file_location("_bench_engine", ROOT / "bench" / "engine.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _both(cd, duration, **kw):
    """(generic result, specialised result) of the same compiled diagram."""
    g = dataclasses.replace(cd, kernel="generic").simulate(duration, **kw)
    s = dataclasses.replace(cd, kernel="specialized").simulate(duration, **kw)
    return g, s


def _assert_identical(g, s):
    assert g.signals.keys() == s.signals.keys()
    for k in g.signals:
        assert np.array_equal(g[k], s[k]), k
    assert np.array_equal(g.final_state.x, s.final_state.x)
    assert np.array_equal(g.final_state.sig, s.final_state.sig)


def _delay_sampled_nonlinear():
    """A linear-hold source through a lag, a delay (shadowed: fed by a group), saturation,
    dead zone, quantizer, a sampled LTI (period 3) back into a group with a Gain."""
    dt = 1e-5
    d = sim.Diagram(dt)
    r = d.add(sim.Sine(1.0, 700.0, "r"))
    lag = d.add(sim.LTI(control.ss([[-2e3]], [[2e3]], [[1.0]], [[0.0]]), "lag"))
    dl = d.add(sim.Delay(3 * dt, "dl", max_time=6 * dt))
    sat = d.add(sim.Saturation(-0.6, 0.6, "sat"))
    dz = d.add(sim.DeadZone(-0.05, 0.05, "dz"))
    q = d.add(sim.Quantizer(1e-3, "q"))
    k = d.add(sim.LTI(control.ss([[0.9, 0.05], [0.0, 0.8]], [[1.0], [0.5]], [[0.3, -0.2]], [[0.1]], 3 * dt), "k"))
    g = d.add(sim.Gain(0.5, "g"))
    e = d.add(sim.Sum("+-", "e"))
    plant = d.add(sim.LTI(control.ss([[-5e3, 0.0], [1.0, -1e3]], [[5e3], [0.0]], [[0.0, 1e3]], [[0.0]]), "plant"))
    d.connect(r.output, e.inputs[0])
    d.connect(plant.output, e.inputs[1])
    d.connect(e.output, lag.input)
    d.connect(lag.output, dl.input)
    d.connect(dl.output, sat.input)
    d.connect(sat.output, dz.input)
    d.connect(dz.output, q.input)
    d.connect(q.output, k.input)
    d.connect(k.output, g.input)
    d.connect(g.output, plant.input)
    for b in (lag, dl, sat, q, k, plant):
        d.probe(b.output, b.name)
    return d.build(kernel="generic")


def _operator_bouc_wen_tunneling():
    """A PI hysteresis operator, a Bouc-Wen block in a loop, a tunnelling current, a product
    and a switch."""
    dt = 1e-6
    d = sim.Diagram(dt)
    r = d.add(sim.Sine(10.0, 2e3, "r"))
    pi = d.add(sim.Hysteresis(H.PIParams(thresholds=np.linspace(0, 8, 5), weights=np.linspace(1.0, 0.2, 5)), "pi"))
    amp = d.add(sim.LTI(control.ss([[-2e4]], [[2e4]], [[1.0]], [[0.0]]), "amp"))
    bw = d.add(sim.BoucWen(single_axis.HysteresisSettings().params(), "bw"))
    pz = d.add(sim.LTI(control.ss([[0.0, 1.0], [-4e8, -2e3]], [[0.0], [4e8 * 1e-8]], [[1.0, 0.0]], [[0.0]]), "pz"))
    gap = d.add(sim.Sum("+-", "gap"))
    c = d.add(sim.Step(5e-10, "c"))
    tn = d.add(sim.Tunneling(1e-9, 1e10, "tn"))
    pr = d.add(sim.Product("pr"))
    sw = d.add(sim.Switch("sw", threshold=0.0))
    d.connect(r.output, pi.input)
    d.connect(pi.output, amp.input)
    d.connect(amp.output, bw.input)
    d.connect(bw.output, pz.input)
    d.connect(c.output, gap.inputs[0])
    d.connect(pz.output, gap.inputs[1])
    d.connect(gap.output, tn.input)
    d.connect(tn.output, pr.inputs[0])
    d.connect(r.output, pr.inputs[1])
    d.connect(r.output, sw.inputs[0])
    d.connect(tn.output, sw.inputs[1])
    d.connect(pr.output, sw.inputs[2])
    for b in (pi, bw, pz, tn, sw):
        d.probe(b.output, b.name)
    return d.build(kernel="generic")


def _stick_slip():
    """A sawtooth drive into a LuGre slider."""
    dt = 1e-6
    d = sim.Diagram(dt)
    amp = d.add(sim.Step(1.5e-6, "amp"))
    fr = d.add(sim.Step(500.0, "fr"))
    dr = d.add(sim.Step(1.0, "dr"))
    saw = d.add(sim.Sawtooth("saw", ramp=0.9, max_amplitude=2e-6))
    ss = d.add(sim.StickSlip(LuGreParams(), "slider", substeps=2))
    for i, s in enumerate((amp, fr, dr)):
        d.connect(s.output, saw.inputs[i])
    d.connect(saw.output, ss.input)
    d.probe(saw.output, "tip")
    d.probe(ss.output, "x_s")
    return d.build(kernel="generic")


def test_default_loop_identical():
    cd = single_axis.build(single_axis.Scenario()).build(kernel="generic")
    _assert_identical(*_both(cd, 5e-3))


@pytest.mark.parametrize("make", [_delay_sampled_nonlinear, _operator_bouc_wen_tunneling, _stick_slip],
                         ids=["delay_sampled_nonlinear", "operator_bouc_wen_tunneling", "stick_slip"])
def test_diagrams_identical(make):
    cd = make()
    g, s = _both(cd, 3e-3)
    assert max(np.ptp(v) for v in g.signals.values()) > 0  # the diagram does something
    _assert_identical(g, s)


@pytest.mark.slow
@pytest.mark.parametrize("rate", [0.0, 25e3], ids=["analog", "digital"])
def test_forty_state_loop_identical(rate):
    cd = _bench_engine().forty_state_loop(rate, kernel="generic")
    _assert_identical(*_both(cd, 2e-3, log_every=7))


def test_chunks_and_continuation_identical(monkeypatch):
    """Across chunk boundaries (read-ahead of a linear source at the chunk's last row) and a
    run continued from a state."""
    monkeypatch.setattr(C, "CHUNK", 97)
    cd = single_axis.build(single_axis.Scenario()).build(kernel="generic")
    g, s = _both(cd, 1e-3, log_every=3)
    _assert_identical(g, s)
    g2 = dataclasses.replace(cd, kernel="generic").simulate(5e-4, state=g.final_state)
    s2 = dataclasses.replace(cd, kernel="specialized").simulate(5e-4, state=s.final_state)
    _assert_identical(g2, s2)


def _unstable():
    d = sim.Diagram(1e-3)
    u = d.add(sim.Step(1.0, "u"))
    p = d.add(sim.LTI(control.ss([[800.0]], [[1.0]], [[1.0]], [[0.0]]), "p"))
    sat = d.add(sim.Product("sq"))  # p², non-finite first
    d.connect(u.output, p.input)
    d.connect(p.output, sat.inputs[0])
    d.connect(p.output, sat.inputs[1])
    d.probe(sat.output, "y")
    return d.build(kernel="generic")


def test_divergence_reported_alike():
    cd = _unstable()
    msgs = []
    for kernel in ("generic", "specialized"):
        with pytest.raises(SimulationError) as exc:
            dataclasses.replace(cd, kernel=kernel).simulate(2.0)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1]
    assert "block sq produced a non-finite output" in msgs[0]


def test_kernel_option_is_checked():
    d = sim.Diagram(1e-6)
    d.add(sim.Step(1.0, "u"))
    with pytest.raises(ParameterError, match="kernel: expected one of 'auto', 'generic', 'specialized'"):
        d.build(kernel="fast")


def test_default_kernel_comes_from_the_environment(monkeypatch):
    """``build()`` without ``kernel=`` takes $PIEZOKIT_KERNEL (the CLI and the cases are switched
    by it), ``"auto"`` when it is unset or empty; a bad value names the variable; an explicit
    ``kernel=`` wins over it."""
    d = sim.Diagram(1e-6)
    d.add(sim.Step(1.0, "u"))
    monkeypatch.delenv(C.KERNEL_ENV, raising=False)
    assert d.build().kernel == "auto"
    monkeypatch.setenv(C.KERNEL_ENV, "")
    assert d.build().kernel == "auto"
    monkeypatch.setenv(C.KERNEL_ENV, "specialized")
    assert d.build().kernel == "specialized"
    assert d.build(kernel="generic").kernel == "generic"
    monkeypatch.setenv(C.KERNEL_ENV, "fastest")
    with pytest.raises(ParameterError, match="PIEZOKIT_KERNEL: expected one of 'auto', 'generic', "
                                             "'specialized' .*got 'fastest'"):
        d.build()


def _gain_loop(k, nonlinear=sim.Saturation):
    d = sim.Diagram(1e-5)
    u = d.add(sim.Sine(1.0, 300.0, "u"))
    g = d.add(sim.Gain(np.array([[1.0, k]]), "g"))
    lag = d.add(sim.LTI(control.ss([[-1e3, 0.0], [0.0, -3e3]], [[1e3], [2e3]], np.eye(2), np.zeros((2, 1))), "lag"))
    sat = d.add(nonlinear(-0.5, 0.5, "sat"))
    d.connect(u.output, lag.input)
    d.connect(lag.output, g.input)
    d.connect(g.output, sat.input)
    d.probe(sat.output, "y")
    return d.build(kernel="specialized")


def test_cache_file_is_reused_and_a_new_zero_pattern_gets_another_kernel(tmp_path, monkeypatch):
    monkeypatch.setenv(S.CACHE_ENV, str(tmp_path))
    cd = _gain_loop(0.25)
    path, written = S.kernel_file(cd)
    assert written and path.parent == tmp_path
    stamp = path.stat().st_mtime_ns
    again = _gain_loop(0.25)                       # a second compile of the same structure
    assert S.kernel_file(again) == (path, False)
    assert S.available(again)
    # same zero pattern, new values: same kernel, results of the new values
    other = cd.with_parameters({"g": np.array([[1.0, -0.7]])})
    assert S.structure_key(other) == S.structure_key(cd)
    _assert_identical(*_both(other, 2e-3))
    # an entry that becomes an exact zero changes the pattern: another kernel, still right
    zero = cd.with_parameters({"g": np.array([[1.0, 0.0]])})
    assert S.structure_key(zero) != S.structure_key(cd)
    assert zero.kernel == "specialized"
    _assert_identical(*_both(zero, 2e-3))
    assert S.kernel_file(zero)[0] != path
    assert path.stat().st_mtime_ns == stamp
    assert sorted(p.name for p in tmp_path.glob("k_*.py")) == sorted([path.name, S.kernel_file(zero)[0].name])


def test_auto_switches_after_enough_steps(tmp_path, monkeypatch):
    monkeypatch.setenv(S.CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(C, "AUTO_STEPS", 500)
    monkeypatch.setattr(C, "_GENERIC_STEPS", {})
    from piezokit.sim import _kernel

    cd = dataclasses.replace(_gain_loop(0.125, sim.DeadZone), kernel="auto")  # a structure of its own
    assert not S.available(cd)
    assert cd._run_function(300) is _kernel.run      # 300 steps so far
    assert cd._run_function(150) is _kernel.run      # 450
    assert cd._run_function(100) is not _kernel.run  # 550 >= 500: generated and compiled
    assert S.available(cd)
    spec = cd._run_function(1)
    # a sweep: one compiled diagram, new values per sample, same zero pattern -> the same kernel
    for v in (0.5, -2.0, 3e-3):
        assert cd.with_parameters({"g": np.array([[1.0, v]])})._run_function(10) is spec
    assert len(list(tmp_path.glob("k_*.py"))) == 1


def test_auto_stays_generic_without_a_writable_cache(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setenv(S.CACHE_ENV, str(blocked / "kernels"))   # under a file: cannot be created
    monkeypatch.setattr(C, "AUTO_STEPS", 1)
    monkeypatch.setattr(C, "_GENERIC_STEPS", {})
    from piezokit.sim import _kernel

    cd = dataclasses.replace(_gain_loop(0.375, lambda lo, hi, name: sim.Quantizer(0.01, name)), kernel="auto")
    assert cd._run_function(10) is _kernel.run
    with pytest.raises(OSError):
        dataclasses.replace(cd, kernel="specialized")._run_function(10)
