"""The paper's quantitative claims beside this model's values (``claims`` of
``report.json``), built from the results of the studies, one helper per claim."""

from __future__ import annotations

from ..model.presets import TABLE3_DAF, TABLE5_INITIAL, TABLE5_OPTIMIZED
from .common import rel

__all__ = ["PAPER", "TABLE3_SPEEDS", "build_claims", "table3_rows"]

PAPER = {
    "rise_50_150": 0.30, "two_span_reduction": 0.30, "car_body_peak_g": 0.03, "frame_peak_g": 0.7,
    "car_accel_reduction": 0.60, "deflection_reduction": 0.25, "opt_iterations": 16,
}
"""The paper's headline figures (sections 5.1, 5.4, abstract)."""

TABLE3_SPEEDS = (25.0, 50.0, 100.0, 125.0, 140.0)
"""The speeds of the paper's Table 3 (m/s)."""

_SPANS = ("span_1", "span_2")
_SUSPENSION_KEYS = ("cp", "cs", "kp", "ks")
# claim entry → key of ``change_vs_initial``: the car-end peak and the peak deflections
_CAR_ACCEL = {"smooth": "smooth_car_end_accel_peak_g", "rough": "rough_car_end_accel_peak_g"}
_DEFLECTION = {f"{w}_{k}": f"{w}_max_deflection_{k}" for w in ("smooth", "rough") for k in _SPANS}
_SMOOTH_OBJECTIVE_KEYS = ("percent_change", "params_final", "objective_initial", "objective_final", "n_iterations")


def _max_deflection(summary: dict, span: str) -> float:
    return summary["max_deflection_m"][span]


def _reductions(change: dict, prefix: str, entries: dict) -> dict:
    """``{prefix_entry: -change[key]}``: reductions (positive = lower) from relative changes."""
    return {f"{prefix}_{entry}": -change[key] for entry, key in entries.items()}


def _rise_50_150(sm2: dict) -> dict:
    return {"paper": PAPER["rise_50_150"],
            **{f"model_{k}": rel(_max_deflection(sm2["150"], k), _max_deflection(sm2["50"], k)) for k in _SPANS}}


def _two_span_reduction(smooth150: dict, single150: dict) -> dict:
    one_span = _max_deflection(single150, "span_1")
    return {"paper": PAPER["two_span_reduction"],
            **{f"model_{k}": -rel(_max_deflection(smooth150, k), one_span) for k in _SPANS}}


def _frame_peak(smooth150: dict, frames: dict) -> dict:
    total, partial = frames["total"], frames["partial"]
    return {"paper": PAPER["frame_peak_g"], "model": smooth150["frame_accel_peak_g"],
            "model_front_frame": total["front_frame_peak_g"],
            "partial_derivative": partial["frame_accel_peak_g"],
            "partial_derivative_front_frame": partial["front_frame_peak_g"],
            "partial_derivative_car_body_peak_g": partial["car_body_accel_peak_g"],
            "partial_derivative_ride_index_change": rel(partial["ride_index"], smooth150["ride_index"])}


def table3_rows(sweep: dict) -> list:
    """The DAF of the paper's Table 3 beside this model's, at each of its speeds the sweep ran.

    Arguments:
        sweep: the sweep's part of the report (``speeds_m_s``, ``per_spans``).

    Returns:
        One dict per speed: ``speed_m_s``, ``paper_single``, ``paper_two``,
        ``guideline``, ``model_single``, ``model_two_span_1``, ``model_two_span_2``.
    """
    speeds = sweep["speeds_m_s"]
    daf1, daf2 = sweep["per_spans"]["1"]["daf"], sweep["per_spans"]["2"]["daf"]
    rows = []
    for V in TABLE3_SPEEDS:
        if V not in speeds:
            continue
        i = speeds.index(V)
        p1, p2, gl = TABLE3_DAF[V]
        rows.append({"speed_m_s": V, "paper_single": p1, "paper_two": p2, "guideline": gl,
                     "model_single": daf1["span_1"][i], "model_two_span_1": daf2["span_1"][i],
                     "model_two_span_2": daf2["span_2"][i]})
    return rows


def _roughness_effect(mc150: dict, smooth150: dict) -> dict:
    return {"paper": "irregularity affects the car body much more than the guideway",
            "deflection_span_1_mean_change": rel(mc150["max_deflection_m"]["span_1"]["mean"],
                                                 _max_deflection(smooth150, "span_1")),
            "car_body_peak_mean_change": rel(mc150["car_body_accel_peak_g"]["mean"],
                                             smooth150["car_body_accel_peak_g"]),
            "ride_index_mean_change": rel(mc150["ride_index"]["mean"], smooth150["ride_index"])}


