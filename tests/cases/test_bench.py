"""The shared bench interface (piezokit.cases.bench.LoopWiring)."""

from __future__ import annotations

import control
import pytest

from piezokit import sim
from piezokit.cases.bench import LoopWiring
from piezokit.errors import DiagramError, ParameterError


def _wiring(**kw):
    d = sim.Diagram(1e-4)
    act = d.add(sim.Saturation(-1.0, 1.0, "act"))
    hidden = d.add(sim.Gain(2.0, "p_gain"))
    sen = d.add(sim.Quantizer(0.01, "sen"))
    d.connect(act.output, hidden.input)
    d.connect(hidden.output, sen.input)
    return LoopWiring(d, act.input, sen.output, sample_rate=1e4, **kw), hidden


def test_discrete_controllers_at_the_board_rate_only():
    w, _ = _wiring()
    w.add(sim.LTI(control.ss([], [], [], [[1.0]], 1e-4), "k_ok"))
    with pytest.raises(DiagramError, match=r"^k_c: .*discrete at 10000 Hz.*continuous"):
        w.add(sim.LTI(control.tf([1.0], [1.0, 1.0]), "k_c"))
    with pytest.raises(DiagramError, match=r"^k_slow: .*got dt = 0.001"):
        w.add(sim.LTI(control.ss([], [], [], [[1.0]], 1e-3), "k_slow"))


def test_block_kinds_and_reserved_names():
    w, hidden = _wiring(reserved_names=("f_x",))
    with pytest.raises(DiagramError, match="^d: Delay blocks cannot run"):
        w.add(sim.Delay(1e-4, "d"))
    for name in ("p_x", "act", "sen", "f_x"):
        with pytest.raises(DiagramError, match=f"^{name}: name reserved"):
            w.add(sim.Gain(1.0, name))
    with pytest.raises(DiagramError, match="p_gain is inside the plant"):
        w.connect(hidden.output, w.actuator)
    with pytest.raises(DiagramError, match="p_gain is inside the plant"):
        w.probe(hidden.output, "spy")
    with pytest.raises(DiagramError, match="reserved"):
        w.probe(w.sensor, "p_sensor")


@pytest.mark.parametrize("kw, match", [({"sample_rate": 0.0}, "sample_rate"),
                                       ({"allowed": ("Gain",)}, "allowed"),
                                       ({"reserved_prefix": ""}, "reserved_prefix"),
                                       ({"reserved_names": (1,)}, "reserved_names")])
def test_arguments_are_checked(kw, match):
    d = sim.Diagram(1e-4)
    act = d.add(sim.Saturation(-1.0, 1.0, "act"))
    sen = d.add(sim.Quantizer(0.01, "sen"))
    args = {"sample_rate": 1e4} | kw
    with pytest.raises(ParameterError, match=match):
        LoopWiring(d, act.input, sen.output, **args)
    with pytest.raises(ParameterError, match="actuator"):
        LoopWiring(d, act.output, sen.output, sample_rate=1e4)
