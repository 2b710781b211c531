"""Plots of responses (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import sys

import numpy as np

from ..model.vehicle import G
from ..model.spectra import profile_psd_estimate

class _Pyplot:
    """``matplotlib.pyplot``, imported on first use (it is 0.35 s of every command's
    start-up otherwise), with the Agg backend unless pyplot was imported before (a
    notebook's own backend is kept)."""

    def __getattr__(self, name):
        if "matplotlib.pyplot" not in sys.modules:
            import matplotlib

            matplotlib.use("Agg")
        import matplotlib.pyplot

        return getattr(matplotlib.pyplot, name)


plt = _Pyplot()

__all__ = ["plot_response", "plot_profile_psd", "plot_sweep", "plot_optimization_history", "plot_before_after",
           "plot_pareto", "plot_growth_rate", "plot_levitation"]


def plot_response(response, path, title: str | None = None, probe_labels=None):
    """Guideway deflection at the probes and car-body acceleration against time.

    Arguments:
        response: a :class:`~maglev_jax.outputs.response.Response`.
        path: output image file (PNG).
        title: figure title.
        probe_labels: one label per probe.

    Returns:
        The path written.
    """
    t = np.asarray(response.t)
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    ax = axes[0]
    probes = np.asarray(response.probes)
    labels = probe_labels or [f"x = {p:.2f} m" for p in probes]
    for k in range(probes.size):
        ax.plot(t, 1e3 * np.asarray(response.deflection[:, k]), label=labels[k])
    ax.set_ylabel("deflection (mm, down +)")
    ax.set_title(title or f"V = {float(response.speed):.1f} m/s")
    ax.legend(loc="best")
    ax.grid(alpha=0.3)
    ax = axes[1]
    acc = np.asarray(response.car_body_accel)
    if acc.shape[-1]:
        for j in range(acc.shape[-1]):
            ax.plot(t, acc[:, j] / G, label=f"car {j + 1} body (CG)" if acc.shape[-1] > 1 else "car body (CG)")
        ends = np.asarray(response.car_end_accel)
        if np.any(np.asarray(response.pitch_accel) != 0):
            ax.plot(t, ends[:, 0, 0] / G, lw=0.8, alpha=0.7, label="front end")
        ax.legend(loc="best")
    else:
        ax.text(0.5, 0.5, "moving forces: no vehicle DOF", ha="center", va="center", transform=ax.transAxes)
    ax.set_ylabel("vertical acceleration (g, down +)")
    ax.set_xlabel("time (s)")
    ax.grid(alpha=0.3)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_profile_psd(x, h, psd, path, n_realizations_label=None, welch_kwargs=None):
    """Irregularity profile and its PSD against the target (like the paper's Figs. 14–15).

    Top: ``h(x)`` in mm (positive down). Bottom, log–log: the Welch estimate of the
    sample PSD, computed per cycle/m (``fs = 1/dx``) and converted to the one-sided
    convention of :mod:`maglev_jax.model.spectra`, ``S(Ω) = S_n(n)/(2π)`` at
    ``Ω = 2πn`` (rad/m), beside the target ``psd(Ω)`` over its band.

    Arguments:
        x: uniform grid (m), ``(n,)``.
        h: profile (m), ``(n,)``, or ``(realizations, n)``: the first realization is
            drawn and the Welch PSDs are averaged over all of them.
        psd: the target :class:`~maglev_jax.model.spectra.PSD`.
        path: output image file (PNG).
        n_realizations_label: legend label of the estimate (default
            "Welch estimate" with the number of realizations).
        welch_kwargs: extra keyword arguments for ``scipy.signal.welch``
            (default ``nperseg``: the largest power of two ≤ n/4, at most 8192).

    Returns:
        The path written.
    """
    x = np.asarray(x, float)
    h = np.atleast_2d(np.asarray(h, float))
    dx = float(x[1] - x[0])
    omega, s_est = profile_psd_estimate(x, h, **(welch_kwargs or {}))
    lo, hi = (float(v) for v in psd.band())
    om_t = np.geomspace(lo, hi, 400)
    s_t = np.asarray(psd(om_t))

    fig, axes = plt.subplots(2, 1, figsize=(8, 7), constrained_layout=True)
    ax = axes[0]
    ax.plot(x, 1e3 * h[0], lw=0.6)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("irregularity h (mm, down +)")
    ax.set_title(f"Guideway irregularity profile (σ = {1e3 * np.std(h[0]):.2f} mm, "
                 f"target {1e3 * np.sqrt(float(psd.variance())):.2f} mm)")
    ax.grid(alpha=0.3)
    ax = axes[1]
    r = h.shape[0]
    label = n_realizations_label or ("Welch estimate" + (f", mean of {r} realizations" if r > 1 else ""))
    keep = (omega >= lo / 3) & (omega <= min(3 * hi, np.pi / dx))
    ax.loglog(omega[keep], s_est[keep], lw=0.9, label=label)
    ax.loglog(om_t, s_t, "k--", lw=1.5, label=f"target {type(psd).__name__}")
    for edge in (lo, hi):
        ax.axvline(edge, color="0.6", ls=":", lw=0.8)
    ax.set_ylim(s_t.min() / 30, s_t.max() * 10)
    ax.set_xlabel("wavenumber Ω (rad/m)")
    ax.set_ylabel("one-sided PSD S(Ω) (m²/(rad/m))")
    ax.set_title("PSD of the generated profile against the target")
    ax.legend(loc="best")
    ax.grid(alpha=0.3, which="both")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_sweep(results: dict, path_deflection, path_daf, paper=None):
    """Figs. 10 and 19 of the paper: maximum midspan deflection and DAF against speed.

    Arguments:
        results: ``{n_spans: speed_sweep(...)}``; the first probe (midspan 1) is plotted.
        path_deflection, path_daf: output PNG files.
        paper: optional Table 3 ``{speed: (single, two, guideline)}`` drawn as markers.

    Returns:
        The two paths.
    """
    out = []
    for path, key, ylabel, scale in ((path_deflection, "max_deflection_m", "max. midspan deflection (mm)", 1e3),
                                     (path_daf, "daf", "DAF, midspan of span 1", 1.0)):
        fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
        for n, r in sorted(results.items()):
            label = f"{n} span{'s' if n > 1 else ''} (this model)"
            ax.plot(r["speeds"], scale * np.asarray(r[key])[:, 0], marker="o", ms=3, label=label)
        if paper and key == "daf":
            v = np.array(sorted(paper))
            vals = np.array([paper[s] for s in v])
            ax.plot(v, vals[:, 0], "s", mfc="none", color="C0", label="paper, single span (Table 3)")
            ax.plot(v, vals[:, 1], "^", mfc="none", color="C1", label="paper, two spans (Table 3)")
            ax.plot(v, vals[:, 2], "k--", lw=1, label="German guideline (Table 3)")
        ax.set_xlabel("vehicle speed (m/s)")
        ax.set_ylabel(ylabel)
        ax.set_title("Maximum midspan deflection" if key != "daf" else "Dynamic amplification factor")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=120)
        plt.close(fig)
        out.append(Path(path))
    return tuple(out)


