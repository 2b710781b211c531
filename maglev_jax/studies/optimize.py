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
  each frame its own four (16 variables per car, 48 for a train of 3).

Two optimisers share the objective and never own the model:

* :func:`minimize_box` — projected quasi-Newton: optax's L-BFGS direction
  (``optax.scale_by_lbfgs``) on the free variables, projection onto the box
  (``optax.projections.projection_box``), backtracking Armijo search along the
  projection arc; variables normalised to ``[0, 1]`` and the objective to its
  initial value; stops on the projected-gradient norm or the relative change.
* the MATLAB-style generalized pattern search of
  :mod:`maglev_jax.studies.pattern_search` (opportunistic, or complete poll with all
  ``2N`` points in one vmapped call).

:func:`optimize_suspension` runs either from a :class:`~maglev_jax.io.config.Config`
and returns an :class:`OptimizationResult`. :func:`pareto_front` sweeps weighted
sums of the ride index and a second measure with a vmapped projected Adam, and
:func:`sensitivities` tabulates ``∂f_R/∂p``, ``∂DAF/∂p`` and the elasticities
``(p/f) ∂f/∂p`` for every physical parameter.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from ..outputs.metrics import rms, ride_index
from .pattern_search import pattern_search
from ..model.presets import TABLE4_BOUNDS, TABLE5_OPTIMIZED
from ..solvers.adaptive import SolverConfig, SolverError, simulate
from ..model.profiles import realization_key, realization_keys
from ..model.vehicle import Suspension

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
]

SUSPENSION_PARAMETERS = ("kp", "cp", "ks", "cs")
"""Names of the four suspension parameters of a frame, in design-vector order."""

METHODS = ("gradient", "pattern", "pattern-vmap")
OBJECTIVES = ("smooth", "rough")
OBJECTIVE_METRICS = ("ride_index", "car_end_peak", "car_end_rms")
"""What the objective minimises per run: the ride index of eq. (30), the peak or the
RMS car-end acceleration (m/s², the worse end of the worse car)."""
DESIGNS = ("paper", "per-frame")


# ---------------------------------------------------------------------------
# design variables
# ---------------------------------------------------------------------------


class SuspensionDesign(eqx.Module):
    """Which suspension parameters are free, and their box; static configuration.

    The design vector ``x`` lists, for each name of ``names`` in order, one value
    (``per_frame=False``: every frame alike) or ``n_frames`` values (frame 1 of
    car 1 first). Parameters not in ``names`` keep the base suspension's values.

    Fields (all static):
        names: free parameters, a subset of ``("kp", "cp", "ks", "cs")``.
        per_frame: one variable per frame instead of one per parameter.
        n_frames: levitation frames of the vehicle (``4 × n_cars``).
        lower, upper: bounds per name, ``((lo, hi), ...)`` (default: Table 4).
    """

    names: tuple[str, ...] = eqx.field(static=True)
    per_frame: bool = eqx.field(static=True)
    n_frames: int = eqx.field(static=True)
    bounds: tuple[tuple[float, float], ...] = eqx.field(static=True)

    def __init__(self, names=SUSPENSION_PARAMETERS, per_frame=False, n_frames=4, bounds=None):
        names = tuple(names)
        bad = [n for n in names if n not in SUSPENSION_PARAMETERS]
        if not names or bad or len(set(names)) != len(names):
            raise ValueError(f"design names must be distinct entries of {SUSPENSION_PARAMETERS}, got {names}")
        if isinstance(n_frames, bool) or int(n_frames) != n_frames or n_frames < 1:
            raise ValueError(f"n_frames must be an integer >= 1, got {n_frames}")
        table = {**TABLE4_BOUNDS, **(bounds or {})}
        bnds = []
        for n in names:
            lo, hi = (float(v) for v in table[n])
            if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo < hi):
                raise ValueError(f"bounds of {n} must satisfy 0 < lower < upper, got ({lo}, {hi})")
            bnds.append((lo, hi))
        self.names = names
        self.per_frame = bool(per_frame)
        self.n_frames = int(n_frames)
        self.bounds = tuple(bnds)

    @property
    def width(self) -> int:
        """Variables per name: ``n_frames`` or 1."""
        return self.n_frames if self.per_frame else 1

    @property
    def n_variables(self) -> int:
        return len(self.names) * self.width

    def lower(self) -> np.ndarray:
        return np.repeat([b[0] for b in self.bounds], self.width).astype(float)

    def upper(self) -> np.ndarray:
        return np.repeat([b[1] for b in self.bounds], self.width).astype(float)

    def labels(self) -> list[str]:
        """One label per variable, e.g. ``"kp"`` or ``"kp[3]"`` (frame 3)."""
        if not self.per_frame:
            return list(self.names)
        return [f"{n}[{i + 1}]" for n in self.names for i in range(self.n_frames)]

    def vector(self, suspension: Suspension) -> np.ndarray:
        """The design vector of ``suspension`` (concrete values).

        Raises:
            ValueError: if a free parameter differs between frames while
                ``per_frame`` is false.
        """
        per = dict(zip(SUSPENSION_PARAMETERS, suspension.per_frame(self.n_frames)))
        out = []
        for n in self.names:
            v = np.asarray(per[n], float)
            if not self.per_frame:
                if not np.allclose(v, v[0], rtol=1e-12, atol=0.0):
                    raise ValueError(f"suspension.{n} differs between frames; use design='per-frame'")
                v = v[:1]
            out.append(v)
        return np.concatenate(out)

    def suspension(self, x, base: Suspension) -> Suspension:
        """``base`` with the free parameters taken from the design vector ``x``
        (traceable: ``x`` may be a JAX tracer)."""
        x = jnp.asarray(x, float)
        per = dict(zip(SUSPENSION_PARAMETERS, base.per_frame(self.n_frames)))
        for k, n in enumerate(self.names):
            v = x[k * self.width:(k + 1) * self.width]
            per[n] = jnp.broadcast_to(v, (self.n_frames,))
        return Suspension(**per)

    def as_dict(self, x, base: Suspension) -> dict:
        """``{"kp": [...], "cp": [...], "ks": [...], "cs": [...]}``, per frame (floats)."""
        s = self.suspension(np.asarray(x, float), base)
        return {n: [float(v) for v in np.asarray(getattr(s, n))] for n in SUSPENSION_PARAMETERS}


