"""EMS benchmark rows (MODEL.md section 8), each beside its baseline in the same run:

    python scripts/benchmark_ems.py [--quick] [--json]

The full ``maglev-jax bench`` includes them.
"""

import json
import sys

import jax

jax.config.update("jax_enable_x64", True)

from maglev_jax.validation.bench_ems import print_ems_table, run_ems_benchmark  # noqa: E402

if __name__ == "__main__":
    quick = "--quick" in sys.argv
    res = run_ems_benchmark(quick=quick, log=lambda m: print(m, file=sys.stderr))
    if "--json" in sys.argv:
        print(json.dumps(res, indent=2))
    else:
        print_ems_table(res)
