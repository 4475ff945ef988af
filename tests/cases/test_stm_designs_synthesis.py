"""``cases.stm.designs.designs(synthesis=...)``: the LMI (no penalty) variant's switch."""

import pytest

from piezokit.cases.stm import designs as D
from piezokit.design.plants import stm_siso_problem
from piezokit.errors import ParameterError


def test_unknown_synthesis_is_a_parameter_error():
    with pytest.raises(ParameterError, match="synthesis"):
        D.designs("eq5", "Hz", synthesis="simplex")


@pytest.mark.slow
def test_lmi_synthesis_uses_no_penalty():
    d = D._synth(stm_siso_problem("x"), "lmi")
    assert d.method == "lmi" and d.regularization is None and d.stable
    assert d.lmi is not None and d.lmi.path  # the continuation ran
