"""The driver of the suspension optimisation: :func:`optimize_suspension` builds the
problem from a configuration (the objective of
:mod:`~maglev_jax.studies.optimize.objective`, the box of
:mod:`~maglev_jax.studies.optimize.design`), runs the gradient search
(:func:`~maglev_jax.studies.optimize.box.minimize_box` on the design normalised to
the box, ``u = (x − lower) / (upper − lower)``, and the objective to its initial
value, ``f(u) = J(x) / J(x_0)``) or the pattern search
(:func:`~maglev_jax.studies.optimize.pattern.pattern_search`), and collects an
:class:`~maglev_jax.studies.optimize.result.OptimizationResult`. The timing
(compilation, the search window, the cost of a gradient) is kept by a
:class:`~maglev_jax.studies.optimize._timing.Stopwatch` beside the search.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ...io.config import load_config
from ...solvers.adaptive import SolverError
from ._choices import check_choice
from ._timing import Stopwatch, best_time
from .box import minimize_box
from .design import DESIGNS, SUSPENSION_PARAMETERS, SuspensionDesign
from .objective import (
    GRADIENT_MODES,
    OBJECTIVE_METRICS,
    OBJECTIVES,
    RideObjective,
    _gradient_mode,
    _terms_and_grad,
    design_terms,
    evaluate_design,
    evaluate_designs,
    objective_from_config,
)
from .pattern import pattern_search
from .result import OptimizationResult

__all__ = ["METHODS", "optimize_suspension"]

METHODS = ("gradient", "pattern", "pattern-vmap")


@dataclasses.dataclass(frozen=True)
class _Problem:
    """One optimisation problem: the configuration, its objective, the design
    space and the start point ``x0`` inside ``[lower, upper]``."""

    config: object
    objective: RideObjective
    space: SuspensionDesign
    x0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @property
    def base(self):
        """The suspension the design vector modifies."""
        return self.objective.car.suspension

    @property
    def realizations(self) -> int:
        """Runs per objective evaluation, ``K``."""
        return self.objective.n_realizations


@dataclasses.dataclass(frozen=True)
class _Search:
    """What a search found, and what it spent."""

    f0: float
    x_final: np.ndarray
    f_final: float
    n_iterations: int
    n_evaluations: int
    message: str
    n_simulations: float
    grad_cost_ratio: float | None = None
    terms0: dict | None = None
    """The terms at the start point, where the search computed them."""


class _History:
    """The history entries of a run, passed to ``progress`` as they are recorded."""

    def __init__(self, problem: _Problem, clock: Stopwatch, progress: Callable | None):
        self.entries = []
        self._problem, self._clock, self._progress = problem, clock, progress

    def _add(self, entry: dict) -> None:
        self.entries.append(entry)
        if self._progress:
            self._progress(entry)

    def gradient(self, iteration, x, f, n_sim, grad_norm=None) -> None:
        """An iteration of the gradient search at ``x`` (physical units), value ``f``."""
        p = self._problem
        entry = {"iteration": int(iteration), "objective": float(f), "params": p.space.as_dict(x, p.base)}
        if grad_norm is not None:
            entry["grad_norm"] = float(grad_norm)
        entry["n_simulations"] = float(n_sim)
        entry["wall_s"] = self._clock.since_search()
        self._add(entry)

    def poll(self, h: dict, times: list) -> None:
        """An iteration of the pattern search (its history entry ``h``); ``times``
        holds the clock time of every evaluation so far."""
        p, n = self._problem, h["n_evaluations"]
        self._add({"iteration": h["iteration"], "objective": h["fun"], "params": p.space.as_dict(h["x"], p.base),
                   "n_simulations": float(n * p.realizations),
                   "wall_s": self._clock.since_search(times[n - 1]) if n > 1 else 0.0,
                   "mesh_size": h["mesh_size"]})


def _problem(config, objective, realizations, seed, design, n_cars, names, bounds, solver, metric, tail_s,
             engine, penalties) -> _Problem:
    """The configuration (with ``tail_s`` and ``n_cars`` applied), its objective on
    ``engine`` and the design space, checked: a maglev car, the start point inside
    the bounds."""
    cfg = load_config(None) if config is None else config
    if tail_s is not None:
        cfg = cfg.with_overrides(simulation__tail_s=float(tail_s))
    if cfg.data["vehicle"]["type"] != "maglev-car":
        raise ValueError(f"optimisation needs vehicle.type = 'maglev-car', got {cfg.data['vehicle']['type']!r}")
    if n_cars is not None:
        cfg = cfg.with_overrides(vehicle__n_cars=n_cars)
    obj = objective_from_config(cfg, objective, realizations, seed, solver, engine=engine, metric=metric,
                                **penalties)
    space = SuspensionDesign(names, per_frame=(design == "per-frame"), n_frames=obj.car.n_frames, bounds=bounds)
    lo, hi = space.lower(), space.upper()
    x0 = space.vector(obj.car.suspension)
    if np.any(x0 < lo) or np.any(x0 > hi):
        bad = [lab for lab, v, a, b in zip(space.labels(), x0, lo, hi) if not a <= v <= b]
        raise ValueError(f"initial suspension values outside the bounds: {', '.join(bad)}; "
                         f"bounds {dict(zip(space.names, space.bounds))}")
    return _Problem(config=cfg, objective=obj, space=space, x0=x0, lower=lo, upper=hi)


def _forward(objective, space, x):
    """``J`` at ``x``, NaN where the solver failed: the pattern search's evaluation.
    With the fast engine from the terms ``J`` depends on alone
    (:func:`evaluate_design`: the scan then carries nothing else); with the
    adaptive engine from the run with every term (:func:`_simulation`: one compiled
    program serves the search and the report)."""
    if objective.engine == "fast":
        return evaluate_design(objective, space, x)
    t = _simulation(objective, space, x)
    return jnp.where(t["success"], t["objective"], jnp.nan)


def _simulation(objective, space, x):
    """One forward run with every term (:func:`design_terms`): the unit of the cost
    measurement, and the terms reported at the start and the end."""
    return design_terms(objective, space, x)


def _check_start(f0: float) -> None:
    if not np.isfinite(f0):
        raise SolverError("the solver did not finish the window at the initial point; raise simulation.max_steps")


def _gradient_cost(p: _Problem, mode: str) -> float:
    """Measured wall time of a value-and-gradient run over a forward run with every
    term (both compiled already), one run each."""
    xm = jnp.asarray(p.x0)
    return (best_time(_terms_and_grad, p.objective, p.space, xm, mode, repeat=1)
            / best_time(_simulation, p.objective, p.space, xm, repeat=1))


def _run_gradient(p: _Problem, mode: str, clock: Stopwatch, history: _History, *, max_iterations, gtol, ftol,
                  measure_cost) -> _Search:
    """:func:`minimize_box` on ``f(u) = J(lower + u (upper − lower)) / J(x0)`` with
    the gradient ``∂f/∂u = (upper − lower) ∂J/∂x / J(x0)`` through the solver."""
    obj, space, x0, lo = p.objective, p.space, p.x0, p.lower
    width = p.upper - lo
    with clock.compiling():  # the first gradient evaluation gives the initial value
        terms0, g0 = jax.block_until_ready(_terms_and_grad(obj, space, jnp.asarray(x0), mode))
        f0 = float(jnp.where(terms0["success"], terms0["objective"], jnp.nan))
        full0 = jax.block_until_ready(_simulation(obj, space, jnp.asarray(x0)))  # every term, for the report
    _check_start(f0)
    ratio = _gradient_cost(p, mode) if measure_cost else None
    cost = (ratio if ratio is not None else 1.0) * p.realizations
    start = {"x": np.asarray(x0, float), "out": (terms0, g0)}

    def vg(u):
        x = lo + u * width
        if start and np.allclose(x, start["x"], rtol=1e-14, atol=0.0):  # the start point: already evaluated
            terms, g = start.pop("out")
            start.clear()
        else:
            terms, g = _terms_and_grad(obj, space, jnp.asarray(x), mode)
        v = jnp.where(terms["success"], terms["objective"], jnp.nan)
        return float(v) / f0, np.asarray(g) * width / f0

    with clock.searching():
        res = minimize_box(
            vg, (x0 - lo) / width, max_iterations=100 if max_iterations is None else int(max_iterations),
            gtol=gtol, ftol=ftol,
            callback=lambda e: history.gradient(e["iteration"], lo + e["u"] * width, e["f"] * f0,
                                                e["n_evaluations"] * cost, e["grad_norm"]),
        )
    return _Search(f0=f0, x_final=np.clip(lo + res["u"] * width, lo, p.upper), f_final=res["f"] * f0,
                   n_iterations=res["n_iterations"], n_evaluations=res["n_evaluations"], message=res["message"],
                   n_simulations=res["n_evaluations"] * cost, grad_cost_ratio=ratio, terms0=full0)


def _batched(p: _Problem, times: list, clock: Stopwatch) -> tuple[Callable, float]:
    """The objective of a complete poll in one compiled call for ``2N`` points
    (:func:`evaluate_designs`), compiled here, and its value at the start point."""
    obj, space, x0 = p.objective, p.space, p.x0
    n_poll = 2 * space.n_variables
    with clock.compiling():
        f0 = evaluate_designs(obj, space, jnp.broadcast_to(jnp.asarray(x0), (n_poll, x0.size)))[0]

    def batch_fun(xs):
        k = xs.shape[0]  # pad to 2N points: one compiled shape for every poll
        pad = np.concatenate([xs, np.broadcast_to(xs[:1], (n_poll - k, xs.shape[1]))])
        vals = np.asarray(evaluate_designs(obj, space, jnp.asarray(pad)))[:k]
        times.extend([time.perf_counter()] * k)
        return vals

    return batch_fun, float(f0)


def _run_pattern(p: _Problem, method: str, clock: Stopwatch, history: _History, *, max_iterations,
                 pattern_options) -> _Search:
    """:func:`pattern_search` on ``J(x)``: opportunistic (``"pattern"``) or a complete
    poll of the ``2N`` points in one compiled call (``"pattern-vmap"``, which then
    also gives the start point's value)."""
    obj, space, x0 = p.objective, p.space, p.x0
    times = []  # the clock time of every evaluation, for the history
    batch_fun = None
    if method == "pattern-vmap":
        batch_fun, f0 = _batched(p, times, clock)
    with clock.compiling():
        if batch_fun is None:
            f0 = float(_forward(obj, space, jnp.asarray(x0)))
        full0 = jax.block_until_ready(_simulation(obj, space, jnp.asarray(x0)))  # every term, for the report
    _check_start(f0)
    start = [np.asarray(x0, float)]

    def fun(x):
        if start and np.allclose(x, start[0], rtol=1e-14, atol=0.0):  # the start point: evaluated already
            start.clear()
            v = f0
        else:
            v = float(_forward(obj, space, jnp.asarray(x)))
        times.append(time.perf_counter())
        return v

    opts = dict(complete_poll=(method == "pattern-vmap"), batch_fun=batch_fun, max_iterations=max_iterations,
                callback=lambda h: history.poll(h, times))
    opts.update(pattern_options or {})
    with clock.searching():
        res = pattern_search(fun, x0, p.lower, p.upper, **opts)
    return _Search(f0=f0, x_final=res.x, f_final=res.fun, n_iterations=res.n_iterations,
                   n_evaluations=res.n_evaluations, message=res.message,
                   n_simulations=float(res.n_evaluations * p.realizations), terms0=full0)


def _terms(objective, design, x, t=None):
    """The terms at ``x`` as floats (``t``: computed already); the solver must have finished."""
    t = _simulation(objective, design, jnp.asarray(x, float)) if t is None else t
    if not bool(t["success"]):
        raise SolverError("the solver did not finish the window at the design point; raise simulation.max_steps")
    return {k: float(v) for k, v in t.items() if k != "success"}


def optimize_suspension(config=None, *, method="gradient", objective="smooth", realizations=4, seed=None,
                        design="paper", n_cars=None, max_iterations=None, names=SUSPENSION_PARAMETERS,
                        bounds=None, gtol=1e-6, ftol=1e-10, pattern_options=None, measure_cost=True, solver=None,
                        gradient_mode="auto", progress: Callable | None = None, metric="ride_index",
                        tail_s=None, engine=None, **penalties) -> OptimizationResult:
    """Optimise the suspension of a configuration's car for ride comfort.

    Arguments:
        config: a :class:`~maglev_jax.io.config.Config` (``None``: the paper's case:
            two spans, 10 modes, one car at 150 m/s, Table 5 initial values).
        method: ``"gradient"`` (:func:`minimize_box` with exact gradients through
            the solver), ``"pattern"`` (MATLAB GPS, opportunistic poll) or
            ``"pattern-vmap"`` (complete poll, the ``2N`` points in one compiled call).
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
            :func:`~maglev_jax.studies.optimize.pattern_search`.
        measure_cost: time one forward run and one value-and-gradient run
            (compiled) to count gradient evaluations in simulations.
        gradient_mode: ``"auto"`` (with the adaptive engine forward mode up to
            :data:`FORWARD_MODE_MAX_VARIABLES` variables, reverse above; with the
            fast engine reverse), ``"forward"`` or ``"reverse"``.
        progress: called with each history entry as it is recorded.
        solver: a :class:`~maglev_jax.solvers.adaptive.SolverConfig` instead of the config's.
        metric: what is minimised per run (:data:`OBJECTIVE_METRICS`): ``"ride_index"``
            (eq. 30), ``"car_end_peak"`` or ``"car_end_rms"`` (car-end acceleration,
            the measure the paper's section 5.4 reports).
        tail_s: the free-vibration tail of the window (s) instead of the config's
            ``simulation.tail_s``; ``0``: the crossing alone.
        engine: ``"fast"`` (the step maps of each design built once, the ``K``
            profiles run as one batch), ``"diffrax"`` (the adaptive solver per
            profile) or ``None`` (fast for a linear vehicle, diffrax for a
            nonlinear levitation law); see :mod:`~maglev_jax.studies.optimize.engine`.
        **penalties: ``air_gap_weight``, ``deflection_weight``, ``air_gap_limit``,
            ``deflection_limit``, ``penalty`` (see :func:`ride_objective`).

    Returns:
        :class:`OptimizationResult`.

    Raises:
        ValueError: bad choices, or an initial point outside the bounds.
        NonlinearVehicleError: ``engine="fast"`` for a nonlinear levitation law.
        SolverError: the solver failed at the start or the end point.
    """
    clock = Stopwatch()
    check_choice("method", method, METHODS)
    check_choice("gradient_mode", gradient_mode, GRADIENT_MODES)
    check_choice("objective", objective, OBJECTIVES)
    check_choice("design", design, DESIGNS)
    check_choice("metric", metric, OBJECTIVE_METRICS)
    p = _problem(config, objective, realizations, seed, design, n_cars, names, bounds, solver, metric, tail_s,
                 engine, penalties)
    mode = _gradient_mode(gradient_mode, p.space.n_variables, p.objective.engine) if method == "gradient" else None
    history = _History(p, clock, progress)
    if method == "gradient":
        run = _run_gradient(p, mode, clock, history, max_iterations=max_iterations, gtol=gtol, ftol=ftol,
                            measure_cost=measure_cost)
    else:
        run = _run_pattern(p, method, clock, history, max_iterations=max_iterations,
                           pattern_options=pattern_options)
    space, cfg = p.space, p.config
    terms_initial = _terms(p.objective, space, p.x0, run.terms0)
    p_init, p_final = space.as_dict(p.x0, p.base), space.as_dict(run.x_final, p.base)
    pct = {k: [100.0 * (b - a) / a for a, b in zip(p_init[k], p_final[k])] for k in SUSPENSION_PARAMETERS}
    return OptimizationResult(
        method=method, objective_initial=run.f0, objective_final=float(run.f_final), params_initial=p_init,
        params_final=p_final, percent_change=pct, n_iterations=int(run.n_iterations),
        n_simulations=float(run.n_simulations), wall_s=float(clock.search_s), history=history.entries,
        objective=objective, design=design, n_variables=space.n_variables, realizations=p.realizations,
        seed=None if objective == "smooth" else int(cfg.data["roughness"]["seed"] if seed is None else seed),
        n_evaluations=int(run.n_evaluations), grad_cost_ratio=run.grad_cost_ratio, compile_s=float(clock.compile_s),
        message=run.message, terms_initial=terms_initial,
        terms_final=_terms(p.objective, space, run.x_final), config=cfg, design_space=space, solver=p.objective.solver,
        gradient_mode=mode, total_s=clock.total(), metric=metric, tail_s=cfg.tail_s, engine=p.objective.engine,
        engine_info=p.objective.engine_info(),
    )
