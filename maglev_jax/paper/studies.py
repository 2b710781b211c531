"""The paper's studies of the guideway (its sections 5.1–5.3), one function each,
every one returning its part of the report and writing its figures:

* :func:`smooth_study`: the smooth two-span runs at ``settings.smooth_speeds``
  (``maglev-jax simulate --spans 2 --speed V``);
* :func:`frames_study`: the levitation frames at 150 m/s with both gap rates, and
  :func:`smooth_figures` (Figs. 8, 9, 11, 12, 13);
* :func:`sweep_study`: the speed sweep over one and two spans (``maglev-jax sweep``;
  Figs. 10, 19, ``sweep.md``, ``sweep.csv``);
* :func:`roughness_study`: the profile of realization 0 and the Welch PSD of
  generated profiles against the target (Figs. 14, 15);
* :func:`rough_run_study`: the rough run against the smooth one at 150 m/s (Figs. 16–18);
* :func:`montecarlo_study`: the Monte Carlo study (``maglev-jax montecarlo``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..io.files import atomic_write_text
from ..io.plots import plot_sweep
from ..io.summary import probe_names
from ..model.irregularity import sample_profile, spectral_profile
from ..model.presets import TABLE3_DAF
from ..model.profiles import realization_key, realization_keys
from ..model.vehicle import G
from ..solvers.options import SolverError
from ..studies.montecarlo import run_study
from ..studies.engines import pick_engine
from ..studies.sweep import ENGINES as SWEEP_ENGINES, speed_sweep, sweep_table
from .common import Context, as_np
from .figures import plot_profile, plot_profile_welch, plot_time_histories, profile_psd_estimate
from .settings import SWEEP_CHUNK

__all__ = ["smooth_study", "frames_study", "smooth_figures", "sweep_study", "roughness_study", "rough_run_study",
           "montecarlo_study"]

_SWEEP_KEYS = ("max_deflection_m", "static_deflection_m", "daf")


def _peak_abs(x) -> float:
    return float(np.max(np.abs(as_np(x))))


def smooth_study(ctx: Context):
    """The smooth two-span guideway at each of ``settings.smooth_speeds``.

    Arguments:
        ctx: the shared context.

    Returns:
        ``(smooth, responses)``: ``{"2": {speed: summary}, "1": {}}`` (speeds as
        ``f"{V:g}"``; the single span is filled in by :func:`sweep_study`) and the
        responses by speed.
    """
    smooth, responses = {"2": {}, "1": {}}, {}
    for V in ctx.settings.smooth_speeds:
        r, summary, _ = ctx.runner.run(ctx.runner.cfg(guideway__n_spans=2, simulation__speed=V))
        smooth["2"][f"{V:g}"], responses[V] = summary, r
    return smooth, responses


def _frame_peaks(resp) -> dict:
    fa = np.max(np.abs(as_np(resp.frame_accel)), axis=0) / G
    return {"front_frame_peak_g": float(fa[0]), "frame_peaks_g": [float(v) for v in fa],
            "frame_accel_peak_g": float(fa.max())}


def frames_study(ctx: Context, resp_150):
    """The levitation frames at 150 m/s, two spans: with the default total derivative
    of the gap (the smooth run ``resp_150``) and with the paper's literal partial
    derivative (no ``V φ' q`` term; ``simulation.gap_rate = "partial"``).

    Arguments:
        ctx: the shared context.
        resp_150: the smooth two-span response at 150 m/s.

    Returns:
        ``(frames, resp_partial)``: ``{"total": ..., "partial": ...}`` with the frame
        peaks (g; the partial one with the car body's peak and the ride index), and
        the response with the partial derivative.
    """
    r_part, summ_part, _ = ctx.runner.run(ctx.runner.cfg(guideway__n_spans=2, simulation__speed=150.0,
                                                         simulation__gap_rate="partial"))
    frames = {"total": _frame_peaks(resp_150), "partial": _frame_peaks(r_part)}
    frames["partial"].update(car_body_accel_peak_g=summ_part["car_body_accel_peak_g"],
                             ride_index=summ_part["ride_index"])
    return frames, r_part


def _speed_series(ctx: Context, responses, get, scale=1.0):
    return [{"t": as_np(responses[V].t), "y": scale * as_np(get(responses[V])), "label": f"V = {V:g} m/s"}
            for V in ctx.settings.smooth_speeds]


def _deflection_figures(ctx: Context, smooth, responses):
    """Figs. 8 and 9: the deflection at both midspans."""
    span = float(ctx.runner.base.data["guideway"]["span_length"])
    sm2 = smooth["2"]
    for key, k, where in (("fig08", 0, "0.5L"), ("fig09", 1, "1.5L")):
        series = _speed_series(ctx, responses, lambda r, k=k: r.deflection[:, k], 1e3)
        for sr, V in zip(series, ctx.settings.smooth_speeds):
            sr["label"] += f" (max {1e3 * sm2[f'{V:g}']['max_deflection_m'][f'span_{k + 1}']:.3f} mm)"
        ctx.written[key] = plot_time_histories(
            series, ctx.fig(key), title=f"Two-span guideway deflection at x = {where} = {(k + 0.5) * span:.2f} m "
            "(smooth guideway)", ylabel="deflection (mm, down +)",
            note=f"static max {1e3 * sm2['150']['static_deflection_m'][f'span_{k + 1}']:.3f} mm; "
                 "t = 0: front frame enters the guideway")


def smooth_figures(ctx: Context, smooth, responses, frames, resp_partial):
    """Figs. 8, 9, 11, 12 and 13 of the smooth two-span runs.

    Arguments:
        ctx: the shared context (the figures are recorded in ``ctx.written``).
        smooth, responses: as :func:`smooth_study` returns them.
        frames, resp_partial: as :func:`frames_study` returns them.

    Returns:
        ``None``.
    """
    speeds = ctx.settings.smooth_speeds
    _deflection_figures(ctx, smooth, responses)
    series = _speed_series(ctx, responses, lambda r: r.car_body_accel[:, 0], 1 / G)
    for sr, V in zip(series, speeds):
        sr["label"] += f" (peak {smooth['2'][f'{V:g}']['car_body_accel_peak_g']:.4f} g)"
    ctx.written["fig11"] = plot_time_histories(series, ctx.fig("fig11"), title="Car-body vertical acceleration at "
                                               "the centre of gravity (two spans, smooth)",
                                               ylabel="acceleration (g, down +)")
    series = _speed_series(ctx, responses, lambda r: r.pitch_accel[:, 0])
    for sr, V in zip(series, speeds):
        sr["label"] += f" (peak {_peak_abs(responses[V].pitch_accel):.4f} rad/s²)"
    ctx.written["fig12"] = plot_time_histories(series, ctx.fig("fig12"), title="Car-body angular (pitch) "
                                               "acceleration (two spans, smooth)",
                                               ylabel="pitch acceleration (rad/s²)")
    series = _speed_series(ctx, responses, lambda r: r.frame_accel[:, 0], 1 / G)
    for sr, V in zip(series, speeds):
        sr["label"] += f" (peak {_peak_abs(responses[V].frame_accel[:, 0]) / G:.3f} g)"
    series.append({"t": as_np(resp_partial.t), "y": as_np(resp_partial.frame_accel[:, 0]) / G,
                   "style": {"color": "k", "ls": "--", "lw": 0.9},
                   "label": f"V = 150 m/s, paper's partial derivative for the gap rate (peak "
                            f"{frames['partial']['front_frame_peak_g']:.3f} g)"})
    ctx.written["fig13"] = plot_time_histories(series, ctx.fig("fig13"), title="Vertical acceleration of the first "
                                               "(front) levitation frame (two spans, smooth)",
                                               ylabel="acceleration (g, down +)",
                                               note="solid: total derivative (default); dashed: simulation.gap_rate "
                                                    "= \"partial\"")


def sweep_study(ctx: Context):
    """The speed sweep over one and two spans, as ``maglev-jax sweep --spans 1,2``;
    writes ``sweep.md``, ``sweep.csv`` and Figs. 10, 19.

    Arguments:
        ctx: the shared context.

    Returns:
        ``(sweep, single_150)``: ``{"speeds_m_s", "per_spans": {n: {key: {probe:
        values}}}}`` (keys ``max_deflection_m``, ``static_deflection_m``, ``daf``) and
        the single span's summary at 150 m/s.

    Raises:
        SolverError: the solver did not finish at some speed.
    """
    s = ctx.settings
    results, names = {}, {}
    for n in (1, 2):
        c = ctx.runner.cfg(guideway__n_spans=n)
        g, v = c.build()
        engine = pick_engine(v, None, SWEEP_ENGINES, "diffrax")  # as the command: fast for the paper's car
        r = speed_sweep(g, v, list(s.sweep_speeds), tail_s=c.tail_s, solver=c.solver(max(s.sweep_speeds)),
                        chunk_size=None if engine == "fast" else SWEEP_CHUNK, engine=engine)
        if not r["success"].all():
            raise SolverError(f"the sweep did not finish at some speeds ({n} spans); raise simulation.max_steps")
        results[n], names[n] = r, probe_names(r["probes"].size, True)
    md, csv = sweep_table(results, names, TABLE3_DAF)
    atomic_write_text(ctx.out / "sweep.md", md)
    atomic_write_text(ctx.out / "sweep.csv", csv)
    ctx.written["fig10"], ctx.written["fig19"] = plot_sweep(results, ctx.fig("fig10"), ctx.fig("fig19"), TABLE3_DAF)
    speeds = [float(v) for v in s.sweep_speeds]
    sweep = {"speeds_m_s": speeds, "per_spans": {
        str(n): {key: {nm: [float(x) for x in results[n][key][:, k]] for k, nm in enumerate(names[n])}
                 for key in _SWEEP_KEYS} for n in (1, 2)}}
    i150 = speeds.index(150.0)
    single_150 = {"source": "maglev-jax sweep --spans 1", "speed_m_s": 150.0, "n_spans": 1,
                  **{key: {"span_1": float(results[1][key][i150, 0])} for key in _SWEEP_KEYS},
                  "car_body_accel_peak_g": float(results[1]["car_body_accel_peak_g"][i150])}
    return sweep, single_150


def _rough_config(ctx: Context):
    return ctx.runner.cfg(guideway__n_spans=2, simulation__speed=150.0, roughness__model="power-law")


def _generated_profiles(ctx: Context, psd):
    """``settings.psd_realizations`` profiles of ``settings.psd_length`` (m) at λ_min/10."""
    s = ctx.settings
    dx = float(psd.wavelength_min) / 10
    xp = np.arange(0.0, s.psd_length, dx)
    keys = realization_keys(0, s.psd_realizations)
    draw = jax.jit(lambda keys: jax.vmap(lambda k: sample_profile(spectral_profile(k, psd, length=s.psd_length), 0.0,
                                                                  s.psd_length, dx)(jnp.asarray(xp))[0])(keys))
    return xp, as_np(draw(keys))


def roughness_study(ctx: Context):
    """The irregularity: realization 0 over the simulated stretch (Fig. 14) and the
    Welch PSD of generated profiles against the target (Fig. 15).

    Arguments:
        ctx: the shared context.

    Returns:
        ``(roughness, psd)``: the PSD's parameters, the target's and realization 0's
        σ, the median and RMS log ratio of estimate to target over the band, and
        the target PSD.
    """
    s = ctx.settings
    rough_cfg = _rough_config(ctx)
    psd = rough_cfg.psd()
    gen = rough_cfg.profile_generator()
    prof0 = gen(realization_key(rough_cfg.data["roughness"]["seed"], 0))
    xs = np.linspace(gen.x0, gen.x0 + gen.length, 4000)
    h0 = as_np(prof0(jnp.asarray(xs))[0])
    total = float(rough_cfg.guideway().total_length())
    ctx.written["fig14"] = plot_profile(xs, h0, ctx.fig("fig14"), guideway_length=total,
                                        title=f"Guideway irregularity, realization 0 (σ = {1e3 * np.std(h0):.2f} mm; "
                                              f"target σ = {1e3 * np.sqrt(float(psd.variance())):.2f} mm)")
    xp, hp = _generated_profiles(ctx, psd)
    ctx.written["fig15"] = plot_profile_welch(
        xp, hp, psd, ctx.fig("fig15"), title="PSD of generated guideway profiles against the target",
        label=f"Welch estimate, mean of {s.psd_realizations} profiles of {s.psd_length:g} m")
    om, s_est = profile_psd_estimate(xp, hp)
    lo, hi = (float(v) for v in psd.band())
    band = (om >= lo * 2) & (om <= hi / 2)
    psd_ratio = s_est[band] / as_np(psd(om[band]))
    roughness = {"model": "power-law", "A": float(psd.A), "w": float(psd.w),
                 "wavelength_min_m": float(psd.wavelength_min), "wavelength_max_m": float(psd.wavelength_max),
                 "sigma_target_m": float(np.sqrt(float(psd.variance()))),
                 "sigma_profile0_m": float(np.std(h0)),
                 "psd_ratio_median": float(np.median(psd_ratio)),
                 "psd_log_ratio_rms": float(np.sqrt(np.mean(np.log(psd_ratio) ** 2)))}
    return roughness, psd


def rough_run_study(ctx: Context, smooth_150: dict, resp_smooth):
    """The rough two-span run at 150 m/s (realization 0, as ``maglev-jax simulate``
    with ``roughness.model`` set) against the smooth one: Figs. 16–18.

    Arguments:
        ctx: the shared context.
        smooth_150: the smooth run's summary; resp_smooth: its response.

    Returns:
        The rough run's summary.
    """
    rr, rough_summ, _ = ctx.runner.run(_rough_config(ctx), rough=True)
    rs = resp_smooth

    def pair(get, scale):
        return [{"t": as_np(rs.t), "y": scale * as_np(get(rs)), "label": "smooth guideway", "style": {"color": "C0"}},
                {"t": as_np(rr.t), "y": scale * as_np(get(rr)), "label": "rough guideway (realization 0)",
                 "style": {"color": "C3", "lw": 0.9}}]

    series = pair(lambda r: r.deflection[:, 0], 1e3)
    series[0]["label"] += f", max {1e3 * smooth_150['max_deflection_m']['span_1']:.3f} mm"
    series[1]["label"] += f", max {1e3 * rough_summ['max_deflection_m']['span_1']:.3f} mm"
    ctx.written["fig16"] = plot_time_histories(series, ctx.fig("fig16"), title="Deflection at x = 0.5L, 150 m/s: "
                                               "smooth against rough guideway", ylabel="deflection (mm, down +)")
    series = pair(lambda r: r.car_body_accel[:, 0], 1 / G)
    series[0]["label"] += f", peak {smooth_150['car_body_accel_peak_g']:.4f} g"
    series[1]["label"] += f", peak {rough_summ['car_body_accel_peak_g']:.4f} g"
    ctx.written["fig17"] = plot_time_histories(series, ctx.fig("fig17"), title="Car-body vertical acceleration (CG), "
                                               "150 m/s: smooth against rough guideway",
                                               ylabel="acceleration (g, down +)")
    series = pair(lambda r: r.pitch_accel[:, 0], 1.0)
    for sr, r in zip(series, (rs, rr)):
        sr["label"] += f", peak {_peak_abs(r.pitch_accel):.4f} rad/s²"
    ctx.written["fig18"] = plot_time_histories(series, ctx.fig("fig18"), title="Car-body pitch acceleration, 150 m/s: "
                                               "smooth against rough guideway", ylabel="pitch acceleration (rad/s²)")
    return rough_summ


def montecarlo_study(ctx: Context, progress: bool):
    """The Monte Carlo study on the two-span guideway, as ``maglev-jax montecarlo
    --speeds ... --realizations K --chunk-size C``.

    Arguments:
        ctx: the shared context.
        progress: show the progress bar.

    Returns:
        ``{"speeds_m_s", "n_realizations", "chunk_size", "seed", "amplitudes",
        "wall_s", "per_speed"}``, ``per_speed`` the statistics at each speed with the
        deflections by midspan.
    """
    s = ctx.settings
    mc_cfg = ctx.runner.cfg(guideway__n_spans=2)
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
    ctx.log.info(f"Monte Carlo: {mc.wall_s:.1f} s")
    return {"speeds_m_s": [float(v) for v in s.mc_speeds], "n_realizations": s.mc_realizations,
            "chunk_size": s.mc_chunk, "seed": int(mc_cfg.data["roughness"]["seed"]),
            "amplitudes": mc_cfg.data["roughness"]["amplitudes"], "wall_s": mc.wall_s, "per_speed": per_speed}
