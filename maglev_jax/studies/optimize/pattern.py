"""Generalized pattern search (GPS) for box-bounded minimisation.

A derivative-free optimiser that follows MATLAB's Global Optimization Toolbox
``patternsearch`` with its classic defaults (``PollMethod='GPSPositiveBasis2N'``,
``UseCompletePoll=false``, ``InitialMeshSize=1``, ``MeshExpansionFactor=2``,
``MeshContractionFactor=0.5``, ``MeshTolerance=1e-6``, ``StepTolerance=1e-6``,
``FunctionTolerance=1e-6``, ``MaxIterations=100*N``, ``MaxFunctionEvaluations=2000*N``).

The search runs in variables normalised to the box,
``u = (x - lower) / (upper - lower)`` in ``[0, 1]^N``, so one mesh size serves
every coordinate whatever its physical units.

>>> import numpy as np
>>> from maglev_jax.studies.optimize import pattern_search
>>> r = pattern_search(lambda x: float(np.sum((x - 0.3) ** 2)), [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0])
>>> np.allclose(r.x, 0.3, atol=1e-5)
True
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

__all__ = ["PatternSearchResult", "pattern_search"]


@dataclasses.dataclass
class PatternSearchResult:
    """Outcome of :func:`pattern_search`.

    Attributes:
        x: best point found, in physical units, shape ``(N,)``.
        fun: objective value at ``x``.
        n_iterations: number of poll iterations performed.
        n_evaluations: number of objective evaluations (the start point included;
            poll points outside the box are neither evaluated nor counted).
        message: which stopping test ended the search.
        history: one dict per iteration, starting with iteration 0 (the start point),
            with keys ``"iteration"``, ``"fun"`` (best value after the iteration),
            ``"mesh_size"`` (mesh size after the expansion/contraction of the
            iteration), ``"x"`` (best point, physical units), ``"n_evaluations"``
            (cumulative count) and ``"success"`` (whether the poll improved).
    """

    x: np.ndarray
    fun: float
    n_iterations: int
    n_evaluations: int
    message: str
    history: list[dict]


def _as_vector(name: str, value) -> np.ndarray:
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name} must be a 1-D array of numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a 1-D array of numbers, got {value!r}") from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} must have at least one entry")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"{name} must be finite, got {name}[{bad[0]}] = {arr[bad[0]]}")
    return arr


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value}")
    return value


def _check_count(name: str, value, default: int) -> int:
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a positive integer, got {value!r}")
    if not np.isfinite(value) or int(value) != value or int(value) < 1:
        raise ValueError(f"{name} must be a positive integer, got {value}")
    return int(value)


@dataclasses.dataclass(frozen=True)
class _Settings:
    """The checked mesh factors, tolerances and budgets of one search."""

    initial_mesh_size: float
    expansion: float
    contraction: float
    mesh_tolerance: float
    step_tolerance: float
    function_tolerance: float
    max_iterations: int
    max_evaluations: int


def _checked_box(fun, x0, lower, upper) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(x0, lower, upper)`` as float vectors, after the shape, callability, bound
    order and start-point tests of :func:`pattern_search` (in that order)."""
    lower = _as_vector("lower", lower)
    upper = _as_vector("upper", upper)
    x0 = _as_vector("x0", x0)
    if lower.shape != upper.shape:
        raise ValueError(f"lower and upper must have the same shape, got {lower.shape} and {upper.shape}")
    if x0.shape != lower.shape:
        raise ValueError(f"x0 must have the same shape as lower and upper, got {x0.shape} and {lower.shape}")
    if not callable(fun):
        raise TypeError(f"fun must be callable, got {type(fun).__name__}")
    bad = np.flatnonzero(~(lower < upper))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"lower must be strictly less than upper element-wise, got lower[{i}] = {lower[i]} "
                         f">= upper[{i}] = {upper[i]}")
    bad = np.flatnonzero(~((x0 >= lower) & (x0 <= upper)))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"x0 must lie inside [lower, upper], got x0[{i}] = {x0[i]} outside "
                         f"[{lower[i]}, {upper[i]}]")
    return x0, lower, upper


