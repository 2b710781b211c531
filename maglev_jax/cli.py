"""Command-line interface: ``maglev-jax <command> [options]``.

Every error in the input (flags, parameter file) prints one line on stderr
and exits with code 2; nothing prints a traceback for bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from .solve import SolverError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors."""

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(2, f"maglev-jax: error: {message}\n")


class InputError(Exception):
    """Bad user input: reported in one line with exit code 2."""


def _add_common(p):
    p.add_argument("--params", metavar="FILE", help="TOML parameter file (missing keys: the paper's values)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="DIR", help="write results (npz, JSON, plots) into DIR")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="maglev-jax", description="Differentiable maglev vehicle–guideway simulator.")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"maglev-jax {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("simulate", help="one crossing of the guideway")
    _add_common(p)
    p.add_argument("--spans", type=int, metavar="N", help="number of spans (overrides guideway.n_spans)")
    p.add_argument("--speed", type=float, metavar="V", help="speed in m/s (overrides simulation.speed)")
    p.add_argument("--modes", type=int, metavar="N", help="beam modes (overrides guideway.n_modes)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("montecarlo", help="roughness Monte Carlo over speeds x realizations")
    _add_common(p)
    p.add_argument("--speeds", metavar="LIST", help="comma-separated speeds in m/s (default: simulation.speed)")
    p.add_argument("--realizations", type=int, default=100, metavar="N", help="profiles per speed (100)")
    p.add_argument("--seed", type=int, metavar="S", help="random seed (overrides roughness.seed)")
    p.add_argument("--chunk-size", type=int, default=16, metavar="C", help="runs per saved chunk (16)")
    p.add_argument("--resume", action="store_true", help="continue the study found in --out")
    p.add_argument("--histories", action="store_true",
                   help="also keep every run's deflection and car-body acceleration histories (runs.npz)")
    p.set_defaults(func=cmd_montecarlo)

    p = sub.add_parser("sweep", help="speed sweep: max/static deflection and DAF per midspan")
    _add_common(p)
    p.add_argument("--spans", default=None, metavar="LIST", help="span counts, e.g. 1,2 (default: guideway.n_spans)")
    p.add_argument("--speeds", default="25:150:5", metavar="SPEC",
                   help="start:stop:step or a comma-separated list in m/s (default 25:150:5)")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("optimize", help="optimise the suspension for ride comfort (paper section 5.4)")
    _add_common(p)
    p.add_argument("--method", choices=("gradient", "pattern", "pattern-vmap"), default="gradient",
                   help="gradients through the solver, or MATLAB-style pattern search (opportunistic, or complete "
                        "poll in one vmapped call); default gradient")
    p.add_argument("--objective", choices=("smooth", "rough"), default="smooth",
                   help="ride index on the smooth guideway, or its mean over rough realizations (default smooth)")
    p.add_argument("--realizations", type=int, default=4, metavar="K",
                   help="rough realizations, fixed keys of roughness.seed (4)")
    p.add_argument("--design", choices=("paper", "per-frame"), default="paper",
                   help="four parameters shared by all frames, or four per frame (default paper)")
    p.add_argument("--max-iterations", type=int, default=None, metavar="N", help="iteration budget")
    p.set_defaults(func=cmd_optimize)

    p = sub.add_parser("bench", help="benchmark against the scipy baseline (see BENCHMARKS.md)")
    p.add_argument("--quick", action="store_true", help="fewer configurations and smaller batches")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.set_defaults(func=cmd_bench)
    return parser


def _load(args, **overrides):
    from .config import load_config

    try:
        cfg = load_config(args.params)
        cfg = cfg.with_overrides(**overrides)
        cfg.build()
    except (ValueError, TypeError) as e:
        raise InputError(str(e)) from None
    return cfg


def cmd_simulate(args) -> int:
    import jax

    from .plots import plot_response
    from .solve import ensure_success, simulate
    from .summary import probe_names, save_response, simulation_summary

    cfg = _load(args, guideway__n_spans=args.spans, simulation__speed=args.speed, guideway__n_modes=args.modes)
    guideway, vehicle = cfg.build()
    solver = cfg.solver()
    t0 = time.perf_counter()
    profile = None
    if cfg.rough:  # realization 0 of roughness.seed, the same profile as a Monte Carlo run's first
        profile = cfg.profile_generator()(jax.random.fold_in(jax.random.PRNGKey(cfg.data["roughness"]["seed"]), 0))
    run = jax.jit(lambda g, v, V, tail, prof: simulate(g, v, V, tail_s=tail, probes=cfg.probes, solver=solver,
                                                      irregularity=prof))
    resp = ensure_success(jax.block_until_ready(run(guideway, vehicle, cfg.speed, cfg.tail_s, profile)), solver)
    wall = time.perf_counter() - t0
    default_probes = cfg.probes is None
    summary = simulation_summary(resp, guideway, cfg.data["vehicle"]["type"], default_probes)
    summary["wall_s"] = wall
    if args.out:
        save_response(resp, args.out, summary, cfg.to_toml())
        names = probe_names(int(resp.probes.shape[0]), default_probes)
        plot_response(resp, f"{args.out}/response.png",
                      title=f"{cfg.data['vehicle']['type']}, {guideway.n_spans} span(s), V = {cfg.speed:g} m/s",
                      probe_labels=[f"{n} (x = {float(p):.2f} m)" for n, p in zip(names, resp.probes)])
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print_summary(summary)
        if args.out:
            print(f"wrote {args.out}/response.npz, summary.json, params.toml, response.png")
    return 0


def _parse_speeds(text, default):
    if text is None:
        return [default]
    try:
        speeds = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"--speeds must be a comma-separated list of numbers in m/s, got {text!r}") from None
    if not speeds or not all(v > 0 and v < float("inf") for v in speeds):
        raise InputError(f"--speeds must list positive, finite speeds in m/s, got {text!r}")
    return speeds


def cmd_montecarlo(args) -> int:
    import numpy as np

    from . import __version__
    from .montecarlo import run_study
    from .summary import probe_names

    cfg = _load(args, roughness__seed=args.seed)
    if args.realizations < 1:
        raise InputError(f"--realizations must be an integer >= 1, got {args.realizations}")
    if args.chunk_size < 1:
        raise InputError(f"--chunk-size must be an integer >= 1, got {args.chunk_size}")
    if args.resume and not args.out:
        raise InputError("--resume needs --out DIR (the directory of the interrupted study)")
    speeds = _parse_speeds(args.speeds, cfg.speed)
    try:
        for v in speeds:
            cfg.with_overrides(simulation__speed=v)
    except (ValueError, TypeError) as e:
        raise InputError(str(e)) from None
    guideway, vehicle = cfg.build()
    gen = cfg.profile_generator(max(speeds))
    seed = cfg.data["roughness"]["seed"]
    names = probe_names(len(cfg.probes) if cfg.probes is not None else guideway.n_spans, cfg.probes is None)
    identity = {"parameters": json.loads(json.dumps(cfg.data))}
    try:
        res = run_study(guideway, vehicle, speeds, args.realizations, gen, seed=seed, tail_s=cfg.tail_s,
                        probes=cfg.probes, solver=cfg.solver(), chunk_size=args.chunk_size, out_dir=args.out,
                        resume=args.resume, identity=identity, progress=True, histories=args.histories)
    except ValueError as e:
        raise InputError(str(e)) from None
    except KeyboardInterrupt:
        where = f"; finished chunks are in {args.out}, rerun with --resume" if args.out else ""
        print(f"maglev-jax: interrupted{where}", file=sys.stderr)
        return 130
    for entry in res.stats:
        entry["max_deflection_m"] = dict(zip(names, entry["max_deflection_m"].values()))
    out = {"speeds_m_s": speeds, "n_realizations": args.realizations, "seed": seed,
           "roughness": {k: v for k, v in cfg.data["roughness"].items() if v is not None},
           "wall_s": res.wall_s, "per_speed": res.stats,
           "maglev_jax_version": __version__, "jax_version": jax_version()}
    if args.out:
        from pathlib import Path

        from .montecarlo import _atomic_save_npz, _atomic_write_text

        _atomic_write_text(Path(args.out, "results.json"), json.dumps(out, indent=2) + "\n")
        _atomic_save_npz(Path(args.out, "runs.npz"), speeds=np.asarray(speeds), **res.runs)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        _print_montecarlo(out)
    return 0


def cmd_sweep(args) -> int:
    from pathlib import Path

    from .plots import plot_sweep
    from .presets import TABLE3_DAF
    from .summary import probe_names
    from .sweep import parse_speeds, speed_sweep, sweep_table

    cfg = _load(args)
    try:
        speeds = parse_speeds(args.speeds)
        spans = [cfg.data["guideway"]["n_spans"]] if args.spans is None else [int(v) for v in args.spans.split(",")]
    except ValueError as e:
        msg = str(e) if "--speeds" in str(e) else \
            f"--spans must be a comma-separated list of integers, got {args.spans!r}"
        raise InputError(msg) from None
    if cfg.probes is not None:
        raise InputError("simulation.probes cannot be used with sweep over several span counts; leave it out")
    results, names, out = {}, {}, {"speeds_m_s": speeds, "per_spans": {}}
    t0 = time.perf_counter()
    for n in spans:
        try:
            c = cfg.with_overrides(guideway__n_spans=n)
            for v in speeds:
                c.with_overrides(simulation__speed=v)
        except (ValueError, TypeError) as e:
            raise InputError(str(e)) from None
        g, v = c.build()
        r = speed_sweep(g, v, speeds, tail_s=c.tail_s, solver=c.solver())
        if not r["success"].all():
            bad = [s for s, ok in zip(speeds, r["success"]) if not ok]
            raise SolverError(f"the solver did not finish at speeds {bad} m/s; raise simulation.max_steps")
        results[n], names[n] = r, probe_names(r["probes"].size, True)
        nan = lambda x: None if x != x else float(x)  # noqa: E731
        out["per_spans"][str(n)] = {
            "speeds_m_s": speeds,
            **{key: {nm: [float(x) for x in r[key][:, k]] for k, nm in enumerate(names[n])}
               for key in ("max_deflection_m", "static_deflection_m", "daf")},
            "car_body_accel_peak_g": [nan(x) for x in r["car_body_accel_peak_g"]],
        }
    out["wall_s"] = time.perf_counter() - t0
    md, csv = sweep_table(results, names, TABLE3_DAF)
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        Path(args.out, "sweep.md").write_text(md)
        Path(args.out, "sweep.csv").write_text(csv)
        Path(args.out, "sweep.json").write_text(json.dumps(out, indent=2) + "\n")
        plot_sweep(results, Path(args.out, "max_deflection_vs_speed.png"), Path(args.out, "daf_vs_speed.png"),
                   TABLE3_DAF)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(md, end="")
        if args.out:
            print(f"wrote {args.out}/sweep.md, sweep.csv, sweep.json, max_deflection_vs_speed.png, daf_vs_speed.png")
    return 0


def cmd_optimize(args) -> int:
    from pathlib import Path

    from .optimize import optimization_table_md, optimize_suspension, resimulate, response_reductions
    from .plots import plot_before_after, plot_optimization_history

    cfg = _load(args)
    if args.realizations < 1:
        raise InputError(f"--realizations must be an integer >= 1, got {args.realizations}")
    if args.max_iterations is not None and args.max_iterations < 1:
        raise InputError(f"--max-iterations must be an integer >= 1, got {args.max_iterations}")
    if args.objective == "rough" and cfg.psd() is None:
        raise InputError("--objective rough needs roughness.model other than 'smooth' in the parameter file")
    if cfg.data["vehicle"]["type"] != "maglev-car":
        raise InputError(f"optimize needs vehicle.type = 'maglev-car', got {cfg.data['vehicle']['type']!r}")
    try:
        res = optimize_suspension(cfg, method=args.method, objective=args.objective, realizations=args.realizations,
                                  design=args.design, max_iterations=args.max_iterations)
    except ValueError as e:
        raise InputError(str(e)) from None
    out = res.to_dict()
    if args.out:
        d = Path(args.out)
        d.mkdir(parents=True, exist_ok=True)
        r0, r1 = resimulate(res, "initial"), resimulate(res, "final")
        full = {**res.to_dict(history=True), "reductions_pct": response_reductions(r0, r1)}
        (d / "result.json").write_text(json.dumps(full, indent=2) + "\n")
        (d / "table.md").write_text(optimization_table_md(res))
        (d / "params_final.toml").write_text(res.config_final().to_toml())
        plot_optimization_history(res, d / "history.png")
        plot_before_after(r0, r1, d)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(optimization_table_md(res), end="")
        print(f"  {res.message}")
        if args.out:
            print(f"wrote {args.out}/result.json, table.md, params_final.toml, history.png, "
                  "car_body_accel_before_after.png, deflection_before_after.png")
    return 0


def cmd_bench(args) -> int:
    from .bench import print_table, run_benchmark

    log = (lambda m: print(m, file=sys.stderr)) if args.json else print
    res = run_benchmark(quick=args.quick, log=log)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print_table(res)
    return 0


def jax_version():
    import jax

    return jax.__version__


def _fmt(stat, scale=1.0, digits=4):
    if stat is None:
        return "-"
    m, sd, p95 = (scale * stat[k] for k in ("mean", "std", "p95"))
    return f"{m:.{digits}g} ± {sd:.{digits}g} (p95 {p95:.{digits}g})"


def _print_montecarlo(out):
    print(f"Monte Carlo: {out['n_realizations']} realizations per speed, seed {out['seed']}, "
          f"roughness {out['roughness']['model']}; {out['wall_s']:.1f} s")
    for e in out["per_speed"]:
        print(f"  V = {e['speed_m_s']:g} m/s ({e['n_failed']} failed of {e['n_runs']})")
        for k, st in e["max_deflection_m"].items():
            print(f"    max deflection {k}: {_fmt(st, 1e3)} mm")
        print(f"    car-body RMS accel: {_fmt(e['car_body_accel_rms_m_s2'])} m/s^2")
        print(f"    car-body peak accel: {_fmt(e['car_body_accel_peak_g'])} g")
        print(f"    ride index: {_fmt(e['ride_index'])} m/s^2")


def _print_summary(s):
    print(f"{s['vehicle_type']} at {s['speed_m_s']:g} m/s over {s['n_spans']} span(s), {s['n_modes']} modes"
          f"{' (rigid)' if s['rigid'] else ''}; {s['n_steps']} steps, {s['wall_s']:.2f} s")
    for k in s["max_deflection_m"]:
        daf = "" if s["daf"] is None else f"  DAF {s['daf'][k]:.4f}"
        print(f"  {k}: max deflection {1e3 * s['max_deflection_m'][k]:.4f} mm, "
              f"static {1e3 * s['static_deflection_m'][k]:.4f} mm{daf}")
    for key, label in (("car_body_accel_peak_g", "car body (CG) peak"), ("car_end_accel_peak_g", "car end peak"),
                       ("frame_accel_peak_g", "frame peak")):
        if s[key] is not None:
            print(f"  {label}: {s[key]:.4f} g")
    if s["ride_index"] is not None:
        print(f"  ride index (eq. 30): {s['ride_index']:.5f} m/s^2")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except InputError as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        print(f"maglev-jax: error: {msg}", file=sys.stderr)
        return 2
    except SolverError as e:
        print(f"maglev-jax: solver failure: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("maglev-jax: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
