"""Benchmark: maglev-jax against the scipy baseline on the paper's case, in one run.

The case is the paper's: two spans, 10 modes, one 6-DOF car at 150 m/s, default
window (crossing + 0.5 s). Every figure is measured in this process (float32 in a
child process, since JAX's 64-bit switch is global):

* baseline: ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-8) with a vectorised
  numpy right-hand side (:mod:`maglev_jax.validation.reference`), one run after another;
* maglev-jax single runs after compilation for several solver settings, with the
  relative error of the peak deflection and the car-body RMS acceleration against a
  tight reference (scipy DOP853 at rtol 1e-12);
* batched Monte Carlo runs (``vmap`` over roughness realizations) for a range of
  batch sizes, float64 and float32;
* reverse- and forward-mode gradients of the ride index with respect to the four
  suspension parameters, against the cost of a forward run;
* compile time, peak memory, and the cost as modes, spans, cars and duration grow;
* the arithmetic floor: XLA's operation count of one right-hand-side evaluation ×
  evaluations per run, over this machine's measured rate for the same kind of
  (transcendental-heavy, vectorised) code.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from . import reference
from ._timing import timed as _timed
from .bench_ems import print_ems_table, run_ems_benchmark
from ..io.config import Config
from ..model.coupling import CoupledSystem
from ..outputs.metrics import ride_index, rms
from ..model.profiles import ProfileGenerator, realization_key, realization_keys
from ..solvers.adaptive import SolverConfig, simulate
from ..solvers.fast import build_maps, lapack_threads, run_fast, run_maps, step_plan
from ..model.irregularity import PeriodicProfile, periodic_profile
from ..model.presets import paper_car, paper_suspension
from ..studies.montecarlo import fast_chunk_runner

__all__ = ["run_benchmark", "print_table"]

_FAST = {
    "tsit5 rtol 1e-8 (default)": dict(),
    "dopri8 rtol 1e-8": dict(method="dopri8", rtol=1e-8, atol=1e-12),
    "dopri8 rtol 1e-10": dict(method="dopri8", rtol=1e-10, atol=1e-14),
    "tsit5 fixed dt 5e-4": dict(dt=5e-4),
    "tsit5 fixed dt 2e-4": dict(dt=2e-4),
}


def _peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _machine_rate(n=1 << 22, repeats=5):
    """Measured flop rate of vectorised transcendental-heavy code (sin, exp, fma) on
    this machine, in flop/s as XLA counts them."""
    x = jnp.linspace(0.0, 10.0, n)
    f = jax.jit(lambda x: jnp.sin(1.1 * x) * jnp.exp(-0.01 * x) + jnp.cos(0.9 * x) * x)
    flops = f.lower(x).compile().cost_analysis()
    flops = (flops[0] if isinstance(flops, list) else flops).get("flops", 0.0)
    _, t = _timed(f, x, repeats=repeats)
    return flops / t, flops


def _rhs_flops(g, car, speed):
    sys_ = CoupledSystem(g, car, speed)
    st = sys_.initial_state()
    on = sys_.on_guideway(0.5)
    c = jax.jit(lambda t, y: sys_.vector_field(t, y, on)).lower(0.1, st).compile().cost_analysis()
    return (c[0] if isinstance(c, list) else c).get("flops", 0.0)


def _stages(method):
    return {"tsit5": 6, "dopri5": 6, "dopri8": 12}[method]


def run_benchmark(quick: bool = False, log=print) -> dict:
    """Run every measurement; return the figures as a dict (``--json`` prints it)."""
    cfg = Config.from_dict({})
    g, car = cfg.build()
    V = cfg.speed
    out = {"machine": {"cpu_count": os.cpu_count(), "devices": [str(d) for d in jax.devices()],
                       "jax": jax.__version__, "backend": jax.default_backend()}, "quick": quick}

    # --- baseline and tight reference --------------------------------------------------
    log("baseline: scipy solve_ivp DOP853 rtol 1e-8, vectorised numpy RHS ...")
    n_base = 1 if quick else 3
    t = time.perf_counter()
    for _ in range(n_base):
        base = reference.simulate_reference(cfg.data, rtol=1e-8, atol=1e-12)
    baseline_s = (time.perf_counter() - t) / n_base
    tight = reference.simulate_reference(cfg.data, rtol=1e-12, atol=1e-16, t_eval=base["t"])
    ref_peak = float(np.max(tight["deflection"][:, 0]))
    ref_rms = float(np.sqrt(np.trapezoid(tight["car_body_accel"][:, 0] ** 2, tight["t"]) / tight["t"][-1]))
    out["baseline_s_per_sim"] = baseline_s
    out["baseline_nfev"] = int(base["nfev"])
    out["baseline_rel_error"] = abs(float(np.max(base["deflection"][:, 0])) - ref_peak) / ref_peak

    # --- single runs -------------------------------------------------------------------
    singles = []
    for label, kw in (list(_FAST.items())[:3] if quick else _FAST.items()):
        solver = SolverConfig(**kw)
        f = jax.jit(lambda V, solver=solver: simulate(g, car, V, solver=solver))
        first, best = _timed(f, V)
        r = f(V)
        peak = float(jnp.max(r.deflection[:, 0]))
        arms = float(rms(r.car_body_accel[:, 0], r.t))
        singles.append({"config": label, "compile_s": first - best, "s_per_sim": best,
                        "n_steps": int(r.n_steps),
                        "rel_error_peak": abs(peak - ref_peak) / ref_peak,
                        "rel_error_rms": abs(arms - ref_rms) / ref_rms})
        log(f"  single {label}: {best * 1e3:.1f} ms, compile {first - best:.1f} s, "
            f"err {singles[-1]['rel_error_peak']:.1e}")
    out["single"] = singles
    out["compile_s"] = singles[0]["compile_s"]

    # --- arithmetic floor -----------------------------------------------------------
    rate, _ = _machine_rate()
    flops_rhs = _rhs_flops(g, car, V)
    best_single = min(singles, key=lambda e: e["s_per_sim"])
    method = _FAST[best_single["config"]].get("method", "tsit5")
    n_rhs = best_single["n_steps"] * _stages(method)
    floor_s = flops_rhs * n_rhs / rate
    out["floor"] = {"flops_per_rhs": flops_rhs, "rhs_per_sim": n_rhs, "machine_flop_s": rate,
                    "floor_s_per_sim": floor_s, "config": best_single["config"]}

    # --- batched Monte Carlo (float64 here, float32 in a child process) ---------------
    out["batched"] = _batched(quick, log)
    out["batched_f64_rtol1e-5"] = _batched(quick, log, dict(rtol=1e-5, atol=1e-9, n_save=1001), "f64 rtol 1e-5",
                                           ref_peak=out["batched"][0]["ref_peak_m"])
    ref_rough = out["batched"][0]["ref_peak_m"]
    f32 = _float32_child(quick, log)
    for e in f32:  # float32 runs against the float64 tight reference of the same profile
        e["ref_peak_m"] = ref_rough
        e["rel_error_peak"] = abs(e["peak_first_m"] - ref_rough) / ref_rough
    out["batched_f32"] = f32
    best_b = min(out["batched"], key=lambda e: e["s_per_sim"])
    out["batched_s_per_sim"] = best_b["s_per_sim"]
    out["speedup_vs_baseline"] = baseline_s / best_b["s_per_sim"]
    out["floor"]["ratio_to_floor"] = best_b["s_per_sim"] / floor_s
    out["rel_error"] = {"single": {e["config"]: e["rel_error_peak"] for e in singles},
                        "batched_f64": best_b.get("rel_error_peak"),
                        "batched_f32": min(f32, key=lambda e: e["s_per_sim"]).get("rel_error_peak") if f32 else None}

    # --- gradients ---------------------------------------------------------------------
    out["gradients"] = _gradients(g, car, V, log)

    # --- scaling -------------------------------------------------------------------------
    out["scaling"] = _scaling(quick, log)

    # --- the fast engine (maglev_jax.solvers.fast) --------------------------------------------
    with lapack_threads(1):  # the maps' small LAPACK solves: OpenBLAS threads only wait (solvers/fast/threads.py)
        fast = _fast_section(quick, log, baseline_s)
    out["fast"] = fast
    out["diffrax_batched_s_per_sim"] = out["batched_s_per_sim"]
    best_f = min(fast["batched"], key=lambda e: e["s_per_sim"])
    out["batched_s_per_sim"] = best_f["s_per_sim"]
    out["speedup_vs_baseline"] = baseline_s / best_f["s_per_sim"]
    out["study_1000_speedup_vs_baseline"] = fast["study_1000"]["speedup_vs_baseline"]
    out["grad_over_forward"] = fast["gradients"]["reverse_over_forward"]
    out["compile_s"] = max(fast["compile_s"].values())
    out["rel_error"]["fast_batched_f64"] = best_f["rel_error_peak"]
    out["rel_error"]["fast_batched_f32"] = fast["f32"][0]["rel_error_peak"] if fast["f32"] else None
    out["floor"]["fast"] = fast["floor"]
    out["ems"] = run_ems_benchmark(quick, log)
    out["peak_rss_mb"] = _peak_rss_mb()
    return out


def _mc_setup(dtype_note=""):
    cfg = Config.from_dict({})
    g, car = cfg.build()
    gen = ProfileGenerator.covering(cfg.psd(), g, car, cfg.speed, cfg.tail_s)
    return cfg, g, car, gen


def _batched(quick, log, solver_kw=None, label="f64", ref_peak=None):
    cfg, g, car, gen = _mc_setup()
    # the interpolated profile is C¹, so the forcing is only continuous: Tsit5 copes far
    # better than Dopri8 there (measured 0.5 s vs 2.1 s per rough run at rtol 1e-8)
    solver = SolverConfig(**(solver_kw or dict(rtol=1e-8, atol=1e-12, n_save=1001)))
    tight = SolverConfig(rtol=1e-11, atol=1e-15, n_save=1001)

    def one(k, s):
        r = simulate(g, car, cfg.speed, irregularity=gen(k), solver=s)
        return jnp.max(r.deflection[:, 0]), ride_index(r), r.success

    sizes = [1, 16] if quick else [1, 16, 64]
    rows = []
    keys_all = realization_keys(0, max(sizes))
    for n in sizes:
        f = jax.jit(jax.vmap(lambda k: one(k, solver)))
        keys = keys_all[:n]
        t = time.perf_counter()
        jax.block_until_ready(f(keys))
        first = time.perf_counter() - t
        t = time.perf_counter()
        peak, ri, ok = jax.block_until_ready(f(keys))
        dt = time.perf_counter() - t
        if ref_peak is None and label == "f64":
            ref_peak = float(jax.jit(lambda k: one(k, tight))(keys_all[0])[0])
        err = abs(float(peak[0]) - ref_peak) / ref_peak if ref_peak is not None else None
        rows.append({"batch": n, "s_per_sim": dt / n, "compile_s": first - dt, "rel_error_peak": err,
                     "peak_first_m": float(peak[0]), "ref_peak_m": ref_peak, "all_ok": bool(np.all(ok))})
        log(f"  batched {label} n={n}: {dt / n * 1e3:.1f} ms/sim" + (f", err {err:.1e}" if err is not None else ""))
    return rows


def _float32_child(quick, log):
    env = dict(os.environ, MAGLEV_JAX_X64="0")
    code = ("import json,sys; from maglev_jax.validation.bench import _batched; "
            f"print('@@' + json.dumps(_batched({quick!r}, lambda m: print(m, file=sys.stderr), "
            "dict(rtol=1e-5, atol=1e-9, n_save=1001), 'f32')))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    for line in p.stderr.splitlines():
        if line.startswith("  batched"):
            log(line)
    for line in p.stdout.splitlines():
        if line.startswith("@@"):
            return json.loads(line[2:])
    log(f"  float32 run failed: {p.stderr[-500:]}")
    return []


def _gradients(g, car, V, log):
    def ride(p, adjoint):
        sus = paper_suspension(kp=p[0], cp=p[1], ks=p[2], cs=p[3])
        solver = SolverConfig(adjoint=adjoint)
        return ride_index(simulate(g, paper_car(suspension=sus), V, solver=solver))

    p0 = jnp.array([2.95e7, 537500.0, 170300.0, 21150.0])
    fwd = jax.jit(lambda p: ride(p, "reverse"))
    rev = jax.jit(jax.grad(lambda p: ride(p, "reverse")))
    jfw = jax.jit(jax.jacfwd(lambda p: ride(p, "forward")))
    _, t_f = _timed(fwd, p0)
    c_r, t_r = _timed(rev, p0)
    c_j, t_j = _timed(jfw, p0, repeats=1)
    log(f"  gradient: forward run {t_f * 1e3:.0f} ms, reverse {t_r * 1e3:.0f} ms ({t_r / t_f:.2f}x), "
        f"forward-mode 4 params {t_j * 1e3:.0f} ms ({t_j / t_f:.2f}x)")
    return {"forward_s": t_f, "reverse_s": t_r, "forward_mode_s": t_j, "reverse_over_forward": t_r / t_f,
            "forward_mode_over_forward": t_j / t_f, "reverse_compile_s": c_r - t_r}


def _scaling(quick, log):
    rows = []
    solver = SolverConfig(method="dopri8", rtol=1e-8, atol=1e-12, n_save=1001)
    cases = ([("modes", m, {"guideway": {"n_modes": m}}) for m in (5, 10, 20, 40)]
             + [("spans", n, {"guideway": {"n_spans": n}}) for n in (1, 2, 4, 8)]
             + [("cars", n, {"vehicle": {"n_cars": n}}) for n in (1, 2, 4, 8)]
             + [("tail_s", t, {"simulation": {"tail_s": t}}) for t in (0.5, 2.0, 5.0)])
    if quick:
        cases = [c for c in cases if c[1] in (5, 10, 1, 2, 0.5, 2.0)]
    for name, value, user in cases:
        cfg = Config.from_dict(user)
        g, car = cfg.build()
        f = jax.jit(lambda V, g=g, car=car, cfg=cfg: simulate(g, car, V, tail_s=cfg.tail_s, solver=solver))
        first, best = _timed(f, cfg.speed, repeats=2)
        r = f(cfg.speed)
        window = float(r.t[-1])
        rows.append({"vary": name, "value": value, "s_per_sim": best, "compile_s": first - best,
                     "n_steps": int(r.n_steps), "window_s": window,
                     "us_per_step": best / max(int(r.n_steps), 1) * 1e6})
        log(f"  scaling {name}={value}: {best * 1e3:.1f} ms, {int(r.n_steps)} steps, window {window:.2f} s")
    return rows


# ---------------------------------------------------------------------------
# fast engine
# ---------------------------------------------------------------------------


def _fast_setup():
    cfg, g, car, gen = _mc_setup()
    return cfg, g, car, gen, fast_chunk_runner


def _gemm_rate(rows, cols, batch=1024, steps=2000, repeats=3):
    """Flop rate of this machine on the engine's kernel: a scan of
    ``(rows × cols) @ (cols × batch)`` products (XLA's own count)."""
    M = jnp.full((steps, rows, cols), 1e-3)
    x0 = jnp.ones((cols, batch))

    def run(M, x):
        def st(x, m):  # the product feeds the next step, like the state does
            y = m @ x
            return (jnp.concatenate([y, x[: cols - rows]]) if rows < cols else y[:cols]), None
        return jax.lax.scan(st, x, M)[0]

    f = jax.jit(run)
    _, t = _timed(f, M, x0, repeats=repeats)
    return 2.0 * rows * cols * batch * steps / t


def _fast_reference(g, car, V, profile, tail):
    r = simulate(g, car, V, irregularity=profile, tail_s=tail,
                 solver=SolverConfig(rtol=1e-12, atol=1e-16, n_save=20001))
    return float(r.max_deflection()[0]), float(ride_index(r))


def _fast_batched(quick, log, sizes=None):
    """Batched rough Monte Carlo with the fast engine, as run_study runs it."""
    cfg, g, car, gen, runner = _fast_setup()
    t = time.perf_counter()
    run, info = runner(g, car, cfg.speed, gen, tail_s=cfg.tail_s)
    maps_s = time.perf_counter() - t
    sizes = sizes or ([1, 64, 256] if quick else [1, 16, 64, 256, 1024, 4096])
    keys_all = realization_keys(0, max(sizes))
    rows = []
    for n in sizes:
        keys = keys_all[:n]
        t = time.perf_counter()
        jax.block_until_ready(run(keys))
        first = time.perf_counter() - t
        reps = 3 if n <= 64 else 2
        best = np.inf
        for _ in range(reps):
            t = time.perf_counter()
            res = jax.block_until_ready(run(keys))
            best = min(best, time.perf_counter() - t)
        rows.append({"batch": n, "s_per_sim": best / n, "compile_s": first - best,
                     "all_ok": bool(np.all(res["success"])), "peak_first_m": float(res["max_deflection_m"][0, 0]),
                     "ride_first": float(res["ride_index"][0])})
        log(f"  fast batched n={n}: {best / n * 1e3:.3f} ms/sim (first call {first:.1f} s)")
    return rows, info, maps_s


def _fast_f32_child(quick, log, coef_path):
    env = dict(os.environ, MAGLEV_JAX_X64="0")
    code = ("import json,sys; from maglev_jax.validation.bench import _fast_f32_entry; "
            f"print('@@' + json.dumps(_fast_f32_entry({quick!r}, {str(coef_path)!r})))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    for line in p.stdout.splitlines():
        if line.startswith("@@"):
            return json.loads(line[2:])
    log(f"  float32 fast run failed: {p.stderr[-800:]}")
    return []


def _fast_f32_entry(quick, coef_path):
    """Child-process part of the float32 measurement: timings of the batched runs,
    and the peak of realization 0 from its float64 coefficients cast to float32."""
    rows, info, _ = _fast_batched(quick, lambda m: print(m, file=sys.stderr), sizes=[64, 256] if quick else [256, 1024])
    z = np.load(coef_path)
    cfg, g, car, gen, _ = _fast_setup()
    plan = step_plan(g, car, info["dx_m"] * (1 + 1e-12), tail_s=cfg.tail_s, max_speed=cfg.speed)
    maps = jax.jit(lambda: build_maps(g, car, cfg.speed, tail_s=cfg.tail_s, plan=plan))()
    prof = PeriodicProfile(jnp.asarray(z["coef_re"], jnp.float32), jnp.asarray(z["coef_im"], jnp.float32),
                           float(z["period"]), int(z["m0"]))
    o = jax.jit(run_maps)(maps, prof)
    for r in rows:
        r["peak_m"] = float(o["max_deflection_m"][0])
        r["ride"] = float(o["ride_index"])
    return rows


def _fast_study(g, car, V, tail, gen, plan, baseline_s, n_runs=1000, chunk=250, repeats=3):
    """A 1000-run study at one speed as ``run_study`` runs it once compiled: the maps
    built, the runs in chunks of ``chunk`` (best of ``repeats``), against the baseline.

    Returns:
        Dict: ``s`` (maps and runs), ``maps_s``, ``n_chunks``, ``chunk``,
        ``speedup_vs_baseline`` (``n_runs · baseline_s / s``).
    """
    run, _ = fast_chunk_runner(g, car, V, gen, tail_s=tail)
    build = jax.jit(lambda V: build_maps(g, car, V, tail_s=tail, plan=plan))
    keys = realization_keys(0, n_runs)
    chunks = [keys[i:i + chunk] for i in range(0, n_runs, chunk)]
    jax.block_until_ready(build(V))
    for k in {c.shape[0]: c for c in chunks}.values():  # compile every chunk size
        jax.block_until_ready(run(k))
    best, maps_best = np.inf, np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(build(V))
        t_maps = time.perf_counter() - t
        for k in chunks:
            jax.block_until_ready(run(k))
        best, maps_best = min(best, time.perf_counter() - t), min(maps_best, t_maps)
    return {"s": best, "maps_s": maps_best, "n_chunks": len(chunks), "chunk": chunk, "n_runs": n_runs,
            "speedup_vs_baseline": n_runs * baseline_s / best}


def _fast_section(quick, log, baseline_s):
    log("fast engine (fixed Gauss-Legendre gl6 steps in position, shared step maps, metrics in the scan) ...")
    cfg, g, car, gen, runner = _fast_setup()
    V, tail = cfg.speed, cfg.tail_s
    res = {"compile_s": {}}

    # single smooth runs: end to end (maps + run), and with the maps prebuilt
    plan = step_plan(g, car, 0.05, tail_s=tail, max_speed=V)
    eff_tail = plan.tail_duration(V, tail)
    f_all = jax.jit(lambda V: run_fast(g, car, V, tail_s=tail, plan=plan))
    first, best = _timed(f_all, V)
    maps = jax.jit(lambda V: build_maps(g, car, V, tail_s=tail, plan=plan))(V)
    f_run = jax.jit(run_maps)
    first_r, best_r = _timed(f_run, maps)
    o = f_run(maps)
    ref_peak, ref_ride = _fast_reference(g, car, V, None, eff_tail)
    res["single"] = {"s_per_sim": best, "s_per_sim_maps_prebuilt": best_r, "n_steps": plan.n_steps,
                     "dx_m": plan.uniform_h, "rel_error_peak": abs(float(o["max_deflection_m"][0]) / ref_peak - 1),
                     "rel_error_ride": abs(float(o["ride_index"]) / ref_ride - 1)}
    res["compile_s"]["single"] = first - best
    log(f"  fast single smooth: {best * 1e3:.1f} ms end to end, {best_r * 1e3:.2f} ms with maps prebuilt, "
        f"{plan.n_steps} steps, peak err {res['single']['rel_error_peak']:.1e}")

    # batched rough runs, float64
    rows, info, maps_s = _fast_batched(quick, log)
    res["compile_s"]["batched"] = max(r["compile_s"] for r in rows)
    res["maps_s"] = maps_s
    res["info"] = info
    # accuracy: realization 0 against a tight adaptive solution on the same profile
    k0 = realization_key(0, 0)
    plan_mc = step_plan(g, car, info["dx_m"] * (1 + 1e-12), tail_s=tail, max_speed=V)
    n_fft = 1 << int(np.ceil(np.log2(plan_mc.n_steps + int(round(float(np.max(plan_mc.offsets)) / plan_mc.uniform_h))
                                      + 2)))
    period = n_fft * plan_mc.uniform_h
    prof0 = periodic_profile(k0, cfg.psd(), period)
    ref_peak_r, ref_ride_r = _fast_reference(g, car, V, prof0, info["tail_s"])
    for r in rows:
        r["rel_error_peak"] = abs(r["peak_first_m"] / ref_peak_r - 1)
        r["rel_error_ride"] = abs(r["ride_first"] / ref_ride_r - 1)
        r["speedup_vs_baseline"] = baseline_s / r["s_per_sim"]
    res["batched"] = rows
    # the step maps again, compiled: what each further study at this speed and parameter set pays
    build = jax.jit(lambda V: build_maps(g, car, V, tail_s=tail, plan=plan_mc))
    _, res["maps_build_s"] = _timed(build, V)
    per_sim = min(r["s_per_sim"] for r in rows if r["batch"] <= 1024)
    res["study_1000_s_estimate"] = maps_s + 1000 * per_sim
    res["study_1000_compiled_s_estimate"] = res["maps_build_s"] + 1000 * per_sim
    log(f"  fast step maps: {maps_s:.2f} s with compilation, {res['maps_build_s']:.3f} s compiled; a 1000-run study "
        f"{res['study_1000_s_estimate']:.2f} s ({res['study_1000_compiled_s_estimate']:.2f} s compiled) = "
        f"{1000 * baseline_s / res['study_1000_compiled_s_estimate']:.0f}x the baseline per run, maps included")
    st = res["study_1000"] = _fast_study(g, car, V, tail, gen, plan_mc, baseline_s)
    log(f"  fast 1000-run study, measured (maps built and {st['n_chunks']} chunks of {st['chunk']} runs, compiled): "
        f"{st['s']:.3f} s (maps {st['maps_s']:.3f} s) = {st['speedup_vs_baseline']:.0f}x the baseline per run")

    # float32, in a child process (the 64-bit switch is global)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "coef.npz")
        np.savez(path, coef_re=np.asarray(prof0.coef_re), coef_im=np.asarray(prof0.coef_im), period=period,
                 m0=prof0.m0)
        f32 = _fast_f32_child(quick, log, path)
    for r in f32:
        r["rel_error_peak"] = abs(r["peak_m"] / ref_peak_r - 1)
        r["rel_error_ride"] = abs(r["ride"] / ref_ride_r - 1)
        log(f"  fast batched float32 n={r['batch']}: {r['s_per_sim'] * 1e3:.3f} ms/sim, peak err "
            f"{r['rel_error_peak']:.1e}")
    res["f32"] = f32

    # gradients of the ride index with respect to the four suspension parameters
    def ride(p):
        sus = paper_suspension(kp=p[0], cp=p[1], ks=p[2], cs=p[3])
        return run_fast(g, paper_car(suspension=sus), V, tail_s=tail, plan=plan)["ride_index"]

    p0 = jnp.array([2.95e7, 537500.0, 170300.0, 21150.0])
    fwd = jax.jit(ride)
    rev = jax.jit(jax.grad(ride))
    jfw = jax.jit(jax.jacfwd(ride))
    _, t_f = _timed(fwd, p0)
    c_r, t_r = _timed(rev, p0)
    c_j, t_j = _timed(jfw, p0)
    res["gradients"] = {"forward_s": t_f, "reverse_s": t_r, "forward_mode_s": t_j, "reverse_over_forward": t_r / t_f,
                        "forward_mode_over_forward": t_j / t_f, "reverse_compile_s": c_r - t_r}
    res["compile_s"]["gradient"] = c_r - t_r
    log(f"  fast gradient: forward {t_f * 1e3:.1f} ms, reverse {t_r * 1e3:.1f} ms ({t_r / t_f:.2f}x), "
        f"forward mode {t_j * 1e3:.1f} ms ({t_j / t_f:.2f}x)")

    # arithmetic floor of the batched run: the one matrix product per step and the FFTs
    rows_m, cols_m = int(maps.M.shape[1]), int(maps.M.shape[2])
    K = int(info["n_steps"])
    n_nodes = 5
    flops_step = 2.0 * rows_m * cols_m
    flops_fft = 2 * (n_nodes - 1) * 2.5 * n_fft * np.log2(n_fft)
    flops = K * flops_step + flops_fft
    rate = _gemm_rate(rows_m, cols_m)
    best_b = min(rows, key=lambda r: r["s_per_sim"])
    res["floor"] = {"flops_per_sim": flops, "flops_per_step": flops_step, "flops_fft": flops_fft, "n_steps": K,
                    "gemm_shape": [rows_m, cols_m], "machine_flop_s": rate, "floor_s_per_sim": flops / rate,
                    "ratio_to_floor": best_b["s_per_sim"] / (flops / rate)}
    log(f"  fast floor: {flops:.3g} flop/sim at {rate:.3g} flop/s -> {flops / rate * 1e3:.3f} ms; best batched "
        f"{best_b['s_per_sim'] * 1e3:.3f} ms = {res['floor']['ratio_to_floor']:.1f}x")

    # scaling: end-to-end single smooth runs and batched rough runs (batch 64) at the default step
    res["scaling"] = _fast_scaling(quick, log)
    return res


def _fast_scaling(quick, log):
    cases = ([("modes", m, {"guideway": {"n_modes": m}}) for m in (5, 10, 20, 30, 40)]
             + [("spans", n, {"guideway": {"n_spans": n}}) for n in (1, 2, 4, 8)]
             + [("cars", n, {"vehicle": {"n_cars": n}}) for n in (1, 2, 4, 8)]
             + [("tail_s", t, {"simulation": {"tail_s": t}}) for t in (0.5, 2.0, 5.0)])
    if quick:
        cases = [c for c in cases if c[1] in (5, 10, 1, 2, 0.5)]
    rows = []
    for name, value, user in cases:
        cfg = Config.from_dict(user)
        g, car = cfg.build()
        V = cfg.speed
        try:
            gen = ProfileGenerator.covering(cfg.psd(), g, car, V, cfg.tail_s)
            run, info = fast_chunk_runner(g, car, V, gen, tail_s=cfg.tail_s)
            plan = step_plan(g, car, info["dx_m"] * (1 + 1e-12), tail_s=cfg.tail_s, max_speed=V)
            f = jax.jit(lambda V, g=g, car=car, cfg=cfg, plan=plan: run_fast(g, car, V, tail_s=cfg.tail_s, plan=plan))
            first, best = _timed(f, V, repeats=2)
            keys = jax.random.split(jax.random.PRNGKey(0), 64)
            jax.block_until_ready(run(keys))
            t1 = time.perf_counter()
            jax.block_until_ready(run(keys))
            tb = (time.perf_counter() - t1) / 64
            window = float(np.sum(np.diff(plan.x)) / V + plan.tail_duration(V, cfg.tail_s))
            rows.append({"vary": name, "value": value, "s_per_sim": best, "compile_s": first - best,
                         "n_steps": plan.n_steps, "window_s": window, "batched_s_per_sim": tb,
                         "us_per_step": best / plan.n_steps * 1e6, "profile": info["profile"].split(",")[0]})
            log(f"  fast scaling {name}={value}: single {best * 1e3:.1f} ms, batched {tb * 1e3:.3f} ms/sim, "
                f"{plan.n_steps} steps")
        except ValueError as e:
            rows.append({"vary": name, "value": value, "error": str(e)})
            log(f"  fast scaling {name}={value}: {e}")
    return rows


def print_table(res: dict, log=print):
    """Human-readable summary of :func:`run_benchmark`'s figures."""
    log(f"\nmachine: {res['machine']['cpu_count']} cores, {res['machine']['backend']}, jax {res['machine']['jax']}")
    log(f"baseline (scipy DOP853 rtol 1e-8): {res['baseline_s_per_sim']:.3f} s/sim, "
        f"{res['baseline_nfev']} RHS evaluations, peak error {res['baseline_rel_error']:.1e}")
    log("| configuration | ms/sim | speed-up | steps | compile s | peak rel. err | RMS rel. err |")
    log("|---|---|---|---|---|---|---|")
    for e in res["single"]:
        log(f"| single, {e['config']} | {e['s_per_sim'] * 1e3:.1f} | {res['baseline_s_per_sim'] / e['s_per_sim']:.0f}x"
            f" | {e['n_steps']} | {e['compile_s']:.1f} | {e['rel_error_peak']:.1e} | {e['rel_error_rms']:.1e} |")
    for tag in ("batched", "batched_f64_rtol1e-5", "batched_f32"):
        for e in res[tag]:
            log(f"| {tag.replace('_', ' ')} rough, batch {e['batch']} | {e['s_per_sim'] * 1e3:.2f} | "
                f"{res['baseline_s_per_sim'] / e['s_per_sim']:.0f}x | | {e['compile_s']:.1f} | "
                f"{e['rel_error_peak']:.1e} | |")
    fl = res["floor"]
    log(f"arithmetic floor: {fl['flops_per_rhs']:.0f} flop/RHS x {fl['rhs_per_sim']} RHS = "
        f"{fl['flops_per_rhs'] * fl['rhs_per_sim']:.3g} flop/sim at {fl['machine_flop_s']:.3g} flop/s "
        f"-> {fl['floor_s_per_sim'] * 1e3:.2f} ms/sim; best batched is {fl['ratio_to_floor']:.1f}x the floor")
    gr = res["gradients"]
    log(f"gradient of the ride index (4 suspension parameters): reverse {gr['reverse_over_forward']:.2f}x a "
        f"forward run, forward mode {gr['forward_mode_over_forward']:.2f}x")
    log("| vary | value | ms/sim | steps | µs/step | window s | compile s |")
    log("|---|---|---|---|---|---|---|")
    for e in res["scaling"]:
        log(f"| {e['vary']} | {e['value']} | {e['s_per_sim'] * 1e3:.1f} | {e['n_steps']} | {e['us_per_step']:.1f} | "
            f"{e['window_s']:.2f} | {e['compile_s']:.1f} |")
    if "fast" in res:
        fa = res["fast"]
        si = fa["single"]
        log(f"\nfast engine: single smooth {si['s_per_sim'] * 1e3:.1f} ms end to end "
            f"({si['s_per_sim_maps_prebuilt'] * 1e3:.2f} ms with maps prebuilt), {si['n_steps']} steps, "
            f"peak err {si['rel_error_peak']:.1e}; step maps for the study {fa['maps_s']:.2f} s "
            f"({fa.get('maps_build_s', float('nan')):.3f} s compiled)")
        if "study_1000" in fa:
            st = fa["study_1000"]
            log(f"1000-run study (maps built, {st['n_chunks']} chunks of {st['chunk']}, compiled): {st['s']:.3f} s "
                f"= {st['speedup_vs_baseline']:.0f}x the baseline per run, maps included")
        log("| fast batched rough | ms/sim | speed-up vs baseline | first call s | peak rel. err | ride rel. err |")
        log("|---|---|---|---|---|---|")
        for e in fa["batched"]:
            log(f"| float64, batch {e['batch']} | {e['s_per_sim'] * 1e3:.3f} | {e['speedup_vs_baseline']:.0f}x | "
                f"{e['compile_s']:.1f} | {e['rel_error_peak']:.1e} | {e['rel_error_ride']:.1e} |")
        for e in fa["f32"]:
            log(f"| float32, batch {e['batch']} | {e['s_per_sim'] * 1e3:.3f} | "
                f"{res['baseline_s_per_sim'] / e['s_per_sim']:.0f}x | {e['compile_s']:.1f} | "
                f"{e['rel_error_peak']:.1e} | {e['rel_error_ride']:.1e} |")
        fl = fa["floor"]
        log(f"fast floor: {fl['flops_per_sim']:.3g} flop/sim ({fl['n_steps']} steps x {fl['flops_per_step']:.0f} "
            f"+ FFT {fl['flops_fft']:.3g}) at {fl['machine_flop_s']:.3g} flop/s -> {fl['floor_s_per_sim'] * 1e3:.3f} "
            f"ms/sim; best batched is {fl['ratio_to_floor']:.1f}x the floor")
        gr = fa["gradients"]
        log(f"fast gradient of the ride index: reverse {gr['reverse_over_forward']:.2f}x a forward run, "
            f"forward mode {gr['forward_mode_over_forward']:.2f}x")
        log("| vary | value | single ms | batched ms/sim | steps | window s | compile s |")
        log("|---|---|---|---|---|---|---|")
        for e in fa["scaling"]:
            if "error" in e:
                log(f"| {e['vary']} | {e['value']} | {e['error']} | | | | |")
                continue
            log(f"| {e['vary']} | {e['value']} | {e['s_per_sim'] * 1e3:.1f} | {e['batched_s_per_sim'] * 1e3:.3f} | "
                f"{e['n_steps']} | {e['window_s']:.2f} | {e['compile_s']:.1f} |")
        log(f"headline: batched {res['batched_s_per_sim'] * 1e3:.3f} ms/sim = {res['speedup_vs_baseline']:.0f}x the "
            f"baseline; gradient {res['grad_over_forward']:.2f}x forward; compile up to {res['compile_s']:.1f} s")
    if "ems" in res:
        print_ems_table(res["ems"], log)
    log(f"peak memory (RSS): {res['peak_rss_mb']:.0f} MB")
