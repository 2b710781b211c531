"""The paper's suspension study (its section 5.4), one function each:

* :func:`run_optimisation` / :func:`optimisation_study`: this model's optimisation
  (:mod:`maglev_jax.studies.optimize`, as ``maglev-jax optimize``) and its history
  (Fig. 20);
* :func:`suspension_study`: the initial suspension, the paper's Table 5 optimised
  values and this model's optima re-simulated at 150 m/s, smooth and rough, with
  the rough objective's terms, the changes against the initial suspension, the
  before/after responses (Figs. 21, 22) and car-body acceleration PSDs with ISO
  2631-1 weighted RMS (Figs. 23, 24).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..io.config import load_config
from ..io.files import json_safe
from ..io.plots import plot_optimization_history
from ..model.presets import TABLE5_INITIAL, TABLE5_OPTIMIZED
from ..model.vehicle import G
from ..solvers.options import SolverError
from .common import Context, accel_psd, as_np, comfort_numbers, float_params, rel, stationary_psd, suspension_overrides
from .figures import plot_accel_psd, plot_time_histories
from ..studies.optimize import SuspensionDesign, design_terms, optimize_suspension, rough_objective
from .settings import ReproduceSettings

__all__ = ["run_optimisation", "optimisation_study", "suspension_cases", "rough_terms", "suspension_study"]

_PEAK_KEYS = ("car_end_accel_peak_g", "car_body_accel_peak_g", "ride_index")
_ROUGH_MEAN_KEYS = ("ride_index", "car_end_peak", "car_end_rms", "max_deflection")
_STYLES = {"initial": {"color": "k", "lw": 1.2}, "paper_table5": {"color": "C1"}, "model_optimum": {"color": "C2"},
           "model_optimum_smooth": {"color": "C4", "ls": ":"}}
_PSD_NOTE = "UTACV limit curve not drawn:\nno citable source for its numbers"


def _optimisation_config(settings: ReproduceSettings):
    return load_config(None).with_overrides(guideway__n_modes=settings.n_modes)


def _optimise_once(cfg, settings: ReproduceSettings, method: str, objective: str, log):
    res = optimize_suspension(cfg, method=method, objective=objective, realizations=settings.opt_realizations,
                              seed=0, max_iterations=settings.opt_max_iterations)
    d = json_safe(res.to_dict())
    d["history_objective"] = [float(h["objective"]) for h in res.history]
    if log:
        what = f"mean over {res.realizations} rough profiles" if objective == "rough" else "smooth guideway"
        log(f"optimisation ({method}, {what}): ride index {d['objective_initial']:.5g} -> "
            f"{d['objective_final']:.5g} m/s^2 in {d['n_iterations']} iterations, {d['n_simulations']:.0f} "
            f"simulations, {d['wall_s']:.1f} s")
    return res, d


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
    if not settings.optimise or not settings.opt_methods:
        return {}, {"status": "not run (settings.optimise = False)"}
    cfg = _optimisation_config(settings)
    rough = settings.opt_objective == "rough"
    results = {}
    info = {"status": "ok", "objective": settings.opt_objective,
            "realizations": settings.opt_realizations if rough else 1, "seed": int(cfg.data["roughness"]["seed"]),
            "tail_s": cfg.tail_s, "methods": {}}
    for method in settings.opt_methods:
        results[method], info["methods"][method] = _optimise_once(cfg, settings, method, settings.opt_objective, log)
    info["best"] = min(info["methods"], key=lambda m: info["methods"][m]["objective_final"])
    info["window"] = results[info["best"]].window
    if settings.opt_smooth_beside and rough:
        results["smooth"], info["smooth"] = _optimise_once(cfg, settings, "gradient", "smooth", log)
    return results, info


def optimisation_study(ctx: Context):
    """:func:`run_optimisation` with the reproduction's settings, and its history (Fig. 20).

    Arguments:
        ctx: the shared context.

    Returns:
        ``(info, results)`` as :func:`run_optimisation` returns them, swapped: the
        JSON-ready dict first.
    """
    opt_runs, opt_info = run_optimisation(ctx.settings, ctx.log.info)
    if opt_runs:
        main_runs = [opt_runs[m] for m in ctx.settings.opt_methods]
        others = main_runs[1:] + ([opt_runs["smooth"]] if "smooth" in opt_runs else [])
        path = ctx.fig("fig20")
        ctx.written["fig20"] = plot_optimization_history(main_runs[0], path, others=others) or path
    return opt_info, opt_runs


def _params_of(run: dict) -> dict:
    """An optimisation run's final parameters, one value where every frame has the same."""
    return {k: (float(v[0]) if np.ndim(v) and np.all(np.asarray(v) == v[0]) else list(v))
            for k, v in run["params_final"].items()}


