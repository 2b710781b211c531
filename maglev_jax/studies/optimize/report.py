"""Reports of a suspension optimisation: the Table 5 comparison, the re-simulation
of the initial and the optimised suspension, and the response reductions of the
paper's Figs. 21 and 22."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ...model.presets import TABLE5_OPTIMIZED
from ...model.profiles import realization_key
from ...outputs.metrics import rms, ride_index
from ...solvers.adaptive import SolverError, simulate
from ._choices import check_choice
from .result import OptimizationResult

__all__ = ["optimization_table_md", "resimulate", "response_reductions"]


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
    """Simulate the optimised configuration with the initial or the final suspension,
    by the adaptive solver whatever engine evaluated the objective (its histories
    make the before/after figures).

    Smooth objective: the smooth guideway; rough objective: realization 0 of the
    seed of the configuration's generator (the profile ``maglev-jax simulate``
    uses; the fast engine's rough objective draws periodic profiles of the same PSD
    instead). Same solver, probes and tail.

    Arguments:
        result: an :class:`OptimizationResult`.
        which: ``"initial"`` or ``"final"``.

    Returns:
        The :class:`~maglev_jax.outputs.response.Response`.
    """
    check_choice("which", which, ("initial", "final"))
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
    initial values (positive = less): ``100 (1 − m_final / m_initial)``.

    Arguments:
        resp_initial, resp_final: the :class:`~maglev_jax.outputs.response.Response`
            with the initial and the final suspension (e.g. from :func:`resimulate`).

    Returns:
        Dict of percentages: ``car_end_accel_peak_pct``, ``car_body_accel_peak_pct``,
        ``car_body_accel_rms_pct``, ``max_deflection_pct`` and ``ride_index_pct``.
    """
    def red(a, b):
        return 100.0 * (1.0 - float(b) / float(a))

    def end_peak(r):
        return np.max(np.abs(np.asarray(r.car_end_accel)))

    def cg_rms(r):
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
