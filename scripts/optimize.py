"""Suspension optimisation: gradients through the solver against pattern search.

Runs :func:`maglev_jax.studies.optimize.optimize_suspension` (the library function behind
``maglev-jax optimize``) once per method on the same problem and writes each
run's JSON, the two histories in one plot (like the paper's Fig. 20), the
Table-5-like tables, the before/after responses (Figs. 21–22) of the first
method and a comparison of objectives and wall times:

    python scripts/optimize.py --out opt_paper                       # 4 variables, 1 car
    python scripts/optimize.py --design per-frame --out opt_16       # 16 variables
    python scripts/optimize.py --design per-frame --n-cars 3 --out opt_48
    python scripts/optimize.py --methods gradient --objective rough --realizations 8 --out opt_rough
"""

import argparse
import json
import sys
from pathlib import Path

from maglev_jax.io.config import load_config
from maglev_jax.studies.optimize import optimization_table_md, optimize_suspension, resimulate, response_reductions
from maglev_jax.io.plots import plot_before_after, plot_optimization_history


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--params", metavar="FILE", help="TOML parameter file (default: the paper's case)")
    p.add_argument("--methods", default="gradient,pattern", help="comma-separated methods (gradient,pattern)")
    p.add_argument("--objective", choices=("smooth", "rough"), default="smooth")
    p.add_argument("--realizations", type=int, default=4)
    p.add_argument("--design", choices=("paper", "per-frame"), default="paper")
    p.add_argument("--n-cars", type=int, default=None)
    p.add_argument("--max-iterations", type=int, default=None, help="budget of every method")
    p.add_argument("--pattern-max-evaluations", type=int, default=None, help="evaluation budget of pattern search")
    p.add_argument("--out", metavar="DIR", required=True)
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    args = p.parse_args(argv)

    def progress(e):
        if not args.quiet:
            print(f"  it {e['iteration']:4d}  f = {e['objective']:.8g}  sims {e['n_simulations']:8.1f}  "
                  f"{e['wall_s']:8.1f} s", file=sys.stderr, flush=True)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_config(args.params)
    runs = []
    for method in args.methods.split(","):
        opts = {"max_evaluations": args.pattern_max_evaluations} if method != "gradient" else None
        r = optimize_suspension(cfg, method=method, objective=args.objective, realizations=args.realizations,
                                design=args.design, n_cars=args.n_cars, max_iterations=args.max_iterations,
                                pattern_options=opts, progress=progress)
        (out / f"{method}.json").write_text(json.dumps(r.to_dict(history=True), indent=2) + "\n")
        (out / f"{method}_table.md").write_text(optimization_table_md(r))
        print(json.dumps(r.to_dict(), indent=2), flush=True)
        runs.append(r)
    plot_optimization_history(runs[0], out / "history.png", others=runs[1:])
    r0, r1 = resimulate(runs[0], "initial"), resimulate(runs[0], "final")
    plot_before_after(r0, r1, out)
    summary = {
        "methods": {r.method: {"objective_final": r.objective_final, "wall_s": r.wall_s, "compile_s": r.compile_s,
                               "n_simulations": r.n_simulations, "n_iterations": r.n_iterations} for r in runs},
        "reductions_pct": response_reductions(r0, r1),
    }
    if len(runs) > 1:
        a, b = runs[0], runs[1]
        summary[f"{a.method}_vs_{b.method}"] = {
            "objective_rel_diff": a.objective_final / b.objective_final - 1.0,
            "wall_ratio": b.wall_s / a.wall_s,
            "wall_ratio_with_compile": (b.wall_s + b.compile_s) / (a.wall_s + a.compile_s),
        }
    (out / "comparison.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