def suspension_cases(opt_info: dict, optimised: bool) -> dict:
    """The suspensions re-simulated: name → parameter values.

    Arguments:
        opt_info: the optimisation's JSON-ready dict (:func:`run_optimisation`).
        optimised: the optimisation ran (its results are not empty).

    Returns:
        ``initial`` (Table 5's initial values), ``paper_table5`` (its optimised
        values) and, after an optimisation, ``model_optimum`` (the best method's)
        and ``model_optimum_smooth`` (the smooth objective's beside it).
    """
    cases = {"initial": TABLE5_INITIAL, "paper_table5": TABLE5_OPTIMIZED}
    if optimised:
        cases["model_optimum"] = _params_of(opt_info["methods"][opt_info["best"]])
        if "smooth" in opt_info:
            cases["model_optimum_smooth"] = _params_of(opt_info["smooth"])
    return cases


def rough_terms(settings: ReproduceSettings, cases: dict) -> dict:
    """The rough objective's terms of each suspension.

    Arguments:
        settings: the optimisation's realizations and modes.
        cases: name → parameter values.

    Returns:
        name → ``{"tail": ..., "crossing_only": ...}``: the means over the ``K``
        profiles of the optimisation (ride index, peak and RMS car-end
        acceleration, peak air gap, peak deflection) over the window with the
        configuration's tail and over the crossing alone (the same profiles), on
        the optimisation's default engine (the fast one for this linear car).

    Raises:
        SolverError: the solver did not finish a rough run.
    """
    cfg = _optimisation_config(settings)
    obj = rough_objective(cfg, settings.opt_realizations, seed=int(cfg.data["roughness"]["seed"]))
    paper, frames = (SuspensionDesign(per_frame=pf, n_frames=obj.car.n_frames) for pf in (False, True))
    windows = (("tail", obj), ("crossing_only", obj.with_tail(0.0)))
    out = {}
    for name, values in cases.items():
        uniform = all(np.ndim(v) == 0 for v in values.values())  # the optimiser's own compiled design space
        space = paper if uniform else frames
        x = np.concatenate([np.broadcast_to(np.asarray(values[k], float), (space.width,)) for k in space.names])
        out[name] = {}
        for window, o in windows:
            t = design_terms(o, space, jnp.asarray(x))
            if not bool(t["success"]):
                raise SolverError(f"the solver did not finish a rough run of the {name} suspension")
            out[name][window] = {k: float(v) for k, v in t.items() if k not in ("success", "objective")}
    return out


def _resimulate(ctx: Context, values: dict):
    """One suspension at 150 m/s on two spans: smooth, rough (realization 0) and
    smooth over the crossing alone; ``(case, (smooth response, rough response, car))``."""
    c = ctx.runner.cfg(guideway__n_spans=2, simulation__speed=150.0, **suspension_overrides(values))
    r_s, sm, _ = ctx.runner.run(c)
    r_r, rg, _ = ctx.runner.run(c.with_overrides(roughness__model="power-law"), rough=True)
    _, sm0, _ = ctx.runner.run(c.with_overrides(simulation__tail_s=0.0))
    case = {"params": float_params(values), "smooth": sm, "rough": rg, "comfort_rough": comfort_numbers(r_r),
            "smooth_crossing_only": {k: sm0[k] for k in ("ride_index", "car_end_accel_peak_g")}}
    return case, (r_s, r_r, c.vehicle())


def _change_vs_initial(d: dict, ini: dict) -> dict:
    """The relative changes of one suspension's figures against the initial one's."""
    ch = {f"{which}_{key}": rel(d[which][key], ini[which][key]) for which in ("smooth", "rough") for key in _PEAK_KEYS}
    for which in ("smooth", "rough"):
        for k in ("span_1", "span_2"):
            ch[f"{which}_max_deflection_{k}"] = rel(d[which]["max_deflection_m"][k], ini[which]["max_deflection_m"][k])
    ch["smooth_crossing_only_ride_index"] = rel(d["smooth_crossing_only"]["ride_index"],
                                                ini["smooth_crossing_only"]["ride_index"])
    if "rough_mean" in d:
        for key in _ROUGH_MEAN_KEYS:
            ch[f"rough_mean_{key}"] = rel(d["rough_mean"][key], ini["rough_mean"][key])
            ch[f"rough_mean_crossing_only_{key}"] = rel(d["rough_mean_crossing_only"][key],
                                                        ini["rough_mean_crossing_only"][key])
    return ch


def suspension_study(ctx: Context, opt_info: dict, optimised: bool, psd):
    """Every suspension of :func:`suspension_cases` re-simulated at 150 m/s, with the
    rough objective's terms (after a rough optimisation), the changes against the
    initial suspension, and Figs. 21–24.

    Arguments:
        ctx: the shared context.
        opt_info: the optimisation's JSON-ready dict; optimised: it ran.
        psd: the track PSD of the rough runs (for the stationary PSDs).

    Returns:
        name → ``{"params", "smooth", "rough", "comfort_rough", "smooth_crossing_only",
        ["rough_mean", "rough_mean_crossing_only"], "change_vs_initial"}``.
    """
    cases = suspension_cases(opt_info, optimised)
    susp, responses = {}, {}
    for name, values in cases.items():
        susp[name], responses[name] = _resimulate(ctx, values)
    if optimised and opt_info["objective"] == "rough":
        for name, t in rough_terms(ctx.settings, cases).items():
            susp[name]["rough_mean"], susp[name]["rough_mean_crossing_only"] = t["tail"], t["crossing_only"]
    ini = susp["initial"]
    for d in susp.values():
        d["change_vs_initial"] = _change_vs_initial(d, ini)
    labels = _case_labels(opt_info)
    _optimised_response_figures(ctx, susp, responses, opt_info, labels)
    _comfort_psd_figures(ctx, susp, responses, psd, labels)
    return susp


