"""piezokit.design.mu: structured singular value analysis and D-K iteration.

* :mod:`~piezokit.design.mu.structure` — block structures (full, repeated scalar complex);
* :mod:`~piezokit.design.mu.bounds` — μ bounds of one matrix (Osborne / LMI D-scalings, power
  iteration);
* :mod:`~piezokit.design.mu.analysis` — μ over frequency, robust-stability and
  robust-performance margins;
* :mod:`~piezokit.design.mu.problems` — generalized plants with uncertainty channels (seed 001
  and 002 models), D-scaled plants;
* :mod:`~piezokit.design.mu.dk` — D-K iteration (μ synthesis);
* :mod:`~piezokit.design.mu.sampling` — Monte Carlo of sampled uncertain plants.
"""

from piezokit.design.mu.analysis import (MuAnalysis, RobustPerformanceMargin, RobustStabilityMargin,
                                         closed_loop, mu_analysis, robust_performance_margin,
                                         robust_stability_margin)
from piezokit.design.mu.dk import DKResult, DKStep, ScalingFit, dk_iteration, fit_scaling
from piezokit.design.mu.bounds import MuPoint, lower_bound, mu_bounds, upper_bound
from piezokit.design.mu.problems import (UncertainProblem, cantilever_uncertain_problem,
                                         input_multiplicative_problem, scaled_plant,
                                         stick_slip_uncertain_problem)
from piezokit.design.mu.sampling import (MonteCarloStability, ball_perturbations, gain_delay_plants,
                                         pade_cascade, perturbation_stability, plant_samples_stability,
                                         worst_case_perturbation)
from piezokit.design.mu.structure import BlockStructure, UncertaintyBlock

__all__ = [
    "BlockStructure", "DKResult", "DKStep", "ScalingFit", "dk_iteration", "fit_scaling", "MuAnalysis", "MuPoint", "RobustPerformanceMargin", "RobustStabilityMargin",
    "UncertainProblem", "UncertaintyBlock", "cantilever_uncertain_problem", "closed_loop",
    "input_multiplicative_problem", "lower_bound", "mu_analysis", "mu_bounds",
    "robust_performance_margin", "robust_stability_margin", "scaled_plant",
    "stick_slip_uncertain_problem", "upper_bound", "MonteCarloStability", "ball_perturbations",
    "gain_delay_plants", "pade_cascade", "perturbation_stability", "plant_samples_stability",
    "worst_case_perturbation",
]
