"""Command-line interface: ``maglev-jax <command> [options]``.

Every error in the input (flags, parameter file, an unusable ``--out``) prints
one line on stderr and exits with code 2; nothing prints a traceback for bad
input. A solver failure exits with code 1 (a sweep still writes the speeds that
finished, with ``null`` for the failed ones); an interrupted run exits with 130.
A :class:`~maglev_jax.solvers.resolution.ResolutionWarning` prints one line
``maglev-jax: warning: ...`` on stderr and the run goes on. Every file written
carries the provenance of :func:`maglev_jax.io.files.run_metadata`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

from ..model.profiles import realization_key
from ..studies.speeds import parse_speeds
from ..solvers.options import SolverError
from .._version import __version__
from ..io.compile_cache import enable_compilation_cache
from ..io.config import load_config
from ..io.files import atomic_savez, atomic_write_json, atomic_write_text, dumps_json, prepare_out_dir, run_metadata
from ..io.stability_report import parse_positions, stability_rows, stability_table
from ..io.plots import plot_before_after, plot_optimization_history, plot_response, plot_sweep
from ..io.summary import probe_names, save_response, simulation_summary
from ..model.presets import TABLE3_DAF
from ..outputs.levitation import levitation_summary
from ..paper.reproduce import reproduce
from ..solvers.adaptive import ensure_success, simulate
from ..solvers.resolution import ResolutionWarning, check_resolution
from ..solvers.stability import check_position, default_position
from ..studies.montecarlo import run_study
from ..studies.distributed import check_processes, initialize, is_leader, process_count, run_on_leader
from ..studies.optimize import optimization_table_md, optimize_suspension, resimulate, response_reductions
from ..studies.engines import pick_engine
from ..studies.sweep import ENGINES as SWEEP_ENGINES, speed_sweeps, sweep_table
from ..validation.bench import print_table, run_benchmark
from .arguments import InputError, add_codesign_arguments


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors."""

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(2, f"maglev-jax: error: {message}\n")


