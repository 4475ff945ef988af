"""Case studies: complete systems of the seed papers, built from the other layers.

Each case module that can be run as a scenario defines ``Scenario`` (frozen dataclass read from
TOML by :func:`piezokit.scenarios.load`) and ``run(scenario, out_dir) -> RunSummary``.
"""

from piezokit.cases.runfolder import RunSummary, write_run_folder

__all__ = ["RunSummary", "write_run_folder"]
