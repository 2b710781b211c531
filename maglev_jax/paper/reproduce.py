r"""Reproduce the paper's studies with this model, end to end (``maglev-jax reproduce``).

Runs every study of the paper (its sections 5.1–5.4) through the same library
functions the individual CLI commands use, writes one figure for each of the
paper's Figs. 8–24 that has data behind it, and ``report.md`` / ``report.json``:
each quantitative claim of the paper beside the value this model gives.

Studies (the CLI command that gives the same numbers in brackets):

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

>>> from maglev_jax.paper.reproduce import reproduce
>>> report = reproduce("results", quick=True)      # doctest: +SKIP
>>> report["claims"]["rise_50_150"]["model_span_1"]  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..io.config import load_config
from ..solvers.adaptive import ensure_success, simulate
from ..model.profiles import realization_key, realization_keys
from ..model.vehicle import G

__all__ = ["ReproduceSettings", "FULL", "QUICK", "reproduce", "FIGURES"]

FIGURES = {
    "fig08": ("fig08_deflection_0.5L.png",
              "Fig. 8: two-span guideway deflection at x = 0.5L (midspan 1) for 50, 100 and 150 m/s, smooth guideway"),
    "fig09": ("fig09_deflection_1.5L.png",
              "Fig. 9: two-span guideway deflection at x = 1.5L (midspan 2) for 50, 100 and 150 m/s, smooth guideway"),
    "fig10": ("fig10_max_deflection_vs_speed.png",
              "Fig. 10: maximum midspan deflection (span 1) against speed, single span and two spans"),
    "fig11": ("fig11_car_body_accel.png",
              "Fig. 11: car-body vertical acceleration at the centre of gravity, 50/100/150 m/s, two spans"),
    "fig12": ("fig12_car_body_pitch_accel.png",
              "Fig. 12: car-body angular (pitch) acceleration, 50/100/150 m/s, two spans"),
    "fig13": ("fig13_frame1_accel.png",
              "Fig. 13: vertical acceleration of the first (front) levitation frame, 50/100/150 m/s, two spans"),
    "fig14": ("fig14_roughness_profile.png",
              "Fig. 14: guideway irregularity profile (realization 0 of the default power-law PSD)"),
    "fig15": ("fig15_roughness_psd.png",
              "Fig. 15: Welch PSD of generated profiles against the target PSD"),
    "fig16": ("fig16_smooth_vs_rough_deflection.png",
              "Fig. 16: deflection at x = 0.5L at 150 m/s, smooth against rough guideway"),
    "fig17": ("fig17_smooth_vs_rough_car_body_accel.png",
              "Fig. 17: car-body vertical acceleration at 150 m/s, smooth against rough guideway"),
    "fig18": ("fig18_smooth_vs_rough_pitch_accel.png",
              "Fig. 18: car-body pitch acceleration at 150 m/s, smooth against rough guideway"),
    "fig19": ("fig19_daf_vs_speed.png",
              "Fig. 19: DAF of the midspan-1 deflection against speed, with the paper's Table 3 and the guideline"),
    "fig20": ("fig20_optimization_history.png",
              "Fig. 20: objective (ride index, eq. 30; mean over the rough profiles, and the smooth objective beside "
              "it) at each iteration of this model's optimisation"),
    "fig21": ("fig21_car_end_accel_optimized.png",
              "Fig. 21: car-body front-end vertical acceleration, initial against optimised suspensions, 150 m/s, "
              "rough guideway (realization 0; the optimisation's guideway)"),
    "fig22": ("fig22_deflection_optimized.png",
              "Fig. 22: guideway deflection at both midspans, initial against optimised suspensions, 150 m/s, "
              "rough guideway (realization 0)"),
    "fig23": ("fig23_accel_psd_initial.png",
              "Fig. 23: PSD of the car-body vertical acceleration, initial (Table 5) suspension, rough guideway"),
    "fig24": ("fig24_accel_psd_optimized.png",
              "Fig. 24: PSD of the car-body vertical acceleration, optimised suspension, rough guideway"),
}
"""Figure key → (file name, caption)."""

PAPER = {
    "rise_50_150": 0.30, "two_span_reduction": 0.30, "car_body_peak_g": 0.03, "frame_peak_g": 0.7,
    "car_accel_reduction": 0.60, "deflection_reduction": 0.25, "opt_iterations": 16,
}
"""The paper's headline figures (sections 5.1, 5.4, abstract)."""


@dataclasses.dataclass(frozen=True)
class ReproduceSettings:
    """Sizes of the reproduction's studies.

    Attributes:
        n_modes: beam modes of every guideway (the paper's case: 10).
        smooth_speeds: speeds of the smooth runs of Figs. 8–13 (m/s).
        sweep_speeds: speeds of the sweep of Figs. 10, 19 (m/s); must include Table 3's.
        mc_speeds: speeds of the Monte Carlo study (m/s).
        mc_realizations: rough profiles per speed.
        mc_chunk: runs per vmapped chunk.
        psd_realizations, psd_length: profiles (of this length, m) behind Fig. 15.
        optimise: run this model's suspension optimisation (needs :mod:`maglev_jax.studies.optimize`).
        opt_methods: optimisation methods run (``"pattern"``: the paper's pattern
            search; ``"gradient"``: exact gradients through the solver).
        opt_objective, opt_realizations, opt_max_iterations: passed to
            ``optimize_suspension``. The default objective is the ride index averaged
            over ``opt_realizations`` rough profiles (common random numbers), the
            guideway the paper's comfort assessment implies.
        opt_smooth_beside: also optimise the smooth-guideway objective (exact
            gradients) and show its optimum beside the rough one.
    """

    n_modes: int = 10
    smooth_speeds: tuple = (50.0, 100.0, 150.0)
    sweep_speeds: tuple = tuple(float(v) for v in range(25, 151, 5))
    mc_speeds: tuple = (50.0, 100.0, 150.0)
    mc_realizations: int = 100
    mc_chunk: int = 25
    psd_realizations: int = 8
    psd_length: float = 1000.0
    optimise: bool = True
    opt_methods: tuple = ("pattern", "gradient")
    opt_objective: str = "rough"
    opt_realizations: int = 8
    opt_max_iterations: int | None = None
    opt_smooth_beside: bool = True


