"""The paper's car with electromagnetic levitation beside the paper's linear primary
(MODEL.md section 8): the small-signal equal and the difference at full amplitude.

:func:`ems_car` gives the paper's car with an :class:`~maglev_jax.model.ems.EMSLevitation`
whose small-signal law is the paper's ``(k_p, c_p)`` (gap-rate feedback; an ideal current
loop unless ``current_gain`` is given). :func:`ems_linear_comparison` runs both cars over
the paper's two-span guideway and reports the peaks and RMS of the gap variation, the body
and frame accelerations, and their relative differences.
"""

from __future__ import annotations

import numpy as np

from ..model.ems import EMSLevitation, equivalent_gains
from ..model.presets import EMS_MAGNET, TABLE2_VEHICLE, TABLE5_INITIAL, paper_car, paper_guideway, paper_suspension
from ..model.vehicle import MaglevCar
from ..outputs.metrics import ride_metrics
from ..solvers.adaptive import SolverConfig, simulate

__all__ = ["ems_car", "ems_linear_comparison"]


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
