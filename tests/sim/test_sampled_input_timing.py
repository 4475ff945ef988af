"""A sampled LTI block reads its input at its own sample instant, with or without feedthrough.

Found by the STM sampled-controller study (docs/cases/stm.md, "Sampled controllers"): a
discrete block with D = 0 fed by a continuous linear group reads the group's output of the
previous plant step (3, 7, 11 … instead of 4, 8, 12 …); with any D ≠ 0, or fed by a source
directly, it reads the current one. Marked as a known failure (strict: it fails once fixed, so
the mark is then removed).
"""

import control
import numpy as np
import pytest

from piezokit import sim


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


@pytest.mark.xfail(strict=True, reason="sampled LTI without feedthrough reads a linear group's "
                   "output one plant step late (known, reported by the STM study)")
def test_sampled_block_without_feedthrough_reads_the_current_input_of_a_group():
    np.testing.assert_allclose(_sampled_unit_delay(0.0, True), np.repeat([0.0, 0.0, 4.0, 8.0, 12.0], 4))