# ---------------------------------------------------------------------------
# objectives
# ---------------------------------------------------------------------------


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
    _check_choice("metric", metric, OBJECTIVE_METRICS)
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
    the config's)."""
    g, v = config.build()
    return ride_objective(g, v, config.speed, tail_s=config.tail_s, probes=config.probes,
                          solver=solver or config.solver(), **penalties)


def rough_objective(config, realizations=4, seed=None, solver=None, **penalties) -> RideObjective:
    """Mean ride objective over ``realizations`` rough profiles of the config's
    ``[roughness]`` PSD, keys ``fold_in(PRNGKey(seed), k)``, ``k < realizations``
    (``seed`` default: ``roughness.seed``). Realization 0 is the profile that
    ``maglev-jax simulate`` uses on a rough guideway."""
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
    """:func:`smooth_objective` or :func:`rough_objective` by name."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    if objective == "smooth":
        return smooth_objective(config, solver, **penalties)
    return rough_objective(config, realizations, seed, solver, **penalties)


@eqx.filter_jit
def evaluate_design(objective: RideObjective, design: SuspensionDesign, x):
    """``J`` at the design vector ``x`` (the objective's car supplies the fixed
    parameters). Compiled once per problem structure, reused across calls."""
    return objective(design.suspension(x, objective.car.suspension))


GRADIENT_MODES = ("auto", "forward", "reverse")
FORWARD_MODE_MAX_VARIABLES = 8
"""``gradient_mode="auto"`` differentiates in forward mode up to this many design
variables (one tangent per variable, cheaper to compile and, for the paper's 4
variables, to run), in reverse mode above."""


def _gradient_mode(mode: str, n_variables: int) -> str:
    _check_choice("gradient_mode", mode, GRADIENT_MODES)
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
    """``J`` at each row of ``xs`` ``(k, N)`` in one vmapped call."""
    return jax.vmap(lambda y: objective(design.suspension(y, objective.car.suspension)))(xs)


@eqx.filter_jit
def design_terms(objective, design, x):
    """The :meth:`RideObjective.terms` at the design vector ``x``."""
    return objective.terms(design.suspension(x, objective.car.suspension))


# ---------------------------------------------------------------------------
# projected quasi-Newton on the unit box
# ---------------------------------------------------------------------------


def _project(u):
    return np.asarray(optax.projections.projection_box(jnp.asarray(u), 0.0, 1.0))


def minimize_box(value_and_grad: Callable, u0, *, max_iterations=100, gtol=1e-6, ftol=1e-10, memory=10,
                 armijo=1e-4, max_backtracks=30, callback: Callable | None = None) -> dict:
    r"""Minimise a smooth function over the unit box ``[0, 1]^N``.

    Projected L-BFGS with an active set: at ``u`` with gradient ``g`` the
    active variables are those on a bound whose gradient points out of the box;
    the direction is ``d = −H g_F`` on the free variables (``H`` the L-BFGS
    inverse-Hessian estimate of ``optax.scale_by_lbfgs``, its memory cleared
    whenever the active set changes or a pair has ``sᵀy <= 0``) and 0 on the
    active ones. The step is ``u⁺ = P(u + α d)``, ``P`` the projection onto the
    box, with ``α = 1, 1/2, ...`` until the Armijo condition
    ``f(u⁺) <= f(u) + c gᵀ(u⁺ − u)`` holds.

    Stops when the projected gradient ``‖P(u − g) − u‖_∞ <= gtol``, when an
    accepted step changes ``f`` by at most ``ftol · max(1, |f|)``, when no step
    along ``d`` or ``−g_F`` decreases ``f``, or after ``max_iterations``.

    Arguments:
        value_and_grad: ``u -> (f, ∂f/∂u)`` (numpy-convertible).
        u0: start point in the box, ``(N,)``.
        max_iterations, gtol, ftol: stopping tests.
        memory: L-BFGS pairs kept.
        armijo: sufficient-decrease constant ``c``.
        max_backtracks: step halvings tried per iteration.
        callback: called after each iteration with a dict (``iteration``, ``u``,
            ``f``, ``grad_norm``, ``n_evaluations``).

    Returns:
        Dict with ``u``, ``f``, ``grad``, ``grad_norm`` (projected, ∞-norm),
        ``n_iterations``, ``n_evaluations`` (calls of ``value_and_grad``), ``message``.
    """
    lbfgs = optax.scale_by_lbfgs(memory_size=int(memory))
    opt = optax.GradientTransformation(jax.jit(lbfgs.init), jax.jit(lbfgs.update))  # one compile, no eager dispatch
    u = _project(np.asarray(u0, float))

    def call(p):
        f, g = value_and_grad(p)
        return float(f), np.asarray(g, float)

    f, g = call(u)
    if not np.isfinite(f) or not np.all(np.isfinite(g)):
        raise SolverError(f"objective or gradient not finite at the start point (f = {f})")
    n_eval, it, message = 1, 0, ""
    state, active_prev = opt.init(jnp.asarray(u)), None

    def pgnorm(u, g):
        return float(np.max(np.abs(u - _project(u - g)))) if u.size else 0.0

    if callback:
        callback({"iteration": 0, "u": u, "f": f, "grad_norm": pgnorm(u, g), "n_evaluations": n_eval})
    while True:
        gn = pgnorm(u, g)
        if gn <= gtol:
            message = f"projected gradient norm {gn:.3g} <= gtol {gtol:.3g}"
            break
        if it >= max_iterations:
            message = f"maximum number of iterations ({max_iterations}) reached"
            break
        it += 1
        active = ((u <= 0.0) & (g > 0.0)) | ((u >= 1.0) & (g < 0.0))
        gf = np.where(active, 0.0, g)
        if active_prev is None or np.any(active != active_prev):
            state = opt.init(jnp.asarray(u))
        active_prev = active
        accepted = None
        for attempt in range(2):  # quasi-Newton direction, then steepest descent
            upd, new_state = opt.update(jnp.asarray(gf), state, jnp.asarray(u))
            d = -np.where(active, 0.0, np.asarray(upd))
            if attempt == 1 or not np.dot(d, gf) < 0.0:
                state = opt.init(jnp.asarray(u))
                upd, new_state = opt.update(jnp.asarray(gf), state, jnp.asarray(u))
                d = -np.where(active, 0.0, np.asarray(upd))
            alpha = 1.0
            for _ in range(max_backtracks):
                ut = _project(u + alpha * d)
                if np.array_equal(ut, u):
                    break
                ft, gt = call(ut)
                n_eval += 1
                if np.isfinite(ft) and ft <= f + armijo * float(np.dot(g, ut - u)):
                    accepted = (ut, ft, gt)
                    break
                alpha *= 0.5
            if accepted is not None:
                break
        if accepted is None:
            message = "no step along the search direction decreases f (line search failed)"
            it -= 1
            break
        ut, ft, gt = accepted
        s, y = ut - u, np.where(active, 0.0, gt) - gf
        state = new_state if float(np.dot(s, y)) > 1e-12 * float(np.dot(s, s)) else opt.init(jnp.asarray(ut))
        df = abs(f - ft)
        u, f, g = ut, ft, gt
        if callback:
            callback({"iteration": it, "u": u, "f": f, "grad_norm": pgnorm(u, g), "n_evaluations": n_eval})
        if df <= ftol * max(1.0, abs(f)):
            message = f"relative change in f {df / max(1.0, abs(f)):.3g} <= ftol {ftol:.3g}"
            break
    return {"u": u, "f": f, "grad": g, "grad_norm": pgnorm(u, g), "n_iterations": it, "n_evaluations": n_eval,
            "message": message}


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------


@dataclasses.dataclass
class OptimizationResult:
    """Outcome of :func:`optimize_suspension`.

    Attributes:
        method: ``"gradient"``, ``"pattern"`` or ``"pattern-vmap"``.
        objective_initial, objective_final: ``J`` at the start and the end (m/s²).
        params_initial, params_final: ``{"kp", "cp", "ks", "cs"}`` → per-frame lists.
        percent_change: ``100 (final − initial) / initial`` per parameter and frame.
        n_iterations: optimiser iterations.
        n_simulations: forward-simulation equivalents: objective evaluations ×
            realizations, a gradient evaluation counted as ``grad_cost_ratio``
            simulations (its measured wall-time cost).
        wall_s: wall time of the search (s), compilation excluded (``compile_s``).
        total_s: wall time of the whole call (s): set-up, compilation, the cost
            measurement, the search and the final terms.
        gradient_mode: ``"forward"`` or ``"reverse"`` (gradient method), else ``None``.
        history: one dict per iteration (0 = start): ``iteration``, ``objective``,
            ``params``, ``grad_norm`` (gradient method), ``n_simulations``, ``wall_s``.
        objective: ``"smooth"`` or ``"rough"``; design: ``"paper"`` or ``"per-frame"``.
        n_variables, realizations, seed, n_evaluations (objective or gradient
        calls), grad_cost_ratio (value-and-gradient / forward wall time, measured;
        ``None`` for pattern search), compile_s, message, terms_initial,
        terms_final (ride index, air gap, deflection at both ends), config (the
        :class:`~maglev_jax.io.config.Config` optimised), design_space.
    """

    method: str
    objective_initial: float
    objective_final: float
    params_initial: dict
    params_final: dict
    percent_change: dict
    n_iterations: int
    n_simulations: float
    wall_s: float
    history: list
    objective: str = "smooth"
    design: str = "paper"
    n_variables: int = 4
    realizations: int = 1
    seed: int | None = None
    n_evaluations: int = 0
    grad_cost_ratio: float | None = None
    compile_s: float = 0.0
    message: str = ""
    terms_initial: dict | None = None
    terms_final: dict | None = None
    config: object = None
    design_space: object = None
    solver: object = None
    gradient_mode: str | None = None
    total_s: float = 0.0
    metric: str = "ride_index"
    tail_s: float = 0.5

    @property
    def window(self) -> str:
        """The window the objective's RMS values and peaks run over, in words."""
        return ("the crossing alone (tail_s = 0)" if self.tail_s == 0 else
                f"the crossing plus a {self.tail_s:g} s free-vibration tail")

    def suspension_final(self) -> Suspension:
        """The final suspension (per-frame arrays), to re-simulate."""
        return Suspension(**{k: np.asarray(v, float) for k, v in self.params_final.items()})

    def suspension_initial(self) -> Suspension:
        return Suspension(**{k: np.asarray(v, float) for k, v in self.params_initial.items()})

    def config_final(self, which: str = "final"):
        """The optimised :class:`~maglev_jax.io.config.Config` with the final (or the
        initial) suspension, per-frame lists, such that ``maglev-jax simulate
        --params`` on its :meth:`~maglev_jax.io.config.Config.to_toml` text runs the
        objective's case: ``roughness.model = "smooth"`` for the smooth objective;
        for the rough one, ``roughness.seed`` = the objective's seed (``simulate``
        then runs realization 0, the objective itself when ``realizations = 1``)."""
        params = self.params_final if which == "final" else self.params_initial
        extra = {"roughness__model": "smooth"} if self.objective == "smooth" else \
            {"roughness__model": self.config.data["roughness"]["model"], "roughness__seed": self.seed}
        return self.config.with_overrides(**{f"suspension__{k}": list(v) for k, v in params.items()}, **extra)

    def car_final(self):
        """The vehicle of the config with the final suspension."""
        return self.config_final().vehicle()

    def to_dict(self, history: bool = False) -> dict:
        """JSON-ready dict: the keys of the command-line output, then extras."""
        out = {
            "method": self.method,
            "objective_initial": self.objective_initial,
            "objective_final": self.objective_final,
            "params_initial": self.params_initial,
            "params_final": self.params_final,
            "percent_change": self.percent_change,
            "n_iterations": self.n_iterations,
            "n_simulations": self.n_simulations,
            "wall_s": self.wall_s,
            "objective": self.objective,
            "design": self.design,
            "n_variables": self.n_variables,
            "realizations": self.realizations,
            "seed": self.seed,
            "n_evaluations": self.n_evaluations,
            "grad_cost_ratio": self.grad_cost_ratio,
            "compile_s": self.compile_s,
            "total_s": self.total_s,
            "gradient_mode": self.gradient_mode,
            "metric": self.metric,
            "tail_s": self.tail_s,
            "window": self.window,
            "message": self.message,
            "terms_initial": self.terms_initial,
            "terms_final": self.terms_final,
        }
        if history:
            out["history"] = self.history
        return out


