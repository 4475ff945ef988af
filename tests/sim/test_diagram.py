"""Build-time checks, divergence, continuation, results on disk."""

import control
import numpy as np
import pytest

from piezokit import dynamics as dyn
from piezokit import sim
from piezokit.errors import DiagramError, ParameterError, SimulationError


def test_unconnected_input_is_named():
    d = sim.Diagram(1e-6)
    d.add(sim.Step(1.0, "r"), sim.Sum("+-", "e"))
    d.connect(d.blocks[0].output, d.blocks[1].inputs[0])
    with pytest.raises(DiagramError, match=r"input e\.u1 is not connected"):
        d.build()


def test_width_mismatch_and_double_drive():
    d = sim.Diagram(1e-6)
    r = d.add(sim.Source(np.zeros((10, 2)), "r"))
    g = d.add(sim.Gain(1.0, "g"))
    with pytest.raises(DiagramError, match="width mismatch"):
        d.connect(r.output, g.input)
    d.connect(r.output[0], g.input)
    with pytest.raises(DiagramError, match="already driven"):
        d.connect(r.output[1], g.input)


def test_nonlinear_algebraic_loop_is_reported():
    d = sim.Diagram(1e-6)
    r = d.add(sim.Step(1.0, "r"))
    s = d.add(sim.Sum("+-", "s"))
    sat = d.add(sim.Saturation(-1, 1, "sat"))
    d.connect(r.output, s.inputs[0])
    d.connect(sat.output, s.inputs[1])
    d.connect(s.output, sat.input)
    with pytest.raises(DiagramError, match="algebraic loop.*sat"):
        d.build()


def test_sample_period_must_be_a_multiple_of_dt():
    d = sim.Diagram(1e-6)
    r = d.add(sim.Step(1.0, "r"))
    k = d.add(sim.LTI(control.c2d(control.tf([1.0], [1.0, 1.0]), 2.5e-6), "k"))
    d.connect(r.output, k.input)
    with pytest.raises(DiagramError, match="not a whole multiple"):
        d.build()


def test_block_from_another_diagram_and_bad_names():
    d1, d2 = sim.Diagram(1e-6), sim.Diagram(1e-6)
    r = d1.add(sim.Step(1.0, "r"))
    g = d2.add(sim.Gain(1.0, "g"))
    with pytest.raises(DiagramError, match="not added"):
        d2.connect(r.output, g.input)
    with pytest.raises(ParameterError, match="name"):
        sim.Gain(1.0, "bad name")
    with pytest.raises(ParameterError, match="dt"):
        sim.Diagram(-1e-6)
    with pytest.raises(DiagramError, match="already"):
        d2.add(sim.Gain(2.0, "g"))


def test_divergence_names_block_and_time():
    d = sim.Diagram(1e-3)
    r = d.add(sim.Step(1.0, "r"))
    s = d.add(sim.Sum("++", "s"))
    p = d.add(sim.LTI(control.tf([1e3], [1.0, 0.0]), "p"))   # positive feedback around an integrator
    q = d.add(sim.Quantizer(1e-12, "q"))
    d.connect(r.output, s.inputs[0])
    d.connect(q.output, s.inputs[1])
    d.connect(s.output, p.input)
    d.connect(p.output, q.input)
    with pytest.raises(SimulationError, match=r"diverged.*at t = [0-9.e+-]+ s"):
        d.build().simulate(10.0)


@pytest.mark.parametrize("bad_step", [0, 4, 10])
def test_divergence_reports_the_step_and_the_first_unit_that_produced_it(bad_step):
    # v² overflows to inf at exactly one step (also the run's last, checked after the loop);
    # the saturation after the product sees inf too but comes later in the schedule
    v = np.ones(11)
    v[bad_step] = 1e200
    d = sim.Diagram(1e-3)
    src = d.add(sim.Source(v, "v"))
    prod = d.add(sim.Product("prod"))
    sat = d.add(sim.Saturation(-1.0, 1.0, "sat"))
    d.connect(src.output, prod.inputs[0])
    d.connect(src.output, prod.inputs[1])
    d.connect(prod.output, sat.input)
    with pytest.raises(SimulationError, match=rf"block prod produced a non-finite output .*\(step {bad_step}\)"):
        d.build().simulate(10e-3)


def _loop():
    d = sim.Diagram(1e-6)
    r = d.add(sim.Sine(0.1, 100.0, "r"))
    n = d.add(sim.WhiteNoise(1e-4, "n"))
    e = d.add(sim.Sum("+-+", "e"))
    k = d.add(sim.LTI(control.c2d(control.tf([0.3, 3000.0], [1.0, 0.0]), 2e-5, "tustin"), "k"))
    p = d.add(sim.LTI(dyn.second_order(1.0, dyn.hz(630), 0.7), "p"))
    d.connect(r.output, e.inputs[0])
    d.connect(p.output, e.inputs[1])
    d.connect(n.output, e.inputs[2])
    d.connect(e.output, k.input)
    d.connect(k.output, p.input)
    d.probe(p.output, "y", unit="m")
    return d.build()


