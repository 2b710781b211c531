r"""Solving the levitation co-design problem
(:class:`~maglev_jax.studies.optimize.codesign.CoDesignProblem`) by exact gradients or
by pattern search.

Every method searches the same variables: ``u`` in ``[0, 1]^N`` with
``x = lower · (upper/lower)^u`` (logarithmic in the box: the gains' default box spans
a factor 16, and a step in ``u`` is then a relative change of every parameter), the
objective scaled by its value at the start, ``F(u) = f(x)/f(x₀)``.

* **Gradient** (``method="gradient"``, the default): sequential quadratic programming
  (SciPy's SLSQP) on ``u`` with the exact Jacobian of the objective and of every
  constraint, one compiled program giving values and Jacobian (reverse mode through the
  fixed-step runs and the eigenvalues: one forward pass, one backward pass per output).
  The multipliers are recovered at the result from the KKT condition on the free
  variables (:func:`kkt_multipliers`), whose residual is reported.
* **Augmented Lagrangian** (``method="augmented-lagrangian"``; Powell–Hestenes–Rockafellar
  for inequalities)

      L(u; λ, μ) = F(u) + Σ_j [max(0, λ_j + μ (g_j(u) + m))² − λ_j²] / (2μ),

  minimised over the box by :func:`~maglev_jax.studies.optimize.box.minimize_box`
  with exact gradients (reverse mode through the fixed-step runs and through the
  eigenvalues of the stability constraint); after each inner search
  ``λ ← max(0, λ + μ (g + m))``, and ``μ ← 10 μ`` when the largest violation did not
  fall to a quarter.
* **Pattern search** (``method="pattern"``): the faithful GPS of
  :func:`~maglev_jax.studies.optimize.pattern.pattern_search` (opportunistic poll, one
  design at a time) on the exact penalty ``F(u) + ρ Σ_j max(0, g_j(u) + m)``
  (``rho``, default 100: larger than the multipliers the gradient method finds, so that
  the penalty's minimiser is the constrained one).

Every method asks each constraint for a small slack ``m`` (``margin``, default 1e-3:
``g_j + m ≤ 0``), so that its result is strictly feasible. The constraints ``g_j`` are
the smooth upper bounds of
:mod:`~maglev_jax.studies.optimize.constraints`, so a point with every ``g_j ≤ 0`` is
truly feasible. Each method returns the **best feasible point it evaluated** (not its
last iterate), with the constraint values there; ``feasible = False`` and the least
infeasible point when it found none.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np

from ...solvers.fast import fast_jit
from .box import minimize_box
from .codesign import CoDesignProblem
from .pattern import pattern_search

__all__ = ["CODESIGN_METHODS", "CoDesignResult", "solve_codesign"]

CODESIGN_METHODS = ("gradient", "augmented-lagrangian", "pattern")
"""The two solvers of :func:`solve_codesign`."""


@dataclasses.dataclass
class CoDesignResult:
    """Outcome of :func:`solve_codesign`.

    Attributes:
        method: one of :data:`CODESIGN_METHODS`.
        names: the design's labels.
        x0, x: start and best feasible design (physical units).
        objective_initial, objective_final: ``f`` at ``x0`` and ``x``.
        constraints_initial, constraints_final: ``{name: g}`` at ``x0`` and ``x``.
        feasible: whether ``x`` satisfies every constraint.
        growth_rates_initial, growth_rates_final: growth rates at the problem's positions (1/s).
        gap_min_initial, gap_min_final: smallest absolute gap over every run (m).
        current_peak_initial, current_peak_final: largest coil current (A).
        n_evaluations: designs evaluated (gradient: value-and-gradient calls).
        n_iterations: inner iterations (gradient, summed) or polls (pattern).
        n_outer: outer (multiplier) iterations of the gradient method, 1 for pattern search.
        multipliers: ``λ`` of the gradient methods (SQP: from the KKT condition at the
            result), ``None`` for pattern search.
        wall_s: seconds of the search after its first evaluation (compilation excluded).
        total_s: seconds of the whole call (compilation included).
        history: one dict per evaluation: ``evaluation``, ``objective``, ``max_constraint``,
            ``feasible``, ``best_feasible`` (best feasible objective so far, or ``None``).
        message: why the search stopped.
    """

    method: str
    names: list
    x0: np.ndarray
    x: np.ndarray
    objective_initial: float
    objective_final: float
    constraints_initial: dict
    constraints_final: dict
    feasible: bool
    growth_rates_initial: list
    growth_rates_final: list
    gap_min_initial: float
    gap_min_final: float
    current_peak_initial: float
    current_peak_final: float
    n_evaluations: int
    n_iterations: int
    n_outer: int
    multipliers: list | None
    wall_s: float
    total_s: float
    history: list
    message: str

    def to_dict(self, history: bool = False) -> dict:
        """JSON-ready dict (the history only when asked)."""
        out = {k: v for k, v in dataclasses.asdict(self).items() if k != "history"}
        out["x0"], out["x"] = [float(v) for v in self.x0], [float(v) for v in self.x]
        out["params_initial"] = dict(zip(self.names, out["x0"]))
        out["params_final"] = dict(zip(self.names, out["x"]))
        out["objective_change_pct"] = 100.0 * (self.objective_final / self.objective_initial - 1.0)
        if history:
            out["history"] = self.history
        return out


def _map(problem: CoDesignProblem):
    lo, hi = problem.design.lower(), problem.design.upper()
    ratio = np.log(hi / lo)
    to_x = lambda u: jnp.asarray(lo) * jnp.exp(jnp.asarray(ratio) * u)  # noqa: E731
    to_u = lambda x: np.clip(np.log(np.asarray(x, float) / lo) / ratio, 0.0, 1.0)  # noqa: E731
    return to_x, to_u


class _Record:
    """Every evaluated design, the best feasible one and the least infeasible one."""

    def __init__(self, names):
        self.names, self.history = names, []
        self.best = None  # (f, u, terms) of the best feasible point
        self.least = None  # (max g, u, terms) of the least infeasible point
        self._terms = {}

    def at(self, u):
        """The terms evaluated at ``u`` (every point a search accepts was evaluated)."""
        return self._terms[np.asarray(u, float).tobytes()]

    def add(self, u, terms):
        self._terms[np.asarray(u, float).tobytes()] = terms
        f = float(terms["objective"])
        g = np.asarray(terms["constraints"], float)
        gmax = float(np.max(g))
        ok = bool(np.all(g <= 0.0)) and bool(terms["success"]) and np.isfinite(f)
        if ok and (self.best is None or f < self.best[0]):
            self.best = (f, np.array(u, float), terms)
        if not ok and np.isfinite(gmax) and (self.least is None or gmax < self.least[0]):
            self.least = (gmax, np.array(u, float), terms)
        self.history.append({"evaluation": len(self.history) + 1, "objective": f, "max_constraint": gmax,
                             "feasible": ok, "best_feasible": None if self.best is None else self.best[0]})


def solve_codesign(problem: CoDesignProblem, x0=None, *, method: str = "gradient", sigma_min: float | None = None,
                   margin: float = 1e-3,
                   max_iterations: int = 100, max_outer: int = 8, max_inner: int = 25, mu0: float = 10.0,
                   rho: float = 100.0,
                   mesh_tolerance: float = 1e-6, max_evaluations: int | None = None, max_polls: int | None = None,
                   callback=None) -> CoDesignResult:
    """Solve ``problem`` from ``x0`` (default: the base vehicle's design) by ``method``.

    Arguments:
        problem: the :class:`~maglev_jax.studies.optimize.codesign.CoDesignProblem`.
        x0: start design (physical units; inside the box).
        method: ``"gradient"`` (SQP with exact gradients), ``"augmented-lagrangian"``
            or ``"pattern"`` (GPS on the exact penalty); module docstring.
        sigma_min: the stability margin asked (1/s; default the problem's): the growth
            constraint is shifted by the difference, so one problem (one compilation)
            serves a front of margins (:func:`~maglev_jax.studies.optimize.codesign_study.codesign_front`).
        margin: slack ``m`` asked of every constraint (``g_j + m ≤ 0``).
        max_iterations: SLSQP's iteration budget (``"gradient"``).
        max_outer, max_inner, mu0: outer iterations, inner iterations per outer one and
            the first penalty parameter of the augmented Lagrangian.
        rho: the exact penalty's weight (pattern search).
        mesh_tolerance: the pattern search's mesh (and step) tolerance in ``u`` (MATLAB's default 1e-6).
        max_evaluations, max_polls: the pattern search's evaluation and iteration
            budgets (default ``2000 N`` and ``100 N``, MATLAB's).
        callback: called with each history entry.

    Returns:
        :class:`CoDesignResult`.

    Raises:
        ValueError: an unknown ``method``, ``x0`` outside the box, or a start point
            whose objective or constraints are not finite.
    """
    if method not in CODESIGN_METHODS:
        raise ValueError(f"method must be one of {CODESIGN_METHODS}, got {method!r}")
    for name, v, lo in (("margin", margin, 0.0), ("mu0", mu0, 1e-12), ("rho", rho, 1e-12)):
        if not (float(v) >= lo and np.isfinite(float(v))):
            raise ValueError(f"{name} must be a finite number >= {lo}, got {v}")
    t_start = time.perf_counter()
    design = problem.design
    lo, hi = design.lower(), design.upper()
    x0 = design.vector(problem.vehicle) if x0 is None else np.asarray(x0, float)
    if x0.shape != lo.shape or np.any(x0 < lo) or np.any(x0 > hi):
        raise ValueError(f"x0 must be {lo.size} values inside the design's box [{lo}, {hi}], got {x0}")
    to_x, to_u = _map(problem)
    u0 = to_u(x0)
    rec = _Record(design.labels())
    n_g = len(problem.constraint_names)

    progs = _programs(problem)
    delta = np.zeros(n_g)
    if sigma_min is not None:
        if not (float(sigma_min) >= 0.0 and np.isfinite(float(sigma_min))):
            raise ValueError(f"sigma_min must be a finite number >= 0 (1/s), got {sigma_min}")
        delta[list(problem.constraint_names).index("growth")] = float(sigma_min) - problem.sigma_min
    shift = (jnp.asarray(delta), float(margin))

    def start(terms):
        f0 = float(terms["objective"])
        if not (np.isfinite(f0) and f0 > 0 and np.all(np.isfinite(terms["constraints"]))):
            raise ValueError(f"the start design's objective or constraints are not finite (f = {f0}, "
                             f"g = {terms['constraints']})")
        return f0

    if method == "gradient":
        t0, f0, wall0, message, n_iter, lam = _sqp(progs["vj"], shift, start, rec, u0, max_iterations, callback)
        n_outer = 1
    elif method == "augmented-lagrangian":
        t0, f0, wall0, message, n_outer, n_iter, lam = _augmented_lagrangian(
            progs["vg"], shift, start, rec, u0, n_g, margin, max_outer, max_inner, mu0, callback)
    else:
        t0, f0, wall0, message, n_iter = _penalty_pattern(progs["one"], shift, start, rec, u0, rho, mesh_tolerance,
                                                          max_evaluations, max_polls, callback)
        n_outer, lam = 1, None
    n_eval = len(rec.history)
    wall = time.perf_counter() - wall0
    if rec.best is not None:
        f_best, u_best, t_best = rec.best
        feasible = True
    else:
        _, u_best, t_best = rec.least
        f_best, feasible = float(t_best["objective"]), False
        message += "; no feasible design found (the least infeasible one is returned)"
    x_best = np.asarray(to_x(jnp.asarray(u_best)))
    names = list(problem.constraint_names)
    return CoDesignResult(
        method=method, names=design.labels(), x0=x0, x=x_best, objective_initial=f0,
        objective_final=float(t_best["objective"]) if feasible else f_best,
        constraints_initial=dict(zip(names, map(float, t0["constraints"]))),
        constraints_final=dict(zip(names, map(float, t_best["constraints"]))), feasible=feasible,
        growth_rates_initial=[float(v) for v in t0["growth_rates"]],
        growth_rates_final=[float(v) for v in t_best["growth_rates"]],
        gap_min_initial=float(t0["gap_min"]), gap_min_final=float(t_best["gap_min"]),
        current_peak_initial=float(t0["current_peak"]), current_peak_final=float(t_best["current_peak"]),
        n_evaluations=n_eval, n_iterations=int(n_iter), n_outer=int(n_outer),
        multipliers=None if lam is None else [float(v) for v in lam], wall_s=wall,
        total_s=time.perf_counter() - t_start, history=rec.history, message=message)


def _programs(problem: CoDesignProblem) -> dict:
    """The compiled programs of the searches on ``problem``, made once per problem:
    ``one(u, f0, delta, m) -> (F, g + m, terms)`` and ``vg``, the value and gradient in
    ``u`` of the augmented Lagrangian ``(u, λ, μ, f0, delta, m) -> ((L, terms), ∂L/∂u)``
    and ``vj``, the Jacobian of ``(F, g + m)`` in ``u`` with the values,
    ``(u, f0, delta, m) -> (J, (v, terms))`` (``delta`` shifts the constraints,
    ``terms`` holds the shifted ones)."""
    cached = getattr(problem, "_search_programs", None)
    if cached is not None:
        return cached
    to_x, _ = _map(problem)

    def scaled(u, f0, delta, m):
        terms = problem._terms(to_x(u))
        terms = {**terms, "constraints": terms["constraints"] + delta}
        return terms["objective"] / f0, terms["constraints"] + m, terms

    def merit(u, lam, mu, f0, delta, m):
        F, g, terms = scaled(u, f0, delta, m)
        return F + jnp.sum(jnp.square(jnp.maximum(0.0, lam + mu * g)) - lam * lam) / (2.0 * mu), terms

    def values(u, f0, delta, m):
        F, g, terms = scaled(u, f0, delta, m)
        v = jnp.concatenate([F[None], g])
        return v, (v, terms)

    # XLA's CPU options of the fast sweep (solvers/fast/compiler.py): the value-and-Jacobian
    # program of the paper's EMS car (K = 8) compiled in ~10 s instead of ~25 s, its
    # results equal to the last bit (docs/codesign.md)
    progs = {"one": fast_jit(scaled), "vg": fast_jit(jax.value_and_grad(merit, has_aux=True)),
             "vj": fast_jit(jax.jacrev(values, has_aux=True))}
    problem._search_programs = progs
    return progs


def kkt_multipliers(jac, u, active, *, bound_tol=1e-9):
    r"""Multipliers of the active constraints at ``u`` from the KKT condition on the free
    variables, ``∇F + Σ_j λ_j ∇g_j = 0`` with ``λ ≥ 0`` (non-negative least squares), and
    its residual ``‖∇F + Σ_j λ_j ∇g_j‖_∞`` over the free variables: near zero at a KKT
    point (a first-order optimality check of the result).

    Arguments:
        jac: the Jacobian of ``(F, g_1 … g_m)`` in ``u``, ``(1 + m, N)``.
        u: the point in ``[0, 1]^N`` (a variable within ``bound_tol`` of a bound is not free).
        active: which constraints are active, ``(m,)`` booleans.

    Returns:
        ``(λ (m,), residual)``; inactive constraints get 0.
    """
    import scipy.optimize  # on first use

    jac = np.asarray(jac, float)
    gF, G = jac[0], jac[1:]
    u = np.asarray(u, float)
    free = (u > bound_tol) & (u < 1.0 - bound_tol)
    active = np.asarray(active, bool)
    lam = np.zeros(G.shape[0])
    if free.any() and active.any():
        lam[active], _ = scipy.optimize.nnls(G[active][:, free].T, -gF[free])
    res = gF[free] + lam @ G[:, free]
    return lam, float(np.max(np.abs(res))) if res.size else 0.0


def _sqp(vj, shift, start, rec, u0, max_iterations, callback):
    """The gradient method of :func:`solve_codesign`: SciPy's SLSQP on ``u`` with the exact
    Jacobian of the objective and every constraint (module docstring)."""
    import scipy.optimize  # on first use: the command line's start-up does not need it

    cache = {}

    def at(u):
        u = np.asarray(u, float)
        key = u.tobytes()
        if key not in cache:
            J, (v, terms) = jax.device_get(vj(jnp.asarray(u), f0, *shift))
            cache[key] = (np.asarray(v, float), np.asarray(J, float))
            rec.add(u, terms)
            if callback:
                callback(rec.history[-1])
        return cache[key]

    J, (v, t0) = jax.device_get(vj(jnp.asarray(u0), 1.0, *shift))  # compiles
    f0 = start(t0)
    v, J = np.array(v, float), np.array(J, float)
    v[0], J[0] = v[0] / f0, J[0] / f0  # the objective's row scaled: the start is evaluated once
    cache[np.asarray(u0, float).tobytes()] = (v, J)
    rec.add(u0, t0)
    if callback:
        callback(rec.history[-1])
    wall0 = time.perf_counter()
    r = scipy.optimize.minimize(
        lambda u: at(u)[0][0], u0, jac=lambda u: at(u)[1][0], method="SLSQP", bounds=[(0.0, 1.0)] * len(u0),
        constraints=[{"type": "ineq", "fun": lambda u: -at(u)[0][1:], "jac": lambda u: -at(u)[1][1:]}],
        options={"maxiter": int(max_iterations), "ftol": 1e-10})
    v, J = at(r.x)
    lam, resid = kkt_multipliers(J, r.x, np.abs(v[1:]) <= 1e-6)
    msg = f"SLSQP: {r.message} ({r.nit} iterations; KKT residual {resid:.2g} on the free variables)"
    return t0, f0, wall0, msg, int(r.nit), lam


def _augmented_lagrangian(vg, shift, start, rec, u0, n_g, margin, max_outer, max_inner, mu0, callback):
    """The gradient method of :func:`solve_codesign` (module docstring)."""
    lam, mu = np.zeros(n_g), float(mu0)
    u, n_iter, message = u0, 0, ""
    viol_prev, F_prev = np.inf, np.inf

    def call(p):
        (val, terms), grad = jax.device_get(vg(jnp.asarray(p), jnp.asarray(lam), jnp.asarray(mu), jnp.asarray(f0),
                                               *shift))
        rec.add(p, terms)
        if callback:
            callback(rec.history[-1])
        return val, grad

    f0 = 1.0
    (_, t0), _ = jax.device_get(vg(jnp.asarray(u0), jnp.asarray(lam), jnp.asarray(mu), jnp.asarray(f0), *shift))
    f0 = start(t0)  # compiled; the start point's terms
    call(u)
    wall0 = time.perf_counter()
    for n_outer in range(1, int(max_outer) + 1):
        res = minimize_box(call, u, max_iterations=int(max_inner), gtol=1e-6, ftol=1e-9)
        u, n_iter = res["u"], n_iter + res["n_iterations"]
        g = np.asarray(rec.at(u)["constraints"], float) + margin
        viol = float(np.max(np.maximum(g, 0.0)))
        F = float(rec.at(u)["objective"]) / f0
        lam = np.maximum(0.0, lam + mu * g)
        if viol <= 0.0 and abs(F - F_prev) <= 1e-5:
            message = f"feasible, objective settled to 1e-5 after {n_outer} outer iterations"
            break
        if viol > 0.25 * viol_prev:
            mu *= 10.0
        viol_prev, F_prev = viol, F
    else:
        message = f"maximum number of outer iterations ({max_outer}) reached"
    return t0, f0, wall0, message, n_outer, n_iter, lam


def _penalty_pattern(one, shift, start, rec, u0, rho, mesh_tolerance, max_evaluations, max_polls, callback):
    """The pattern search of :func:`solve_codesign` on the exact penalty (module docstring)."""
    t0 = jax.device_get(one(jnp.asarray(u0), 1.0, *shift))[2]
    f0 = start(t0)

    def penalty(p):
        F, g, terms = jax.device_get(one(jnp.asarray(p), f0, *shift))
        rec.add(p, terms)
        if callback:
            callback(rec.history[-1])
        val = float(F) + rho * float(np.sum(np.maximum(0.0, g)))
        return val if np.isfinite(val) and bool(terms["success"]) else np.inf

    penalty(u0)  # compiled above; records the start point
    wall0 = time.perf_counter()
    r = pattern_search(penalty, u0, np.zeros_like(u0), np.ones_like(u0), mesh_tolerance=mesh_tolerance,
                       step_tolerance=mesh_tolerance, max_evaluations=max_evaluations, max_iterations=max_polls)
    return t0, f0, wall0, r.message, r.n_iterations


def codesign_histories(problem: CoDesignProblem, result: CoDesignResult, *, realization: int = 0,
                       n_positions: int = 41) -> dict:
    """What the report draws: the start and the optimum run over one of the problem's
    profiles (the first speed), and their growth rates along the guideway.

    Arguments:
        problem: the problem solved.
        result: its :class:`CoDesignResult`.
        realization: which of the problem's ``K`` profiles.
        n_positions: growth-rate positions from the first to the last of
            :func:`~maglev_jax.studies.optimize.codesign.default_positions`' span.

    Returns:
        ``{"t", "gap_initial", "gap_final", "car_body_accel_initial", "car_body_accel_final"
        (nt, ...), "positions", "growth_initial", "growth_final"}`` as numpy arrays.
    """
    from ...solvers.fast.nonlinear import run_fixed_step
    from ...solvers.stability import stability_along
    from .codesign import default_positions

    V, plan, profiles = problem.runs[0]
    profile = jax.tree_util.tree_map(lambda a: a[int(realization)], profiles)
    pos = default_positions(problem.guideway, problem.vehicle, int(n_positions))
    out = {"positions": pos}
    for which, x in (("initial", result.x0), ("final", result.x)):
        car = problem.design.vehicle(jnp.asarray(x), problem.vehicle)
        r = run_fixed_step(problem.guideway, car, V, profile, plan=plan, tail_s=problem.tail_s)
        out["t"] = np.asarray(r.t)
        out[f"gap_{which}"] = np.asarray(r.levitation["gap"])
        out[f"car_body_accel_{which}"] = np.asarray(r.car_body_accel)
        out[f"growth_{which}"] = np.asarray(stability_along(problem.guideway, car, jnp.asarray(pos)).growth_rate)
    return out


def codesign_config(config, problem: CoDesignProblem, x):
    """The parameter file's :class:`~maglev_jax.io.config.Config` with the design ``x``:
    the gains as ``[levitation]`` values, ``ks``, ``cs`` per frame in ``[suspension]``
    (``simulate``, ``stability`` and ``montecarlo`` accept it).

    Raises:
        ValueError: a design with gains per frame (a parameter file holds one value
            of each gain).
    """
    per = problem.design.as_dict(np.asarray(x, float), problem.vehicle)
    over = {}
    for name, values in per.items():
        if name in ("ks", "cs"):
            over[f"suspension__{name}"] = [float(v) for v in values]
        elif name in problem.design.names:
            if len(set(values)) != 1:
                raise ValueError(f"{name} differs between frames; a parameter file holds one value of each gain")
            over[f"levitation__{name}"] = float(values[0])
    return config.with_overrides(**over)
