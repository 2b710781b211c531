r"""Sensitivities of the ride index (eq. 30) and the DAF (eq. 31) to the physical
parameters: ``∂f/∂p`` by reverse-mode differentiation through the solver and the
elasticities ``ε = (p/f) ∂f/∂p``."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ...io.config import load_config
from ...model.vehicle import Suspension
from ...outputs.metrics import ride_index
from ...solvers.adaptive import SolverError, simulate
from .design import SUSPENSION_PARAMETERS

__all__ = ["sensitivities", "sensitivity_table_md"]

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
    """Markdown table of :func:`sensitivities`.

    Arguments:
        rows: the rows of :func:`sensitivities` (at least one).

    Returns:
        Markdown text: value, ``∂f_R/∂p``, its elasticity ``(p/f_R) ∂f_R/∂p``,
        ``∂DAF/∂p`` and its elasticity per parameter.
    """
    lines = [f"Sensitivities at ride index {rows[0]['ride_index']:.6g} m/s^2, DAF {rows[0]['daf']:.5g}", "",
             "| parameter | value | d f_R / d p | elasticity f_R | d DAF / d p | elasticity DAF |",
             "|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['parameter']} | {r['value']:.6g} | {r['d_ride_index']:.4g} | "
                     f"{r['elasticity_ride_index']:+.4f} | {r['d_daf']:.4g} | {r['elasticity_daf']:+.4f} |")
    return "\n".join(lines) + "\n"
