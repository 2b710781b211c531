r"""Projected quasi-Newton minimisation over the unit box ``[0, 1]^N``.

The search of :func:`~maglev_jax.studies.optimize.optimize_suspension`'s gradient
method: optax's L-BFGS direction (``optax.scale_by_lbfgs``) on the free variables,
projection onto the box (``optax.projections.projection_box``) and a backtracking
Armijo search along the projection arc,
``u⁺ = P(u + α d)`` with ``f(u⁺) <= f(u) + c gᵀ(u⁺ − u)``.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ...solvers.adaptive import SolverError

__all__ = ["minimize_box"]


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
