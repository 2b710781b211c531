r"""Studies around a levitation co-design optimum: the front of comfort against the
stability margin, and the sensitivities of the optimum.

* :func:`codesign_front`: the optimum for each required margin ``σ_min`` (the growth
  rate at most ``−σ_min`` everywhere), each solve started from the previous optimum;
  comfort is bought with margin along this curve.
* :func:`codesign_scan`: the problem's terms on a grid of designs (is anything in the box
  feasible at all?).
* :func:`codesign_sensitivities`: at a design, the gradient of the objective and of
  every constraint with respect to every parameter (reverse mode through the runs and
  the eigenvalues), as elasticities ``(x/f) ∂f/∂x``; with the multipliers of the
  gradient method, ``∂f*/∂b_j = −λ_j f₀`` is the first-order change of the optimal
  objective when constraint ``j`` is relaxed by ``b_j`` (``g_j ≤ b_j``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ...solvers.fast import fast_jit
from .codesign import CoDesignProblem
from .codesign_search import CoDesignResult, solve_codesign

__all__ = ["codesign_front", "codesign_scan", "codesign_sensitivities"]


def codesign_front(problem: CoDesignProblem, sigma_mins, *, x0=None, method: str = "gradient", **kwargs) -> list:
    """Optimal objective against the required stability margin.

    Arguments:
        problem: the problem (its other constraints unchanged).
        sigma_mins: the margins ``σ_min`` (1/s), solved in the order given.
        x0: the first solve's start (default the base vehicle's design).
        method: as :func:`~maglev_jax.studies.optimize.codesign_search.solve_codesign`.
        **kwargs: passed to it.

    Returns:
        One dict per margin: ``sigma_min``, ``objective``, ``feasible``, ``growth_max``
        (the largest growth rate at the problem's positions, 1/s), ``x`` and ``result``
        (the :class:`~maglev_jax.studies.optimize.codesign_search.CoDesignResult`).
    """
    out, start = [], x0
    for s in sigma_mins:
        r = solve_codesign(problem, start, method=method, sigma_min=float(s), **kwargs)
        out.append({"sigma_min": float(s), "objective": r.objective_final, "feasible": r.feasible,
                    "growth_max": max(r.growth_rates_final), "x": [float(v) for v in r.x], "result": r})
        if r.feasible:
            start = r.x
    return out


def codesign_sensitivities(problem: CoDesignProblem, x, result: CoDesignResult | None = None) -> dict:
    """Gradients and elasticities of the objective and the constraints at ``x``.

    Arguments:
        problem: the problem.
        x: the design (physical units).
        result: the gradient method's result at ``x``, for its multipliers (optional).

    Returns:
        ``{"names", "objective", "d_objective" (∂f/∂x), "elasticity" ((x/f) ∂f/∂x),
        "constraints" {name: g}, "d_constraints" {name: ∂g/∂x}, "multipliers" {name: λ}
        (or ``None``), "d_optimum_d_relaxation" {name: −λ f₀} (or ``None``)}``.
    """
    x = np.asarray(x, float)
    jac, val = (np.asarray(a) for a in jax.device_get(_values_and_jacobian(problem)(jnp.asarray(x))))
    names = list(problem.constraint_names)
    f, df = float(val[0]), jac[0]
    out = {"names": problem.design.labels(), "objective": f, "d_objective": df.tolist(),
           "elasticity": (x * df / f).tolist(),
           "constraints": dict(zip(names, map(float, val[1:]))),
           "d_constraints": {n: jac[1 + k].tolist() for k, n in enumerate(names)},
           "multipliers": None, "d_optimum_d_relaxation": None}
    if result is not None and result.multipliers is not None:
        lam = dict(zip(names, result.multipliers))
        out["multipliers"] = lam
        out["d_optimum_d_relaxation"] = {n: -v * result.objective_initial for n, v in lam.items()}
    return out


def _values_and_jacobian(problem: CoDesignProblem):
    """``x -> (J, v)``: the objective and the constraints ``v = (f, g_1 … g_m)`` at the
    design ``x`` (physical units) and their Jacobian in ``x``, from one compiled program
    (the values are the reverse pass's own forward values), made once per problem."""
    cached = getattr(problem, "_sensitivity_program", None)
    if cached is None:
        def values(v):
            t = problem._terms(v)
            out = jnp.concatenate([t["objective"][None], t["constraints"]])
            return out, out

        cached = fast_jit(jax.jacrev(values, has_aux=True))
        problem._sensitivity_program = cached
    return cached


def codesign_scan(problem: CoDesignProblem, factors: dict, x0=None) -> list:
    """The objective and the constraints on the grid ``x0 · factors`` (every combination).

    Arguments:
        problem: the problem.
        factors: ``{label: factors}`` for some of the design's labels; the others stay at ``x0``.
        x0: the grid's centre (default the base vehicle's design).

    Returns:
        One dict per design, the feasible ones first, then by the largest constraint:
        ``x``, ``objective``, ``constraints`` {name: g}, ``max_constraint``, ``feasible``.

    Raises:
        ValueError: a label that is not one of the design's.
    """
    import itertools

    labels = problem.design.labels()
    bad = [k for k in factors if k not in labels]
    if bad:
        raise ValueError(f"factors: {bad} are not design labels {labels}")
    x0 = problem.design.vector(problem.vehicle) if x0 is None else np.asarray(x0, float)
    keys = list(factors)
    rows = []
    for combo in itertools.product(*(factors[k] for k in keys)):
        x = np.array(x0, float)
        for k, f in zip(keys, combo):
            x[labels.index(k)] *= float(f)
        t = jax.device_get(problem.terms(jnp.asarray(x)))
        g = np.asarray(t["constraints"], float)
        rows.append({"x": [float(v) for v in x], "objective": float(t["objective"]),
                     "constraints": dict(zip(problem.constraint_names, map(float, g))),
                     "max_constraint": float(np.max(g)), "feasible": bool(np.all(g <= 0.0) and t["success"])})
    return sorted(rows, key=lambda r: (not r["feasible"], r["max_constraint"]))
