"""Speed-sweep benchmark: the fast engine against the adaptive solver, and the cost
against the number of speeds:

    python scripts/benchmark_sweep.py [--quick] [--json]
"""

import json
import sys

import jax

jax.config.update("jax_enable_x64", True)

from maglev_jax.validation.bench_sweep import print_sweep_table, run_sweep_benchmark  # noqa: E402

if __name__ == "__main__":
    res = run_sweep_benchmark(quick="--quick" in sys.argv, log=lambda m: print(m, file=sys.stderr))
    if "--json" in sys.argv:
        print(json.dumps(res, indent=2))
    else:
        print_sweep_table(res)