def _optimised_reductions(susp: dict):
    """The car-end peak and deflection reductions of the paper's Table 5 values and of
    this model's optimum, against the initial suspension."""
    t5 = susp["paper_table5"]["change_vs_initial"]
    car = {"paper": PAPER["car_accel_reduction"], **_reductions(t5, "paper_table5_in_model", _CAR_ACCEL)}
    defl = {"paper": PAPER["deflection_reduction"], **_reductions(t5, "paper_table5_in_model", _DEFLECTION)}
    if "rough_mean" in susp["initial"]:
        car["paper_table5_in_model_rough_mean"] = -t5["rough_mean_car_end_peak"]
    if "model_optimum" in susp:
        mo = susp["model_optimum"]["change_vs_initial"]
        car.update(_reductions(mo, "model_optimum", _CAR_ACCEL))
        defl.update(_reductions(mo, "model_optimum", _DEFLECTION))
        if "rough_mean" in susp["model_optimum"]:
            car["model_optimum_rough_mean"] = -mo["rough_mean_car_end_peak"]
            defl["model_optimum_rough_mean"] = -mo["rough_mean_max_deflection"]
    return car, defl


def _table5(susp: dict, opt_info: dict, tail_s: float) -> dict:
    """Table 5: the paper's changes, its values re-simulated here, and this model's optimum."""
    ini = susp["initial"]
    t5 = {"paper_percent_change": {k: 100 * rel(TABLE5_OPTIMIZED[k], TABLE5_INITIAL[k]) for k in _SUSPENSION_KEYS},
          "paper_values_ride_index_in_model": susp["paper_table5"]["smooth"]["ride_index"],
          "initial_ride_index_in_model": ini["smooth"]["ride_index"],
          "window": f"the crossing plus a {tail_s:g} s free-vibration tail",
          "objective": opt_info.get("objective"), "realizations": opt_info.get("realizations")}
    if "rough_mean" in ini:
        t5["rough_mean_change_vs_initial"] = {
            name: {k: d["change_vs_initial"][f"rough_mean_{k}"] for k in ("ride_index", "car_end_peak",
                                                                           "max_deflection")}
            for name, d in susp.items()}
    if "model_optimum" in susp:
        best = opt_info["methods"][opt_info["best"]]
        t5.update(model_method=opt_info["best"], model_percent_change=best.get("percent_change"),
                  model_params_final=best.get("params_final"),
                  model_n_iterations={m: d["n_iterations"] for m, d in opt_info["methods"].items()},
                  model_objective_final=best.get("objective_final"),
                  model_optimum_ride_index_resimulated=susp["model_optimum"]["smooth"]["ride_index"])
        if "smooth" in opt_info:
            t5["smooth_objective"] = {"method": "gradient",
                                      **{k: opt_info["smooth"][k] for k in _SMOOTH_OBJECTIVE_KEYS}}
    return t5


def build_claims(rep: dict, tail_s: float) -> dict:
    """The paper's claims beside this model's values.

    Arguments:
        rep: the report so far: ``smooth``, ``frames_150``, ``sweep``,
            ``montecarlo``, ``suspension``, ``optimisation``.
        tail_s: the free-vibration tail of the runs (s), named in Table 5's window.

    Returns:
        Claim → dict with the paper's figure (``paper``) and this model's values:
        ``rise_50_150`` (when 50 and 150 m/s ran), ``two_span_reduction``,
        ``car_body_peak_g``, ``frame_peak_g``, ``table3``, ``roughness_effect_150``
        (when the Monte Carlo study ran at 150 m/s), ``car_accel_reduction``,
        ``deflection_reduction``, ``table5``.
    """
    sm2 = rep["smooth"]["2"]
    smooth150 = sm2["150"]
    claims = {}
    if "50" in sm2 and "150" in sm2:
        claims["rise_50_150"] = _rise_50_150(sm2)
    claims["two_span_reduction"] = _two_span_reduction(smooth150, rep["smooth"]["1"]["150"])
    claims["car_body_peak_g"] = {"paper": PAPER["car_body_peak_g"], "model": smooth150["car_body_accel_peak_g"]}
    claims["frame_peak_g"] = _frame_peak(smooth150, rep["frames_150"])
    claims["table3"] = table3_rows(rep["sweep"])
    mc150 = next((e for e in rep["montecarlo"]["per_speed"] if e["speed_m_s"] == 150.0), None)
    if mc150 is not None:
        claims["roughness_effect_150"] = _roughness_effect(mc150, smooth150)
    claims["car_accel_reduction"], claims["deflection_reduction"] = _optimised_reductions(rep["suspension"])
    claims["table5"] = _table5(rep["suspension"], rep["optimisation"], tail_s)
    return claims