def _terms(objective, design, x):
    t = design_terms(objective, design, jnp.asarray(x, float))
    if not bool(t["success"]):
        raise SolverError("the solver did not finish the window at the design point; raise simulation.max_steps")
    return {k: float(v) for k, v in t.items() if k != "success"}


def _time(f, *args, repeat=2):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        best = min(best, time.perf_counter() - t0)
    return best


def _check_choice(name, value, allowed):
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")


def optimize_suspension(config=None, *, method="gradient", objective="smooth", realizations=4, seed=None,
                        design="paper", n_cars=None, max_iterations=None, names=SUSPENSION_PARAMETERS,
                        bounds=None, gtol=1e-6, ftol=1e-10, pattern_options=None, measure_cost=True, solver=None,
                        gradient_mode="auto", progress: Callable | None = None, metric="ride_index",
                        tail_s=None, **penalties) -> OptimizationResult:
    """Optimise the suspension of a configuration's car for ride comfort.

    Arguments:
        config: a :class:`~maglev_jax.io.config.Config` (``None``: the paper's case:
            two spans, 10 modes, one car at 150 m/s, Table 5 initial values).
        method: ``"gradient"`` (:func:`minimize_box` with exact gradients through
            the solver), ``"pattern"`` (MATLAB GPS, opportunistic poll) or
            ``"pattern-vmap"`` (complete poll, the ``2N`` points in one vmapped call).
        objective: ``"smooth"`` or ``"rough"`` (mean over ``realizations``
            profiles with keys ``fold_in(PRNGKey(seed), k)``; ``seed`` default
            ``roughness.seed``).
        design: ``"paper"`` (4 variables, all frames alike) or ``"per-frame"``
            (4 per frame).
        n_cars: cars in the train (``None``: the config's ``vehicle.n_cars``).
        max_iterations: iteration budget (default: 100 for the gradient method,
            MATLAB's ``100 N`` for pattern search).
        names: free parameters (subset of ``kp, cp, ks, cs``).
        bounds: bounds per name overriding Table 4, ``{"kp": (lo, hi), ...}``.
        gtol, ftol: stopping tests of :func:`minimize_box`.
        pattern_options: extra keyword arguments for
            :func:`~maglev_jax.studies.pattern_search.pattern_search`.
        measure_cost: time one forward run and one value-and-gradient run
            (compiled) to count gradient evaluations in simulations.
        gradient_mode: ``"auto"`` (forward mode up to
            :data:`FORWARD_MODE_MAX_VARIABLES` variables, reverse above),
            ``"forward"`` or ``"reverse"``.
        progress: called with each history entry as it is recorded.
        solver: a :class:`~maglev_jax.solvers.adaptive.SolverConfig` instead of the config's.
        metric: what is minimised per run (:data:`OBJECTIVE_METRICS`): ``"ride_index"``
            (eq. 30), ``"car_end_peak"`` or ``"car_end_rms"`` (car-end acceleration,
            the measure the paper's section 5.4 reports).
        tail_s: the free-vibration tail of the window (s) instead of the config's
            ``simulation.tail_s``; ``0``: the crossing alone.
        **penalties: ``air_gap_weight``, ``deflection_weight``, ``air_gap_limit``,
            ``deflection_limit``, ``penalty`` (see :func:`ride_objective`).

    Returns:
        :class:`OptimizationResult`.

    Raises:
        ValueError: bad choices, or an initial point outside the bounds.
        SolverError: the solver failed at the start or the end point.
    """
    from ..io.config import load_config

    t_start = time.perf_counter()
    _check_choice("method", method, METHODS)
    _check_choice("gradient_mode", gradient_mode, GRADIENT_MODES)
    _check_choice("objective", objective, OBJECTIVES)
    _check_choice("design", design, DESIGNS)
    _check_choice("metric", metric, OBJECTIVE_METRICS)
    cfg = load_config(None) if config is None else config
    if tail_s is not None:
        cfg = cfg.with_overrides(simulation__tail_s=float(tail_s))
    if cfg.data["vehicle"]["type"] != "maglev-car":
        raise ValueError(f"optimisation needs vehicle.type = 'maglev-car', got {cfg.data['vehicle']['type']!r}")
    if n_cars is not None:
        cfg = cfg.with_overrides(vehicle__n_cars=n_cars)
    obj = objective_from_config(cfg, objective, realizations, seed, solver, metric=metric, **penalties)
    base = obj.car.suspension
    space = SuspensionDesign(names, per_frame=(design == "per-frame"), n_frames=obj.car.n_frames, bounds=bounds)
    lo, hi = space.lower(), space.upper()
    x0 = space.vector(base)
    if np.any(x0 < lo) or np.any(x0 > hi):
        bad = [lab for lab, v, a, b in zip(space.labels(), x0, lo, hi) if not a <= v <= b]
        raise ValueError(f"initial suspension values outside the bounds: {', '.join(bad)}; "
                         f"bounds {dict(zip(space.names, space.bounds))}")
    K = obj.n_realizations
    mode = _gradient_mode(gradient_mode, space.n_variables) if method == "gradient" else None

    def f_jit(o, x):  # one compiled forward run serves the search, the terms and the cost measurement
        t = design_terms(o, space, x)
        return jnp.where(t["success"], t["objective"], jnp.nan)

    def vg_jit(o, x):
        return _terms_and_grad(o, space, x, mode)

    t0 = time.perf_counter()
    if method == "gradient":  # the first gradient evaluation gives the initial value
        terms0, g0 = jax.block_until_ready(vg_jit(obj, jnp.asarray(x0)))
        f0 = float(jnp.where(terms0["success"], terms0["objective"], jnp.nan))
    else:
        f0 = float(f_jit(obj, jnp.asarray(x0)))
    compile_s = time.perf_counter() - t0
    if not np.isfinite(f0):
        raise SolverError("the solver did not finish the window at the initial point; raise simulation.max_steps")
    history = []
    clock = {"t0": None}

    def record(iteration, x, f, n_sim, grad_norm=None):
        entry = {"iteration": int(iteration), "objective": float(f), "params": space.as_dict(x, base)}
        if grad_norm is not None:
            entry["grad_norm"] = float(grad_norm)
        entry["n_simulations"] = float(n_sim)
        entry["wall_s"] = time.perf_counter() - clock["t0"]
        history.append(entry)
        if progress:
            progress(entry)

    ratio = None
    width = hi - lo
    if method == "gradient":
        if measure_cost:
            xm = jnp.asarray(x0)
            t0 = time.perf_counter()
            jax.block_until_ready(f_jit(obj, xm))
            compile_s += time.perf_counter() - t0
            ratio = _time(vg_jit, obj, xm, repeat=1) / _time(f_jit, obj, xm)
        cost = (ratio if ratio is not None else 1.0) * K
        start = {"x": np.asarray(x0, float), "out": (terms0, g0)}

        def vg(u):
            x = lo + u * width
            if start and np.allclose(x, start["x"], rtol=1e-14, atol=0.0):  # the start point: already evaluated
                terms, g = start.pop("out")
                start.clear()
            else:
                terms, g = vg_jit(obj, jnp.asarray(x))
            v = jnp.where(terms["success"], terms["objective"], jnp.nan)
            return float(v) / f0, np.asarray(g) * width / f0

        clock["t0"] = time.perf_counter()
        res = minimize_box(
            vg, (x0 - lo) / width, max_iterations=100 if max_iterations is None else int(max_iterations),
            gtol=gtol, ftol=ftol,
            callback=lambda e: record(e["iteration"], lo + e["u"] * width, e["f"] * f0, e["n_evaluations"] * cost,
                                      e["grad_norm"]),
        )
        wall = time.perf_counter() - clock["t0"]
        x_final = np.clip(lo + res["u"] * width, lo, hi)
        f_final, n_it, n_ev, msg = res["f"] * f0, res["n_iterations"], res["n_evaluations"], res["message"]
        n_sim = n_ev * cost
    else:
        times = []
        batch_fun = None
        if method == "pattern-vmap":
            n_poll = 2 * space.n_variables
            def fb_jit(o, xs):
                return evaluate_designs(o, space, xs)

            t0 = time.perf_counter()
            jax.block_until_ready(fb_jit(obj, jnp.broadcast_to(jnp.asarray(x0), (n_poll, x0.size))))
            compile_s += time.perf_counter() - t0

            def batch_fun(xs):
                k = xs.shape[0]  # pad to 2N points: one compiled shape for every poll
                pad = np.concatenate([xs, np.broadcast_to(xs[:1], (n_poll - k, xs.shape[1]))])
                vals = np.asarray(fb_jit(obj, jnp.asarray(pad)))[:k]
                times.extend([time.perf_counter()] * k)
                return vals

        def fun(x):
            v = float(f_jit(obj, jnp.asarray(x)))
            times.append(time.perf_counter())
            return v

        def on_iteration(h):
            n = h["n_evaluations"]
            history.append({"iteration": h["iteration"], "objective": h["fun"], "params": space.as_dict(h["x"], base),
                            "n_simulations": float(n * K),
                            "wall_s": (times[n - 1] - clock["t0"]) if n > 1 else 0.0,
                            "mesh_size": h["mesh_size"]})
            if progress:
                progress(history[-1])

        opts = dict(complete_poll=(method == "pattern-vmap"), batch_fun=batch_fun, max_iterations=max_iterations,
                    callback=on_iteration)
        opts.update(pattern_options or {})
        clock["t0"] = time.perf_counter()
        res = pattern_search(fun, x0, lo, hi, **opts)
        wall = time.perf_counter() - clock["t0"]
        x_final, f_final, n_it, n_ev, msg = res.x, res.fun, res.n_iterations, res.n_evaluations, res.message
        n_sim = float(n_ev * K)

    p_init, p_final = space.as_dict(x0, base), space.as_dict(x_final, base)
    pct = {k: [100.0 * (b - a) / a for a, b in zip(p_init[k], p_final[k])] for k in SUSPENSION_PARAMETERS}
    return OptimizationResult(
        method=method, objective_initial=f0, objective_final=float(f_final), params_initial=p_init,
        params_final=p_final, percent_change=pct, n_iterations=int(n_it), n_simulations=float(n_sim),
        wall_s=float(wall), history=history, objective=objective, design=design, n_variables=space.n_variables,
        realizations=K, seed=None if objective == "smooth" else int(cfg.data["roughness"]["seed"] if seed is None
                                                                     else seed),
        n_evaluations=int(n_ev), grad_cost_ratio=ratio, compile_s=float(compile_s), message=msg,
        terms_initial=_terms(obj, space, x0), terms_final=_terms(obj, space, x_final),
        config=cfg, design_space=space, solver=obj.solver, gradient_mode=mode,
        total_s=time.perf_counter() - t_start, metric=metric, tail_s=cfg.tail_s,
    )


