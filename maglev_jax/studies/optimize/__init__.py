r"""Suspension optimisation (MODEL.md section 7; the paper's sections 4 and 5.4).

Problem: minimise the ride index of eq. (30),

    ``f_R = Σ_{n=1}^{N} (RMS[z̈_v] + |l_n| RMS[θ̈_v]) / N²``,

of the paper's car at 150 m/s over the two-span guideway, over the suspension
parameters ``(k_p, c_p, k_s, c_s)`` of the levitation frames, inside the box of
Table 4, from Table 5's initial values. Variants:

* ``objective="smooth"``: one run on the smooth guideway;
* ``objective="rough"``: the mean of ``f_R`` over ``K`` rough realizations with
  fixed keys ``fold_in(PRNGKey(seed), k)`` (common random numbers: the same
  profiles at every design, so the objective is a deterministic function);
* ``metric``: what is minimised per run: ``"ride_index"`` (eq. 30, default),
  ``"car_end_peak"`` (the peak car-end acceleration the paper's section 5.4 names,
  ``max |z̈_v ± (L_v/2) θ̈_v|``) or ``"car_end_rms"`` (its RMS, the worse end);
* ``tail_s``: the window the RMS values run over: the crossing plus the
  configuration's free-vibration tail (default 0.5 s), or the crossing alone
  with ``tail_s=0``;
* optional penalties: ``+ w_gap · max|air gap| + w_defl · max deflection`` and
  exterior quadratic penalties above chosen limits;
* ``design="paper"``: four variables shared by every frame; ``"per-frame"``:
  each frame its own four (16 variables per car, 48 for a train of 3);
* ``engine``: ``"fast"`` (:mod:`maglev_jax.solvers.fast`: the step maps of a design
  built once per evaluation on a static step plan, the ``K`` profiles run through
  them as one batch; the default for a linear vehicle) or ``"diffrax"`` (the
  adaptive solver per profile; the default for a nonlinear levitation law, which
  the fast engine refuses).

Two optimisers share the objective and never own the model:

* :func:`minimize_box` — projected quasi-Newton: optax's L-BFGS direction
  (``optax.scale_by_lbfgs``) on the free variables, projection onto the box
  (``optax.projections.projection_box``), backtracking Armijo search along the
  projection arc; variables normalised to ``[0, 1]`` and the objective to its
  initial value; stops on the projected-gradient norm or the relative change.
* the MATLAB-style generalized pattern search of
  :mod:`maglev_jax.studies.optimize.pattern` (opportunistic, or complete poll with all
  ``2N`` points in one compiled call).

:func:`optimize_suspension` runs either from a :class:`~maglev_jax.io.config.Config`
and returns an :class:`OptimizationResult`. :func:`pareto_front` sweeps weighted
sums of the ride index and a second measure with a vmapped projected Adam, and
:func:`sensitivities` tabulates ``∂f_R/∂p``, ``∂DAF/∂p`` and the elasticities
``(p/f) ∂f/∂p`` for every physical parameter.

Modules, one concept each:

* :mod:`~maglev_jax.studies.optimize.design`: the design variables and their box;
* :mod:`~maglev_jax.studies.optimize.ems_design`: the levitation co-design's variables
  (controller gains with the secondary suspension) and their box;
* :mod:`~maglev_jax.studies.optimize.constraints`: the co-design's smooth constraints
  (growth rate along the guideway, air gap, coil current), upper bounds of the true ones;
* :mod:`~maglev_jax.studies.optimize.codesign`: the co-design problem on the fixed-step
  engine (:class:`CoDesignProblem`);
* :mod:`~maglev_jax.studies.optimize.codesign_search`: :func:`solve_codesign`, the
  augmented Lagrangian with exact gradients and the pattern search on an exact penalty;
* :mod:`~maglev_jax.studies.optimize.codesign_study`: the front of comfort against the
  stability margin and the sensitivities of a co-design optimum;
* :mod:`~maglev_jax.studies.optimize.engine`: the engines of the objective, the fast
  engine's step plan and profiles;
* :mod:`~maglev_jax.studies.optimize.objective`: the ride objective, its batched
  and differentiated evaluation (forward or reverse mode);
* :mod:`~maglev_jax.studies.optimize.box`: the projected L-BFGS over the unit box;
* :mod:`~maglev_jax.studies.optimize.pattern`: the generalized pattern search;
* :mod:`~maglev_jax.studies.optimize.result`: :class:`OptimizationResult`;
* :mod:`~maglev_jax.studies.optimize.driver`: :func:`optimize_suspension`;
* :mod:`~maglev_jax.studies.optimize.report`: the Table 5 comparison, re-simulation
  and response reductions;
* :mod:`~maglev_jax.studies.optimize.pareto`: :func:`pareto_front`;
* :mod:`~maglev_jax.studies.optimize.sensitivity`: :func:`sensitivities`.
"""

from .box import minimize_box
from .codesign import CODESIGN_METRICS, CoDesignProblem
from .codesign_search import CODESIGN_METHODS, CoDesignResult, codesign_config, codesign_histories, solve_codesign
from .codesign_study import codesign_front, codesign_scan, codesign_sensitivities
from .design import DESIGNS, SUSPENSION_PARAMETERS, SuspensionDesign
from .ems_design import EMS_PARAMETERS, EMSDesign
from .driver import METHODS, optimize_suspension
from .engine import ENGINES, FastEngine, build_fast_engine, fast_profiles
from .objective import (
    FORWARD_MODE_MAX_VARIABLES,
    GRADIENT_MODES,
    OBJECTIVE_METRICS,
    OBJECTIVES,
    RideObjective,
    design_terms,
    evaluate_design,
    evaluate_designs,
    objective_from_config,
    ride_objective,
    rough_objective,
    smooth_objective,
    value_and_grad_design,
)
from .pareto import pareto_front
from .pattern import PatternSearchResult, pattern_search
from .report import optimization_table_md, resimulate, response_reductions
from .result import OptimizationResult
from .sensitivity import sensitivities, sensitivity_table_md

__all__ = [
    "SUSPENSION_PARAMETERS",
    "SuspensionDesign",
    "RideObjective",
    "ride_objective",
    "smooth_objective",
    "rough_objective",
    "objective_from_config",
    "evaluate_design",
    "value_and_grad_design",
    "GRADIENT_MODES",
    "evaluate_designs",
    "design_terms",
    "minimize_box",
    "OptimizationResult",
    "OBJECTIVE_METRICS",
    "optimize_suspension",
    "pareto_front",
    "sensitivities",
    "sensitivity_table_md",
    "optimization_table_md",
    "response_reductions",
    "resimulate",
    "PatternSearchResult",
    "pattern_search",
    "METHODS",
    "OBJECTIVES",
    "DESIGNS",
    "FORWARD_MODE_MAX_VARIABLES",
    "ENGINES",
    "FastEngine",
    "build_fast_engine",
    "fast_profiles",
    "EMS_PARAMETERS",
    "EMSDesign",
    "CODESIGN_METRICS",
    "CODESIGN_METHODS",
    "CoDesignProblem",
    "CoDesignResult",
    "solve_codesign",
    "codesign_config",
    "codesign_histories",
    "codesign_front",
    "codesign_scan",
    "codesign_sensitivities",
]
