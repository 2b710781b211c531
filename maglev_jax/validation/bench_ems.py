"""Benchmark rows of the electromagnetic levitation (MODEL.md section 8), each beside its
baseline in the same run:

* a single EMS crossing (the paper's car on magnets with a finite current loop, 150 m/s,
  adaptive solver) beside the numpy/scipy reference of the same equations;
* batched rough EMS runs per simulation: the fixed-step engine beside the adaptive solver
  vmapped over realizations;
* a whole 1000-run rough EMS study at 150 m/s (:func:`~maglev_jax.studies.montecarlo.run_study`,
  chunking and statistics included);
* the gradient of the growth rate (Li et al. 2015 case) and of the ride index (a crossing)
  w.r.t. the three controller gains, as a cost ratio to the forward computation.
"""

from __future__ import annotations

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..io.config import Config
from ..model.presets import li2015_case
from ..model.profiles import ProfileGenerator, realization_keys
from ..outputs.metrics import ride_metrics
from ..paper.ems import ems_car
from ..solvers.adaptive import SolverConfig, simulate
from ..solvers.stability import stability
from ..studies.montecarlo import fixed_step_chunk_runner, run_metrics, run_study
from . import reference
from ._timing import timed as _best

__all__ = ["run_ems_benchmark", "print_ems_table"]


def _gains(car, p):
    return eqx.tree_at(lambda c: (c.levitation.gap_gain, c.levitation.velocity_gain, c.levitation.current_gain),
                       car, tuple(p))


def _single(log):
    cfg = Config.from_dict({"levitation": {"type": "ems", "current_gain": 65.0}})
    g, car = cfg.build()
    V = cfg.speed
    f = jax.jit(lambda V: simulate(g, car, V).max_deflection())
    first, best = _best(f, V)
    t = time.perf_counter()
    ref = reference.simulate_reference(cfg.data, rtol=1e-8, atol=1e-12)
    base = time.perf_counter() - t
    err = abs(float(f(V)[0]) - float(np.max(ref["deflection"][:, 0]))) / float(np.max(ref["deflection"][:, 0]))
    log(f"  EMS single crossing: {best * 1e3:.1f} ms (compile {first - best:.1f} s); reference {base:.2f} s; "
        f"peak deflection rel. difference {err:.1e}")
    return {"s_per_sim": best, "compile_s": first - best, "reference_s": base, "rel_diff_peak": err}, cfg, g, car


def _batched(cfg, g, car, quick, log):
    V = cfg.speed
    gen = ProfileGenerator.covering(cfg.psd(), g, car, V, cfg.tail_s)
    rows = []
    for B in ((64,) if quick else (64, 256)):
        run, info = fixed_step_chunk_runner(g, car, V, gen, tail_s=cfg.tail_s)
        keys = realization_keys(0, B)
        first, best = _best(run, keys, repeats=1 if quick else 2)
        rows.append({"engine": "fixed-step", "batch": B, "s_per_sim": best / B, "compile_s": first - best,
                     "n_steps": info["n_steps"]})
        log(f"  EMS fixed-step rough, batch {B}: {best / B * 1e3:.2f} ms/sim ({info['n_steps']} steps)")
    B = 4 if quick else 16
    fn = jax.jit(jax.vmap(lambda k: run_metrics(g, car, V, k, gen, tail_s=cfg.tail_s,
                                                solver=SolverConfig(rtol=1e-6, atol=1e-9))["ride_index"]))
    first, best = _best(fn, realization_keys(0, B), repeats=1)
    rows.append({"engine": "diffrax (rtol 1e-6)", "batch": B, "s_per_sim": best / B, "compile_s": first - best,
                 "n_steps": None})
    log(f"  EMS diffrax rough, batch {B}: {best / B * 1e3:.1f} ms/sim")
    return rows, gen