# ---------------------------------------------------------------------------
# reports
# ---------------------------------------------------------------------------


def optimization_table_md(result: OptimizationResult, paper: dict | None = TABLE5_OPTIMIZED) -> str:
    """A table like the paper's Table 5: initial and optimised value and percent
    change per parameter (per frame when they differ), beside the paper's values.

    Arguments:
        result: an :class:`OptimizationResult`.
        paper: the paper's optimised values per parameter (Table 5), or ``None``.

    Returns:
        Markdown text.
    """
    units = {"kp": "N/m", "cp": "N s/m", "ks": "N/m", "cs": "N s/m"}
    head = "| parameter | initial | optimised | change (%) |"
    sep = "|---|---:|---:|---:|"
    if paper:
        head += " paper optimised | paper change (%) |"
        sep += "---:|---:|"
    what = {"ride_index": "ride index", "car_end_peak": "peak car-end acceleration",
            "car_end_rms": "RMS car-end acceleration"}[result.metric]
    rough = f" over {result.realizations} profiles" if result.objective == "rough" else ""
    lines = [f"Suspension optimisation ({result.method}, {result.objective} objective{rough}, {result.design} design; "
             f"window: {result.window}): "
             f"{what} {result.objective_initial:.6g} -> {result.objective_final:.6g} m/s^2 "
             f"({100 * (result.objective_final / result.objective_initial - 1):+.2f} %), "
             f"{result.n_iterations} iterations, {result.n_simulations:.0f} simulations, {result.wall_s:.1f} s", "",
             head, sep]
    for k in ("cp", "cs", "kp", "ks"):  # the paper's order
        a, b, pc = result.params_initial[k], result.params_final[k], result.percent_change[k]
        same = np.allclose(b, b[0], rtol=1e-12) and np.allclose(a, a[0], rtol=1e-12)
        rows = [(f"{k} ({units[k]})", a[0], b[0], pc[0])] if same else \
            [(f"{k}[{i + 1}] ({units[k]})", a[i], b[i], pc[i]) for i in range(len(b))]
        for label, ai, bi, pci in rows:
            line = f"| {label} | {ai:,.6g} | {bi:,.6g} | {pci:+.2f} |"
            if paper:
                line += f" {paper[k]:,.6g} | {100 * (paper[k] / ai - 1):+.2f} |"
            lines.append(line)
    return "\n".join(lines) + "\n"


