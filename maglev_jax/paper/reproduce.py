r"""Reproduce the paper's studies with this model, end to end (``maglev-jax reproduce``).

Runs every study of the paper (its sections 5.1–5.4) through the same library
functions the individual CLI commands use, writes one figure for each of the
paper's Figs. 8–24 that has data behind it, and ``report.md`` / ``report.json``:
each quantitative claim of the paper beside the value this model gives.

Studies (the CLI command that gives the same numbers in brackets; the functions in
:mod:`maglev_jax.paper.studies` and :mod:`maglev_jax.paper.suspension`):

1. smooth two-span guideway at 50, 100, 150 m/s and the single span at 150 m/s
   (``maglev-jax simulate --spans N --speed V --json``): Figs. 8, 9, 11, 12, 13;
   the 30 % rise of the peak deflection, the two-span reduction, 0.03 g, 0.7 g;
2. speed sweep over one and two spans (``maglev-jax sweep --spans 1,2 --speeds
   ...``): Figs. 10 and 19, Table 3;
3. roughness: the profile of realization 0 and the Welch PSD of generated
   profiles against the target (Figs. 14, 15, as ``scripts/profile_psd.py``),
   the rough run against the smooth one at 150 m/s (Figs. 16–18; ``simulate``
   with ``roughness.model`` set) and a Monte Carlo study (``maglev-jax
   montecarlo``);
4. suspension: the paper's Table 5 optimised values re-simulated in this model,
   this model's own optimum (:mod:`maglev_jax.studies.optimize`, when installed), the
   history (Fig. 20), before/after responses (Figs. 21, 22) and car-body
   acceleration PSDs with ISO 2631-1 weighted RMS (Figs. 23, 24).

The claims are assembled by :mod:`maglev_jax.paper.claims`, the Markdown by
:mod:`maglev_jax.paper.report`.

>>> from maglev_jax.paper.reproduce import reproduce
>>> report = reproduce("results", quick=True)      # doctest: +SKIP
>>> report["claims"]["rise_50_150"]["model_span_1"]  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import jax

from .._version import __version__
from ..io.config import load_config
from ..io.files import atomic_write_json, atomic_write_text
from .claims import build_claims
from .common import Context, Progress, Runner
from .report import render_report
from .settings import FIGURES, FULL, QUICK, ReproduceSettings, check_settings, settings_mode
from .studies import (
    frames_study,
    montecarlo_study,
    rough_run_study,
    roughness_study,
    smooth_figures,
    smooth_study,
    sweep_study,
)
from .suspension import optimisation_study, suspension_study

__all__ = ["ReproduceSettings", "FULL", "QUICK", "reproduce", "FIGURES"]


def _guideway_studies(ctx: Context, rep: dict, progress: bool):
    """Steps 1–3: smooth runs, speed sweep, roughness and Monte Carlo, into ``rep``;
    returns the track PSD of the rough runs."""
    s = ctx.settings
    ctx.log.step(f"smooth guideway, two spans at {', '.join(f'{v:g}' for v in s.smooth_speeds)} m/s "
                 "(maglev-jax simulate)", "smooth")
    smooth, responses = smooth_study(ctx)
    rep["smooth"] = smooth
    rep["frames_150"], resp_partial = frames_study(ctx, responses[150.0])
    smooth_figures(ctx, smooth, responses, rep["frames_150"], resp_partial)

    ctx.log.step(f"speed sweep, {len(s.sweep_speeds)} speeds x 1 and 2 spans (maglev-jax sweep)", "sweep")
    rep["sweep"], smooth["1"]["150"] = sweep_study(ctx)

    ctx.log.step("rough guideway: profile and PSD, rough run at 150 m/s (simulate with roughness.model), "
                 f"Monte Carlo {s.mc_realizations} realizations x {', '.join(f'{v:g}' for v in s.mc_speeds)} m/s",
                 "roughness")
    rep["roughness"], psd = roughness_study(ctx)
    rep["rough_150"] = rough_run_study(ctx, smooth["2"]["150"], responses[150.0])
    rep["montecarlo"] = montecarlo_study(ctx, progress)
    return psd


def _suspension_studies(ctx: Context, rep: dict, psd):
    """Steps 4–5: this model's optimisation and the suspensions re-simulated, into ``rep``."""
    ctx.log.step("suspension optimisation (maglev_jax.studies.optimize)", "optimisation")
    rep["optimisation"], opt_runs = optimisation_study(ctx)
    ctx.log.step("suspension: initial, paper's Table 5 and optimised values re-simulated at 150 m/s, comfort PSDs",
                 "suspension")
    rep["suspension"] = suspension_study(ctx, rep["optimisation"], bool(opt_runs), psd)


def reproduce(out_dir, quick: bool = False, progress: bool = True, settings: ReproduceSettings | None = None) -> dict:
    """Run the paper's studies with this model; write figures, ``report.md`` and
    ``report.json`` into ``out_dir``.

    Arguments:
        out_dir: output directory (created).
        quick: the :data:`QUICK` sizes instead of :data:`FULL` (coarser speed grid,
            fewer rough realizations; the same modes and solver).
        progress: print one line per step (and the Monte Carlo bar) on stderr.
        settings: explicit :class:`ReproduceSettings` (overrides ``quick``).

    Returns:
        The report as a dict (the content of ``report.json``): ``claims`` (each
        paper claim beside this model's value), ``smooth``, ``sweep``,
        ``roughness``, ``montecarlo``, ``suspension``, ``optimisation``,
        ``comfort``, ``figures`` (file → caption), ``wall_s``.
    """
    s = settings or (QUICK if quick else FULL)
    check_settings(s)
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    base = load_config(None).with_overrides(guideway__n_modes=s.n_modes)
    ctx = Context(settings=s, runner=Runner(base), out=out, log=Progress(progress, 5))
    mode = settings_mode(s)
    rep = {"maglev_jax_version": __version__, "jax_version": jax.__version__, "mode": mode, "quick": mode == "quick",
           "settings": dataclasses.asdict(s)}
    psd = _guideway_studies(ctx, rep, progress)
    _suspension_studies(ctx, rep, psd)
    rep["claims"] = build_claims(rep, base.tail_s)
    rep["figures"] = {FIGURES[k][0]: FIGURES[k][1] for k in FIGURES if k in ctx.written}
    rep["figures_missing"] = {FIGURES[k][0]: f"optimisation {rep['optimisation']['status']}" for k in FIGURES
                              if k not in ctx.written}
    rep["timings_s"] = ctx.log.finish()
    rep["wall_s"] = time.perf_counter() - t_start
    atomic_write_json(out / "report.json", rep)
    atomic_write_text(out / "report.md", render_report(rep))
    ctx.log.info(f"done in {rep['wall_s']:.1f} s; wrote {len(ctx.written)} figures, report.md and report.json in "
                 f"{out}")
    return rep
