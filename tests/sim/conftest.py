"""Engine tests that run on both kernels: a module opts in with
``pytestmark = pytest.mark.usefixtures("engine_kernel")``, and each of its tests then runs with
every diagram built for the generic kernel and again for the kernel specialised to the diagram
(``Diagram.build(kernel=...)``; see tests/sim/test_specialize.py for their identity)."""

import functools

import pytest

from piezokit import sim


@pytest.fixture(params=["generic", "specialized"])
def engine_kernel(request, monkeypatch):
    build = sim.Diagram.build

    @functools.wraps(build)
    def with_kernel(self, *, kernel=request.param):
        return build(self, kernel=kernel)

    monkeypatch.setattr(sim.Diagram, "build", with_kernel)
    return request.param
