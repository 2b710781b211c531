"""The paper's car with electromagnetic levitation beside the paper's linear primary
(MODEL.md section 8): the small-signal equal and the difference at full amplitude.

:func:`ems_car` gives the paper's car with an :class:`~maglev_jax.model.ems.EMSLevitation`
whose small-signal law is the paper's ``(k_p, c_p)`` (gap-rate feedback; an ideal current
loop unless ``current_gain`` is given). :func:`ems_linear_comparison` runs both cars over
the paper's two-span guideway and reports the peaks and RMS of the gap variation, the body
and frame accelerations, and their relative differences.
"""

from __future__ import annotations

from pathlib import Path

import equinox as eqx
import jax
import numpy as np

from ..io.plots import plot_growth_rate, plot_levitation
from ..model.ems import EMSLevitation, equivalent_gains
from ..model.presets import (
    EMS_MAGNET,
    LI2015_CASE,
    TABLE2_VEHICLE,
    TABLE5_INITIAL,
    li2015_case,
    paper_car,
    paper_guideway,
    paper_suspension,
)
from ..model.vehicle import MaglevCar
from ..outputs.metrics import ride_metrics
from ..solvers.adaptive import SolverConfig, simulate
from ..solvers.stability import stability, stability_boundary

__all__ = ["ems_car", "ems_linear_comparison", "growth_rate_curve", "ems_figures"]


def ems_car(nominal_gap=EMS_MAGNET["nominal_gap"], current_gain=None, derivative="gap", **magnet) -> MaglevCar:
    """The paper's car (Table 2) on electromagnets equivalent to Table 5's ``(k_p, c_p)``.

    Arguments:
        nominal_gap: ``δ₀`` (m).
        current_gain: ``k_I`` (V/A), or ``None`` for an ideal current loop.
        derivative: ``"gap"`` (the equivalence of MODEL.md §8 is exact in the small-signal
            limit) or ``"absolute"``.
        magnet: other :class:`~maglev_jax.model.ems.EMSLevitation` arguments (``turns``,
            ``pole_area``, ``gap_min``, ``current_max``).

    Returns:
        :class:`~maglev_jax.model.vehicle.MaglevCar`.
    """
    turns = magnet.pop("turns", EMS_MAGNET["turns"])
    area = magnet.pop("pole_area", EMS_MAGNET["pole_area"])
    W = paper_car().static_loads()
    kP, kD = equivalent_gains(TABLE5_INITIAL["kp"], TABLE5_INITIAL["cp"], W[0], turns, area, nominal_gap)
    law = EMSLevitation(turns, area, nominal_gap, kP, kD, 65.0 if current_gain is None else current_gain,
                        derivative=derivative, ideal=current_gain is None, **magnet)
    return MaglevCar(suspension=paper_suspension(), levitation=law, **TABLE2_VEHICLE)


def _measures(r):
    m = ride_metrics(r)
    gap = np.asarray(r.air_gap)
    return {"air_gap_variation_peak_m": float(np.max(np.abs(gap))),
            "car_body_accel_rms_m_s2": float(m["car_body_accel_rms_m_s2"]),
            "car_body_accel_peak_m_s2": float(m["car_body_accel_peak_m_s2"]),
            "frame_accel_rms_m_s2": float(m["frame_accel_rms_m_s2"]),
            "frame_accel_peak_m_s2": float(m["frame_accel_peak_m_s2"]),
            "max_deflection_m": float(np.max(r.max_deflection())) if r.q.shape[-1] else 0.0}