@eqx.filter_jit
def _simulate_jit(guideway, car, speed, tail_s, profile, probes, solver):
    return simulate(guideway, car, speed, irregularity=profile, tail_s=tail_s, probes=probes, solver=solver)


def resimulate(result: OptimizationResult, which: str = "final"):
    """Simulate the optimised configuration with the initial or the final suspension.

    Smooth objective: the smooth guideway; rough objective: realization 0 of the
    seed (the profile ``maglev-jax simulate`` uses). Same solver, probes and tail.

    Arguments:
        result: an :class:`OptimizationResult`.
        which: ``"initial"`` or ``"final"``.

    Returns:
        The :class:`~maglev_jax.outputs.response.Response`.
    """
    _check_choice("which", which, ("initial", "final"))
    cfg = result.config_final(which)
    g, car = cfg.build()
    profile = None
    if result.objective == "rough":
        profile = cfg.profile_generator()(realization_key(result.seed, 0))
    probes = None if cfg.probes is None else jnp.asarray(cfg.probes)
    r = _simulate_jit(g, car, jnp.asarray(cfg.speed), jnp.asarray(cfg.tail_s), profile, probes,
                      result.solver or cfg.solver())
    if not bool(r.success):
        raise SolverError("the solver did not finish the window; raise simulation.max_steps")
    return r


