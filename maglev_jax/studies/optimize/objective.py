r"""The ride objective of the suspension optimisation (MODEL.md section 7; the paper's eq. 30).

``J(s) = mean_k m(s; h_k) + w_gap · mean_k G_k + w_defl · mean_k D_k
+ ρ [(G/G_lim − 1)₊² + (D/D_lim − 1)₊²]``

with ``m`` the metric minimised per run (:data:`OBJECTIVE_METRICS`: the ride index
``f_R = Σ_{n=1}^{N} (RMS[z̈_v] + |l_n| RMS[θ̈_v]) / N²`` of eq. 30 by default, or the
peak or RMS car-end acceleration), over one smooth run (``objective="smooth"``) or
``K`` rough realizations with fixed keys ``fold_in(PRNGKey(seed), k)``
(``objective="rough"``: common random numbers, so ``J`` is a deterministic function
of the suspension). The objective is evaluated at a design vector alone
(:func:`evaluate_design`), over a batch of designs (:func:`evaluate_designs`) or with
its gradient in forward or reverse mode (:func:`value_and_grad_design`), by either
engine of :mod:`~maglev_jax.studies.optimize.engine` (``engine=None``: the fast
step-map engine for a linear vehicle, the adaptive solver for a nonlinear
levitation law).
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
from ...solvers.fast import default_dx
from ._choices import check_choice
from .design import SuspensionDesign
from .engine import FastEngine, build_fast_engine, fast_profiles, fast_runs, objective_engine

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


_PENALISED = ("air_gap_peak", "max_deflection")
"""The terms a penalty can act on."""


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

    ``engine="fast"``: every evaluation builds the step maps of the suspension once
    and runs the ``K`` profiles through them as one batch, on the static step plan
    of ``fast`` (its window is fixed: :meth:`with_tail` gives the objective over
    another one); ``engine="diffrax"``: one adaptive solve per profile.

    :meth:`terms` computes every term; :meth:`value` (and calling the objective)
    only those ``J`` depends on (the metric and ``penalty_terms``), so that a
    search and its gradient skip the others.

    Fields:
        guideway, car, speed, tail_s: the model (traced; the optimiser never owns it).
        profiles: batched :class:`~maglev_jax.model.irregularity.Irregularity` (leading
            axis ``K``) or ``None`` (smooth guideway).
        air_gap_weight, deflection_weight: weights (m/s² per m), traced.
        air_gap_limit, deflection_limit: limits (m) of the quadratic penalties,
            ``inf`` for none; traced.
        penalty: factor ``ρ`` (m/s²) of the limit penalties.
        probes: deflection probes (static; ``None``: midspans).
        solver: static :class:`~maglev_jax.solvers.adaptive.SolverConfig` (the
            adaptive engine's, and the one a re-simulation uses).
        metric: static, one of :data:`OBJECTIVE_METRICS`.
        engine: static, ``"fast"`` or ``"diffrax"``
            (:data:`~maglev_jax.studies.optimize.engine.ENGINES`).
        fast: static :class:`~maglev_jax.studies.optimize.engine.FastEngine` (the
            step plan) with the fast engine, else ``None``.
        penalty_terms: static, the terms besides the metric that ``J`` depends on
            (``"air_gap_peak"`` for a non-zero weight or a finite limit of the
            air gap, ``"max_deflection"`` likewise); a weight or limit changed
            afterwards to act on another term is an error.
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
    engine: str = eqx.field(static=True, default="diffrax")
    fast: FastEngine | None = eqx.field(static=True, default=None)
    penalty_terms: tuple[str, ...] = eqx.field(static=True, default=_PENALISED)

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

    def _runs(self, car) -> dict:
        """The per-run terms of ``car``: ``(K,)`` arrays, scalars when smooth."""
        if self.engine == "fast":
            return fast_runs(self.guideway, car, self.speed, self.fast, self.profiles, self.probes)
        if self.profiles is None:
            return self._one(car, None)
        return jax.vmap(lambda p: self._one(car, p))(self.profiles)

    def terms(self, suspension: Suspension) -> dict:
        """Ride index, peak and RMS car-end acceleration, peak air-gap variation, peak
        deflection (means over the realizations), the objective ``J`` and the solver
        success flag.

        Arguments:
            suspension: the :class:`~maglev_jax.model.vehicle.Suspension` (may be traced).

        Returns:
            Dict of scalars: ``ride_index``, ``car_end_peak``, ``car_end_rms``,
            ``air_gap_peak``, ``max_deflection``, ``success`` and ``objective``.
        """
        car = eqx.tree_at(lambda c: c.suspension, self.car, suspension)
        out = self._runs(car)
        if self.profiles is not None:
            out = {k: (jnp.all(v) if k == "success" else jnp.mean(v)) for k, v in out.items()}
        return {**out, "objective": self._guard(self._objective(out, _PENALISED))}

    def value(self, suspension: Suspension):
        """The objective ``J`` from the terms it depends on alone, and whether the
        runs succeeded.

        Arguments:
            suspension: the :class:`~maglev_jax.model.vehicle.Suspension` (may be traced).

        Returns:
            ``(J, success)``: ``J`` (m/s², NaN where a run failed) and the flag.
        """
        car = eqx.tree_at(lambda c: c.suspension, self.car, suspension)
        runs = self._runs(car)
        names = (self.metric,) + self.penalty_terms
        if self.engine == "fast":  # fixed steps: a run fails only by leaving the finite numbers
            ok = jnp.all(jnp.stack([jnp.all(jnp.isfinite(runs[k])) for k in names]))
        else:
            ok = jnp.all(runs["success"])
        out = {k: runs[k] if self.profiles is None else jnp.mean(runs[k]) for k in names}
        J = self._guard(self._objective(out, self.penalty_terms))
        return jnp.where(ok, J, jnp.nan), ok

    def __call__(self, suspension: Suspension):
        """The objective ``J`` (m/s²); NaN when the solver failed (never a silent value)."""
        return self.value(suspension)[0]

    def _objective(self, out: dict, names) -> jax.Array:
        """``J`` from the (mean) terms ``out``, with the penalties on ``names`` alone."""
        weights = {"air_gap_peak": (self.air_gap_weight, self.air_gap_limit),
                   "max_deflection": (self.deflection_weight, self.deflection_limit)}
        J = out[self.metric]
        for k in names:
            w, limit = weights[k]
            J = J + w * out[k] + self.penalty * _relu2(out[k] / limit - 1.0)
        return J

    def _guard(self, J):
        """``J``, raising at run time where the traced fields no longer match the
        static set-up: the fast engine's window, or a penalty outside ``penalty_terms``."""
        bad = []
        if self.engine == "fast":  # the static plan fixes the window
            bad.append(self.tail_s != self.fast.tail_s)
        for k, (w, limit) in (("air_gap_peak", (self.air_gap_weight, self.air_gap_limit)),
                              ("max_deflection", (self.deflection_weight, self.deflection_limit))):
            if k not in self.penalty_terms:
                bad.append((w != 0) | jnp.isfinite(limit))
        if not bad:
            return J
        return eqx.error_if(J, jnp.any(jnp.stack(bad)),
                            "RideObjective.tail_s or a penalty weight or limit differs from what the objective was "
                            "built for; build it again (ride_objective, RideObjective.with_tail)")

    @property
    def n_realizations(self) -> int:
        """Runs per evaluation, ``K`` (1 when smooth)."""
        if self.profiles is None:
            return 1
        return int(jax.tree_util.tree_leaves(self.profiles)[0].shape[0])

    def engine_info(self) -> dict | None:
        """The fast engine's step plan in words and numbers
        (:meth:`~maglev_jax.studies.optimize.engine.FastEngine.info`), ``None`` with
        the adaptive engine."""
        return None if self.fast is None else self.fast.info(self.speed)

    def with_tail(self, tail_s) -> RideObjective:
        """The objective over another window: the crossing plus ``tail_s`` of free
        vibration, with the same profiles (and, with the fast engine, the same step).

        Arguments:
            tail_s: the tail (s), >= 0; for a rough objective no longer than its own
                (its profiles cover that window).

        Returns:
            A :class:`RideObjective`.

        Raises:
            ValueError: a negative tail, or a longer one for a rough objective.
        """
        tail, own = float(tail_s), float(self.tail_s)
        if not (np.isfinite(tail) and tail >= 0):
            raise ValueError(f"tail_s must be a finite number of seconds >= 0, got {tail_s}")
        if self.profiles is not None and tail > own:
            raise ValueError(f"tail_s = {tail:g} s is longer than the rough objective's {own:g} s, which its "
                             "profiles cover; build a new rough objective for a longer window")
        fast = self.fast
        if self.engine == "fast":
            fast = build_fast_engine(self.guideway, self.car, self.speed, tail, dx=fast.dx, method=fast.method,
                                     profile_kind=fast.profile_kind, period=fast.period)
        return dataclasses.replace(self, tail_s=jnp.asarray(tail, float), fast=fast)


