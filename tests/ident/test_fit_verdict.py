"""A fit's ``converged`` is the solver's own status on a finite result, never assumed."""

import numpy as np
import pytest

from piezokit.errors import IdentificationError
from piezokit.hysteresis import PIParams, simulate_pi
from piezokit.ident.hyst_common import make_result
from piezokit.ident.hysteresis import fit_pi, spread_thresholds


def _record():
    t = np.linspace(0, 2, 2001)
    u = 40 * np.sin(2 * np.pi * t)
    y = simulate_pi(PIParams(spread_thresholds(u, 8), np.r_[0.45, np.full(7, 0.04)]), u).output
    return u, y


def test_pi_fit_reports_the_solver_status():
    u, y = _record()
    res = fit_pi(u, y, n=8)
    assert res.info["status"] > 0 and res.info["converged"] is True
    assert res.to_dict()["converged"] is True and res.rms_pct < 1e-3


@pytest.mark.parametrize("status,converged", [(1, True), (3, True), (0, False), (-1, False)])
def test_converged_follows_the_status(status, converged):
    u, y = _record()
    res = make_result("pi", PIParams(spread_thresholds(u, 2), np.r_[0.4, 0.1]), 0.0, u, y, y.copy(),
                      0.0, {"status": status})
    assert res.info["converged"] is converged and res.to_dict()["converged"] is converged


def test_no_status_no_verdict():
    u, y = _record()
    res = make_result("pi", PIParams(spread_thresholds(u, 2), np.r_[0.4, 0.1]), 0.0, u, y, y.copy(), 0.0)
    assert res.to_dict()["converged"] is None


@pytest.mark.parametrize("bad", ["yp", "offset"])
def test_non_finite_result_is_an_error(bad):
    u, y = _record()
    yp = y.copy()
    off = 0.0
    if bad == "yp":
        yp[5] = np.nan
    else:
        off = np.inf
    with pytest.raises(IdentificationError, match="non-finite"):
        make_result("pi", PIParams(spread_thresholds(u, 2), np.r_[0.4, 0.1]), off, u, y, yp, 0.0,
                    {"status": 1})