def _checked_settings(n, initial_mesh_size, expansion, contraction, mesh_tolerance, step_tolerance,
                      function_tolerance, max_iterations, max_evaluations, batch_fun) -> _Settings:
    """The :class:`_Settings` of a search in ``n`` variables (budgets default to
    ``100 n`` iterations and ``2000 n`` evaluations), after the factor, tolerance,
    budget and ``batch_fun`` tests of :func:`pattern_search` (in that order)."""
    initial_mesh_size = _check_positive("initial_mesh_size", initial_mesh_size)
    expansion = _check_positive("expansion", expansion)
    if expansion < 1.0:
        raise ValueError(f"expansion must be >= 1, got {expansion}")
    contraction = _check_positive("contraction", contraction)
    if contraction >= 1.0:
        raise ValueError(f"contraction must be < 1, got {contraction}")
    mesh_tolerance = _check_positive("mesh_tolerance", mesh_tolerance)
    step_tolerance = _check_positive("step_tolerance", step_tolerance)
    function_tolerance = _check_positive("function_tolerance", function_tolerance)
    max_iterations = _check_count("max_iterations", max_iterations, 100 * n)
    max_evaluations = _check_count("max_evaluations", max_evaluations, 2000 * n)
    if batch_fun is not None and not callable(batch_fun):
        raise ValueError("batch_fun must be callable or None")
    return _Settings(initial_mesh_size, expansion, contraction, mesh_tolerance, step_tolerance,
                     function_tolerance, max_iterations, max_evaluations)


def _stop_message(mesh: float, iteration: int, n_eval: int, s: _Settings) -> str:
    """The message of the first budget or mesh test that stops the search before
    a poll, in MATLAB's order; ``""`` to go on."""
    if mesh < s.mesh_tolerance:
        return f"mesh size {mesh:.3g} below mesh_tolerance {s.mesh_tolerance:.3g}"
    if iteration >= s.max_iterations:
        return f"maximum number of iterations ({s.max_iterations}) reached"
    if n_eval >= s.max_evaluations:
        return f"maximum number of function evaluations ({s.max_evaluations}) reached"
    return ""


def _poll(trial: np.ndarray, f: float, evaluate: Callable, batch: Callable | None, complete: bool):
    """One poll of the feasible points ``trial`` (normalised units) around the
    current point of value ``f``.

    Returns:
        ``(u_new, f_new, n)``: the accepted point (``None`` when none is strictly
        lower than ``f``), its value (``f`` when none) and the evaluations spent.
    """
    if complete and len(trial):
        if batch is not None:
            values = np.asarray(batch(trial), dtype=float).reshape(-1)
            if values.shape[0] != trial.shape[0]:
                raise ValueError(f"batch_fun returned {values.shape[0]} values for {trial.shape[0]} points")
        else:
            values = np.array([evaluate(p) for p in trial])
        best = int(np.argmin(np.where(np.isnan(values), np.inf, values)))
        if values[best] < f:
            return trial[best], float(values[best]), len(trial)
        return None, f, len(trial)
    n = 0
    for p in trial:
        value = evaluate(p)
        n += 1
        if value < f:
            return p, value, n
    return None, f, n


def _update(u, f, u_new, f_new, mesh: float, s: _Settings):
    """The point, value and mesh size after a poll, and the convergence test.

    A successful poll (``u_new`` not ``None``) moves to ``u_new`` and multiplies
    the mesh by ``expansion``; it has converged when the step
    ``‖u_new − u‖₂ < step_tolerance`` and ``|f − f_new| < function_tolerance ·
    max(1, |f_new|)``. An unsuccessful one multiplies the mesh by ``contraction``.

    Returns:
        ``(u, f, mesh, converged)``.
    """
    if u_new is None:
        return u, f, mesh * s.contraction, False
    step = float(np.linalg.norm(u_new - u))
    df = abs(f - f_new)
    converged = step < s.step_tolerance and df < s.function_tolerance * max(1.0, abs(f_new))
    return u_new, f_new, mesh * s.expansion, converged