def plot_optimization_history(result, path, others=()):
    """Objective against iteration (like the paper's Fig. 20), and against the
    number of simulations, for one or several optimisation runs.

    Arguments:
        result: an :class:`~maglev_jax.studies.optimize.OptimizationResult`.
        path: output PNG file.
        others: more results drawn on the same axes (e.g. the other method).

    Returns:
        The path written.
    """
    runs = [result, *others]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for r in runs:
        it = [h["iteration"] for h in r.history]
        f = [h["objective"] for h in r.history]
        n = [h["n_simulations"] for h in r.history]
        what = f"{r.method}, {r.objective}" + (f" (K = {r.realizations})" if r.objective == "rough" else "")
        label = f"{what}: {r.n_iterations} it., {r.n_simulations:.0f} sims, {r.wall_s:.1f} s"
        axes[0].plot(it, f, marker="o", ms=3, label=label)
        axes[1].plot(n, f, marker="o", ms=3, label=what)
    axes[0].set_xlabel("iteration")
    axes[1].set_xlabel("simulations (gradient evaluations counted at their measured cost)")
    for ax in axes:
        ax.set_ylabel("objective: ride index f_R (m/s²)")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[0].set_title("Objective function at each iteration")
    axes[1].set_title("Objective against simulation cost")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_before_after(resp_initial, resp_final, path_or_dir, labels=("initial (Table 5)", "optimised")):
    """Car-end vertical acceleration (Fig. 21) and guideway midspan deflection
    (Fig. 22) with the initial and the optimised suspension.

    Arguments:
        resp_initial, resp_final: :class:`~maglev_jax.outputs.response.Response` of the two runs.
        path_or_dir: a ``.png`` file (both panels in one figure), or a directory
            receiving ``car_body_accel_before_after.png`` and
            ``deflection_before_after.png``.
        labels: legend labels of the two runs.

    Returns:
        The list of paths written.
    """
    target = Path(path_or_dir)
    one = target.suffix.lower() == ".png"
    panels = []

    def accel(ax):
        for r, lab, ls in ((resp_initial, labels[0], "-"), (resp_final, labels[1], "-")):
            ends = np.asarray(r.car_end_accel)[:, 0, 0] / G
            ax.plot(np.asarray(r.t), ends, ls, lw=0.9, label=f"{lab}: peak {np.max(np.abs(ends)):.4f} g")
        ax.set_ylabel("front-end car-body acceleration (g, down +)")
        ax.set_title("Vertical acceleration of the end of the car body")

    def defl(ax):
        for r, lab in ((resp_initial, labels[0]), (resp_final, labels[1])):
            d = 1e3 * np.asarray(r.deflection)
            k = int(np.argmax(np.max(d, axis=0)))
            ax.plot(np.asarray(r.t), d[:, k], lw=0.9,
                    label=f"{lab}: midspan {k + 1}, peak {np.max(d[:, k]):.4f} mm")
        ax.set_ylabel("guideway deflection (mm, down +)")
        ax.set_title("Guideway deflection at the midspan of the largest peak")

    if one:
        fig, axes = plt.subplots(2, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
        panels.append((fig, axes, target))
        accel(axes[0])
        defl(axes[1])
    else:
        for fn, name in ((accel, "car_body_accel_before_after.png"), (defl, "deflection_before_after.png")):
            fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
            fn(ax)
            panels.append((fig, [ax], target / name))
    out = []
    for fig, axes, path in panels:
        for ax in axes:
            ax.grid(alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        axes[-1].set_xlabel("time (s)")
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=120)
        plt.close(fig)
        out.append(Path(path))
    return out


def plot_pareto(front, path):
    """Ride index against the second measure of :func:`~maglev_jax.studies.optimize.pareto_front`.

    Returns:
        The path written.
    """
    f, s, nd = (np.asarray(front[k]) for k in ("ride_index", "secondary", "nondominated"))
    fig, ax = plt.subplots(figsize=(6.5, 4.5), constrained_layout=True)
    ax.plot(1e3 * s[nd], f[nd], "o-", label="non-dominated")
    if np.any(~nd):
        ax.plot(1e3 * s[~nd], f[~nd], "x", color="0.5", label="dominated")
    f0, s0 = front["initial"]
    ax.plot(1e3 * s0, f0, "k*", ms=10, label="initial (Table 5)")
    for fi, si, w in zip(f, s, np.asarray(front["weights"])):
        ax.annotate(f"w={w:.2f}", (1e3 * si, fi), fontsize=7, xytext=(3, 3), textcoords="offset points")
    name = "peak air-gap variation" if front["secondary_name"] == "air_gap" else "peak guideway deflection"
    ax.set_xlabel(f"{name} (mm)")
    ax.set_ylabel("ride index f_R (m/s²)")
    ax.set_title(f"Pareto front: ride index vs {name}")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_growth_rate(values, beam, rigid, path, *, boundary=None, xlabel="current-loop gain k_I (V/A)",
                     published=None):
    """Growth rate of the vehicle–guideway loop against a parameter, on the beam and on rigid track.

    Arguments:
        values: the parameter values.
        beam, rigid: growth rates (1/s) at them.
        path: output PNG.
        boundary: the parameter at the stability boundary (vertical line), or ``None``.
        xlabel: the parameter's label with its unit.
        published: optional ``[(value, growth rate), ...]`` points to mark.

    Returns:
        The path written.
    """
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    ax.plot(values, beam, label="elastic guideway")
    ax.plot(values, rigid, "--", label="rigid guideway")
    ax.axhline(0.0, color="k", lw=0.8)
    if boundary is not None:
        ax.axvline(boundary, color="C3", lw=0.8, label=f"boundary {boundary:.3f}")
    if published:
        ax.plot(*zip(*published), "ko", ms=4, label="published")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("growth rate Re λ (1/s)")
    ax.legend(loc="best")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_levitation(response, path, title: str | None = None):
    """Absolute air gap and coil current of every magnet against time.

    Arguments:
        response: a :class:`~maglev_jax.outputs.response.Response` of a vehicle on magnets.
        path: output PNG.
        title: figure title.

    Returns:
        The path written.
    """
    t = np.asarray(response.t)
    gap = np.asarray(response.levitation["gap"])
    cur = np.asarray(response.levitation["current"])
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    for i in range(gap.shape[1]):
        axes[0].plot(t, 1e3 * gap[:, i], label=f"magnet {i + 1}")
        axes[1].plot(t, cur[:, i], label=f"magnet {i + 1}")
    axes[0].set_ylabel("air gap δ (mm)")
    axes[0].set_title(title or f"V = {float(response.speed):.1f} m/s")
    axes[1].set_ylabel("coil current (A)")
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        ax.legend(loc="best")
        ax.grid(alpha=0.3)
    return _save(fig, path)


def _save(fig, path):
    """Write ``fig`` to ``path`` (PNG, 120 dpi), creating the folder; close it; return the path."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_codesign(results, histories: dict, out_dir) -> list:
    """The levitation co-design's figures: ``codesign_history.png`` (objective and largest
    constraint against evaluation, one line per method), ``gap_before_after.png`` and
    ``car_body_accel_before_after.png`` (one run over the same profile at the start and
    at the optimum), ``growth_rate_before_after.png`` (the growth rate along the guideway).

    Arguments:
        results: one or several :class:`~maglev_jax.studies.optimize.CoDesignResult`.
        histories: :func:`~maglev_jax.studies.optimize.codesign_histories` of the first.
        out_dir: output directory.

    Returns:
        The paths written.
    """
    out = Path(out_dir)
    results = list(results) if isinstance(results, (list, tuple)) else [results]
    paths = []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for r in results:
        n = [h["evaluation"] for h in r.history]
        best = [np.nan if h["best_feasible"] is None else h["best_feasible"] for h in r.history]
        axes[0].plot(n, best, label=f"{r.method}: {r.n_evaluations} evaluations, {r.wall_s:.1f} s")
        axes[1].plot(n, [h["max_constraint"] for h in r.history], lw=0.8, label=r.method)
    axes[0].set_ylabel("best feasible objective")
    axes[1].set_ylabel("largest constraint g (≤ 0: feasible)")
    axes[1].axhline(0.0, color="k", lw=0.8)
    for ax in axes:
        ax.set_xlabel("design evaluations")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    paths.append(_save(fig, out / "codesign_history.png"))
    h = histories
    t = h["t"]
    for key, label, scale in (("gap", "air gap δ (mm)", 1e3), ("car_body_accel", "car-body acceleration (m/s²)", 1.0)):
        fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
        for which, style in (("initial", "-"), ("final", "--")):
            y = np.asarray(h[f"{key}_{which}"]) * scale
            y = y.reshape(y.shape[0], -1)
            for k in range(y.shape[1]):
                ax.plot(t, y[:, k], style, lw=0.8, label=f"{which}" + (f", {k + 1}" if y.shape[1] > 1 else ""))
        ax.set_xlabel("t (s)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
        paths.append(_save(fig, out / f"{key}_before_after.png"))
    fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
    ax.plot(h["positions"], h["growth_initial"], label="initial")
    ax.plot(h["positions"], h["growth_final"], "--", label="optimum")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("front-frame position (m)")
    ax.set_ylabel("growth rate max Re λ (1/s)")
    ax.grid(alpha=0.3)
    ax.legend()
    paths.append(_save(fig, out / "growth_rate_before_after.png"))
    return paths
