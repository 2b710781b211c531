r"""Pareto front of the ride index against a second measure (the peak air-gap
variation or the peak guideway deflection), by a vmapped sweep of weighted sums
``J_w(u) = (1 − w) f_R(u)/f_R(u_0) + w S(u)/S(u_0)`` minimised by projected Adam."""

from __future__ import annotations

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from ...io.config import load_config
from ._choices import check_choice
from .design import DESIGNS, SUSPENSION_PARAMETERS, SuspensionDesign
from .objective import smooth_objective

__all__ = ["pareto_front"]


def pareto_front(config=None, *, secondary="air_gap", n_points=6, n_steps=30, learning_rate=0.05,
                 design="paper", names=SUSPENSION_PARAMETERS, bounds=None, weights=None, solver=None) -> dict:
    r"""Pareto front of the ride index against a second measure, by a vmapped
    sweep of weighted sums.

    For each weight ``w`` (default ``n_points`` values in ``[0, 1]``) the scalarised
    objective ``J_w(u) = (1 − w) f_R(u)/f_R(u_0) + w S(u)/S(u_0)`` (``S`` the peak
    air-gap variation or the peak guideway deflection, ``u`` the design normalised
    to the box) is minimised by ``n_steps`` of projected Adam (``optax.adam``,
    then ``optax.projections.projection_box``); all weights run together under
    one ``jax.vmap``, on the adaptive engine (``engine="diffrax"``: the fast
    engine's step maps are built per design, and this sweep vmaps over the
    designs of every weight). The best iterate of each weight is kept, and the
    points that no other point dominates in ``(f_R, S)`` are flagged.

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
    check_choice("secondary", secondary, ("air_gap", "deflection"))
    check_choice("design", design, DESIGNS)
    cfg = load_config(None) if config is None else config
    obj = smooth_objective(cfg, solver, engine="diffrax")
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
