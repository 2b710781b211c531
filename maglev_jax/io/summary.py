"""JSON-ready summaries and files of a simulation (used by the CLI and scripts)."""

from __future__ import annotations

import numpy as np

from ..outputs.metrics import peaks_g, ride_index
from .files import atomic_savez, atomic_write_json, atomic_write_text, prepare_out_dir

__all__ = ["simulation_summary", "save_response"]


def _per_probe(values, names):
    return {n: float(v) for n, v in zip(names, np.asarray(values))}


def probe_names(n_probes: int, default_probes: bool):
    prefix = "span" if default_probes else "probe"
    return [f"{prefix}_{k + 1}" for k in range(n_probes)]


def simulation_summary(response, guideway, vehicle_type: str, default_probes: bool = True) -> dict:
    """Headline figures of one run.

    Arguments:
        response: the :class:`~maglev_jax.outputs.response.Response`.
        guideway: the guideway it ran on.
        vehicle_type: ``"maglev-car"``, ``"sprung-mass"`` or ``"moving-force"``.
        default_probes: probes are the midspans (keys ``span_k``), else ``probe_k``.

    Returns:
        Dict with ``speed_m_s``, ``n_spans``, ``n_modes``, ``max_deflection_m``,
        ``static_deflection_m``, ``daf`` (mappings per probe; ``daf`` is ``None``
        on a rigid guideway), ``car_body_accel_peak_g``, ``car_end_accel_peak_g``,
        ``frame_accel_peak_g``, ``ride_index`` (``None`` where the vehicle has no
        such part), ``n_steps``.
    """
    names = probe_names(int(response.probes.shape[0]), default_probes)
    rigid = guideway.n_modes == 0
    out = {
        "speed_m_s": float(response.speed),
        "vehicle_type": vehicle_type,
        "n_spans": int(guideway.n_spans),
        "n_modes": int(guideway.n_modes),
        "rigid": bool(rigid),
        "probes_m": _per_probe(response.probes, names),
        "max_deflection_m": _per_probe(response.max_deflection(), names),
        "static_deflection_m": _per_probe(response.static_deflection, names),
        "daf": None if rigid else _per_probe(response.daf(), names),
    }
    has_body = response.car_body_accel.shape[-1] > 0
    pk = peaks_g(response) if has_body else {}
    out["car_body_accel_peak_g"] = float(pk["car_body_accel_peak_g"]) if has_body else None
    out["car_end_accel_peak_g"] = float(pk["car_end_accel_peak_g"]) if vehicle_type == "maglev-car" else None
    out["frame_accel_peak_g"] = (float(pk["frame_accel_peak_g"])
                                 if has_body and pk["frame_accel_peak_g"] is not None else None)
    out["ride_index"] = float(ride_index(response)) if has_body else None
    out["n_steps"] = int(response.n_steps)
    return out


def save_response(response, out_dir, summary: dict | None = None, config_toml: str | None = None,
                  metadata: dict | None = None):
    """Write ``response.npz`` (all time histories), ``summary.json`` and
    ``params.toml`` (the full parameter set) into ``out_dir``, each atomically
    (write-then-rename). ``metadata`` (see :func:`maglev_jax.io.files.run_metadata`)
    is stored in the npz as the JSON string ``metadata``; non-finite numbers in
    the summary are written as ``null``.

    Returns:
        The list of written paths.
    """
    out = prepare_out_dir(out_dir)
    arrays = {k: np.asarray(v) for k, v in vars(response).items()}
    paths = [atomic_savez(out / "response.npz", metadata=metadata, compressed=True, **arrays)]
    if summary is not None:
        paths.append(atomic_write_json(out / "summary.json", summary))
    if config_toml is not None:
        paths.append(atomic_write_text(out / "params.toml", config_toml))
    return paths
