"""One registry of model kinds: every kind round-trips through JSON to the same prediction."""

import json

import numpy as np
import pytest

from piezokit.hysteresis import (BoucWenCompensator, BoucWenParams, LogCreepParams, MPIParams, PIParams,
                                 PreisachParams, RDPIParams, simulate_pi)
from piezokit.hysteresis.registry import OPERATORS, engine_codes, fittable, get, kind_of
from piezokit.hysteresis.serialize import load_model, model_from_dict, save_model
from piezokit.ident.hysteresis import spread_thresholds
from piezokit.sim.blocks import OPERATOR_CODES


class Record:
    """The minimal record the registry's fit adapters read."""

    def __init__(self, t, u, y):
        self.time, self.input, self.output = t, u, y
        self.dt = float(np.mean(np.diff(t)))


def _loop_record(n=600):
    t = np.linspace(0.0, 2.0, n)
    u = 20.0 * np.sin(2 * np.pi * t) * (1.0 - 0.3 * t / 2.0) + 5.0
    pi = PIParams(spread_thresholds(u, 8), np.r_[0.5, np.full(7, 0.05)])
    y = simulate_pi(pi, u).output + 3.0 + 0.01 * np.random.default_rng(1).standard_normal(n)
    return Record(t, u, y)


def _creep_record():
    t = np.arange(400) * 1e-3
    u = np.where(t > 0.05, 10.0, 0.0)
    y = 0.8 * u + 0.2 * u * (1 - np.exp(-np.maximum(t - 0.05, 0) / 0.05)) + 1.5
    return Record(t, u, y)


def _pi():
    return PIParams(np.array([0.0, 2.0, 5.0]), np.array([0.6, 0.1, 0.05]))


# Kinds without a fit are built; a kind missing here fails test_every_kind_has_a_round_trip.
BUILT = {
    "mpi_inverse": lambda: MPIParams(np.array([0.0, 2.0]), np.array([1.0, 0.2]), np.array([-3.0, 0.0, 4.0]),
                                     np.array([0.1, 1.0, 0.3])).inverse(),
    "rdpi": lambda: RDPIParams(np.array([0.0, 2.0, 5.0]), np.array([1e-3, 2e-4, 0.0]), np.array([0.6, 0.1, 0.05])),
    "bouc_wen_compensator": lambda: BoucWenCompensator(BoucWenParams()),
    "log_creep": lambda: LogCreepParams(2.0, 0.05, 0.01),
}
FIT_SIZES = {"pi": 8, "mpi": 5, "preisach": 6, "creep": 4, "rdpi_inverse": 3, "bouc_wen": 0}


def test_every_kind_has_a_round_trip():
    assert set(OPERATORS) == set(BUILT) | set(fittable())
    assert set(fittable()) == set(FIT_SIZES)


def test_engine_codes_are_the_kernels():
    # the kernel branches on these literal codes (sim/_kernel.py _operator): they must not move
    assert OPERATOR_CODES == engine_codes() == {
        "PIParams": 1, "MPIParams": 2, "MPIInverseParams": 3, "RDPIParams": 4,
        "RDPIInverseParams": 5, "PreisachParams": 6, "CreepParams": 7, "BoucWenCompensator": 8}


@pytest.mark.parametrize("kind", sorted(OPERATORS))
def test_round_trip_predicts_the_same(kind, tmp_path):
    entry = get(kind)
    if kind in BUILT:
        model, offset = BUILT[kind](), 0.25
        rec = _loop_record(300)
        x, _ = entry.signals(rec.input, rec.output, rec.time)
        if kind == "log_creep":
            x = x + 0.01
        expected = entry.predict(model, x, rec.dt) + offset
        skip = 0
    else:
        rec = _creep_record() if kind == "creep" else _loop_record()
        skip = 0 if kind == "creep" else 40
        res = entry.fit(rec, entry.default_sizes(FIT_SIZES[kind]), skip)
        model, offset = res.model, res.offset
        x, _ = entry.signals(rec.input, rec.output, rec.time)
        expected = res.predicted
    assert kind_of(model) == kind and model.to_dict()["kind"] == kind
    path = save_model(tmp_path / f"{kind}.json", model, offset)
    loaded, off2 = load_model(path)
    assert type(loaded) is type(model)
    got = entry.predict(loaded, x, rec.dt)[skip:] + off2
    scale = max(1.0, float(np.ptp(expected)))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * scale)
    # and the dict form alone (no file) round-trips too
    again, off3 = model_from_dict(json.loads(path.read_text()))
    np.testing.assert_allclose(entry.predict(again, x, rec.dt)[skip:] + off3, expected, rtol=0, atol=1e-12 * scale)


def test_preisach_offset_survives_saving(tmp_path):
    # the model's own y_0 was overwritten by the fit's 0 offset when saved
    model = PreisachParams(np.array([1.0, 2.0]), np.array([-1.0, 0.0]), np.array([0.5, 0.2]), offset=7.0)
    u = np.sin(np.linspace(0, 12, 200)) * 3
    loaded, off = load_model(save_model(tmp_path / "p.json", model, 0.5))
    want = get("preisach").predict(model, u, 1.0) + 0.5
    np.testing.assert_allclose(get("preisach").predict(loaded, u, 1.0) + off, want, atol=1e-12)


def test_unknown_kind_is_named():
    from piezokit.errors import ParameterError

    with pytest.raises(ParameterError, match="unknown kind 'nope'"):
        model_from_dict({"kind": "nope"})
    with pytest.raises(ParameterError, match="not a registered model kind"):
        kind_of(object())


def test_model_files_that_are_not_models_are_one_line_errors(tmp_path):
    from piezokit.errors import ParameterError

    cases = {"bin.json": bytes(range(256)) * 2, "list.json": b"[1, 2]",
             "fields.json": b'{"kind": "pi", "thresholds": [0, 1], "weight": [1, 0.1]}',
             "offset.json": b'{"kind": "pi", "thresholds": [0, 1], "weights": [1, 0.1], "offset": "x"}'}
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(ParameterError) as exc:
            load_model(tmp_path / name)
        assert "\n" not in str(exc.value), name
    with pytest.raises(ParameterError, match="is a folder"):
        load_model(tmp_path)
    (tmp_path / "bom.json").write_bytes(b"\xef\xbb\xbf" + json.dumps(_pi().to_dict()).encode())
    model, off = load_model(tmp_path / "bom.json")           # a UTF-8 BOM is accepted
    np.testing.assert_array_equal(model.weights, _pi().weights)
