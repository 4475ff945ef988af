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