def response_reductions(resp_initial, resp_final) -> dict:
    """Reductions of the peak car-end acceleration (Fig. 21), the RMS car-body
    acceleration and the peak guideway deflection (Fig. 22), in percent of the
    initial values (positive = less)."""
    def red(a, b):
        return 100.0 * (1.0 - float(b) / float(a))

    def end_peak(r):
        return np.max(np.abs(np.asarray(r.car_end_accel)))

    def cg_rms(r):
        from ..outputs.metrics import rms

        return float(np.max(np.asarray(rms(r.car_body_accel, r.t))))

    def cg_peak(r):
        return np.max(np.abs(np.asarray(r.car_body_accel)))

    def defl(r):
        return float(np.max(np.asarray(r.max_deflection())))

    return {
        "car_end_accel_peak_pct": red(end_peak(resp_initial), end_peak(resp_final)),
        "car_body_accel_peak_pct": red(cg_peak(resp_initial), cg_peak(resp_final)),
        "car_body_accel_rms_pct": red(cg_rms(resp_initial), cg_rms(resp_final)),
        "max_deflection_pct": red(defl(resp_initial), defl(resp_final)),
        "ride_index_pct": red(ride_index(resp_initial), ride_index(resp_final)),
    }


# ---------------------------------------------------------------------------
# multi-objective
# ---------------------------------------------------------------------------


