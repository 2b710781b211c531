"""Reproduce the paper's studies: a thin wrapper over ``maglev-jax reproduce``.

Writes one figure per paper figure (Figs. 8-24), report.md (each claim of the
paper beside this model's value) and report.json into --out.

    python scripts/reproduce.py --quick --out results     # under 3 minutes on 2 cores
    python scripts/reproduce.py --out results_full        # 26-speed sweep, 300 rough runs, both optimisers
"""

import sys

from maglev_jax.cli import main

if __name__ == "__main__":
    sys.exit(main(["reproduce", *sys.argv[1:]]))