def _fast_engine_of(guideway, car, speed, tail_s, profiles, dx, method) -> FastEngine:
    """The fast engine's step plan of :func:`ride_objective`: at ``dx``, or by
    default :func:`~maglev_jax.solvers.fast.default_dx` (no longer than the
    profiles' sample spacing)."""
    one = None if profiles is None else jax.tree_util.tree_map(lambda a: a[0], profiles)
    if dx is None and one is not None:
        if getattr(one, "dx", None) is None:
            raise ValueError("ride_objective: pass dx (m), a step resolving the profiles' shortest wavelength "
                             "(lambda_min/10), for the fast engine with these profiles; rough_objective chooses it")
        dx = default_dx(guideway, float(speed), one, method=method)
    return build_fast_engine(guideway, car, speed, tail_s, dx=dx, method=method)


def ride_objective(guideway, car, speed, *, profiles=None, tail_s=0.5, probes=None, solver=None,
                   air_gap_weight=0.0, deflection_weight=0.0, air_gap_limit=None, deflection_limit=None,
                   penalty=1.0, metric="ride_index", engine=None, dx=None, method="gl6",
                   fast: FastEngine | None = None) -> RideObjective:
    """Build the ride objective (see :class:`RideObjective` for the formula).

    Arguments:
        guideway, car: the models (a :class:`~maglev_jax.model.vehicle.MaglevCar`).
        speed: m/s.
        profiles: batched irregularity (``K`` realizations) or ``None`` (smooth).
        tail_s: free-vibration tail (s).
        probes: deflection probes (m); ``None``: midspans.
        solver: :class:`~maglev_jax.solvers.adaptive.SolverConfig` (the adaptive
            engine's; kept for re-simulation with the fast engine).
        air_gap_weight, deflection_weight: penalty weights (m/s² per m), >= 0.
        air_gap_limit, deflection_limit: limits (m, > 0) above which the
            quadratic penalty ``penalty · (G/G_lim − 1)²`` acts; ``None``: none.
        penalty: factor of the limit penalties (m/s²), >= 0.
        metric: what is minimised per run, one of :data:`OBJECTIVE_METRICS`.
        engine: ``"fast"``, ``"diffrax"`` or ``None`` (fast for a linear
            vehicle, diffrax for a nonlinear levitation law).
        dx: the fast engine's largest step in position (m); default
            :func:`~maglev_jax.solvers.fast.default_dx` (with profiles: needed
            unless they carry a sample spacing).
        method: the fast engine's integration method (``"gl6"``, ``"rk6"``, ``"rk4"``).
        fast: a prebuilt :class:`~maglev_jax.studies.optimize.engine.FastEngine`
            (its plan; overrides ``dx`` and ``method``).

    Returns:
        A :class:`RideObjective`, callable on a :class:`~maglev_jax.model.vehicle.Suspension`.

    Raises:
        ValueError: bad weights, limits, metric or engine.
        NonlinearVehicleError: ``engine="fast"`` for a nonlinear levitation law.
    """
    check_choice("metric", metric, OBJECTIVE_METRICS)
    for name, v in (("air_gap_weight", air_gap_weight), ("deflection_weight", deflection_weight),
                    ("penalty", penalty)):
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, got {v}")
    for name, v in (("air_gap_limit", air_gap_limit), ("deflection_limit", deflection_limit)):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number of metres or None, got {v}")
    engine = objective_engine(car, engine)
    used = tuple(k for k, w, lim in zip(_PENALISED, (air_gap_weight, deflection_weight),
                                         (air_gap_limit, deflection_limit)) if w != 0 or lim is not None)
    if engine == "fast" and fast is None:
        fast = _fast_engine_of(guideway, car, speed, tail_s, profiles, dx, method)
    elif engine != "fast":
        fast = None
    return RideObjective(
        guideway=guideway, car=car, speed=jnp.asarray(speed, float), tail_s=jnp.asarray(tail_s, float),
        profiles=profiles,
        air_gap_weight=jnp.asarray(air_gap_weight, float), deflection_weight=jnp.asarray(deflection_weight, float),
        air_gap_limit=jnp.asarray(np.inf if air_gap_limit is None else air_gap_limit, float),
        deflection_limit=jnp.asarray(np.inf if deflection_limit is None else deflection_limit, float),
        penalty=jnp.asarray(penalty, float),
        probes=None if probes is None else tuple(float(p) for p in np.atleast_1d(probes)),
        solver=SolverConfig() if solver is None else solver, metric=metric, engine=engine, fast=fast,
        penalty_terms=used,
    )