def pareto_front(config=None, *, secondary="air_gap", n_points=6, n_steps=30, learning_rate=0.05,
                 design="paper", names=SUSPENSION_PARAMETERS, bounds=None, weights=None, solver=None) -> dict:
    r"""Pareto front of the ride index against a second measure, by a vmapped
    sweep of weighted sums.

    For each weight ``w`` (default ``n_points`` values in ``[0, 1]``) the scalarised
    objective ``J_w(u) = (1 − w) f_R(u)/f_R(u_0) + w S(u)/S(u_0)`` (``S`` the peak
    air-gap variation or the peak guideway deflection, ``u`` the design normalised
    to the box) is minimised by ``n_steps`` of projected Adam (``optax.adam``,
    then ``optax.projections.projection_box``); all weights run together under
    one ``jax.vmap``. The best iterate of each weight is kept, and the points
    that no other point dominates in ``(f_R, S)`` are flagged.

    Arguments:
        config: a :class:`~maglev_jax.io.config.Config` (``None``: the paper's case).
        secondary: ``"air_gap"`` or ``"deflection"``.
        n_points: number of weights (ignored when ``weights`` is given).
        n_steps: Adam steps per weight.
        learning_rate: Adam step in normalised units.
        design, names, bounds: as :func:`optimize_suspension`.
        weights: explicit weights in ``[0, 1]``.
        solver: a :class:`~maglev_jax.solvers.adaptive.SolverConfig` instead of the config's.

    Returns:
        Dict of numpy arrays: ``weights`` ``(W,)``, ``ride_index`` ``(W,)`` (m/s²),
        ``secondary`` ``(W,)`` (m), ``x`` ``(W, N)`` design vectors,
        ``nondominated`` ``(W,)`` bool; plus ``secondary_name``, ``labels``
        (variable names), ``initial`` (``(f_R, S)`` at the start), ``wall_s``.
    """
    from ..io.config import load_config

    _check_choice("secondary", secondary, ("air_gap", "deflection"))
    _check_choice("design", design, DESIGNS)
    cfg = load_config(None) if config is None else config
    obj = smooth_objective(cfg, solver)
    base = obj.car.suspension
    space = SuspensionDesign(names, per_frame=(design == "per-frame"), n_frames=obj.car.n_frames, bounds=bounds)
    lo, hi = jnp.asarray(space.lower()), jnp.asarray(space.upper())
    u0 = jnp.clip((jnp.asarray(space.vector(base)) - lo) / (hi - lo), 0.0, 1.0)
    w = jnp.linspace(0.0, 1.0, int(n_points)) if weights is None else jnp.asarray(weights, float)
    if w.ndim != 1 or not bool(jnp.all((w >= 0) & (w <= 1))):
        raise ValueError(f"weights must be a 1-D list of numbers in [0, 1], got {np.asarray(w)}")
    key = "air_gap_peak" if secondary == "air_gap" else "max_deflection"

    def measures(o, u):
        t = o.terms(space.suspension(lo + u * (hi - lo), base))
        return jnp.where(t["success"], t["ride_index"], jnp.nan), t[key]

    t0 = time.perf_counter()
    f_ref, s_ref = eqx.filter_jit(measures)(obj, u0)
    adam = optax.adam(learning_rate)

    def run(o, wi):
        def scal(u):
            f, s = measures(o, u)
            return (1.0 - wi) * f / f_ref + wi * s / s_ref, (f, s)

        def step(carry, _):
            u, st, best = carry
            (val, (f, s)), g = jax.value_and_grad(scal, has_aux=True)(u)
            better = val < best[0]
            best = (jnp.where(better, val, best[0]), jnp.where(better, u, best[1]),
                    jnp.where(better, f, best[2]), jnp.where(better, s, best[3]))
            upd, st = adam.update(g, st, u)
            u = optax.projections.projection_box(optax.apply_updates(u, upd), 0.0, 1.0)
            return (u, st, best), None

        init = (u0, adam.init(u0), (jnp.inf, u0, f_ref, s_ref))
        (u, st, best), _ = jax.lax.scan(step, init, None, length=int(n_steps))
        # the last iterate too
        fl, sl = measures(o, u)
        vl = (1.0 - wi) * fl / f_ref + wi * sl / s_ref
        take = vl < best[0]
        return (jnp.where(take, u, best[1]), jnp.where(take, fl, best[2]), jnp.where(take, sl, best[3]))

    u_best, f_best, s_best = eqx.filter_jit(jax.vmap(run, in_axes=(None, 0)))(obj, w)
    f_best, s_best = np.asarray(f_best), np.asarray(s_best)
    nd = np.array([not np.any((f_best <= f_best[i]) & (s_best <= s_best[i])
                              & ((f_best < f_best[i]) | (s_best < s_best[i]))) for i in range(f_best.size)])
    return {"weights": np.asarray(w), "ride_index": f_best, "secondary": s_best,
            "x": np.asarray(lo + u_best * (hi - lo)), "nondominated": nd, "secondary_name": secondary,
            "labels": space.labels(), "initial": (float(f_ref), float(s_ref)), "wall_s": time.perf_counter() - t0}


