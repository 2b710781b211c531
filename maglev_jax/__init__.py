"""maglev-jax: a differentiable JAX simulator of a maglev vehicle on a flexible guideway.

Importing the package turns on 64-bit floats (``jax_enable_x64``): validation
runs in float64 by default. Set the environment variable ``MAGLEV_JAX_X64=0``
before the import to leave JAX in its 32-bit default (every array is then
float32; see BENCHMARKS.md for the accuracy this gives). The public API is re-exported here:

>>> import maglev_jax as mj
>>> g = mj.paper_guideway(n_spans=2, n_modes=10)
>>> car = mj.paper_car()
>>> r = mj.simulate(g, car, speed=150.0)
>>> r.max_deflection(), r.daf(), mj.ride_index(r)
"""

import os

import jax

if os.environ.get("MAGLEV_JAX_X64", "1") != "0":
    jax.config.update("jax_enable_x64", True)

from .io.config import DEFAULTS, Config, load_config  # noqa: E402
from .model.coupling import CoupledSystem  # noqa: E402
from .model.levitation import AbstractLevitation, LinearPrimary, NonlinearVehicleError  # noqa: E402
from .model.guideway import (  # noqa: E402
    AbstractGuideway,
    ModalBeam,
    RigidGuideway,
    make_guideway,
    multi_span,
    simple_beam_influence,
    single_span,
    two_span,
    two_span_symmetric_roots,
)
from .outputs import comfort  # noqa: E402
from .model import presets  # noqa: E402
from .model import spectra  # noqa: E402
from .solvers.frequency import body_accel_psd, body_accel_rms, body_accel_transfer  # noqa: E402
from .model.irregularity import (  # noqa: E402
    CosineSum,
    HermiteProfile,
    Irregularity,
    LinearProfile,
    Smooth,
    filter_profile,
    sample_profile,
    spectral_profile,
)
from .studies.optimize import (  # noqa: E402
    CoDesignProblem,
    CoDesignResult,
    EMSDesign,
    OptimizationResult,
    RideObjective,
    SuspensionDesign,
    minimize_box,
    optimization_table_md,
    optimize_suspension,
    pareto_front,
    ride_objective,
    rough_objective,
    sensitivities,
    smooth_objective,
    solve_codesign,
)
from .model.profiles import ProfileGenerator, realization_key, realization_keys  # noqa: E402
from .studies.montecarlo import MonteCarloResult, run_metrics, run_study  # noqa: E402
from .studies.sweep import speed_sweep, speed_sweeps  # noqa: E402
from .model.spectra import FilterPSD, GermanPSD, PowerLaw, make_psd  # noqa: E402
from .outputs.metrics import peak_abs, peaks_g, ride_index, ride_metrics, rms  # noqa: E402
from .model.presets import (  # noqa: E402
    TABLE1_GUIDEWAY,
    TABLE2_VEHICLE,
    TABLE4_BOUNDS,
    TABLE5_INITIAL,
    TABLE5_OPTIMIZED,
    paper_car,
    paper_guideway,
    paper_suspension,
    yang_yau_case,
)
from .solvers.resolution import ResolutionWarning, check_resolution  # noqa: E402
from .outputs.response import Response, grid_max, static_envelope  # noqa: E402
from .solvers.adaptive import SolverConfig, SolverError, ensure_success, simulate, window  # noqa: E402
from .model.vehicle import (  # noqa: E402
    AbstractVehicle, G, MaglevCar, MovingForces, SprungMass, Suspension, VehicleSystem, state_space,
)

from .model.ems import EMSLevitation, equivalent_gains, equivalent_linear  # noqa: E402
from .model.presets import li2015_case  # noqa: E402
from .outputs.levitation import beam_energy_balance, levitation_summary  # noqa: E402
from .solvers.stability import (  # noqa: E402
    Stability,
    fit_growth,
    simulate_standing,
    stability,
    stability_along,
    stability_boundary,
)
from ._version import __version__  # noqa: E402, F401

__all__ = [
    "AbstractGuideway", "AbstractLevitation", "AbstractVehicle", "LinearPrimary", "NonlinearVehicleError",
    "speed_sweep", "speed_sweeps", "ride_metrics", "presets",
    "comfort",
    "Config", "CosineSum", "CoupledSystem", "DEFAULTS", "FilterPSD", "G", "GermanPSD", "HermiteProfile",
    "Irregularity", "LinearProfile", "MaglevCar", "ModalBeam", "MonteCarloResult", "MovingForces", "PowerLaw",
    "ProfileGenerator", "realization_key", "realization_keys",
    "ResolutionWarning", "Response", "RigidGuideway", "Smooth", "SolverConfig", "SolverError",
    "SprungMass",
    "Suspension", "TABLE1_GUIDEWAY", "TABLE2_VEHICLE", "TABLE4_BOUNDS", "TABLE5_INITIAL", "TABLE5_OPTIMIZED",
    "VehicleSystem", "body_accel_psd", "body_accel_rms", "body_accel_transfer", "check_resolution", "ensure_success",
    "filter_profile", "grid_max", "load_config", "make_guideway", "make_psd", "multi_span", "paper_car",
    "paper_guideway", "paper_suspension", "peak_abs", "peaks_g", "ride_index", "rms", "run_metrics",
    "run_study", "sample_profile", "simple_beam_influence", "simulate", "single_span", "spectra",
    "spectral_profile", "state_space", "static_envelope", "two_span", "two_span_symmetric_roots", "window",
    "yang_yau_case",
    "OptimizationResult", "RideObjective", "SuspensionDesign", "minimize_box", "optimization_table_md",
    "optimize_suspension", "pareto_front", "ride_objective", "rough_objective", "sensitivities", "smooth_objective",
    "CoDesignProblem", "CoDesignResult", "EMSDesign", "solve_codesign",
    "EMSLevitation", "equivalent_gains", "equivalent_linear", "li2015_case", "beam_energy_balance",
    "levitation_summary", "Stability", "fit_growth", "simulate_standing", "stability", "stability_along",
    "stability_boundary",
]
