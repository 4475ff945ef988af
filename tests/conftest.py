"""Shared test configuration.

Hypothesis runs derandomized (same examples every run) and without deadlines, since the first
call of a numba kernel includes its compilation.
"""

from hypothesis import HealthCheck, settings

settings.register_profile(
    "piezokit",
    deadline=None,
    derandomize=True,
    max_examples=60,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("piezokit")

# Kernels specialised per diagram (piezokit.sim.kinds._specialize) are generated into a cache
# directory; the suite keeps its own inside the repository's .pytest_cache (ignored by git)
# instead of the user's ~/.cache, unless PIEZOKIT_KERNEL_CACHE is set. Subprocesses inherit it.
import os as _os
from pathlib import Path as _Path

_os.environ.setdefault("PIEZOKIT_KERNEL_CACHE",
                       str(_Path(__file__).resolve().parent.parent / ".pytest_cache" / "piezokit-kernels"))