FULL = ReproduceSettings()
"""The full study: 26-speed sweep (25–150 m/s every 5 m/s), 100 rough realizations
at each of 50, 100, 150 m/s, pattern search to convergence."""

QUICK = ReproduceSettings(sweep_speeds=(25.0, 50.0, 80.0, 100.0, 125.0, 140.0, 150.0), mc_speeds=(150.0,),
                          mc_realizations=8, mc_chunk=8, psd_realizations=4, opt_methods=("gradient",))
"""``--quick``: 7 sweep speeds (Table 3's five, 80 and 150 m/s), 8 rough
realizations at 150 m/s only, 4 profiles behind Fig. 15, and the optimisation by
exact gradients only (the full run adds the paper's pattern search on the same
objective); the same 10 modes, solver and 8 rough profiles in the objective."""

TABLE3_SPEEDS = (25.0, 50.0, 100.0, 125.0, 140.0)
SWEEP_CHUNK = 8  # speeds per vmapped call, the default of ``maglev-jax sweep --chunk-size``


class _Log:
    def __init__(self, enabled: bool, n_steps: int):
        self.enabled, self.n, self.k, self.t0 = enabled, n_steps, 0, time.perf_counter()
        self.timings, self.key, self.t_step = {}, None, self.t0

    def finish(self):
        self.timings[self.key] = time.perf_counter() - self.t_step
        return {k: round(v, 2) for k, v in self.timings.items()}

    def step(self, what: str, key: str):
        now = time.perf_counter()
        if self.k:
            self.timings[self.key] = now - self.t_step
        self.k, self.key, self.t_step = self.k + 1, key, now
        if self.enabled:
            print(f"[{time.perf_counter() - self.t0:7.1f} s] {self.k}/{self.n} {what}", file=sys.stderr, flush=True)

    def info(self, what: str):
        if self.enabled:
            print(f"[{time.perf_counter() - self.t0:7.1f} s]     {what}", file=sys.stderr, flush=True)


class _Runner:
    """One smooth or rough crossing exactly as ``maglev-jax simulate`` runs it."""

    def __init__(self, base_cfg):
        self.base = base_cfg
        self._jit, self._profiles = {}, {}

    def cfg(self, **overrides):
        return self.base.with_overrides(**overrides)

    def run(self, cfg, rough: bool = False):
        """``(response, summary, guideway)`` of ``cfg`` (rough: realization 0 of
        ``roughness.seed``, the profile ``simulate`` uses when the file sets
        ``roughness.model``)."""
        from ..io.summary import simulation_summary

        guideway, vehicle = cfg.build()
        solver = cfg.solver()
        profile = None
        if rough:
            gen = cfg.profile_generator()
            seed = cfg.data["roughness"]["seed"]
            ident = (repr(gen.psd), gen.x0, gen.length, gen.dx, gen.n_components, seed)
            if ident not in self._profiles:  # the same profile for every suspension: draw it once
                self._profiles[ident] = gen(realization_key(seed, 0))
            profile = self._profiles[ident]
        from ..solvers.resolution import check_resolution

        check_resolution(guideway, vehicle, cfg.speed, solver=solver, tail_s=cfg.tail_s, irregularity=profile)
        if solver not in self._jit:
            self._jit[solver] = jax.jit(lambda g, v, V, tail, prof: simulate(
                g, v, V, tail_s=tail, probes=None, solver=solver, irregularity=prof))
        resp = ensure_success(jax.block_until_ready(self._jit[solver](guideway, vehicle, cfg.speed, cfg.tail_s,
                                                                      profile)), solver)
        summary = simulation_summary(resp, guideway, cfg.data["vehicle"]["type"], True)
        summary["ride_index"] = float(summary["ride_index"])
        return resp, summary, guideway


def _np(x):
    return np.asarray(x)


def _rel(a, b):
    return float(a) / float(b) - 1.0


def _suspension_overrides(values: dict):
    return {f"suspension__{k}": (list(map(float, v)) if np.ndim(v) else float(v)) for k, v in values.items()}


def _accel_psd(resp, nperseg: int = 1024):
    """Welch PSD (g²/Hz) of the car-body CG acceleration of one run."""
    from ..outputs.comfort import welch_psd

    t = _np(resp.t)
    a = _np(resp.car_body_accel[:, 0]) / G
    f, p = welch_psd(a, float(t[1] - t[0]), nperseg=min(nperseg, a.size))
    return _np(f), _np(p)


def _comfort_numbers(resp):
    from ..outputs.comfort import iso2631_comfort_class, sperling_wz, weighted_rms
    from ..outputs.metrics import rms

    t = _np(resp.t)
    dt = float(t[1] - t[0])
    a = resp.car_body_accel[:, 0]
    aw = float(weighted_rms(a, dt))
    return {"iso2631_wk_rms_m_s2": aw, "iso2631_class": iso2631_comfort_class(aw),
            "sperling_wz": float(sperling_wz(a, dt)), "rms_m_s2": float(rms(a, resp.t))}