def _study(cfg, g, car, gen, quick, log):
    n = 128 if quick else 1000
    t = time.perf_counter()
    res = run_study(g, car, [cfg.speed], n, gen, chunk_size=256 if not quick else 64, progress=False,
                    tail_s=cfg.tail_s)
    wall = time.perf_counter() - t
    st = res.stats[0]
    log(f"  EMS study, {n} rough runs at {cfg.speed:g} m/s: {wall:.1f} s whole study; {st['n_contact']} contacts "
        f"({st['contact_fraction']:.1%}), {st['n_failed']} failed")
    return {"n_runs": n, "wall_s": wall, "n_contact": st["n_contact"], "contact_fraction": st["contact_fraction"],
            "n_failed": st["n_failed"]}


def _gradients(log):
    g, car, X = li2015_case(65.0)
    p0 = jnp.array([5500.0, 50.0, 65.0])
    fwd = jax.jit(lambda p: stability(g, _gains(car, p), X).growth_rate)
    grad = jax.jit(jax.grad(lambda p: stability(g, _gains(car, p), X).growth_rate))
    _, t_f = _best(fwd, p0)
    _, t_g = _best(grad, p0)
    gc = Config.from_dict({"guideway": {"n_modes": 6}, "simulation": {"tail_s": 0.2}})
    gw, _ = gc.build()
    car_e = ems_car(current_gain=65.0)
    q0 = jnp.stack([car_e.levitation.gap_gain, car_e.levitation.velocity_gain, car_e.levitation.current_gain])
    ride = lambda p: ride_metrics(simulate(gw, _gains(car_e, p), 150.0, tail_s=0.2))["ride_index"]  # noqa: E731
    rf, rg = jax.jit(ride), jax.jit(jax.grad(ride))
    _, r_f = _best(rf, q0, repeats=2)
    _, r_g = _best(rg, q0, repeats=2)
    log(f"  gradients w.r.t. (k_P, k_D, k_I): growth rate {t_g / t_f:.2f}x its forward ({t_f * 1e3:.1f} ms); "
        f"ride index {r_g / r_f:.2f}x a forward crossing ({r_f * 1e3:.0f} ms)")
    return {"growth_rate_forward_s": t_f, "growth_rate_grad_over_forward": t_g / t_f,
            "ride_forward_s": r_f, "ride_grad_over_forward": r_g / r_f}


def run_ems_benchmark(quick: bool = False, log=print) -> dict:
    """Every EMS measurement of the module docstring; the figures as a dict."""
    log("EMS levitation ...")
    single, cfg, g, car = _single(log)
    batched, gen = _batched(cfg, g, car, quick, log)
    return {"single": single, "batched": batched, "study": _study(cfg, g, car, gen, quick, log),
            "gradients": _gradients(log)}


def print_ems_table(res: dict, log=print):
    """Human-readable summary of :func:`run_ems_benchmark`."""
    s = res["single"]
    log(f"\nEMS single crossing (paper car, k_I = 65 V/A, 150 m/s, adaptive): {s['s_per_sim'] * 1e3:.1f} ms/sim, "
        f"compile {s['compile_s']:.1f} s; numpy/scipy reference {s['reference_s']:.2f} s "
        f"({s['reference_s'] / s['s_per_sim']:.0f}x); peak rel. difference {s['rel_diff_peak']:.1e}")
    log("| EMS rough runs | batch | ms/sim | steps | compile s |")
    log("|---|---|---|---|---|")
    for e in res["batched"]:
        log(f"| {e['engine']} | {e['batch']} | {e['s_per_sim'] * 1e3:.2f} | {e['n_steps'] or ''} | "
            f"{e['compile_s']:.1f} |")
    st = res["study"]
    log(f"EMS study: {st['n_runs']} rough runs in {st['wall_s']:.1f} s (contacts {st['n_contact']}, "
        f"{st['contact_fraction']:.1%}; failed {st['n_failed']})")
    gr = res["gradients"]
    log(f"gradient w.r.t. the gains: growth rate {gr['growth_rate_grad_over_forward']:.2f}x forward, ride index "
        f"{gr['ride_grad_over_forward']:.2f}x forward")