def test_continuing_from_final_state_equals_one_run():
    m = _loop()
    whole = m.simulate(2e-3, seed=5)
    # noise differs per segment (each run draws its own stream), so compare a noiseless loop
    first = m.simulate(1e-3, seed=5, inputs={"n": 0.0})
    second = m.simulate(1e-3 - 1e-6, seed=5, inputs={"n": 0.0}, state=first.final_state)
    full = m.simulate(2e-3, seed=5, inputs={"n": 0.0})
    joined = np.concatenate([first["y"], second["y"]])
    np.testing.assert_allclose(joined, full["y"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(second.time, full.time[len(first.time):])
    assert not np.allclose(whole["y"], full["y"])  # the noise does act


def test_unknown_source_override():
    with pytest.raises(ParameterError, match="no source block named 'zz'"):
        _loop().simulate(1e-4, inputs={"zz": 1.0})


def test_result_hdf5_round_trip(tmp_path):
    res = _loop().simulate(1e-3, log_every=7)
    path = res.save(tmp_path / "r.h5")
    back = sim.SimulationResult.load(path)
    np.testing.assert_array_equal(back["y"], res["y"])
    np.testing.assert_array_equal(back.time, res.time)
    assert back.units["y"] == "m" and back.log_every == 7
    np.testing.assert_array_equal(back.final_state.x, res.final_state.x)
    assert np.allclose(np.diff(res.time), 7e-6)


def test_chunked_run_with_progress_bar_equals_unchunked(monkeypatch):
    """Runs longer than one kernel chunk give the same result, with or without the bar."""
    from piezokit.sim import compile as comp

    m = _loop()
    ref = m.simulate(3e-3, seed=2, inputs={"n": 0.0}, log_every=3)
    monkeypatch.setattr(comp, "CHUNK", 257)
    chunked = m.simulate(3e-3, seed=2, inputs={"n": 0.0}, log_every=3, progress=True)
    np.testing.assert_array_equal(chunked["y"], ref["y"])
    np.testing.assert_array_equal(chunked.time, ref.time)


def test_progress_bar_never_writes_to_stdout(monkeypatch, capfd):
    """The bar goes to stderr (stdout may carry a command's --json output), and by default only
    on a terminal: a chunked run whose first chunk compiles a kernel (it looked > 2 s long from
    the first chunk's rate) writes nothing to a pipe."""
    from piezokit.sim import compile as comp

    monkeypatch.setattr(comp, "CHUNK", 257)
    m = _loop()
    m.simulate(3e-3, seed=2, inputs={"n": 0.0}, progress=True)
    out, _ = capfd.readouterr()
    assert out == ""
    real = comp._time.perf_counter
    calls = [0]

    def slow_first_chunk():                   # the first chunk "takes" 10 s (a kernel compile)
        calls[0] += 1
        return real() + (10.0 if calls[0] >= 2 else 0.0)

    monkeypatch.setattr(comp._time, "perf_counter", slow_first_chunk)
    m.simulate(3e-3, seed=2, inputs={"n": 0.0})
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_streamed_run_equals_in_memory_run(tmp_path, monkeypatch):
    """Streaming to HDF5 chunk by chunk writes what the in-memory run returns (noise included:
    each source draws its stream in order across chunks)."""
    from piezokit.sim import compile as comp

    m = _loop()
    ref = m.simulate(3e-3, seed=4, log_every=3)
    monkeypatch.setattr(comp, "CHUNK", 256)
    chunked = m.simulate(3e-3, seed=4, log_every=3)
    np.testing.assert_array_equal(chunked["y"], ref["y"])
    out = m.simulate(3e-3, seed=4, log_every=3, stream_to=tmp_path / "s.h5", compression="lzf")
    assert isinstance(out, sim.StreamedResult) and out.n_rows == len(ref.time)
    back = out.load()
    np.testing.assert_array_equal(back["y"], ref["y"])
    np.testing.assert_array_equal(back.time, ref.time)
    np.testing.assert_array_equal(back.final_state.x, ref.final_state.x)
    assert back.units["y"] == "m" and back.log_every == 3


def test_array_source_too_short_is_named():
    m = _loop()
    with pytest.raises(ParameterError, match="n: 5 samples given, the run needs 1001"):
        m.simulate(1e-3, inputs={"n": np.zeros(5)})