def _stationary_psd(vehicle, psd, speed, f):
    """Car-body CG acceleration PSD on rigid rough track (g²/Hz), ``|H|² S(ω/V)/V``
    (:func:`maglev_jax.solvers.frequency.body_accel_psd`), per Hz: ``S_f = 2π S_ω``."""
    return 2 * np.pi * _np(_body_accel_psd_jit(vehicle, psd, 2 * np.pi * jnp.asarray(f), float(speed))) / G**2


@eqx.filter_jit
def _body_accel_psd_jit(vehicle, psd, omega, speed):
    from ..solvers.frequency import body_accel_psd

    return body_accel_psd(vehicle, psd, omega, speed)


# ---------------------------------------------------------------------------
# the suspension optimisation (maglev_jax.studies.optimize)
# ---------------------------------------------------------------------------


def run_optimisation(settings: ReproduceSettings, log=None):
    """This model's suspension optimisation (MODEL.md section 7) through
    :func:`maglev_jax.studies.optimize.optimize_suspension`, as ``maglev-jax optimize
    --method M --objective O --realizations K``, for each method of
    ``settings.opt_methods``, and (``settings.opt_smooth_beside``) the smooth-guideway
    objective by exact gradients beside it.

    Arguments:
        settings: methods, objective, realizations, iteration cap, modes.
        log: optional callable for a progress line.

    Returns:
        ``(results, info)``: the optimisation results by method, plus ``"smooth"``
        for the smooth objective beside a rough one (empty where the optimisation
        module is not installed), and a JSON-ready dict: per method its ``to_dict()``
        plus the history's objective values, ``best`` (the method with the lowest
        final objective), ``smooth`` (the smooth objective's run), the objective,
        ``realizations``, ``window``, or a ``status`` line.
    """
    try:
        from ..studies.optimize import optimize_suspension
    except ImportError:
        return {}, {"status": "not run: maglev_jax.studies.optimize is not part of this installation"}
    if not settings.optimise or not settings.opt_methods:
        return {}, {"status": "not run (settings.optimise = False)"}
    cfg = load_config(None).with_overrides(guideway__n_modes=settings.n_modes)
    rough = settings.opt_objective == "rough"
    results = {}
    info = {"status": "ok", "objective": settings.opt_objective,
            "realizations": settings.opt_realizations if rough else 1, "seed": int(cfg.data["roughness"]["seed"]),
            "tail_s": cfg.tail_s, "methods": {}}

    def one(method, objective):
        res = optimize_suspension(cfg, method=method, objective=objective, realizations=settings.opt_realizations,
                                  seed=0, max_iterations=settings.opt_max_iterations)
        d = json.loads(json.dumps(res.to_dict(), default=_json_default))
        d["history_objective"] = [float(h["objective"]) for h in res.history]
        if log:
            what = f"mean over {res.realizations} rough profiles" if objective == "rough" else "smooth guideway"
            log(f"optimisation ({method}, {what}): ride index {d['objective_initial']:.5g} -> "
                f"{d['objective_final']:.5g} m/s^2 in {d['n_iterations']} iterations, {d['n_simulations']:.0f} "
                f"simulations, {d['wall_s']:.1f} s")
        return res, d

    for method in settings.opt_methods:
        results[method], info["methods"][method] = one(method, settings.opt_objective)
    info["best"] = min(info["methods"], key=lambda m: info["methods"][m]["objective_final"])
    info["window"] = results[info["best"]].window
    if settings.opt_smooth_beside and rough:
        results["smooth"], info["smooth"] = one("gradient", "smooth")
    return results, info


def _rough_terms(settings: ReproduceSettings, cases: dict) -> dict:
    """The rough objective's terms (means over the ``K`` profiles of the optimisation:
    ride index, peak and RMS car-end acceleration, peak air gap, peak deflection) of
    each suspension of ``cases`` (name → parameter values), over the window with the
    configuration's tail (``"tail"``) and over the crossing alone (``"crossing_only"``,
    the same profiles)."""
    from ..studies.optimize import SuspensionDesign, design_terms, rough_objective

    cfg = load_config(None).with_overrides(guideway__n_modes=settings.n_modes)
    obj = rough_objective(cfg, settings.opt_realizations, seed=int(cfg.data["roughness"]["seed"]))
    paper, frames = (SuspensionDesign(per_frame=pf, n_frames=obj.car.n_frames) for pf in (False, True))
    out = {}
    for name, values in cases.items():
        uniform = all(np.ndim(v) == 0 for v in values.values())  # the optimiser's own compiled design space
        space = paper if uniform else frames
        x = np.concatenate([np.broadcast_to(np.asarray(values[k], float), (space.width,)) for k in space.names])
        out[name] = {}
        for window, o in (("tail", obj), ("crossing_only", eqx.tree_at(lambda o: o.tail_s, obj, jnp.asarray(0.0)))):
            t = design_terms(o, space, jnp.asarray(x))
            if not bool(t["success"]):
                from ..solvers.options import SolverError

                raise SolverError(f"the solver did not finish a rough run of the {name} suspension")
            out[name][window] = {k: float(v) for k, v in t.items() if k not in ("success", "objective")}
    return out


