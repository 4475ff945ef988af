"""piezokit: model, identify, control and simulate piezoelectric nanopositioners.

Layers (see ``docs/architecture.md``):

- :mod:`piezokit.hysteresis`  hysteresis and creep operators, inverses, compensators
- :mod:`piezokit.dynamics`    linear building blocks (amplifiers, piezo modes, sensors, couplings)
- :mod:`piezokit.ident`       identification from measured data
- :mod:`piezokit.design`      controller synthesis (H-infinity, PID, shaping, reduction)
- :mod:`piezokit.sim`         compiled fixed-step multi-rate closed-loop simulation
- :mod:`piezokit.scan`        scan trajectories, sample surfaces, image reconstruction
- :mod:`piezokit.cases`       the case studies of the seed papers
- :mod:`piezokit.io`          data files (CSV, HDF5, TDMS, Gwyddion)
- :mod:`piezokit.report`      figures and HTML reports
- :mod:`piezokit.cli`         the ``piezokit`` command
"""

__version__ = "0.1.0"
