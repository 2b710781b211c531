"""Is any design of the levitation co-design's box feasible at a given roughness?

The case of ``examples/ems_codesign.toml`` (the paper's car on EMS, k_I = 65 V/A, the two
spans at 150 m/s, K = 8 profiles of seed 0) on a grid of the controller gains, at the
default roughness amplitude and at the quarter of it the example uses
(docs/codesign.md, "The case, and the roughness it needs"):

    python scripts/codesign_roughness.py [--scales 1,0.25]
"""

import argparse

from maglev_jax.io.config import Config
from maglev_jax.studies.optimize import CoDesignProblem, EMSDesign, codesign_scan

GRID = {"gap_gain": (0.5, 1.0, 2.0, 4.0), "velocity_gain": (0.5, 1.0, 2.0, 4.0), "current_gain": (1.0, 2.0, 4.0)}

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scales", default="1,0.25", help="roughness amplitudes as multiples of the default A")
    args = ap.parse_args()
    for scale in (float(v) for v in args.scales.split(",")):
        cfg = Config.from_dict({"levitation": {"type": "ems", "current_gain": 65.0},
                                "roughness": {"A": 4.032e-7 * scale}})
        g, car = cfg.build()
        problem = CoDesignProblem(g, car, EMSDesign.for_vehicle(car), cfg.psd(), speeds=(150.0,), n_profiles=8)
        rows = codesign_scan(problem, GRID)
        n_ok = sum(r["feasible"] for r in rows)
        best = rows[0]
        print(f"A = {scale:g} x default: {n_ok} of {len(rows)} grid designs feasible; best: max constraint "
              f"{best['max_constraint']:+.4f}, objective {best['objective']:.5g}, "
              + ", ".join(f"{k} {v:+.4f}" for k, v in best["constraints"].items()))
