"""piezokit.design: verified H∞ synthesis, weights, generalized plants, robustness, reduction,
discretization, PID and input shaping; fixed-structure H∞ tuning (``structured``) and damping
controllers (IRC, PPF; ``damping``).

The main entry point is :func:`hinf_synthesis`; seed problems are built by
:mod:`piezokit.design.plants` (``stm_siso_problem``, ``stm_mimo_problem``,
``cantilever_problem``, ``stick_slip_problem``).
"""

from piezokit.design._ss import hinf_norm
from piezokit.design.damping import (Candidate, DampingDesign, LoopAnalysis, LoopSpec,
                                     add_tracking_controller, analyze_tracking, irc_damping_loop,
                                     irc_design, pi_design, ppf_design, tracking_problem)
from piezokit.design.discretize import check_discrete_loop, discretize, discretize_design
from piezokit.design.hinf import (BisectionStep, HinfDesign, Regularization, RegularizationWarning,
                                  TimeLimitWarning, check_assumptions, hinf_synthesis)
from piezokit.design.hinf_lmi import LmiOptions, LmiReport
from piezokit.design.hinf_limit import RhoSweep, SweepPoint, hinf_rho_sweep
from piezokit.design.hinf_refine import RefineOptions, RefineResult, refine_controller
from piezokit.design.mu import (BlockStructure, DKResult, MuAnalysis, RobustPerformanceMargin,
                               RobustStabilityMargin, UncertainProblem, UncertaintyBlock, dk_iteration,
                               mu_analysis, robust_performance_margin, robust_stability_margin)
from piezokit.design.pid import PID, LoopResult, simulate_loop
from piezokit.design.plants import (HinfProblem, cantilever_problem, interconnect_plant,
                                    mixed_sensitivity, stick_slip_problem, stm_mimo_problem,
                                    stm_siso_problem)
from piezokit.design.reduction import ReducedDesign, ReductionResult, balanced_reduction, reduce_design
from piezokit.design.robust import (Margins, RobustStability, StepMetrics, loop_margins,
                                    multiplicative_uncertainty_weight, robust_stability,
                                    step_metrics, uncertainty_coverage)
from piezokit.design.structured import (IRC, PPF, ParameterizedSS, PIDFilter, PINotch, StartResult,
                                        Structure, StructuredDesign, closed_loop_norm, hinf_structured,
                                        irc_controller, ppf_controller)
from piezokit.design.shaping import (Shaper, binomial_shaper, residual_vibration, sensitivity_curve,
                                     zv_shaper, zvd_shaper)
from piezokit.design.weights import error_weight, makeweight, output_weight

__all__ = [
    "BlockStructure", "DKResult", "MuAnalysis", "RobustPerformanceMargin", "RobustStabilityMargin",
    "UncertainProblem", "UncertaintyBlock", "dk_iteration", "mu_analysis", "robust_performance_margin",
    "robust_stability_margin",
    "IRC", "PPF", "PIDFilter", "PINotch", "ParameterizedSS", "StartResult", "Structure",
    "StructuredDesign", "closed_loop_norm", "hinf_structured", "irc_controller", "ppf_controller",
    "Candidate", "DampingDesign", "LoopAnalysis", "LoopSpec", "add_tracking_controller",
    "analyze_tracking", "irc_damping_loop", "irc_design", "pi_design", "ppf_design",
    "tracking_problem",
    "RefineOptions", "RefineResult", "refine_controller", "RhoSweep", "SweepPoint", "hinf_rho_sweep",
    "BisectionStep", "HinfDesign", "HinfProblem", "LmiOptions", "LmiReport", "LoopResult", "Margins", "PID", "ReducedDesign",
    "ReductionResult", "Regularization", "RegularizationWarning", "RobustStability", "Shaper",
    "StepMetrics", "TimeLimitWarning", "balanced_reduction", "binomial_shaper", "cantilever_problem",
    "check_assumptions", "check_discrete_loop", "discretize", "discretize_design", "error_weight",
    "hinf_norm", "hinf_synthesis", "interconnect_plant", "loop_margins", "makeweight",
    "mixed_sensitivity", "multiplicative_uncertainty_weight", "output_weight", "reduce_design",
    "residual_vibration", "robust_stability", "sensitivity_curve", "simulate_loop", "step_metrics",
    "stick_slip_problem", "stm_mimo_problem", "stm_siso_problem", "uncertainty_coverage",
    "zv_shaper", "zvd_shaper",
]
