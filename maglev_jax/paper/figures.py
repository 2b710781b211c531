"""Figures of the paper-reproduction study (:mod:`maglev_jax.paper.reproduce`): time
histories of several runs on one axis, the irregularity profile and its PSD
against the target (Figs. 14–15), and car-body acceleration PSDs (Figs. 23–24).

Every figure is labelled with units; accelerations are shown in g
(g = 9.81 m/s², MODEL.md section 1), deflections in mm positive downward.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.plots import plt
from ..model.spectra import profile_psd_estimate

__all__ = ["plot_time_histories", "plot_profile", "profile_psd_estimate", "plot_profile_welch", "plot_accel_psd"]
# profile_psd_estimate (model/spectra.py) is re-exported for the notebooks


def _save(fig, path):
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


def plot_time_histories(series, path, *, title: str, ylabel: str, xlabel: str = "time (s)", note: str | None = None,
                        xlim=None):
    """Several time histories on one axis (e.g. one per speed, or smooth against rough).

    Arguments:
        series: list of dicts with ``t`` (s), ``y`` (already in the unit of
            ``ylabel``), ``label`` and optional matplotlib keywords under ``style``.
        path: output PNG.
        title, ylabel, xlabel: labels (units in the axis labels).
        note: optional line of text at the bottom of the axes (e.g. the case).
        xlim: optional ``(lo, hi)`` of the time axis.

    Returns:
        The path written.
    """
    fig, ax = plt.subplots(figsize=(8, 4.6), constrained_layout=True)
    for s in series:
        ax.plot(np.asarray(s["t"]), np.asarray(s["y"]), label=s["label"], **{"lw": 1.1, **s.get("style", {})})
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if xlim is not None:
        ax.set_xlim(*xlim)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if note:
        ax.text(0.01, 0.02, note, transform=ax.transAxes, fontsize=8, color="0.3", va="bottom")
    return _save(fig, path)


def plot_profile(x, h, path, *, title: str, guideway_length: float | None = None):
    """An irregularity profile ``h(x)`` in mm (positive down), with the guideway's
    extent shaded (the paper's Fig. 14).

    Arguments:
        x: positions (m), ``(n,)``; h: profile (m), ``(n,)``.
        path: output PNG.
        title: figure title.
        guideway_length: total guideway length (m), shaded from 0; ``None``: no shading.

    Returns:
        The path written.
    """
    fig, ax = plt.subplots(figsize=(8, 3.8), constrained_layout=True)
    ax.plot(np.asarray(x), 1e3 * np.asarray(h), lw=0.8, color="C0", label="profile h(x)")
    if guideway_length is not None:
        ax.axvspan(0.0, guideway_length, color="C2", alpha=0.12, label="guideway (beyond: rigid ground)")
    ax.set_xlabel("position along the guideway x (m)")
    ax.set_ylabel("irregularity h (mm, down +)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


def plot_profile_welch(x, h, psd, path, *, title: str, label: str):
    """The Welch PSD of generated profiles against the target ``psd`` (the paper's
    Fig. 15), log–log, the target's band marked.

    Arguments:
        x, h: as :func:`profile_psd_estimate`.
        psd: the target :class:`~maglev_jax.model.spectra.PSD`.
        path: output PNG.
        title: figure title; label: legend label of the estimate.

    Returns:
        The path written.
    """
    omega, s_est = profile_psd_estimate(x, h)
    lo, hi = (float(v) for v in psd.band())
    om_t = np.geomspace(lo, hi, 400)
    s_t = np.asarray(psd(om_t))
    dx = float(np.asarray(x)[1] - np.asarray(x)[0])
    keep = (omega >= lo / 3) & (omega <= min(3 * hi, np.pi / dx))
    fig, ax = plt.subplots(figsize=(7.5, 4.8), constrained_layout=True)
    ax.loglog(omega[keep], s_est[keep], lw=0.9, label=label)
    ax.loglog(om_t, s_t, "k--", lw=1.5, label=f"target {type(psd).__name__}")
    edges = f"band edges (λ = {float(psd.wavelength_max):g} m, {float(psd.wavelength_min):g} m)"
    for k, edge in enumerate((lo, hi)):
        ax.axvline(edge, color="0.6", ls=":", lw=0.8, label=edges if k == 0 else None)
    ax.set_ylim(s_t.min() / 30, s_t.max() * 10)
    ax.set_xlabel("wavenumber Ω (rad/m)")
    ax.set_ylabel("one-sided PSD S(Ω) (m²/(rad/m))")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="lower left", fontsize=8)
    return _save(fig, path)


def plot_accel_psd(curves, path, *, title: str, note: str | None = None, fmin: float = 0.5, fmax: float = 100.0):
    """Car-body acceleration PSDs in g²/Hz against frequency (the paper's Figs. 23–24).

    Arguments:
        curves: list of dicts with ``f`` (Hz), ``psd`` (g²/Hz), ``label`` and
            optional matplotlib keywords under ``style``.
        path: output PNG.
        title: figure title; note: optional text line at the bottom of the axes.
        fmin, fmax: frequency range drawn (Hz).

    Returns:
        The path written.
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.8 + 0.22 * len(curves)), constrained_layout=True)
    lo, hi = np.inf, 0.0
    for c in curves:
        f, p = np.asarray(c["f"]), np.asarray(c["psd"])
        m = (f >= fmin) & (f <= fmax) & (p > 0)
        ax.loglog(f[m], p[m], label=c["label"], **{"lw": 1.1, **c.get("style", {})})
        if m.any():
            lo, hi = min(lo, p[m].min()), max(hi, p[m].max())
    if hi > 0:
        ax.set_ylim(max(lo, hi * 1e-5), hi * 5)  # the notches of the delayed inputs would swamp the axis
    ax.set_xlim(fmin, fmax)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("PSD of car-body vertical acceleration (g²/Hz)")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), fontsize=8)  # below the axes: no curve hidden
    if note:
        ax.text(0.99, 0.98, note, transform=ax.transAxes, fontsize=8, color="0.3", ha="right", va="top")
    return _save(fig, path)
