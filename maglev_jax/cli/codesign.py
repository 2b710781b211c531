"""``maglev-jax optimize --design ems``: the levitation co-design from a parameter file
(:func:`~maglev_jax.studies.optimize.solve_codesign`), its output and its files."""

from __future__ import annotations

from pathlib import Path

from ..io.files import atomic_write_json, atomic_write_text, dumps_json, run_metadata
from ..io.plots import plot_codesign
from ..studies.speeds import parse_speeds
from ..studies.optimize import (CoDesignProblem, EMSDesign, codesign_config, codesign_histories,
                                solve_codesign)
from .arguments import InputError

__all__ = ["optimize_ems"]


def optimize_ems(cfg, args) -> int:
    """``optimize --design ems``: the levitation co-design (:func:`~maglev_jax.studies.optimize.solve_codesign`;
    ``--method gradient``: SQP with exact gradients, ``pattern``: pattern search)."""
    if not (args.sigma_min >= 0 and args.sigma_min < float("inf")):
        raise InputError(f"--sigma-min must be a finite number >= 0 (1/s), got {args.sigma_min}")
    if not 0 < args.gap_fraction < 1:
        raise InputError(f"--gap-fraction must lie in (0, 1), got {args.gap_fraction}")
    if not cfg.is_ems:
        raise InputError("--design ems needs levitation.type = 'ems' in the parameter file (a car on "
                         "electromagnets; see docs/ems.md)")
    if args.method not in ("gradient", "pattern"):
        raise InputError(f"--design ems takes --method gradient or pattern, got {args.method!r}")
    if cfg.psd() is None:
        raise InputError("--design ems averages over rough profiles and needs roughness.model other than 'smooth'")
    if args.engine == "diffrax":
        raise InputError("--design ems runs on the fixed-step engine; leave --engine out")
    try:
        speeds = (cfg.speed,) if args.speeds is None else tuple(parse_speeds(args.speeds))
        for v in sorted({min(speeds), max(speeds)}):
            cfg.with_overrides(simulation__speed=v)
    except (ValueError, TypeError) as e:
        raise InputError(str(e)) from None
    guideway, vehicle = cfg.build()
    try:
        design = EMSDesign.for_vehicle(vehicle)
        problem = CoDesignProblem(guideway, vehicle, design, cfg.psd(), speeds=speeds,
                                  n_profiles=args.realizations, seed=cfg.data["roughness"]["seed"],
                                  tail_s=cfg.tail_s if args.tail_s is None else args.tail_s,
                                  sigma_min=args.sigma_min, gap_fraction=args.gap_fraction, metric=args.metric,
                                  amplitudes=cfg.data["roughness"]["amplitudes"])
        budget = "max_iterations" if args.method == "gradient" else "max_polls"
        kw = {} if args.max_iterations is None else {budget: args.max_iterations}
        res = solve_codesign(problem, method=args.method, **kw)
    except (ValueError, TypeError) as e:
        raise InputError(str(e)) from None
    out = res.to_dict()
    if args.out:
        d = Path(args.out)
        final = codesign_config(cfg, problem, res.x)
        meta = run_metadata(parameters=cfg.data, command="maglev-jax optimize --design ems")
        atomic_write_json(d / "result.json", {**res.to_dict(history=True), "metadata": meta})
        atomic_write_text(d / "params_final.toml", final.to_toml())
        atomic_write_text(d / "params_initial.toml", codesign_config(cfg, problem, res.x0).to_toml())
        plot_codesign(res, codesign_histories(problem, res), d)
    if args.json:
        print(dumps_json(out), end="")
    else:
        print(f"levitation co-design ({res.method}), {problem.metric} over K = {args.realizations} profiles at "
              f"{', '.join(f'{v:g}' for v in speeds)} m/s:")
        for k, name in enumerate(res.names):
            print(f"  {name:>14}: {res.x0[k]:12.6g} -> {res.x[k]:12.6g}")
        print(f"  objective: {res.objective_initial:.6g} -> {res.objective_final:.6g} "
              f"({out['objective_change_pct']:+.1f} %), feasible: {res.feasible}")
        print("  constraints (<= 0): " + ", ".join(f"{k} {v:.4g}" for k, v in res.constraints_final.items()))
        print(f"  growth rate along the guideway: max {max(res.growth_rates_final):.4g} 1/s "
              f"(start {max(res.growth_rates_initial):.4g})")
        print(f"  {res.n_evaluations} evaluations, {res.wall_s:.1f} s search, {res.total_s:.1f} s in all; "
              f"{res.message}")
        if args.out:
            print(f"wrote {args.out}/result.json, params_final.toml, params_initial.toml, codesign_history.png, "
                  "gap_before_after.png, car_body_accel_before_after.png, growth_rate_before_after.png")
    return 0