def smooth_objective(config, solver=None, *, engine=None, dx=None, method="gl6", **penalties) -> RideObjective:
    """The smooth-guideway ride objective of a :class:`~maglev_jax.io.config.Config`
    (its guideway, vehicle, speed, tail, probes and solver; ``solver`` overrides
    the config's): ``J`` of :class:`RideObjective` over one run, ``K = 1``.

    Arguments:
        config: a :class:`~maglev_jax.io.config.Config`.
        solver: a :class:`~maglev_jax.solvers.adaptive.SolverConfig` instead of the config's.
        engine, dx, method: the engine and the fast engine's step (see :func:`ride_objective`).
        **penalties: the weights, limits and metric of :func:`ride_objective`.

    Returns:
        A :class:`RideObjective` with ``profiles=None``.
    """
    g, v = config.build()
    return ride_objective(g, v, config.speed, tail_s=config.tail_s, probes=config.probes,
                          solver=solver or config.solver(), engine=engine, dx=dx, method=method, **penalties)


def rough_objective(config, realizations=4, seed=None, solver=None, *, engine=None, dx=None, method="gl6",
                    **penalties) -> RideObjective:
    """Mean ride objective over ``realizations`` rough profiles of the config's
    ``[roughness]`` PSD, keys ``fold_in(PRNGKey(seed), k)``, ``k < realizations``
    (``seed`` default: ``roughness.seed``): the same profiles at every design.

    The profiles are those of a Monte Carlo study on the same engine: with the
    adaptive engine the configuration's generator profiles (realization 0 is the
    profile that ``maglev-jax simulate`` uses on a rough guideway); with the fast
    engine, on a uniform step plan, periodic spectral realizations of the PSD
    sampled exactly by FFT (:func:`~maglev_jax.studies.optimize.engine.fast_profiles`),
    at a step ``dx`` (default ``min(default_dx, λ_min/10)``).

    ``J(s) = mean_{k<K} m(s; h_k) + penalties`` (see :class:`RideObjective`).

    Arguments:
        config: a :class:`~maglev_jax.io.config.Config` with a rough ``[roughness]`` model.
        realizations: ``K``, an integer >= 1.
        seed: the key seed (``None``: ``roughness.seed``).
        solver: a :class:`~maglev_jax.solvers.adaptive.SolverConfig` instead of the config's.
        engine, dx, method: the engine and the fast engine's step (see :func:`ride_objective`).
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
    engine = objective_engine(v, engine)
    gen = config.profile_generator()
    keys = realization_keys(seed, int(realizations))
    common = dict(tail_s=config.tail_s, probes=config.probes, solver=solver or config.solver(), engine=engine)
    if engine == "diffrax":
        return ride_objective(g, v, config.speed, profiles=jax.vmap(gen)(keys), **common, **penalties)
    fast = build_fast_engine(g, v, config.speed, config.tail_s, dx=dx, method=method,
                             wavelength_min=gen.psd.wavelength_min)
    profiles, kind, period = fast_profiles(gen, fast.plan, keys)
    fast = dataclasses.replace(fast, profile_kind=kind, period=period)
    return ride_objective(g, v, config.speed, profiles=profiles, fast=fast, **common, **penalties)


def objective_from_config(config, objective="smooth", realizations=4, seed=None, solver=None, *, engine=None,
                          dx=None, method="gl6", **penalties) -> RideObjective:
    """:func:`smooth_objective` or :func:`rough_objective` by name.

    Arguments:
        config: a :class:`~maglev_jax.io.config.Config`.
        objective: ``"smooth"`` or ``"rough"`` (:data:`OBJECTIVES`).
        realizations, seed: the rough objective's ``K`` and key seed (ignored when smooth).
        solver: a :class:`~maglev_jax.solvers.adaptive.SolverConfig` instead of the config's.
        engine, dx, method: the engine and the fast engine's step (see :func:`ride_objective`).
        **penalties: the weights, limits and metric of :func:`ride_objective`.

    Returns:
        The :class:`RideObjective`.
    """
    check_choice("objective", objective, OBJECTIVES)
    kw = dict(engine=engine, dx=dx, method=method, **penalties)
    if objective == "smooth":
        return smooth_objective(config, solver, **kw)
    return rough_objective(config, realizations, seed, solver, **kw)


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
"""With the adaptive engine, ``gradient_mode="auto"`` differentiates in forward mode up
to this many design variables (one tangent per variable, cheaper to compile and, for
the paper's 4 variables, to run), in reverse mode above. With the fast engine
``"auto"`` is always reverse mode: its value and gradient cost about 1.5 forward
evaluations, forward mode with 4 tangents several times more."""


def _gradient_mode(mode: str, n_variables: int, engine: str = "diffrax") -> str:
    """The differentiation mode ``"auto"`` stands for (see :data:`FORWARD_MODE_MAX_VARIABLES`).

    Arguments:
        mode: one of :data:`GRADIENT_MODES`.
        n_variables: design variables.
        engine: the objective's engine.

    Returns:
        ``"forward"`` or ``"reverse"``.
    """
    check_choice("gradient_mode", mode, GRADIENT_MODES)
    if mode == "auto":
        if engine == "fast":
            return "reverse"
        return "forward" if n_variables <= FORWARD_MODE_MAX_VARIABLES else "reverse"
    return mode


def _with_adjoint(objective: RideObjective, mode: str) -> RideObjective:
    """The objective with its adaptive solver's adjoint set for ``mode`` differentiation."""
    if objective.engine != "diffrax" or objective.solver.adjoint == mode:
        return objective
    return dataclasses.replace(objective, solver=dataclasses.replace(objective.solver, adjoint=mode))


@eqx.filter_jit
def _terms_and_grad(objective: RideObjective, design: SuspensionDesign, x, mode: str = "reverse"):
    """``({"objective": J, "success": ...}, ∂J/∂x)`` at ``x`` (:meth:`RideObjective.value`),
    the gradient in ``mode`` (``"forward"``: one tangent per
    variable, through ``diffrax.ForwardMode`` with the adaptive engine;
    ``"reverse"``: recursive checkpointing with the adaptive engine, the
    transposed scan with the fast one)."""
    objective = _with_adjoint(objective, mode)

    def fun(y):
        return objective.value(design.suspension(y, objective.car.suspension))

    if mode == "reverse":
        (J, ok), g = jax.value_and_grad(fun, has_aux=True)(x)
        return {"objective": J, "success": ok}, g
    J, g, ok = jax.vmap(lambda v: jax.jvp(fun, (x,), (v,), has_aux=True))(jnp.eye(x.shape[0], dtype=x.dtype))
    return {"objective": J[0], "success": ok[0]}, g


def value_and_grad_design(objective: RideObjective, design: SuspensionDesign, x, mode: str = "reverse"):
    """``(J, ∂J/∂x)`` at the design vector ``x`` through the solver.

    Arguments:
        objective, design: the problem.
        x: design vector ``(N,)``.
        mode: ``"reverse"`` (``jax.grad``, cost independent of ``N``),
            ``"forward"`` (``N`` tangents) or ``"auto"`` (see
            :data:`FORWARD_MODE_MAX_VARIABLES`).

    Returns:
        ``J`` (NaN where the solver failed) and its gradient ``(N,)``.
    """
    x = jnp.asarray(x, float)
    terms, g = _terms_and_grad(objective, design, x, _gradient_mode(mode, int(x.shape[0]), objective.engine))
    return jnp.where(terms["success"], terms["objective"], jnp.nan), g


@eqx.filter_jit
def evaluate_designs(objective: RideObjective, design: SuspensionDesign, xs):
    """``J`` at each row of ``xs`` ``(k, N)`` in one compiled call: vmapped with the
    adaptive engine; one design after the other (``lax.map``) with the fast engine,
    whose every evaluation already runs its ``K`` profiles as one batch.

    Arguments:
        objective, design: the problem (as :func:`evaluate_design`).
        xs: design vectors ``(k, N)``.

    Returns:
        ``(k,)`` values ``J(x_i)``, NaN where the solver failed.
    """
    def one(y):
        return objective(design.suspension(y, objective.car.suspension))

    if objective.engine == "fast":
        return jax.lax.map(one, xs)
    return jax.vmap(one)(xs)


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
