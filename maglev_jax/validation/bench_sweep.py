"""Speed-sweep benchmark: the fast engine's shared plan against the adaptive solver,
in one run on one machine, and how the cost grows with the number of speeds.

Rows (the paper's car, 10 modes, smooth guideway, tail 0.5 s):

- the whole command ``maglev-jax sweep --spans 1,2 --speeds 25:150:5 --json`` (26 speeds
  × 2 guideways, start-up and compilation included) on each engine, in a fresh process
  without the compilation cache, and on the fast engine with the cache empty and filled
  (:mod:`maglev_jax.io.compile_cache`);
- the DAFs' largest difference between the two;
- in process, on two spans: the fast sweep's compile time and its cost per speed for
  1 … 101 speeds (one plan shared by all), beside the adaptive solver's per speed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..io.config import load_config
from ..studies.sweep import speed_sweep

__all__ = ["run_sweep_benchmark", "print_sweep_table", "COMMAND"]

COMMAND = ["sweep", "--spans", "1,2", "--speeds", "25:150:5", "--json"]


def _command(engine: str, cache: str = "off") -> tuple[float, dict]:
    """Wall time (s) of the whole command in a fresh interpreter, and its JSON.

    Arguments:
        engine: ``"fast"`` or ``"diffrax"``.
        cache: the compilation cache directory (``MAGLEV_JAX_CACHE``) or ``"off"``.
    """
    t = time.perf_counter()
    env = dict(os.environ, MAGLEV_JAX_CACHE=cache)
    out = subprocess.run([sys.executable, "-m", "maglev_jax.cli", *COMMAND, "--engine", engine],
                         check=True, capture_output=True, text=True, env=env).stdout
    return time.perf_counter() - t, json.loads(out)


def _daf_difference(a: dict, b: dict) -> float:
    """Largest |DAF difference| over span counts, probes and speeds."""
    worst = 0.0
    for n, per in a["per_spans"].items():
        for probe, vals in per["daf"].items():
            worst = max(worst, float(np.max(np.abs(np.asarray(vals) - np.asarray(b["per_spans"][n]["daf"][probe])))))
    return worst


def _scaling(counts, log) -> list[dict]:
    """In-process fast sweeps of ``counts`` speeds (25–150 m/s) on two spans: first call
    (compile included) and a repeat, per speed."""
    g, v = load_config(None).with_overrides(guideway__n_spans=2).build()
    rows = []
    for n in counts:
        speeds = np.linspace(25.0, 150.0, n) if n > 1 else np.array([150.0])
        t = time.perf_counter()
        speed_sweep(g, v, speeds, tail_s=0.5, engine="fast")
        first = time.perf_counter() - t
        t = time.perf_counter()
        speed_sweep(g, v, speeds, tail_s=0.5, engine="fast")
        again = time.perf_counter() - t
        rows.append({"n_speeds": int(n), "first_s": first, "repeat_s": again, "ms_per_speed": 1e3 * again / n})
        log(f"fast sweep, {n} speeds: first {first:.2f} s, repeat {again:.3f} s ({1e3 * again / n:.1f} ms/speed)")
    return rows


def _adaptive_per_speed(log, n: int = 8) -> float:
    """The adaptive sweep's cost per speed on two spans (s), after compilation."""
    c = load_config(None).with_overrides(guideway__n_spans=2)
    g, v = c.build()
    speeds = np.linspace(25.0, 150.0, n)
    speed_sweep(g, v, speeds, tail_s=0.5, solver=c.solver(150.0), chunk_size=n)
    t = time.perf_counter()
    speed_sweep(g, v, speeds, tail_s=0.5, solver=c.solver(150.0), chunk_size=n)
    per = (time.perf_counter() - t) / n
    log(f"adaptive sweep: {1e3 * per:.0f} ms/speed")
    return per


def run_sweep_benchmark(quick: bool = False, log=print) -> dict:
    """Every row of the module docstring.

    Arguments:
        quick: fewer speed counts in the scaling rows.
        log: progress messages.

    Returns:
        Dict: ``command`` (per engine: ``wall_s`` of the whole command, its own
        ``wall_s``), ``daf_max_abs_difference``, ``scaling`` (rows), ``adaptive_ms_per_speed``.
    """
    res = {"command": {}}
    outs = {}
    for engine in ("fast", "diffrax"):
        wall, outs[engine] = _command(engine)
        res["command"][engine] = {"wall_s": wall, "inner_wall_s": outs[engine]["wall_s"]}
        log(f"maglev-jax {' '.join(COMMAND)} --engine {engine}: {wall:.2f} s")
    with tempfile.TemporaryDirectory() as cache:  # the command line's compilation cache, empty then filled
        cold, _ = _command("fast", cache)
        warm, _ = _command("fast", cache)
    res["command"]["fast"].update(cache_cold_s=cold, cache_warm_s=warm)
    log(f"  fast, compilation cache empty: {cold:.2f} s, filled: {warm:.2f} s")
    res["daf_max_abs_difference"] = _daf_difference(outs["fast"], outs["diffrax"])
    res["scaling"] = _scaling((1, 6, 26) if quick else (1, 6, 26, 51, 101), log)
    res["adaptive_ms_per_speed"] = 1e3 * _adaptive_per_speed(log)
    return res


def print_sweep_table(res: dict, log=print) -> None:
    """The rows as a markdown table."""
    c = res["command"]
    log(f"| `maglev-jax {' '.join(COMMAND)}` | fast | diffrax |")
    log("|---|---|---|")
    log(f"| whole command (s) | {c['fast']['wall_s']:.2f} | {c['diffrax']['wall_s']:.2f} |")
    log(f"| sweep inside it (s) | {c['fast']['inner_wall_s']:.2f} | {c['diffrax']['inner_wall_s']:.2f} |")
    log(f"| whole command, compilation cache empty / filled (s) | {c['fast']['cache_cold_s']:.2f} / "
        f"{c['fast']['cache_warm_s']:.2f} | |")
    log(f"\nlargest |DAF difference|: {res['daf_max_abs_difference']:.2e}\n")
    log("| speeds (two spans) | first call (s) | repeat (s) | ms per speed |")
    log("|---|---|---|---|")
    for r in res["scaling"]:
        log(f"| {r['n_speeds']} | {r['first_s']:.2f} | {r['repeat_s']:.3f} | {r['ms_per_speed']:.1f} |")
    log(f"| adaptive solver, per speed | | | {res['adaptive_ms_per_speed']:.0f} |")
