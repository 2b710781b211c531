r"""Outputs of a levitation law with a magnet (MODEL.md section 8): absolute gap, coil
current, contact events, and the guideway's energy balance.

* :func:`contact_events`: the first instant and frame at which the absolute gap
  ``δ = δ₀ + e`` reaches ``δ_min`` (linear interpolation between saved instants);
* :func:`levitation_summary`: ``air_gap_min_m``, ``air_gap_max_m``, ``current_peak_a``,
  ``contact``, ``contact_time_s``, ``contact_frame`` of one run;
* :func:`beam_energy_balance`: the beam's energy ``E = ½ Σ M_k (q̇_k² + ω_k² q_k²)``
  against the work of the contact loads ``P_in = Σ_i (W_i + F_i) Σ_k φ_k(x_i) q̇_k`` and
  the modal damping loss ``P_d = Σ_k 2 ξ ω_k M_k q̇_k²``: ``dE/dt = P_in − P_d``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["contact_events", "levitation_summary", "levitation_metrics", "beam_energy_balance", "LEVITATION_KEYS"]

LEVITATION_KEYS = ("air_gap_min_m", "air_gap_max_m", "current_peak_a", "contact", "contact_time_s")
"""What :func:`levitation_summary` adds to a run's results for a law with a magnet."""


def contact_events(t, gap, gap_min):
    """First contact ``δ ≤ δ_min`` in a run.

    Arguments:
        t: saved instants (s), ``(nt,)``.
        gap: absolute gap ``δ`` (m), ``(nt, n_c)``.
        gap_min: ``δ_min`` (m), scalar or ``(n_c,)``.

    Returns:
        ``(contact, time, frame)``: a bool, the first contact time (s, interpolated
        linearly between the saved instants; NaN without contact) and the index of the
        frame (0 = frame 1; -1 without contact). Concrete numpy values.
    """
    t = np.asarray(t, float)
    margin = np.asarray(gap, float) - np.asarray(gap_min, float)
    hit = margin <= 0.0
    if not hit.any():
        return False, float("nan"), -1
    first = np.argmax(hit, axis=0)  # per frame, the first saved instant in contact
    times = np.full(margin.shape[1], np.inf)
    for f in np.nonzero(hit.any(axis=0))[0]:
        k = first[f]
        if k == 0:
            times[f] = t[0]
        else:
            m0, m1 = margin[k - 1, f], margin[k, f]
            times[f] = t[k - 1] + (t[k] - t[k - 1]) * m0 / (m0 - m1)
    frame = int(np.argmin(times))
    return True, float(times[frame]), frame


def levitation_summary(response, vehicle) -> dict:
    """Gap, current and contact of one run of a vehicle whose law has a magnet.

    Arguments:
        response: a :class:`~maglev_jax.outputs.response.Response` (one run).
        vehicle: its assembled :class:`~maglev_jax.model.vehicle.VehicleSystem`.

    Returns:
        ``{}`` for a law without a gap (the linear law); otherwise ``air_gap_min_m``,
        ``air_gap_max_m`` (absolute gap δ, m), ``current_peak_a`` (A), ``contact``
        (bool), ``contact_time_s`` (s, ``None`` without contact) and ``contact_frame``
        (1-based, ``None`` without contact).
    """
    lev = response.levitation
    if "gap" not in lev:
        return {}
    gap = np.asarray(lev["gap"])
    contact, time, frame = contact_events(response.t, gap, np.asarray(vehicle.levitation.gap_min))
    return {
        "air_gap_min_m": float(gap.min()),
        "air_gap_max_m": float(gap.max()),
        "current_peak_a": float(np.max(np.abs(np.asarray(lev["current"])))),
        "contact": bool(contact),
        "contact_time_s": time if contact else None,
        "contact_frame": frame + 1 if contact else None,
    }


def beam_energy_balance(response, guideway):
    """The beam's energy balance along a run: ``E(t) − E(0)`` against ``∫ (P_in − P_d) dt``.

    Arguments:
        response: a :class:`~maglev_jax.outputs.response.Response`.
        guideway: the guideway it ran on.

    Returns:
        dict of histories ``energy`` (J), ``input_power``, ``damping_power`` (W),
        ``work`` (J, trapezoidal ``∫ (P_in − P_d) dt``) and ``residual`` (J,
        ``E − E(0) − work``), and the scalar ``relative_residual``
        (``max |residual| / max |E − E(0)|``).
    """
    q, qd = response.q, response.qd
    Mk, om, xi = guideway.modal_masses(), guideway.frequencies(), guideway.damping_ratios()
    energy = 0.5 * jnp.sum(Mk * (qd**2 + om**2 * q**2), axis=-1)
    phi = jax.vmap(lambda x: guideway.mode_shapes(x)[0])(response.contact_x)  # (nt, n_c, n)
    loads = response.contact_force  # W_i + F_i
    p_in = jnp.einsum("tc,tck,tk->t", loads, phi, qd)
    p_d = jnp.sum(2.0 * xi * om * Mk * qd**2, axis=-1)
    rate = p_in - p_d
    dt = jnp.diff(response.t)
    work = jnp.concatenate([jnp.zeros(1), jnp.cumsum(0.5 * dt * (rate[1:] + rate[:-1]))])
    residual = energy - energy[0] - work
    scale = jnp.max(jnp.abs(energy - energy[0]))
    return {"energy": energy, "input_power": p_in, "damping_power": p_d, "work": work, "residual": residual,
            "relative_residual": jnp.max(jnp.abs(residual)) / scale}


def levitation_metrics(response, gap_min) -> dict:
    """:func:`levitation_summary` as traceable arrays, for batched runs (Monte Carlo).

    Arguments:
        response: a :class:`~maglev_jax.outputs.response.Response` with a magnet law.
        gap_min: ``δ_min`` (m).

    Returns:
        ``air_gap_min_m``, ``air_gap_max_m``, ``current_peak_a``, ``contact`` (bool) and
        ``contact_time_s`` (the first saved-instant crossing of ``δ_min``, interpolated
        linearly; NaN without contact).
    """
    gap = response.levitation["gap"]
    t = response.t
    margin = gap - gap_min
    hit = margin <= 0.0
    k = jnp.argmax(hit, axis=0)  # first instant in contact per frame (0 if none)
    km = jnp.maximum(k - 1, 0)
    cols = jnp.arange(gap.shape[1])
    m0, m1 = margin[km, cols], margin[k, cols]
    frac = jnp.where((k > 0) & (m0 != m1), m0 / jnp.where(m0 != m1, m0 - m1, 1.0), 0.0)
    tf = jnp.where(hit.any(axis=0), t[km] + (t[k] - t[km]) * frac, jnp.inf)
    first = jnp.min(tf)
    contact = jnp.isfinite(first)
    return {"air_gap_min_m": jnp.min(gap), "air_gap_max_m": jnp.max(gap),
            "current_peak_a": jnp.max(jnp.abs(response.levitation["current"])), "contact": contact,
            "contact_time_s": jnp.where(contact, first, jnp.nan)}
