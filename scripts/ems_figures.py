"""The EMS figures of docs/ems.md (a thin wrapper over maglev_jax.paper.ems.ems_figures):

    python scripts/ems_figures.py [OUT_DIR] [--quick]
"""

import sys

import maglev_jax  # noqa: F401  (float64)
from maglev_jax.paper.ems import ems_figures

if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    for name, path in ems_figures(args[0] if args else "docs", quick="--quick" in sys.argv).items():
        print(f"{name}: {path}")
