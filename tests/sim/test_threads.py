"""The kernel releases the GIL: independent runs in threads give the results of serial runs."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from piezokit.cases import single_axis

# every test here runs on the generic and on the specialised kernel (tests/sim/conftest.py)
pytestmark = pytest.mark.usefixtures("engine_kernel")


def test_threads_run_independent_simulations():
    model = single_axis.build(single_axis.Scenario()).build()
    serial = [model.simulate(2e-3, inputs={"ref": a})["z_p"] for a in (0.1, 0.2)]
    with ThreadPoolExecutor(2) as ex:
        threaded = list(ex.map(lambda a: model.simulate(2e-3, inputs={"ref": a})["z_p"], (0.1, 0.2)))
    for s, t in zip(serial, threaded):
        np.testing.assert_array_equal(s, t)
    assert not np.array_equal(serial[0], serial[1])
