"""Monte Carlo robustness sweeps: many sampled plants against one or several controllers.

``piezokit sweep FILE`` (see ``docs/sweep.md``): :mod:`~piezokit.sweep.spec` reads the sweep
file and draws the samples, :mod:`~piezokit.sweep.targets` applies them to the case,
:mod:`~piezokit.sweep.run` runs them through joblib (loky or Dask) into the Parquet store of
:mod:`~piezokit.sweep.store`, and :mod:`~piezokit.sweep.report` writes the HTML report.
"""

from piezokit.sweep.run import SweepOutcome, SweepPlan, prepare, run_sweep
from piezokit.sweep.spec import Limit, Parameter, SweepSpec, from_dict, load, sample_values

__all__ = ["Limit", "Parameter", "SweepOutcome", "SweepPlan", "SweepSpec", "from_dict", "load",
           "prepare", "run_sweep", "sample_values"]