# ---------------------------------------------------------------------------
# sensitivities
# ---------------------------------------------------------------------------

_SENS_PARAMS = (
    ("suspension.kp", lambda m: m["car"].suspension.kp),
    ("suspension.cp", lambda m: m["car"].suspension.cp),
    ("suspension.ks", lambda m: m["car"].suspension.ks),
    ("suspension.cs", lambda m: m["car"].suspension.cs),
    ("vehicle.car_mass", lambda m: m["car"].car_mass),
    ("vehicle.pitch_inertia", lambda m: m["car"].pitch_inertia),
    ("vehicle.frame_mass_total", lambda m: m["car"].frame_mass_total),
    ("vehicle.length", lambda m: m["car"].length),
    ("guideway.span_length", lambda m: m["guideway"].span_length),
    ("guideway.elastic_modulus", lambda m: m["guideway"].elastic_modulus),
    ("guideway.second_moment", lambda m: m["guideway"].second_moment),
    ("guideway.mass_per_length", lambda m: m["guideway"].mass_per_length),
    ("guideway.damping_ratio", lambda m: m["guideway"].damping_ratio),
    ("simulation.speed", lambda m: m["speed"]),
)


def sensitivities(config=None, parameters=None, solver=None) -> list[dict]:
    r"""Derivatives and elasticities of the ride index and the DAF.

    For each parameter ``p``: ``∂f_R/∂p``, ``∂DAF/∂p`` (DAF: the largest over
    the probes, eq. 31) by reverse-mode differentiation through the solver, and
    the elasticities ``ε = (p/f) ∂f/∂p`` (per cent change of ``f`` per per cent
    change of ``p``). Suspension parameters move every frame together; the
    vehicle length moves the frames and the lever arms with it.

    Arguments:
        config: a :class:`~maglev_jax.io.config.Config` (``None``: the paper's case) of
            a maglev car on a beam guideway, smooth.
        parameters: subset of the names (default: all of ``suspension.kp, cp, ks,
            cs``, ``vehicle.car_mass, pitch_inertia, frame_mass_total, length``,
            ``guideway.span_length, elastic_modulus, second_moment,
            mass_per_length, damping_ratio``, ``simulation.speed``).
        solver: a :class:`~maglev_jax.solvers.adaptive.SolverConfig` instead of the config's.

    Returns:
        One dict per parameter: ``parameter``, ``value``, ``d_ride_index``,
        ``elasticity_ride_index``, ``d_daf``, ``elasticity_daf``; the values
        ``ride_index`` and ``daf`` at the point are in every row.
    """
    from ..io.config import load_config

    cfg = load_config(None) if config is None else config
    if cfg.data["vehicle"]["type"] != "maglev-car":
        raise ValueError("sensitivities need vehicle.type = 'maglev-car'")
    if cfg.data["guideway"]["rigid"]:
        raise ValueError("sensitivities need a beam guideway (guideway.rigid = false): the DAF is undefined")
    g, car = cfg.build()
    table = dict(_SENS_PARAMS)
    names = list(table) if parameters is None else list(parameters)
    bad = [n for n in names if n not in table]
    if bad:
        raise ValueError(f"unknown parameters {bad}; allowed: {', '.join(table)}")
    car = eqx.tree_at(lambda c: c.suspension, car, Suspension(
        **{k: jnp.asarray(float(np.mean(np.asarray(getattr(car.suspension, k), float))))
           for k in SUSPENSION_PARAMETERS}))
    model = {"guideway": g, "car": car, "speed": jnp.asarray(cfg.speed, float)}
    p0 = {n: jnp.asarray(table[n](model), float) for n in names}
    solver, tail, probes = solver or cfg.solver(), cfg.tail_s, cfg.probes

    def outputs(p):
        m = model
        for n in names:
            m = eqx.tree_at(table[n], m, p[n])
        r = simulate(m["guideway"], m["car"], m["speed"], tail_s=tail, probes=probes, solver=solver)
        return jnp.stack([ride_index(r), jnp.max(r.daf())]), r.success

    val, ok = eqx.filter_jit(outputs)(p0)
    if not bool(ok):
        raise SolverError("the solver did not finish the window; raise simulation.max_steps")
    jac = eqx.filter_jit(jax.jacrev(lambda p: outputs(p)[0]))(p0)
    f, daf = (float(v) for v in val)
    rows = []
    for n in names:
        d = np.asarray(jac[n], float)
        pv = float(p0[n])
        rows.append({"parameter": n, "value": pv, "d_ride_index": float(d[0]), "elasticity_ride_index":
                     pv * float(d[0]) / f, "d_daf": float(d[1]), "elasticity_daf": pv * float(d[1]) / daf,
                     "ride_index": f, "daf": daf})
    return rows


def sensitivity_table_md(rows: list[dict]) -> str:
    """Markdown table of :func:`sensitivities`."""
    lines = [f"Sensitivities at ride index {rows[0]['ride_index']:.6g} m/s^2, DAF {rows[0]['daf']:.5g}", "",
             "| parameter | value | d f_R / d p | elasticity f_R | d DAF / d p | elasticity DAF |",
             "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['parameter']} | {r['value']:.6g} | {r['d_ride_index']:.4g} | "
                     f"{r['elasticity_ride_index']:+.4f} | {r['d_daf']:.4g} | {r['elasticity_daf']:+.4f} |")
    return "\n".join(lines) + "\n"