def ems_linear_comparison(speed=150.0, *, nominal_gap=EMS_MAGNET["nominal_gap"], current_gain=None,
                          irregularity=None, guideway=None, n_modes=10, tail_s=0.5, solver=None):
    """The paper's linear car and its EMS equal over the same guideway.

    Arguments:
        speed: ``V`` (m/s).
        nominal_gap, current_gain: the magnet (see :func:`ems_car`).
        irregularity: the profile (default smooth).
        guideway: default the paper's two spans with ``n_modes`` modes.
        tail_s: free-vibration tail (s).
        solver: :class:`~maglev_jax.solvers.adaptive.SolverConfig` (default rtol 1e-9, atol 1e-12).

    Returns:
        ``{"linear": {...}, "ems": {...}, "relative_difference": {...}, "gap_history_difference": x}``:
        peaks and RMS of the gap variation, body and frame accelerations and the maximum
        deflection; ``relative_difference`` = (EMS − linear)/linear per measure;
        ``gap_history_difference`` = max |e_EMS − e_lin| / max |e_lin| over the run.
    """
    g = paper_guideway(n_modes=n_modes) if guideway is None else guideway
    solver = SolverConfig(rtol=1e-9, atol=1e-12) if solver is None else solver
    runs = {name: simulate(g, car, speed, irregularity=irregularity, tail_s=tail_s, solver=solver)
            for name, car in (("linear", paper_car()),
                              ("ems", ems_car(nominal_gap=nominal_gap, current_gain=current_gain)))}
    out = {name: _measures(r) for name, r in runs.items()}
    out["relative_difference"] = {k: (out["ems"][k] - out["linear"][k]) / out["linear"][k] if out["linear"][k] else None
                                  for k in out["linear"]}
    e_lin, e_ems = np.asarray(runs["linear"].air_gap), np.asarray(runs["ems"].air_gap)
    out["gap_history_difference"] = float(np.max(np.abs(e_ems - e_lin)) / np.max(np.abs(e_lin)))
    return out


def growth_rate_curve(current_gains, case=li2015_case):
    """Growth rate of the reference case on the beam and on rigid track against ``k_I``.

    Arguments:
        current_gains: ``k_I`` values (V/A).
        case: ``k_I -> (guideway, vehicle, position)`` (default :func:`~maglev_jax.model.presets.li2015_case`).

    Returns:
        ``(beam, rigid, boundary)``: growth rates (1/s) as arrays, and the ``k_I`` of the
        stability boundary between 65 and 80 V/A (bisection; ``None`` if not bracketed).
    """
    g, car, X = case(65.0)

    def rates(k):
        c = eqx.tree_at(lambda c: c.levitation.current_gain, car, k)
        return stability(g, c, X).growth_rate, stability(g, c, X, rigid=True).growth_rate

    f = jax.jit(rates)
    beam, rigid = (np.asarray(v) for v in jax.jit(jax.vmap(rates))(np.asarray(current_gains, float)))
    try:
        boundary, _ = stability_boundary(lambda k: f(k)[0], 65.0, 80.0, tol=1e-4)
    except ValueError:
        boundary = None
    return beam, rigid, boundary


def ems_figures(out_dir, *, quick: bool = False):
    """The EMS figures of the docs: ``ems_growth_rate.png`` (the reference case against
    ``k_I``, with the boundary and the published points) and ``ems_crossing.png`` (the
    unit with ``k_I = 80`` V/A crossing its beam at 30 m/s: gap and current).

    Returns:
        ``{name: path}``.
    """
    out = Path(out_dir)
    kI = np.linspace(40.0, 120.0, 17 if quick else 81)
    beam, rigid, kb = growth_rate_curve(kI)
    pub = [(k, v["beam"]) for k, v in LI2015_CASE["published"].items()]
    paths = {"growth_rate": plot_growth_rate(kI, beam, rigid, out / "ems_growth_rate.png", boundary=kb,
                                             published=pub)}
    g, car, _ = li2015_case(80.0)
    r = simulate(g, car, 30.0, tail_s=0.3)
    paths["crossing"] = plot_levitation(r, out / "ems_crossing.png",
                                        title="two-magnet unit, k_I = 80 V/A, crossing at 30 m/s")
    return paths
