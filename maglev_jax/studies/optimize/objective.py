r"""The ride objective of the suspension optimisation (MODEL.md section 7; the paper's eq. 30).

``J(s) = mean_k m(s; h_k) + w_gap · mean_k G_k + w_defl · mean_k D_k
+ ρ [(G/G_lim − 1)₊² + (D/D_lim − 1)₊²]``

with ``m`` the metric minimised per run (:data:`OBJECTIVE_METRICS`: the ride index
``f_R = Σ_{n=1}^{N} (RMS[z̈_v] + |l_n| RMS[θ̈_v]) / N²`` of eq. 30 by default, or the
peak or RMS car-end acceleration), over one smooth run (``objective="smooth"``) or
``K`` rough realizations with fixed keys ``fold_in(PRNGKey(seed), k)``
(``objective="rough"``: common random numbers, so ``J`` is a deterministic function
of the suspension). The objective is evaluated at a design vector alone
(:func:`evaluate_design`), in a vmapped batch (:func:`evaluate_designs`) or with its
gradient in forward or reverse mode (:func:`value_and_grad_design`).
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ...model.profiles import realization_keys
from ...model.vehicle import Suspension
from ...outputs.metrics import rms, ride_index
from ...solvers.adaptive import SolverConfig, simulate
from ._choices import check_choice
from .design import SuspensionDesign

__all__ = [
    "OBJECTIVES",
    "OBJECTIVE_METRICS",
    "GRADIENT_MODES",
    "FORWARD_MODE_MAX_VARIABLES",
    "RideObjective",
    "ride_objective",
    "smooth_objective",
    "rough_objective",
    "objective_from_config",
    "evaluate_design",
    "value_and_grad_design",
    "evaluate_designs",
    "design_terms",
]

OBJECTIVES = ("smooth", "rough")
OBJECTIVE_METRICS = ("ride_index", "car_end_peak", "car_end_rms")
"""What the objective minimises per run: the ride index of eq. (30), the peak or the
RMS car-end acceleration (m/s², the worse end of the worse car)."""


def _relu2(x):
    return jnp.square(jnp.maximum(x, 0.0))


class RideObjective(eqx.Module):
    """Ride objective of one car (or train) over the guideway, a pure function of the suspension.

    ``J(s) = mean_k m(s; h_k) + w_gap · mean_k G_k + w_defl · mean_k D_k
    + ρ [(G/G_lim − 1)₊² + (D/D_lim − 1)₊²]``

    with ``m`` the chosen metric (:data:`OBJECTIVE_METRICS`: the ride index ``f_R``
    of eq. 30 by default, or the peak or RMS car-end acceleration),
    ``G_k = max_{t,i} |z_f,i − y_i − s_i|`` the peak air-gap variation and
    ``D_k`` the peak guideway deflection over the probes for realization ``k``
    (one smooth run when ``profiles`` is ``None``). RMS values run over the
    window of ``tail_s`` (the crossing plus that free-vibration tail).

    Fields:
        guideway, car, speed, tail_s: the model (traced; the optimiser never owns it).
        profiles: batched :class:`~maglev_jax.model.irregularity.Irregularity` (leading
            axis ``K``) or ``None`` (smooth guideway).
        air_gap_weight, deflection_weight: weights (m/s² per m), traced.
        air_gap_limit, deflection_limit: limits (m) of the quadratic penalties,
            ``inf`` for none; traced.
        penalty: factor ``ρ`` (m/s²) of the limit penalties.
        probes: deflection probes (static; ``None``: midspans).
        solver: static :class:`~maglev_jax.solvers.adaptive.SolverConfig`.
        metric: static, one of :data:`OBJECTIVE_METRICS`.
    """

    guideway: eqx.Module
    car: eqx.Module
    speed: jax.Array
    tail_s: jax.Array
    profiles: object
    air_gap_weight: jax.Array
    deflection_weight: jax.Array
    air_gap_limit: jax.Array
    deflection_limit: jax.Array
    penalty: jax.Array
    probes: tuple | None = eqx.field(static=True)
    solver: SolverConfig = eqx.field(static=True)
    metric: str = eqx.field(static=True, default="ride_index")

    def _one(self, car, profile):
        r = simulate(self.guideway, car, self.speed, irregularity=profile, tail_s=self.tail_s,
                     probes=None if self.probes is None else jnp.asarray(self.probes), solver=self.solver)
        ends = r.car_end_accel.reshape(r.car_end_accel.shape[0], -1)
        return {
            "ride_index": ride_index(r),
            "car_end_peak": jnp.max(jnp.abs(ends)),
            "car_end_rms": jnp.max(rms(ends, r.t)),
            "air_gap_peak": jnp.max(jnp.abs(r.air_gap)),
            "max_deflection": jnp.max(r.max_deflection()),
            "success": r.success,
        }

    def terms(self, suspension: Suspension) -> dict:
        """Ride index, peak and RMS car-end acceleration, peak air-gap variation, peak
        deflection (means over the realizations), the objective ``J`` and the solver
        success flag."""
        car = eqx.tree_at(lambda c: c.suspension, self.car, suspension)
        if self.profiles is None:
            out = self._one(car, None)
        else:
            runs = jax.vmap(lambda p: self._one(car, p))(self.profiles)
            out = {k: (jnp.all(v) if k == "success" else jnp.mean(v)) for k, v in runs.items()}
        J = (out[self.metric] + self.air_gap_weight * out["air_gap_peak"]
             + self.deflection_weight * out["max_deflection"]
             + self.penalty * (_relu2(out["air_gap_peak"] / self.air_gap_limit - 1.0)
                               + _relu2(out["max_deflection"] / self.deflection_limit - 1.0)))
        return {**out, "objective": J}

    def __call__(self, suspension: Suspension):
        """The objective ``J`` (m/s²); NaN when the solver failed (never a silent value)."""
        t = self.terms(suspension)
        return jnp.where(t["success"], t["objective"], jnp.nan)

    @property
    def n_realizations(self) -> int:
        if self.profiles is None:
            return 1
        return int(jax.tree_util.tree_leaves(self.profiles)[0].shape[0])


def ride_objective(guideway, car, speed, *, profiles=None, tail_s=0.5, probes=None, solver=None,
                   air_gap_weight=0.0, deflection_weight=0.0, air_gap_limit=None, deflection_limit=None,
                   penalty=1.0, metric="ride_index") -> RideObjective:
    """Build the ride objective (see :class:`RideObjective` for the formula).

    Arguments:
        guideway, car: the models (a :class:`~maglev_jax.model.vehicle.MaglevCar`).
        speed: m/s.
        profiles: batched irregularity (``K`` realizations) or ``None`` (smooth).
        tail_s: free-vibration tail (s).
        probes: deflection probes (m); ``None``: midspans.
        solver: :class:`~maglev_jax.solvers.adaptive.SolverConfig`.
        air_gap_weight, deflection_weight: penalty weights (m/s² per m), >= 0.
        air_gap_limit, deflection_limit: limits (m, > 0) above which the
            quadratic penalty ``penalty · (G/G_lim − 1)²`` acts; ``None``: none.
        penalty: factor of the limit penalties (m/s²), >= 0.
        metric: what is minimised per run, one of :data:`OBJECTIVE_METRICS`.

    Returns:
        A :class:`RideObjective`, callable on a :class:`~maglev_jax.model.vehicle.Suspension`.
    """
    check_choice("metric", metric, OBJECTIVE_METRICS)
    for name, v in (("air_gap_weight", air_gap_weight), ("deflection_weight", deflection_weight),
                    ("penalty", penalty)):
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, got {v}")
    for name, v in (("air_gap_limit", air_gap_limit), ("deflection_limit", deflection_limit)):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number of metres or None, got {v}")
    return RideObjective(
        guideway=guideway, car=car, speed=jnp.asarray(speed, float), tail_s=jnp.asarray(tail_s, float),
        profiles=profiles,
        air_gap_weight=jnp.asarray(air_gap_weight, float), deflection_weight=jnp.asarray(deflection_weight, float),
        air_gap_limit=jnp.asarray(np.inf if air_gap_limit is None else air_gap_limit, float),
        deflection_limit=jnp.asarray(np.inf if deflection_limit is None else deflection_limit, float),
        penalty=jnp.asarray(penalty, float),
        probes=None if probes is None else tuple(float(p) for p in np.atleast_1d(probes)),
        solver=SolverConfig() if solver is None else solver, metric=metric,
    )


def _profiles(config, realizations, seed):
    """The ``K`` profiles of realizations ``0..K-1`` of ``seed`` (Monte Carlo's keys)."""
    gen = config.profile_generator()
    keys = realization_keys(seed, realizations)
    return jax.vmap(gen)(keys)


def smooth_objective(config, solver=None, **penalties) -> RideObjective:
    """The smooth-guideway ride objective of a :class:`~maglev_jax.io.config.Config`
    (its guideway, vehicle, speed, tail, probes and solver; ``solver`` overrides
    the config's): ``J`` of :class:`RideObjective` over one run, ``K = 1``.

    Arguments:
        config: a :class:`~maglev_jax.io.config.Config`.
        solver: a :class:`~maglev_jax.solvers.adaptive.SolverConfig` instead of the config's.
        **penalties: the weights, limits and metric of :func:`ride_objective`.

    Returns:
        A :class:`RideObjective` with ``profiles=None``.
    """
    g, v = config.build()
    return ride_objective(g, v, config.speed, tail_s=config.tail_s, probes=config.probes,
                          solver=solver or config.solver(), **penalties)


def rough_objective(config, realizations=4, seed=None, solver=None, **penalties) -> RideObjective:
    """Mean ride objective over ``realizations`` rough profiles of the config's
    ``[roughness]`` PSD, keys ``fold_in(PRNGKey(seed), k)``, ``k < realizations``
    (``seed`` default: ``roughness.seed``). Realization 0 is the profile that
    ``maglev-jax simulate`` uses on a rough guideway.

    ``J(s) = mean_{k<K} m(s; h_k) + penalties`` (see :class:`RideObjective`).

    Arguments:
        config: a :class:`~maglev_jax.io.config.Config` with a rough ``[roughness]`` model.
        realizations: ``K``, an integer >= 1.
        seed: the key seed (``None``: ``roughness.seed``).
        solver: a :class:`~maglev_jax.solvers.adaptive.SolverConfig` instead of the config's.
        **penalties: the weights, limits and metric of :func:`ride_objective`.

    Returns:
        A :class:`RideObjective` over the ``K`` batched profiles.

    Raises:
        ValueError: a bad ``realizations`` or a smooth roughness model.
    """
    if isinstance(realizations, bool) or int(realizations) != realizations or realizations < 1:
        raise ValueError(f"realizations must be an integer >= 1, got {realizations}")
    if config.psd() is None:
        raise ValueError("objective 'rough' needs roughness.model other than 'smooth'")
    seed = int(config.data["roughness"]["seed"] if seed is None else seed)
    g, v = config.build()
    return ride_objective(g, v, config.speed, profiles=_profiles(config, int(realizations), seed),
                          tail_s=config.tail_s, probes=config.probes, solver=solver or config.solver(),
                          **penalties)


def objective_from_config(config, objective="smooth", realizations=4, seed=None, solver=None,
                          **penalties) -> RideObjective:
    """:func:`smooth_objective` or :func:`rough_objective` by name.

    Arguments:
        config: a :class:`~maglev_jax.io.config.Config`.
        objective: ``"smooth"`` or ``"rough"`` (:data:`OBJECTIVES`).
        realizations, seed: the rough objective's ``K`` and key seed (ignored when smooth).
        solver: a :class:`~maglev_jax.solvers.adaptive.SolverConfig` instead of the config's.
        **penalties: the weights, limits and metric of :func:`ride_objective`.

    Returns:
        The :class:`RideObjective`.
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    if objective == "smooth":
        return smooth_objective(config, solver, **penalties)
    return rough_objective(config, realizations, seed, solver, **penalties)


@eqx.filter_jit
def evaluate_design(objective: RideObjective, design: SuspensionDesign, x):
    """``J`` at the design vector ``x`` (the objective's car supplies the fixed
    parameters). Compiled once per problem structure, reused across calls.

    Arguments:
        objective: the :class:`RideObjective`.
        design: the :class:`~maglev_jax.studies.optimize.design.SuspensionDesign`.
        x: design vector ``(N,)``.

    Returns:
        ``J(x)`` (m/s²), NaN where the solver failed.
    """
    return objective(design.suspension(x, objective.car.suspension))


GRADIENT_MODES = ("auto", "forward", "reverse")
FORWARD_MODE_MAX_VARIABLES = 8
"""``gradient_mode="auto"`` differentiates in forward mode up to this many design
variables (one tangent per variable, cheaper to compile and, for the paper's 4
variables, to run), in reverse mode above."""


def _gradient_mode(mode: str, n_variables: int) -> str:
    check_choice("gradient_mode", mode, GRADIENT_MODES)
    if mode == "auto":
        return "forward" if n_variables <= FORWARD_MODE_MAX_VARIABLES else "reverse"
    return mode


def _with_adjoint(objective: RideObjective, mode: str) -> RideObjective:
    """The objective with its solver's adjoint set for ``mode`` differentiation."""
    if objective.solver.adjoint == mode:
        return objective
    return dataclasses.replace(objective, solver=dataclasses.replace(objective.solver, adjoint=mode))


@eqx.filter_jit
def _terms_and_grad(objective: RideObjective, design: SuspensionDesign, x, mode: str = "reverse"):
    """``(terms, ∂J/∂x)``: :meth:`RideObjective.terms` at ``x`` with the
    gradient of its objective ``J``, in ``mode`` (``"forward"``: one tangent per
    variable through ``diffrax.ForwardMode``; ``"reverse"``: recursive
    checkpointing)."""
    objective = _with_adjoint(objective, mode)

    def fun(y):
        t = objective.terms(design.suspension(y, objective.car.suspension))
        return jnp.where(t["success"], t["objective"], jnp.nan), t

    if mode == "reverse":
        (_, terms), g = jax.value_and_grad(fun, has_aux=True)(x)
        return terms, g
    _, g, terms = jax.vmap(lambda v: jax.jvp(fun, (x,), (v,), has_aux=True))(jnp.eye(x.shape[0], dtype=x.dtype))
    return jax.tree_util.tree_map(lambda a: a[0], terms), g


def value_and_grad_design(objective: RideObjective, design: SuspensionDesign, x, mode: str = "reverse"):
    """``(J, ∂J/∂x)`` at the design vector ``x`` through the solver.

    Arguments:
        objective, design: the problem.
        x: design vector ``(N,)``.
        mode: ``"reverse"`` (``jax.grad``, cost independent of ``N``),
            ``"forward"`` (``N`` tangents, ``diffrax.ForwardMode``) or
            ``"auto"`` (forward up to :data:`FORWARD_MODE_MAX_VARIABLES` variables).

    Returns:
        ``J`` (NaN where the solver failed) and its gradient ``(N,)``.
    """
    x = jnp.asarray(x, float)
    terms, g = _terms_and_grad(objective, design, x, _gradient_mode(mode, int(x.shape[0])))
    return jnp.where(terms["success"], terms["objective"], jnp.nan), g


@eqx.filter_jit
def evaluate_designs(objective: RideObjective, design: SuspensionDesign, xs):
    """``J`` at each row of ``xs`` ``(k, N)`` in one vmapped call.

    Arguments:
        objective, design: the problem (as :func:`evaluate_design`).
        xs: design vectors ``(k, N)``.

    Returns:
        ``(k,)`` values ``J(x_i)``, NaN where the solver failed.
    """
    return jax.vmap(lambda y: objective(design.suspension(y, objective.car.suspension)))(xs)


@eqx.filter_jit
def design_terms(objective, design, x):
    """The :meth:`RideObjective.terms` at the design vector ``x``.

    Arguments:
        objective, design: the problem (as :func:`evaluate_design`).
        x: design vector ``(N,)``.

    Returns:
        Dict of scalars: ``ride_index``, ``car_end_peak``, ``car_end_rms``,
        ``air_gap_peak``, ``max_deflection``, ``success`` and ``objective`` (``J``).
    """
    return objective.terms(design.suspension(x, objective.car.suspension))