# ---------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------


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
    from .._version import __version__
    from ..studies.montecarlo import run_study
    from .figures import plot_accel_psd, plot_profile, plot_profile_welch, plot_time_histories
    from ..io.plots import plot_sweep
    from ..model.presets import TABLE3_DAF, TABLE5_INITIAL, TABLE5_OPTIMIZED
    from ..io.summary import probe_names
    from ..studies.sweep import speed_sweep, sweep_table

    s = settings or (QUICK if quick else FULL)
    if 150.0 not in [float(v) for v in s.smooth_speeds]:
        raise ValueError(f"settings.smooth_speeds must include 150 m/s (the paper's case), got {s.smooth_speeds}")
    if 150.0 not in [float(v) for v in s.sweep_speeds]:
        raise ValueError(f"settings.sweep_speeds must include 150 m/s (the paper's case), got {s.sweep_speeds}")
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = _Log(progress, 5)
    fig = {k: out / v[0] for k, v in FIGURES.items()}
    written = {}
    base = load_config(None).with_overrides(guideway__n_modes=s.n_modes)
    runner = _Runner(base)
    mode = "quick" if s == QUICK else ("full" if s == FULL else "custom")
    rep = {"maglev_jax_version": __version__, "jax_version": jax.__version__, "mode": mode, "quick": mode == "quick",
           "settings": dataclasses.asdict(s)}

    # 1 -- smooth runs: Figs. 8, 9, 11, 12, 13 -------------------------------------------------
    log.step(f"smooth guideway, two spans at {', '.join(f'{v:g}' for v in s.smooth_speeds)} m/s "
             "(maglev-jax simulate)", "smooth")
    smooth, resp2 = {"2": {}, "1": {}}, {}
    for V in s.smooth_speeds:
        r, summ, g2 = runner.run(runner.cfg(guideway__n_spans=2, simulation__speed=V))
        smooth["2"][f"{V:g}"], resp2[V] = summ, r
    rep["smooth"] = smooth
    span = float(base.data["guideway"]["span_length"])
    # the frames with the paper's literal gap rate (partial derivative, no V φ' q term) beside the default
    r_part, summ_part, _ = runner.run(runner.cfg(guideway__n_spans=2, simulation__speed=150.0,
                                                 simulation__gap_rate="partial"))
    frames = {}
    for name, r in (("total", resp2.get(150.0)), ("partial", r_part)):
        if r is None:
            continue
        fa = np.max(np.abs(_np(r.frame_accel)), axis=0) / G
        frames[name] = {"front_frame_peak_g": float(fa[0]), "frame_peaks_g": [float(v) for v in fa],
                        "frame_accel_peak_g": float(fa.max())}
    frames["partial"].update(car_body_accel_peak_g=summ_part["car_body_accel_peak_g"],
                             ride_index=summ_part["ride_index"])
    rep["frames_150"] = frames

    def speed_series(get, scale=1.0):
        return [{"t": _np(resp2[V].t), "y": scale * _np(get(resp2[V])), "label": f"V = {V:g} m/s"}
                for V in s.smooth_speeds]

    for key, k, where in (("fig08", 0, "0.5L"), ("fig09", 1, "1.5L")):
        series = speed_series(lambda r, k=k: r.deflection[:, k], 1e3)
        for sr, V in zip(series, s.smooth_speeds):
            sr["label"] += f" (max {1e3 * smooth['2'][f'{V:g}']['max_deflection_m'][f'span_{k + 1}']:.3f} mm)"
        written[key] = plot_time_histories(
            series, fig[key], title=f"Two-span guideway deflection at x = {where} = {(k + 0.5) * span:.2f} m "
            "(smooth guideway)", ylabel="deflection (mm, down +)",
            note=f"static max {1e3 * smooth['2']['150']['static_deflection_m'][f'span_{k + 1}']:.3f} mm; "
                 "t = 0: front frame enters the guideway")
    series = speed_series(lambda r: r.car_body_accel[:, 0], 1 / G)
    for sr, V in zip(series, s.smooth_speeds):
        sr["label"] += f" (peak {smooth['2'][f'{V:g}']['car_body_accel_peak_g']:.4f} g)"
    written["fig11"] = plot_time_histories(series, fig["fig11"], title="Car-body vertical acceleration at the centre "
                                           "of gravity (two spans, smooth)", ylabel="acceleration (g, down +)")
    series = speed_series(lambda r: r.pitch_accel[:, 0])
    for sr, V in zip(series, s.smooth_speeds):
        sr["label"] += f" (peak {float(np.max(np.abs(_np(resp2[V].pitch_accel)))):.4f} rad/s²)"
    written["fig12"] = plot_time_histories(series, fig["fig12"], title="Car-body angular (pitch) acceleration "
                                           "(two spans, smooth)", ylabel="pitch acceleration (rad/s²)")
    series = speed_series(lambda r: r.frame_accel[:, 0], 1 / G)
    for sr, V in zip(series, s.smooth_speeds):
        sr["label"] += f" (peak {float(np.max(np.abs(_np(resp2[V].frame_accel[:, 0])))) / G:.3f} g)"
    series.append({"t": _np(r_part.t), "y": _np(r_part.frame_accel[:, 0]) / G, "style": {"color": "k", "ls": "--",
                                                                                        "lw": 0.9},
                   "label": f"V = 150 m/s, paper's partial derivative for the gap rate (peak "
                            f"{frames['partial']['front_frame_peak_g']:.3f} g)"})
    written["fig13"] = plot_time_histories(series, fig["fig13"], title="Vertical acceleration of the first (front) "
                                           "levitation frame (two spans, smooth)", ylabel="acceleration (g, down +)",
                                           note="solid: total derivative (default); dashed: simulation.gap_rate = "
                                                "\"partial\"")

    # 2 -- speed sweep: Figs. 10, 19, Table 3 -----------------------------------------------------
    log.step(f"speed sweep, {len(s.sweep_speeds)} speeds x 1 and 2 spans (maglev-jax sweep)", "sweep")
    results, names = {}, {}
    for n in (1, 2):
        c = runner.cfg(guideway__n_spans=n)
        g, v = c.build()
        r = speed_sweep(g, v, list(s.sweep_speeds), tail_s=c.tail_s, solver=c.solver(max(s.sweep_speeds)),
                        chunk_size=SWEEP_CHUNK)
        if not r["success"].all():
            from ..solvers.options import SolverError

            raise SolverError(f"the sweep did not finish at some speeds ({n} spans); raise simulation.max_steps")
        results[n], names[n] = r, probe_names(r["probes"].size, True)
    md, csv = sweep_table(results, names, TABLE3_DAF)
    (out / "sweep.md").write_text(md)
    (out / "sweep.csv").write_text(csv)
    written["fig10"], written["fig19"] = plot_sweep(results, fig["fig10"], fig["fig19"], TABLE3_DAF)
    speeds = [float(v) for v in s.sweep_speeds]
    rep["sweep"] = {"speeds_m_s": speeds, "per_spans": {
        str(n): {key: {nm: [float(x) for x in results[n][key][:, k]] for k, nm in enumerate(names[n])}
                 for key in ("max_deflection_m", "static_deflection_m", "daf")} for n in (1, 2)}}
    i150 = speeds.index(150.0)
    smooth["1"]["150"] = {"source": "maglev-jax sweep --spans 1", "speed_m_s": 150.0, "n_spans": 1,
                          **{key: {"span_1": float(results[1][key][i150, 0])}
                             for key in ("max_deflection_m", "static_deflection_m", "daf")},
                          "car_body_accel_peak_g": float(results[1]["car_body_accel_peak_g"][i150])}
    table3 = []
    for V in TABLE3_SPEEDS:
        if V not in speeds:
            continue
        i = speeds.index(V)
        p1, p2, gl = TABLE3_DAF[V]
        table3.append({"speed_m_s": V, "paper_single": p1, "paper_two": p2, "guideline": gl,
                       "model_single": float(results[1]["daf"][i, 0]),
                       "model_two_span_1": float(results[2]["daf"][i, 0]),
                       "model_two_span_2": float(results[2]["daf"][i, 1])})

    # 3 -- roughness: Figs. 14-18, Monte Carlo ----------------------------------------------------
    log.step("rough guideway: profile and PSD, rough run at 150 m/s (simulate with roughness.model), "
             f"Monte Carlo {s.mc_realizations} realizations x {', '.join(f'{v:g}' for v in s.mc_speeds)} m/s",
             "roughness")
    rough_cfg = runner.cfg(guideway__n_spans=2, simulation__speed=150.0, roughness__model="power-law")
    psd = rough_cfg.psd()
    gen = rough_cfg.profile_generator()
    prof0 = gen(realization_key(rough_cfg.data["roughness"]["seed"], 0))
    xs = np.linspace(gen.x0, gen.x0 + gen.length, 4000)
    h0 = _np(prof0(jnp.asarray(xs))[0])
    total = float(g2.total_length())
    written["fig14"] = plot_profile(xs, h0, fig["fig14"], guideway_length=total,
                                    title=f"Guideway irregularity, realization 0 (σ = {1e3 * np.std(h0):.2f} mm; "
                                          f"target σ = {1e3 * np.sqrt(float(psd.variance())):.2f} mm)")
    from ..model.irregularity import sample_profile, spectral_profile

    dx = float(psd.wavelength_min) / 10
    xp = np.arange(0.0, s.psd_length, dx)
    keys = realization_keys(0, s.psd_realizations)
    draw = jax.jit(lambda keys: jax.vmap(lambda k: sample_profile(spectral_profile(k, psd, length=s.psd_length), 0.0,
                                                                  s.psd_length, dx)(jnp.asarray(xp))[0])(keys))
    hp = _np(draw(keys))
    written["fig15"] = plot_profile_welch(
        xp, hp, psd, fig["fig15"], title="PSD of generated guideway profiles against the target",
        label=f"Welch estimate, mean of {s.psd_realizations} profiles of {s.psd_length:g} m")
    from .figures import profile_psd_estimate

    om, s_est = profile_psd_estimate(xp, hp)
    lo, hi = (float(v) for v in psd.band())
    band = (om >= lo * 2) & (om <= hi / 2)
    psd_ratio = s_est[band] / _np(psd(om[band]))
    rep["roughness"] = {"model": "power-law", "A": float(psd.A), "w": float(psd.w),
                        "wavelength_min_m": float(psd.wavelength_min), "wavelength_max_m": float(psd.wavelength_max),
                        "sigma_target_m": float(np.sqrt(float(psd.variance()))),
                        "sigma_profile0_m": float(np.std(h0)),
                        "psd_ratio_median": float(np.median(psd_ratio)),
                        "psd_log_ratio_rms": float(np.sqrt(np.mean(np.log(psd_ratio) ** 2)))}
    rr, rough_summ, _ = runner.run(rough_cfg, rough=True)
    rs = resp2.get(150.0)
    if rs is None:
        rs, _, _ = runner.run(runner.cfg(guideway__n_spans=2, simulation__speed=150.0))
    smooth150 = smooth["2"].get("150") or runner.run(runner.cfg(guideway__n_spans=2, simulation__speed=150.0))[1]
    rep["rough_150"] = rough_summ
    pair = lambda get, scale: [  # noqa: E731
        {"t": _np(rs.t), "y": scale * _np(get(rs)), "label": "smooth guideway", "style": {"color": "C0"}},
        {"t": _np(rr.t), "y": scale * _np(get(rr)), "label": "rough guideway (realization 0)",
         "style": {"color": "C3", "lw": 0.9}}]
    series = pair(lambda r: r.deflection[:, 0], 1e3)
    series[0]["label"] += f", max {1e3 * smooth150['max_deflection_m']['span_1']:.3f} mm"
    series[1]["label"] += f", max {1e3 * rough_summ['max_deflection_m']['span_1']:.3f} mm"
    written["fig16"] = plot_time_histories(series, fig["fig16"], title="Deflection at x = 0.5L, 150 m/s: smooth "
                                           "against rough guideway", ylabel="deflection (mm, down +)")
    series = pair(lambda r: r.car_body_accel[:, 0], 1 / G)
    series[0]["label"] += f", peak {smooth150['car_body_accel_peak_g']:.4f} g"
    series[1]["label"] += f", peak {rough_summ['car_body_accel_peak_g']:.4f} g"
    written["fig17"] = plot_time_histories(series, fig["fig17"], title="Car-body vertical acceleration (CG), 150 m/s: "
                                           "smooth against rough guideway", ylabel="acceleration (g, down +)")
    series = pair(lambda r: r.pitch_accel[:, 0], 1.0)
    for sr, r in zip(series, (rs, rr)):
        sr["label"] += f", peak {float(np.max(np.abs(_np(r.pitch_accel)))):.4f} rad/s²"
    written["fig18"] = plot_time_histories(series, fig["fig18"], title="Car-body pitch acceleration, 150 m/s: smooth "
                                           "against rough guideway", ylabel="pitch acceleration (rad/s²)")

    mc_cfg = runner.cfg(guideway__n_spans=2)
    gmc, vmc = mc_cfg.build()
    mc_gen = mc_cfg.profile_generator(max(s.mc_speeds))
    mc = run_study(gmc, vmc, list(s.mc_speeds), s.mc_realizations, mc_gen, seed=mc_cfg.data["roughness"]["seed"],
                   tail_s=mc_cfg.tail_s, probes=None, solver=mc_cfg.solver(max(s.mc_speeds)), chunk_size=s.mc_chunk,
                   progress=progress)
    mc_names = probe_names(gmc.n_spans, True)
    per_speed = []
    for e in mc.stats:
        e = dict(e)
        e["max_deflection_m"] = dict(zip(mc_names, e["max_deflection_m"].values()))
        per_speed.append(e)
    rep["montecarlo"] = {"speeds_m_s": [float(v) for v in s.mc_speeds], "n_realizations": s.mc_realizations,
                         "chunk_size": s.mc_chunk, "seed": int(mc_cfg.data["roughness"]["seed"]),
                         "amplitudes": mc_cfg.data["roughness"]["amplitudes"],
                         "wall_s": mc.wall_s, "per_speed": per_speed}
    log.info(f"Monte Carlo: {mc.wall_s:.1f} s")

    # 4 -- suspension: Table 5 in this model, this model's optimum, Figs. 20-24 -------------------
    log.step("suspension optimisation (maglev_jax.studies.optimize)", "optimisation")
    opt_runs, opt_info = run_optimisation(s, log.info)
    rep["optimisation"] = opt_info
    if opt_runs:
        from ..io.plots import plot_optimization_history

        main_runs = [opt_runs[m] for m in s.opt_methods]
        others = main_runs[1:] + ([opt_runs["smooth"]] if "smooth" in opt_runs else [])
        written["fig20"] = plot_optimization_history(main_runs[0], fig["fig20"], others=others) or fig["fig20"]

    log.step("suspension: initial, paper's Table 5 and optimised values re-simulated at 150 m/s, comfort PSDs",
             "suspension")
    cases = {"initial": TABLE5_INITIAL, "paper_table5": TABLE5_OPTIMIZED}

    def params_of(d):
        return {k: (float(v[0]) if np.ndim(v) and np.all(np.asarray(v) == v[0]) else list(v))
                for k, v in d["params_final"].items()}

    if opt_runs:
        cases["model_optimum"] = params_of(opt_info["methods"][opt_info["best"]])
        if "smooth" in opt_info:
            cases["model_optimum_smooth"] = params_of(opt_info["smooth"])
    susp = {}
    for name, values in cases.items():
        c = runner.cfg(guideway__n_spans=2, simulation__speed=150.0, **_suspension_overrides(values))
        r_s, sm, _ = runner.run(c)
        r_r, rg, _ = runner.run(c.with_overrides(roughness__model="power-law"), rough=True)
        _, sm0, _ = runner.run(c.with_overrides(simulation__tail_s=0.0))
        susp[name] = {"params": {k: (list(map(float, v)) if np.ndim(v) else float(v)) for k, v in values.items()},
                      "smooth": sm, "rough": rg, "comfort_rough": _comfort_numbers(r_r),
                      "smooth_crossing_only": {k: sm0[k] for k in ("ride_index", "car_end_accel_peak_g")},
                      "_resp": (r_s, r_r, c.vehicle())}
    if opt_runs and opt_info["objective"] == "rough":
        for name, t in _rough_terms(s, cases).items():
            susp[name]["rough_mean"], susp[name]["rough_mean_crossing_only"] = t["tail"], t["crossing_only"]
    ini = susp["initial"]
    for d in susp.values():
        d["change_vs_initial"] = {
            f"{which}_{key}": _rel(d[which][key], ini[which][key])
            for which in ("smooth", "rough") for key in ("car_end_accel_peak_g", "car_body_accel_peak_g",
                                                         "ride_index")}
        for which in ("smooth", "rough"):
            for k in ("span_1", "span_2"):
                d["change_vs_initial"][f"{which}_max_deflection_{k}"] = _rel(d[which]["max_deflection_m"][k],
                                                                           ini[which]["max_deflection_m"][k])
        d["change_vs_initial"]["smooth_crossing_only_ride_index"] = _rel(
            d["smooth_crossing_only"]["ride_index"], ini["smooth_crossing_only"]["ride_index"])
        if "rough_mean" in d:
            for key in ("ride_index", "car_end_peak", "car_end_rms", "max_deflection"):
                d["change_vs_initial"][f"rough_mean_{key}"] = _rel(d["rough_mean"][key], ini["rough_mean"][key])
                d["change_vs_initial"][f"rough_mean_crossing_only_{key}"] = _rel(
                    d["rough_mean_crossing_only"][key], ini["rough_mean_crossing_only"][key])
    k_txt = f"{opt_info.get('realizations')} rough profiles" if opt_info.get("objective") == "rough" else "smooth"
    labels = {"initial": "initial (Table 5 initial values)", "paper_table5": "paper's optimised values (Table 5)",
              "model_optimum": f"this model's optimum ({opt_info.get('best')}, {k_txt})",
              "model_optimum_smooth": "this model's smooth-guideway optimum (gradient)"}
    styles = {"initial": {"color": "k", "lw": 1.2}, "paper_table5": {"color": "C1"}, "model_optimum": {"color": "C2"},
              "model_optimum_smooth": {"color": "C4", "ls": ":"}}
    fig_case = "rough" if opt_info.get("objective") == "rough" else "smooth"
    idx = 1 if fig_case == "rough" else 0
    where = "rough two-span guideway (realization 0)" if fig_case == "rough" else "smooth two-span guideway"
    series = []
    for name, d in susp.items():
        r_ = d["_resp"][idx]
        series.append({"t": _np(r_.t), "y": _np(r_.car_end_accel[:, 0, 0]) / G, "style": styles[name],
                       "label": f"{labels[name]}: peak (either end) {d[fig_case]['car_end_accel_peak_g']:.4f} g"})
    written["fig21"] = plot_time_histories(series, fig["fig21"], title="Car-body front-end vertical acceleration, "
                                           f"150 m/s, {where}", ylabel="acceleration (g, down +)")
    series = []
    for name, d in susp.items():
        r_ = d["_resp"][idx]
        for k, ls in ((0, "-"), (1, "--")):
            series.append({"t": _np(r_.t), "y": 1e3 * _np(r_.deflection[:, k]),
                           "style": {**styles[name], "ls": ls},
                           "label": f"{labels[name]}, {k + 0.5:g}L: max "
                                    f"{1e3 * d[fig_case]['max_deflection_m'][f'span_{k + 1}']:.3f} mm"})
    written["fig22"] = plot_time_histories(series, fig["fig22"], title="Guideway deflection at 0.5L (solid) and 1.5L "
                                           f"(dashed), 150 m/s, {where}", ylabel="deflection (mm, down +)")
    f_st = np.geomspace(0.5, 100.0, 600)
    note = "UTACV limit curve not drawn:\nno citable source for its numbers"
    welch_ini = _accel_psd(ini["_resp"][1])
    st_ini = _stationary_psd(ini["_resp"][2], psd, 150.0, f_st)
    aw = ini["comfort_rough"]["iso2631_wk_rms_m_s2"]
    written["fig23"] = plot_accel_psd(
        [{"f": welch_ini[0], "psd": welch_ini[1], "style": {"color": "k"},
          "label": f"two-span rough run, Welch (ISO 2631 a_w = {aw:.3f} m/s²)"},
         {"f": f_st, "psd": st_ini, "style": {"color": "0.5", "ls": "--"},
          "label": "stationary, rigid rough track: |H|² S(ω/V)/V"}],
        fig["fig23"], title="Car-body acceleration PSD, initial suspension, 150 m/s", note=note)
    curves = [{"f": f_st, "psd": st_ini, "style": {"color": "0.6", "ls": ":"},
               "label": "initial suspension, stationary rigid track (reference)"}]
    for name in ("paper_table5", "model_optimum"):
        if name not in susp:
            continue
        d = susp[name]
        w_f, w_p = _accel_psd(d["_resp"][1])
        aw = d["comfort_rough"]["iso2631_wk_rms_m_s2"]
        curves.append({"f": w_f, "psd": w_p, "style": styles[name],
                       "label": f"{labels[name]}, two-span rough run, Welch (a_w = {aw:.3f} m/s²)"})
        curves.append({"f": f_st, "psd": _stationary_psd(d["_resp"][2], psd, 150.0, f_st),
                       "style": {**styles[name], "ls": "--"}, "label": f"{labels[name]}, stationary rigid track"})
    written["fig24"] = plot_accel_psd(curves, fig["fig24"], title="Car-body acceleration PSD, optimised suspension, "
                                      "150 m/s", note=note)
    for d in susp.values():
        d.pop("_resp")
    rep["suspension"] = susp

    # claims ----------------------------------------------------------------------------------------
    sm2, sm1 = smooth["2"], smooth["1"]
    claims = {}
    if "50" in sm2 and "150" in sm2:
        claims["rise_50_150"] = {
            "paper": PAPER["rise_50_150"],
            "model_span_1": _rel(sm2["150"]["max_deflection_m"]["span_1"], sm2["50"]["max_deflection_m"]["span_1"]),
            "model_span_2": _rel(sm2["150"]["max_deflection_m"]["span_2"], sm2["50"]["max_deflection_m"]["span_2"])}
    claims["two_span_reduction"] = {
        "paper": PAPER["two_span_reduction"],
        "model_span_1": -_rel(smooth150["max_deflection_m"]["span_1"], sm1["150"]["max_deflection_m"]["span_1"]),
        "model_span_2": -_rel(smooth150["max_deflection_m"]["span_2"], sm1["150"]["max_deflection_m"]["span_1"])}
    claims["car_body_peak_g"] = {"paper": PAPER["car_body_peak_g"], "model": smooth150["car_body_accel_peak_g"]}
    claims["frame_peak_g"] = {"paper": PAPER["frame_peak_g"], "model": smooth150["frame_accel_peak_g"],
                              "model_front_frame": frames["total"]["front_frame_peak_g"],
                              "partial_derivative": frames["partial"]["frame_accel_peak_g"],
                              "partial_derivative_front_frame": frames["partial"]["front_frame_peak_g"],
                              "partial_derivative_car_body_peak_g": frames["partial"]["car_body_accel_peak_g"],
                              "partial_derivative_ride_index_change": _rel(frames["partial"]["ride_index"],
                                                                           smooth150["ride_index"])}
    claims["table3"] = table3
    mc150 = next((e for e in per_speed if e["speed_m_s"] == 150.0), None)
    if mc150 is not None:
        claims["roughness_effect_150"] = {
            "paper": "irregularity affects the car body much more than the guideway",
            "deflection_span_1_mean_change": _rel(mc150["max_deflection_m"]["span_1"]["mean"],
                                                  smooth150["max_deflection_m"]["span_1"]),
            "car_body_peak_mean_change": _rel(mc150["car_body_accel_peak_g"]["mean"],
                                              smooth150["car_body_accel_peak_g"]),
            "ride_index_mean_change": _rel(mc150["ride_index"]["mean"], smooth150["ride_index"])}
    t5 = susp["paper_table5"]["change_vs_initial"]
    claims["car_accel_reduction"] = {"paper": PAPER["car_accel_reduction"],
                                     "paper_table5_in_model_smooth": -t5["smooth_car_end_accel_peak_g"],
                                     "paper_table5_in_model_rough": -t5["rough_car_end_accel_peak_g"]}
    claims["deflection_reduction"] = {"paper": PAPER["deflection_reduction"],
                                      **{f"paper_table5_in_model_{w}_{k}": -t5[f"{w}_max_deflection_{k}"]
                                         for w in ("smooth", "rough") for k in ("span_1", "span_2")}}
    claims["table5"] = {"paper_percent_change": {k: 100 * _rel(TABLE5_OPTIMIZED[k], TABLE5_INITIAL[k])
                                                 for k in ("cp", "cs", "kp", "ks")},
                        "paper_values_ride_index_in_model": susp["paper_table5"]["smooth"]["ride_index"],
                        "initial_ride_index_in_model": ini["smooth"]["ride_index"],
                        "window": f"the crossing plus a {base.tail_s:g} s free-vibration tail",
                        "objective": opt_info.get("objective"), "realizations": opt_info.get("realizations")}
    if "rough_mean" in ini:
        claims["table5"]["rough_mean_change_vs_initial"] = {
            name: {k: d["change_vs_initial"][f"rough_mean_{k}"] for k in ("ride_index", "car_end_peak",
                                                                           "max_deflection")}
            for name, d in susp.items()}
        claims["car_accel_reduction"]["paper_table5_in_model_rough_mean"] = -t5["rough_mean_car_end_peak"]
    if "model_optimum" in susp:
        mo = susp["model_optimum"]["change_vs_initial"]
        claims["car_accel_reduction"]["model_optimum_smooth"] = -mo["smooth_car_end_accel_peak_g"]
        claims["car_accel_reduction"]["model_optimum_rough"] = -mo["rough_car_end_accel_peak_g"]
        for w in ("smooth", "rough"):
            for k in ("span_1", "span_2"):
                claims["deflection_reduction"][f"model_optimum_{w}_{k}"] = -mo[f"{w}_max_deflection_{k}"]
        best = opt_info["methods"][opt_info["best"]]
        claims["table5"]["model_method"] = opt_info["best"]
        claims["table5"]["model_percent_change"] = best.get("percent_change")
        claims["table5"]["model_params_final"] = best.get("params_final")
        claims["table5"]["model_n_iterations"] = {m: d["n_iterations"] for m, d in opt_info["methods"].items()}
        claims["table5"]["model_objective_final"] = best.get("objective_final")
        claims["table5"]["model_optimum_ride_index_resimulated"] = susp["model_optimum"]["smooth"]["ride_index"]
        if "rough_mean" in susp["model_optimum"]:
            claims["car_accel_reduction"]["model_optimum_rough_mean"] = -mo["rough_mean_car_end_peak"]
            claims["deflection_reduction"]["model_optimum_rough_mean"] = -mo["rough_mean_max_deflection"]
        if "smooth" in opt_info:
            sm_opt = opt_info["smooth"]
            claims["table5"]["smooth_objective"] = {
                "method": "gradient", "percent_change": sm_opt["percent_change"],
                "params_final": sm_opt["params_final"], "objective_initial": sm_opt["objective_initial"],
                "objective_final": sm_opt["objective_final"], "n_iterations": sm_opt["n_iterations"]}
    rep["claims"] = claims
    rep["figures"] = {FIGURES[k][0]: FIGURES[k][1] for k in FIGURES if k in written}
    rep["figures_missing"] = {FIGURES[k][0]: f"optimisation {opt_info['status']}" for k in FIGURES
                              if k not in written}
    rep["timings_s"] = log.finish()
    rep["wall_s"] = time.perf_counter() - t_start
    (out / "report.json").write_text(json.dumps(rep, indent=2, default=_json_default) + "\n")
    from .report import render_report

    (out / "report.md").write_text(render_report(rep))
    log.info(f"done in {rep['wall_s']:.1f} s; wrote {len(written)} figures, report.md and report.json in {out}")
    return rep


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if hasattr(x, "item"):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