def _add_common(p):
    p.add_argument("--params", metavar="FILE", help="TOML parameter file (missing keys: the paper's values)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="DIR", help="write results (npz, JSON, plots) into DIR")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="maglev-jax", description="Differentiable maglev vehicle–guideway simulator.")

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
    p.add_argument("--speeds", metavar="LIST",
                   help="comma-separated speeds or start:stop:step in m/s (default: simulation.speed)")
    p.add_argument("--realizations", type=int, default=100, metavar="N", help="profiles per speed (100)")
    p.add_argument("--seed", type=int, metavar="S", help="random seed (overrides roughness.seed)")
    p.add_argument("--chunk-size", type=int, default=None, metavar="C",
                   help="runs per saved chunk (256 with the fast and fixed-step engines, 16 with diffrax)")
    p.add_argument("--resume", action="store_true", help="continue the study found in --out")
    p.add_argument("--histories", action="store_true",
                   help="also keep every run's deflection and car-body acceleration histories (runs.npz)")
    p.add_argument("--engine", choices=("fast", "fixed-step", "diffrax"), default=None,
                   help="fast: fixed Gauss-Legendre (gl6) steps with shared step maps (default for "
                        "levitation.type = 'linear'); fixed-step: RK4 steps of the full equations, any "
                        "levitation law (default for 'ems'); diffrax: adaptive steps per run")
    p.add_argument("--coordinator", metavar="HOST:PORT",
                   help="run over several processes or hosts (jax.distributed): process 0's host and a free port, "
                        "the same for every process; with --num-processes and --process-id")
    p.add_argument("--num-processes", type=int, metavar="N", help="processes of a run over several processes (>= 1)")
    p.add_argument("--process-id", type=int, metavar="I",
                   help="this process's index, 0 to N-1; process 0 alone reads and writes --out")
    p.set_defaults(func=cmd_montecarlo)

    p = sub.add_parser("sweep", help="speed sweep: max/static deflection and DAF per midspan")
    _add_common(p)
    p.add_argument("--spans", default=None, metavar="LIST", help="span counts, e.g. 1,2 (default: guideway.n_spans)")
    p.add_argument("--speeds", default="25:150:5", metavar="SPEC",
                   help="start:stop:step or a comma-separated list in m/s (default 25:150:5)")
    p.add_argument("--chunk-size", type=int, default=None, metavar="C",
                   help="speeds per batched call and per saved progress file (default: all speeds on the fast "
                        "engine, 8 on diffrax)")
    p.add_argument("--resume", action="store_true", help="continue the sweep found in --out")
    p.add_argument("--engine", choices=("fast", "diffrax"), default=None,
                   help="fast: step maps of one shared plan in position (default for a linear vehicle); "
                        "diffrax: the adaptive solver (default for levitation.type = 'ems')")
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
    p.add_argument("--metric", choices=("ride_index", "car_end_peak", "car_end_rms"), default="ride_index",
                   help="what is minimised per run: the ride index of eq. (30), or the peak or RMS car-end "
                        "acceleration (the paper's section 5.4); default ride_index")
    p.add_argument("--tail-s", type=float, default=None, metavar="S",
                   help="free-vibration tail of the objective's window in s (default simulation.tail_s; "
                        "0: the crossing alone)")
    add_codesign_arguments(p)
    p.add_argument("--max-iterations", type=int, default=None, metavar="N", help="iteration budget")
    p.add_argument("--engine", choices=("fast", "diffrax"), default=None,
                   help="fast: the step maps of each design built once, the K profiles run as one batch (default "
                        "for a linear vehicle); diffrax: the adaptive solver per profile")
    p.set_defaults(func=cmd_optimize)

    p = sub.add_parser("stability", help="eigenvalues of the vehicle standing on the guideway: self-excited "
                                         "vibration (MODEL.md section 8)")
    p.add_argument("--params", metavar="FILE", help="TOML parameter file (missing keys: the paper's values)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--position", type=float, metavar="X",
                       help="front frame's position in m (overrides stability.position; default: the vehicle "
                            "centred on span 1)")
    where.add_argument("--positions", metavar="LIST",
                       help="comma-separated positions or start:stop:step in m: one analysis per position")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=cmd_stability)

    p = sub.add_parser("bench", help="benchmark against the scipy baseline (see BENCHMARKS.md)")
    p.add_argument("--quick", action="store_true", help="fewer configurations and smaller batches")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("reproduce", help="run the paper's studies: figures for Figs. 8-24, report.md, report.json")
    p.add_argument("--out", metavar="DIR", default="results", help="output directory (default: results)")
    p.add_argument("--quick", action="store_true",
                   help="coarser speed grid and fewer rough realizations (under 3 minutes on 2 cores)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.set_defaults(func=cmd_reproduce)
    return parser


def _load(args, **overrides):
    try:
        cfg = load_config(args.params)
        cfg = cfg.with_overrides(**overrides)
        cfg.build()
    except (ValueError, TypeError) as e:
        raise InputError(str(e)) from None
    return cfg


def _prepare_out(args):
    """Create ``--out`` before any work, so an unusable directory fails at once (exit 2)."""
    if getattr(args, "out", None):
        try:
            prepare_out_dir(args.out)
        except ValueError as e:
            raise InputError(str(e)) from None


def _metadata(cfg, command, seed=None, **extra):
    return run_metadata(parameters=cfg.data, seed=seed, command=f"maglev-jax {command}", **extra)


def cmd_simulate(args) -> int:
    import jax

    cfg = _load(args, guideway__n_spans=args.spans, simulation__speed=args.speed, guideway__n_modes=args.modes)
    _prepare_out(args)
    guideway, vehicle = cfg.build()
    solver = cfg.solver()
    t0 = time.perf_counter()
    profile = None
    seed = None
    if cfg.rough:  # realization 0 of roughness.seed, the same profile as a Monte Carlo run's first
        seed = cfg.data["roughness"]["seed"]
        profile = cfg.profile_generator()(realization_key(seed, 0))
    check_resolution(guideway, vehicle, cfg.speed, solver=solver, tail_s=cfg.tail_s, irregularity=profile)
    run = jax.jit(lambda g, v, V, tail, prof: simulate(g, v, V, tail_s=tail, probes=cfg.probes, solver=solver,
                                                      irregularity=prof))
    resp = ensure_success(jax.block_until_ready(run(guideway, vehicle, cfg.speed, cfg.tail_s, profile)), solver)
    wall = time.perf_counter() - t0
    default_probes = cfg.probes is None
    summary = simulation_summary(resp, guideway, cfg.data["vehicle"]["type"], default_probes)
    summary.update(levitation_summary(resp, vehicle.assemble()))  # {} for the linear law
    summary["wall_s"] = wall
    meta = _metadata(cfg, "simulate", seed)
    summary["metadata"] = meta
    if args.out:
        save_response(resp, args.out, summary, cfg.to_toml(), metadata=meta)
        names = probe_names(int(resp.probes.shape[0]), default_probes)
        plot_response(resp, f"{args.out}/response.png",
                      title=f"{cfg.data['vehicle']['type']}, {guideway.n_spans} span(s), V = {cfg.speed:g} m/s",
                      probe_labels=[f"{n} (x = {float(p):.2f} m)" for n, p in zip(names, resp.probes)])
    if args.json:
        print(dumps_json(summary), end="")
    else:
        _print_summary(summary)
        if args.out:
            print(f"wrote {args.out}/response.npz, summary.json, params.toml, response.png")
    return 0


def _parse_speeds(text, default):
    """``--speeds`` of montecarlo: the parameter file's speed when not given."""
    if text is None:
        return [default]
    try:
        return parse_speeds(text)
    except ValueError as e:
        raise InputError(str(e)) from None


def cmd_montecarlo(args) -> int:
    import numpy as np

    try:  # before any JAX computation: joining a run over several processes must come first
        procs = check_processes(args.coordinator, args.num_processes, args.process_id, flags=True)
    except ValueError as e:
        raise InputError(str(e)) from None
    if args.realizations < 1:
        raise InputError(f"--realizations must be an integer >= 1, got {args.realizations}")
    if args.resume and not args.out:
        raise InputError("--resume needs --out DIR (the directory of the interrupted study)")
    if procs is not None:
        try:
            initialize(*procs, flags=True)
        except RuntimeError as e:
            raise InputError(f"--coordinator {procs[0]}: could not join the run as process {procs[2]} of {procs[1]} "
                             f"({str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__})") from None
    cfg = _load(args, roughness__seed=args.seed)
    if args.engine is None:
        args.engine = "fixed-step" if cfg.is_ems else "fast"
    elif args.engine == "fast" and cfg.is_ems:
        raise InputError("montecarlo --engine fast needs levitation.type = 'linear' (its step maps are linear); "
                         "use --engine fixed-step, the default for levitation.type = 'ems', or diffrax")
    if args.chunk_size is None:
        args.chunk_size = 16 if args.engine == "diffrax" else 256
    if args.chunk_size < 1:
        raise InputError(f"--chunk-size must be an integer >= 1, got {args.chunk_size}")
    speeds = _parse_speeds(args.speeds, cfg.speed)
    try:
        for v in speeds:
            cfg.with_overrides(simulation__speed=v)
    except (ValueError, TypeError) as e:
        raise InputError(str(e)) from None
    try:  # process 0 alone creates --out; its error stops every process
        run_on_leader(lambda: prepare_out_dir(args.out) if args.out else None)
    except ValueError as e:
        raise InputError(str(e)) from None
    guideway, vehicle = cfg.build()
    gen = cfg.profile_generator(max(speeds))
    seed = cfg.data["roughness"]["seed"]
    names = probe_names(len(cfg.probes) if cfg.probes is not None else guideway.n_spans, cfg.probes is None)
    identity = {"parameters": json.loads(json.dumps(cfg.data))}
    try:
        res = run_study(guideway, vehicle, speeds, args.realizations, gen, seed=seed, tail_s=cfg.tail_s,
                        probes=cfg.probes, solver=cfg.solver(max(speeds)), chunk_size=args.chunk_size, out_dir=args.out,
                        resume=args.resume, identity=identity, progress=True, histories=args.histories,
                        engine=args.engine)
    except ValueError as e:
        raise InputError(str(e)) from None
    except KeyboardInterrupt:
        where = f"; finished chunks are in {args.out}, rerun with --resume" if args.out else ""
        print(f"maglev-jax: interrupted{where}", file=sys.stderr)
        return 130
    for entry in res.stats:
        entry["max_deflection_m"] = dict(zip(names, entry["max_deflection_m"].values()))
    meta = _metadata(cfg, "montecarlo", seed, speeds_m_s=speeds, n_realizations=args.realizations,
                     chunk_size=args.chunk_size, engine=args.engine, processes=process_count())
    out = {"speeds_m_s": speeds, "n_realizations": args.realizations, "seed": seed, "engine": args.engine,
           "roughness": {k: v for k, v in cfg.data["roughness"].items() if v is not None},
           "wall_s": res.wall_s, "n_computed_chunks": res.n_computed_chunks, "per_speed": res.stats,
           "n_failed": int(sum(e["n_failed"] for e in res.stats)),
           "maglev_jax_version": __version__, "jax_version": jax_version(), "metadata": meta}
    if args.out and is_leader():  # every process has every run; process 0 alone writes
        atomic_write_json(Path(args.out, "results.json"), out)
        atomic_savez(Path(args.out, "runs.npz"), metadata=meta, speeds=np.asarray(speeds), **res.runs)
    for e in res.stats:
        if e["n_failed"]:
            print(f"maglev-jax: warning: {e['n_failed']} of {e['n_runs']} runs failed at V = {e['speed_m_s']:g} m/s "
                  f"(realizations {_short_list(e['failed_realizations'])}); they are left out of the statistics",
                  file=sys.stderr)
    if args.json:
        print(dumps_json(out), end="")
    else:
        _print_montecarlo(out)
    return 0


def _short_list(items, n=10):
    text = ", ".join(str(v) for v in items[:n])
    return text + (f", ... ({len(items)} in all)" if len(items) > n else "")


def _sweep_guideways(configs, speeds, args) -> dict:
    """The sweep of every span count (:func:`~maglev_jax.studies.sweep.speed_sweeps`:
    their programs compiled at once, the sweeps run one after the other).

    Returns:
        ``{n_spans: result}`` in the order of ``configs``.

    Raises:
        InputError: bad input found by a sweep.
    """
    cases = {}
    try:
        for n, c in configs.items():
            g, v = c.build()
            engine = pick_engine(v, args.engine, SWEEP_ENGINES, "diffrax")
            cases[n] = {"guideway": g, "vehicle": v, "tail_s": c.tail_s, "solver": c.solver(max(speeds)),
                        "chunk_size": args.chunk_size if args.chunk_size is not None or engine == "fast" else 8,
                        "identity": {"parameters": json.loads(json.dumps(c.data))}, "prefix": f"sweep_{n}span",
                        "engine": engine}
        return speed_sweeps(cases, speeds, out_dir=args.out, resume=args.resume)
    except ValueError as e:
        raise InputError(str(e)) from None


def cmd_sweep(args) -> int:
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
    if args.chunk_size is not None and args.chunk_size < 1:
        raise InputError(f"--chunk-size must be an integer >= 1, got {args.chunk_size}")
    if args.resume and not args.out:
        raise InputError("--resume needs --out DIR (the directory of the interrupted sweep)")
    configs = {}
    for n in spans:
        try:
            c = cfg.with_overrides(guideway__n_spans=n)
            for v in sorted({min(speeds), max(speeds)}):  # the speed's check is a range: its ends decide
                c.with_overrides(simulation__speed=v)
        except (ValueError, TypeError) as e:
            raise InputError(str(e)) from None
        configs[n] = c
    _prepare_out(args)
    results, names, failed = {}, {}, {}
    out = {"speeds_m_s": speeds, "chunk_size": args.chunk_size, "per_spans": {}}
    t0 = time.perf_counter()
    n_computed = 0
    try:
        for n, r in _sweep_guideways(configs, speeds, args).items():
            n_computed += r["n_computed_chunks"]
            results[n], names[n] = r, probe_names(r["probes"].size, True)
            bad = [s for s, ok in zip(speeds, r["success"]) if not ok]
            if bad:
                failed[str(n)] = bad
            out["per_spans"][str(n)] = {
                "speeds_m_s": speeds,
                **{key: {nm: list(r[key][:, k]) for k, nm in enumerate(names[n])}
                   for key in ("max_deflection_m", "static_deflection_m", "daf")},
                "car_body_accel_peak_g": list(r["car_body_accel_peak_g"]),
                "success": list(r["success"]),
                "failed_speeds_m_s": bad,
            }
    except KeyboardInterrupt:
        where = f"; finished chunks are in {args.out}, rerun with --resume" if args.out else ""
        print(f"maglev-jax: interrupted{where}", file=sys.stderr)
        return 130
    out["wall_s"] = time.perf_counter() - t0
    out["n_computed_chunks"] = n_computed
    out["failed_speeds_m_s"] = failed
    out["engine"] = next(iter(results.values()))["engine"] if results else None
    out["chunk_size"] = next(iter(results.values()))["chunk_size"] if results else args.chunk_size
    out["metadata"] = _metadata(cfg, "sweep", None, speeds_m_s=speeds, spans=spans, chunk_size=out["chunk_size"],
                                engine=out["engine"])
    md, csv = sweep_table(results, names, TABLE3_DAF)
    if args.out:
        atomic_write_text(Path(args.out, "sweep.md"), md)
        atomic_write_text(Path(args.out, "sweep.csv"), csv)
        atomic_write_json(Path(args.out, "sweep.json"), out)
        plot_sweep(results, Path(args.out, "max_deflection_vs_speed.png"), Path(args.out, "daf_vs_speed.png"),
                   TABLE3_DAF)
    if args.json:
        print(dumps_json(out), end="")
    else:
        print(md, end="")
        if args.out:
            print(f"wrote {args.out}/sweep.md, sweep.csv, sweep.json, max_deflection_vs_speed.png, daf_vs_speed.png")
    if failed:
        text = "; ".join(f"{n} span(s): {', '.join(f'{v:g}' for v in bad)} m/s" for n, bad in failed.items())
        print(f"maglev-jax: solver failure: the solver did not finish at {text} (written as null); "
              "raise simulation.max_steps or loosen rtol", file=sys.stderr)
        return 1
    return 0


def cmd_optimize(args) -> int:
    cfg = _load(args)
    if args.realizations < 1:
        raise InputError(f"--realizations must be an integer >= 1, got {args.realizations}")
    if args.max_iterations is not None and args.max_iterations < 1:
        raise InputError(f"--max-iterations must be an integer >= 1, got {args.max_iterations}")
    if args.tail_s is not None and not (args.tail_s >= 0 and args.tail_s < float("inf")):
        raise InputError(f"--tail-s must be a finite number of seconds >= 0, got {args.tail_s}")
    if args.design == "ems":
        from .codesign import optimize_ems  # the levitation co-design's command

        _prepare_out(args)
        return optimize_ems(cfg, args)
    if args.objective == "rough" and cfg.psd() is None:
        raise InputError("--objective rough needs roughness.model other than 'smooth' in the parameter file")
    if cfg.data["vehicle"]["type"] != "maglev-car":
        raise InputError(f"optimize needs vehicle.type = 'maglev-car', got {cfg.data['vehicle']['type']!r}")
    if cfg.is_ems:
        raise InputError("optimize tunes the linear primary (suspension.kp, cp) and needs levitation.type = "
                         "'linear'; for levitation.type = 'ems' use maglev-jax stability (the gains' effect) or "
                         "optimise the linear car and convert with maglev_jax.model.ems.equivalent_gains")
    _prepare_out(args)
    try:
        res = optimize_suspension(cfg, method=args.method, objective=args.objective, realizations=args.realizations,
                                  design=args.design, max_iterations=args.max_iterations, metric=args.metric,
                                  tail_s=args.tail_s, engine=args.engine)
    except ValueError as e:
        raise InputError(str(e)) from None
    out = res.to_dict()
    if args.out:
        d = Path(args.out)
        r0, r1 = resimulate(res, "initial"), resimulate(res, "final")
        full = {**res.to_dict(history=True), "reductions_pct": response_reductions(r0, r1),
                "metadata": _metadata(cfg, "optimize")}
        atomic_write_json(d / "result.json", full)
        atomic_write_text(d / "table.md", optimization_table_md(res))
        atomic_write_text(d / "params_final.toml", res.config_final().to_toml())
        plot_optimization_history(res, d / "history.png")
        plot_before_after(r0, r1, d)
    if args.json:
        print(dumps_json(out), end="")
    else:
        print(optimization_table_md(res), end="")
        print(f"  {res.message}")
        if args.out:
            print(f"wrote {args.out}/result.json, table.md, params_final.toml, history.png, "
                  "car_body_accel_before_after.png, deflection_before_after.png")
    return 0


def cmd_stability(args) -> int:
    cfg = _load(args)
    guideway, vehicle = cfg.build()
    try:
        if args.positions is not None:
            positions, name = parse_positions(args.positions), "--positions"
        elif args.position is not None:
            positions, name = [args.position], "--position"
        elif cfg.stability_position() is not None:
            positions, name = [cfg.stability_position()], "stability.position"
        else:
            positions, name = [float(default_position(guideway, vehicle))], "position"
        check_position(guideway, positions, name)
    except ValueError as e:
        raise InputError(str(e)) from None
    if guideway.n_modes == 0 and not vehicle.assemble().has_dofs:
        raise InputError(f"stability needs states to analyse: vehicle.type = {cfg.data['vehicle']['type']!r} on "
                         "a rigid guideway has none")
    t0 = time.perf_counter()
    rows = stability_rows(guideway, vehicle, positions)
    out = rows[0] if args.positions is None else {k: [r[k] for r in rows] for k in rows[0]}
    out["wall_s"] = time.perf_counter() - t0
    out["metadata"] = _metadata(cfg, "stability", positions_m=positions)
    if args.json:
        print(dumps_json(out), end="")
    else:
        print(stability_table(rows, f"stability of {cfg.data['vehicle']['type']} (levitation "
                                    f"{cfg.levitation_type}) standing on {guideway.n_spans} span(s), "
                                    f"{guideway.n_modes} modes"), end="")
    return 0


def cmd_bench(args) -> int:
    log = (lambda m: print(m, file=sys.stderr)) if args.json else print
    res = run_benchmark(quick=args.quick, log=log)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print_table(res)
    return 0


def cmd_reproduce(args) -> int:
    _prepare_out(args)
    try:
        rep = reproduce(args.out, quick=args.quick, progress=True)
    except OSError as e:
        raise InputError(f"--out {args.out!r}: {e.strerror or e}") from None
    if args.json:
        print(Path(args.out, "report.json").read_text(), end="")
    else:
        print(f"wrote {len(rep['figures'])} figures, report.md and report.json in {args.out} "
              f"({rep['wall_s']:.1f} s)")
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
    if "air_gap_min_m" in s:
        contact = "none" if not s["contact"] else \
            f"at t = {s['contact_time_s']:.6g} s (frame {s['contact_frame']})"
        print(f"  air gap: {1e3 * s['air_gap_min_m']:.4f} to {1e3 * s['air_gap_max_m']:.4f} mm, current peak "
              f"{s['current_peak_a']:.4g} A; contact: {contact}")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    enable_compilation_cache()

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, ResolutionWarning):
            print(f"maglev-jax: warning: {str(message).splitlines()[0]}", file=sys.stderr)
        else:
            previous(message, category, filename, lineno, file, line)

    previous = warnings.showwarning
    try:
        with warnings.catch_warnings():
            warnings.showwarning = show
            warnings.simplefilter("always", ResolutionWarning)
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
    except OSError as e:  # e.g. the disk filled up while writing --out
        where = f" {e.filename!r}" if getattr(e, "filename", None) else ""
        print(f"maglev-jax: error: cannot write{where}: {e.strerror or e}", file=sys.stderr)
        return 1