def pattern_search(
    fun: Callable[[np.ndarray], float],
    x0,
    lower,
    upper,
    *,
    initial_mesh_size: float = 1.0,
    expansion: float = 2.0,
    contraction: float = 0.5,
    mesh_tolerance: float = 1e-6,
    step_tolerance: float = 1e-6,
    function_tolerance: float = 1e-6,
    max_iterations: int | None = None,
    max_evaluations: int | None = None,
    complete_poll: bool = False,
    batch_fun: Callable[[np.ndarray], np.ndarray] | None = None,
    callback: Callable[[dict], None] | None = None,
) -> PatternSearchResult:
    """Minimise ``fun`` over the box ``[lower, upper]`` by generalized pattern search.

    Algorithm (MATLAB ``patternsearch``, classic GPS with the 2N positive basis):

    1. Normalise: ``u = (x - lower) / (upper - lower)``; the mesh lives in ``u``.
    2. Each iteration polls the points ``u + m * d`` for the directions
       ``d = +e_1, ..., +e_N, -e_1, ..., -e_N`` (``GPSPositiveBasis2N``), with
       ``m`` the current mesh size. Poll points outside ``[0, 1]^N`` are
       infeasible: they are dropped, neither evaluated nor counted.
    3. Opportunistic polling (default, ``UseCompletePoll=false``): the poll stops
       at the first point whose value is strictly lower than the current one.
       With ``complete_poll=True`` all feasible poll points are evaluated and the
       best one is taken if it is strictly lower (the first in poll order on ties).
    4. A successful poll moves to the new point and multiplies the mesh size by
       ``expansion``; an unsuccessful one multiplies it by ``contraction``.
    5. Stopping tests, in MATLAB's order: mesh size below ``mesh_tolerance``;
       iteration count reaching ``max_iterations``; evaluation count reaching
       ``max_evaluations``; and, after a successful poll, a step (Euclidean norm in
       normalised units) below ``step_tolerance`` together with a change in
       ``f`` below ``function_tolerance * max(1, |f|)``.

    Arguments:
        fun: objective, called as ``fun(x)`` with a float array of shape ``(N,)``
            and returning a scalar.
        x0: start point, shape ``(N,)``, inside ``[lower, upper]``.
        lower, upper: finite bounds, shape ``(N,)``, with ``lower < upper``.
        initial_mesh_size: initial mesh size in normalised units (``InitialMeshSize``).
        expansion: mesh expansion factor after a successful poll, ``>= 1``
            (``MeshExpansionFactor``).
        contraction: mesh contraction factor after an unsuccessful poll, in
            ``(0, 1)`` (``MeshContractionFactor``).
        mesh_tolerance: stop when the mesh size falls below it (``MeshTolerance``).
        step_tolerance: step part of the convergence test (``StepTolerance``).
        function_tolerance: function part of the convergence test (``FunctionTolerance``).
        max_iterations: iteration budget, default ``100 * N`` (``MaxIterations``).
        max_evaluations: evaluation budget, default ``2000 * N``
            (``MaxFunctionEvaluations``); a poll is cut short when it is reached.
        complete_poll: evaluate every feasible poll point (``UseCompletePoll``).
        batch_fun: optional vectorised objective taking an array ``(k, N)`` and
            returning ``k`` values (e.g. a ``jax.vmap``-ed ``fun``). With
            ``complete_poll=True`` each poll set is evaluated in one call
            (``UseVectorized``); it gives the same result as ``fun``. Ignored for
            opportunistic polling, which is sequential by nature.
        callback: optional, called with each history entry (the start point
            first) as soon as it is recorded, e.g. to report progress.

    Returns:
        A :class:`PatternSearchResult` with the best point, its value, the
        iteration and evaluation counts, the stopping message and the history.

    Raises:
        TypeError: ``fun`` not callable, non-numeric bounds or budgets.
        ValueError: on mismatched shapes, ``lower >= upper``, ``x0`` outside the
            box, non-positive tolerances or factors, bad budgets, or a
            non-finite ``fun(x0)``; the message names the offending parameter.
    """
    x0, lower, upper = _checked_box(fun, x0, lower, upper)
    n = x0.size
    s = _checked_settings(n, initial_mesh_size, expansion, contraction, mesh_tolerance, step_tolerance,
                          function_tolerance, max_iterations, max_evaluations, batch_fun)
    width = upper - lower

    def to_x(u: np.ndarray) -> np.ndarray:
        # Clip guards against round-off pushing a point a hair outside the box.
        return np.clip(lower + u * width, lower, upper)

    def evaluate(u: np.ndarray) -> float:
        return float(np.asarray(fun(to_x(u))))

    def record(entry: dict) -> None:
        history.append(entry)
        if callback is not None:
            callback(entry)

    batch = None if batch_fun is None else (lambda trial: batch_fun(to_x(trial)))
    directions = np.concatenate([np.eye(n), -np.eye(n)])
    u = np.clip((x0 - lower) / width, 0.0, 1.0)
    f = evaluate(u)
    if not np.isfinite(f):
        raise ValueError(f"fun(x0) must be finite, got {f}")
    n_eval, mesh, iteration, history = 1, s.initial_mesh_size, 0, []
    record({"iteration": 0, "fun": f, "mesh_size": mesh, "x": to_x(u), "n_evaluations": n_eval, "success": False})
    while not (message := _stop_message(mesh, iteration, n_eval, s)):
        iteration += 1
        trial = u + mesh * directions
        feasible = np.all((trial >= 0.0) & (trial <= 1.0), axis=1)
        u_new, f_new, spent = _poll(trial[feasible][: s.max_evaluations - n_eval], f, evaluate, batch,
                                    complete_poll)
        n_eval += spent
        success = u_new is not None
        u, f, mesh, converged = _update(u, f, u_new, f_new, mesh, s)
        record({"iteration": iteration, "fun": f, "mesh_size": mesh, "x": to_x(u), "n_evaluations": n_eval,
                "success": success})
        if converged:
            message = (f"step below step_tolerance {s.step_tolerance:.3g} and change in f below "
                       f"function_tolerance {s.function_tolerance:.3g}")
            break
    return PatternSearchResult(
        x=to_x(u), fun=f, n_iterations=iteration, n_evaluations=n_eval, message=message, history=history
    )
