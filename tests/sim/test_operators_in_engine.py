"""Every hysteresis/creep operator run as an engine block equals its open-loop simulate."""

import numpy as np
import pytest

from piezokit import hysteresis as H
from piezokit import sim
from piezokit.errors import ParameterError

# every test here runs on the generic and on the specialised kernel (tests/sim/conftest.py)
pytestmark = pytest.mark.usefixtures("engine_kernel")

DT = 1e-4
T = np.arange(0, 0.2 + DT / 2, DT)
U = 30 * np.sin(2 * np.pi * 10 * T) * np.exp(-3 * T) + 5 * np.sin(2 * np.pi * 37 * T)


def _engine(model):
    d = sim.Diagram(DT)
    s = d.add(sim.Source(U, "u"))
    h = d.add(sim.Hysteresis(model, "h"))
    d.connect(s.output, h.input)
    d.probe(h.output, "y")
    return d.build().simulate(T[-1])["y"]


def _pi():
    return H.PIParams(thresholds=np.linspace(0, 30, 8), weights=np.linspace(1.0, 0.1, 8))


def _mpi():
    return H.MPIParams(thresholds=np.linspace(0, 30, 6), weights=np.linspace(1.0, 0.2, 6),
                       dz_thresholds=np.array([0.0, 10.0, 20.0]), dz_weights=np.array([1.0, 0.1, 0.05]))


def _rdpi():
    return H.RDPIParams(thresholds=np.linspace(0, 30, 6), slopes=np.full(6, 1e-4),
                        offsets=np.linspace(1.0, 0.2, 6))


CASES = [
    ("pi", _pi, lambda m: H.simulate_pi(m, U).output),
    ("pi_inverse", lambda: _pi().inverse(), lambda m: H.simulate_pi(m, U).output),
    ("mpi", _mpi, lambda m: H.simulate_mpi(m, U).output),
    ("mpi_inverse", lambda: _mpi().inverse(), lambda m: H.simulate_mpi(m, U).output),
    ("rdpi", _rdpi, lambda m: H.simulate_rdpi(m, U, DT).output),
    ("rdpi_inverse", lambda: H.RDPIInverseParams.seed004(y_max=40.0), lambda m: H.simulate_rdpi(m, U, DT).output),
    ("preisach", lambda: H.PreisachParams(*H.preisach_grid(8, -40, 40), weights=np.full(36, 0.5)),
     lambda m: H.simulate_preisach(m, U).output),
    ("creep", lambda: H.CreepParams(gain=1.0, time_constants=np.array([0.01, 0.1]), weights=np.array([0.05, 0.1])),
     lambda m: H.simulate_creep(m, U, DT).output),
    ("bouc_wen_compensator", lambda: H.BoucWenCompensator(), lambda m: H.compensate_bouc_wen(m, U).output),
]


@pytest.mark.parametrize("name, make, reference", CASES, ids=[c[0] for c in CASES])
def test_operator_block_matches_open_loop(name, make, reference):
    try:
        model = make()
    except (TypeError, ParameterError) as exc:  # pragma: no cover - constructor drift is a failure
        pytest.fail(f"cannot build {name}: {exc}")
    np.testing.assert_allclose(_engine(model), reference(model), rtol=1e-12, atol=1e-12)


def test_unknown_model_is_rejected():
    with pytest.raises(ParameterError, match="model: expected one of"):
        sim.Hysteresis(object(), "h")