def _case_labels(opt_info: dict) -> dict:
    k_txt = f"{opt_info.get('realizations')} rough profiles" if opt_info.get("objective") == "rough" else "smooth"
    return {"initial": "initial (Table 5 initial values)", "paper_table5": "paper's optimised values (Table 5)",
            "model_optimum": f"this model's optimum ({opt_info.get('best')}, {k_txt})",
            "model_optimum_smooth": "this model's smooth-guideway optimum (gradient)"}


def _optimised_response_figures(ctx: Context, susp: dict, responses: dict, opt_info: dict, labels: dict):
    """Figs. 21 and 22: car-end acceleration and deflections of every suspension, on
    the optimisation's guideway."""
    fig_case = "rough" if opt_info.get("objective") == "rough" else "smooth"
    idx = 1 if fig_case == "rough" else 0
    where = "rough two-span guideway (realization 0)" if fig_case == "rough" else "smooth two-span guideway"
    series = []
    for name, d in susp.items():
        r_ = responses[name][idx]
        series.append({"t": as_np(r_.t), "y": as_np(r_.car_end_accel[:, 0, 0]) / G, "style": _STYLES[name],
                       "label": f"{labels[name]}: peak (either end) {d[fig_case]['car_end_accel_peak_g']:.4f} g"})
    ctx.written["fig21"] = plot_time_histories(series, ctx.fig("fig21"), title="Car-body front-end vertical "
                                               f"acceleration, 150 m/s, {where}", ylabel="acceleration (g, down +)")
    series = []
    for name, d in susp.items():
        r_ = responses[name][idx]
        for k, ls in ((0, "-"), (1, "--")):
            series.append({"t": as_np(r_.t), "y": 1e3 * as_np(r_.deflection[:, k]),
                           "style": {**_STYLES[name], "ls": ls},
                           "label": f"{labels[name]}, {k + 0.5:g}L: max "
                                    f"{1e3 * d[fig_case]['max_deflection_m'][f'span_{k + 1}']:.3f} mm"})
    ctx.written["fig22"] = plot_time_histories(series, ctx.fig("fig22"), title="Guideway deflection at 0.5L (solid) "
                                               f"and 1.5L (dashed), 150 m/s, {where}",
                                               ylabel="deflection (mm, down +)")


def _comfort_psd_figures(ctx: Context, susp: dict, responses: dict, psd, labels: dict):
    """Figs. 23 and 24: car-body acceleration PSDs of the rough runs (Welch) and on
    rigid rough track (stationary), initial and optimised suspensions."""
    f_st = np.geomspace(0.5, 100.0, 600)
    ini = susp["initial"]
    welch_ini = accel_psd(responses["initial"][1])
    st_ini = stationary_psd(responses["initial"][2], psd, 150.0, f_st)
    aw = ini["comfort_rough"]["iso2631_wk_rms_m_s2"]
    ctx.written["fig23"] = plot_accel_psd(
        [{"f": welch_ini[0], "psd": welch_ini[1], "style": {"color": "k"},
          "label": f"two-span rough run, Welch (ISO 2631 a_w = {aw:.3f} m/s²)"},
         {"f": f_st, "psd": st_ini, "style": {"color": "0.5", "ls": "--"},
          "label": "stationary, rigid rough track: |H|² S(ω/V)/V"}],
        ctx.fig("fig23"), title="Car-body acceleration PSD, initial suspension, 150 m/s", note=_PSD_NOTE)
    curves = [{"f": f_st, "psd": st_ini, "style": {"color": "0.6", "ls": ":"},
               "label": "initial suspension, stationary rigid track (reference)"}]
    for name in ("paper_table5", "model_optimum"):
        if name not in susp:
            continue
        w_f, w_p = accel_psd(responses[name][1])
        aw = susp[name]["comfort_rough"]["iso2631_wk_rms_m_s2"]
        curves.append({"f": w_f, "psd": w_p, "style": _STYLES[name],
                       "label": f"{labels[name]}, two-span rough run, Welch (a_w = {aw:.3f} m/s²)"})
        curves.append({"f": f_st, "psd": stationary_psd(responses[name][2], psd, 150.0, f_st),
                       "style": {**_STYLES[name], "ls": "--"}, "label": f"{labels[name]}, stationary rigid track"})
    ctx.written["fig24"] = plot_accel_psd(curves, ctx.fig("fig24"), title="Car-body acceleration PSD, optimised "
                                          "suspension, 150 m/s", note=_PSD_NOTE)
