r"""Ride and response metrics (MODEL.md section 6): one registry of names, one
set of formulas for both engines.

:data:`METRICS` names every per-run metric with its unit (the unit is also in
the name, except for the dimensionless ``daf`` and the paper's ``ride_index``)
and a one-line description. The adaptive solver's histories
(:func:`ride_metrics`, from a :class:`~maglev_jax.outputs.response.Response`)
and the fast engine's accumulated integrals (:mod:`maglev_jax.solvers.fast`)
reduce to per-channel RMS values and peaks, and both finish them with the
same small functions: :func:`rms_from_integral`, :func:`ride_index_from_rms`
(eq. 30), :func:`dynamic_amplification` (eq. 31), :func:`to_g` and
:func:`channel_metrics`, which returns the registry's keys.

All metrics are differentiable, so they can sit inside ``jax.grad``.
"""

from __future__ import annotations

import jax.numpy as jnp

from ..model.vehicle import G
from .comfort import smooth_max

__all__ = ["METRICS", "ALIASES", "rms", "rms_from_integral", "ride_index", "ride_index_from_rms",
           "dynamic_amplification", "to_g", "worst", "channel_metrics", "select_metrics", "peak_abs", "peaks_g",
           "ride_metrics"]

METRICS = {
    "max_deflection_m": ("m", "largest guideway deflection at each probe over the window (per probe)"),
    "static_deflection_m": ("m", "largest quasi-static deflection at each probe over the vehicle positions"),
    "daf": ("1", "dynamic amplification factor per probe, max dynamic / max static deflection (eq. 31)"),
    "ride_index": ("m/s^2", "ride index f_R of eq. (30) from the heave and pitch RMS, mean over the cars"),
    "car_body_accel_rms_m_s2": ("m/s^2", "RMS car-body heave acceleration at the centre of gravity, worst car"),
    "car_body_accel_peak_m_s2": ("m/s^2", "peak |car-body heave acceleration| at the centre of gravity, worst car"),
    "car_body_accel_peak_g": ("g", "car_body_accel_peak_m_s2 in units of g"),
    "car_end_accel_rms_m_s2": ("m/s^2", "RMS car-end acceleration z'' +- (L_v/2) theta'', worst end and car"),
    "car_end_accel_peak_m_s2": ("m/s^2", "peak |car-end acceleration|, worst end and car"),
    "car_end_accel_peak_g": ("g", "car_end_accel_peak_m_s2 in units of g"),
    "pitch_accel_rms_rad_s2": ("rad/s^2", "RMS car-body pitch acceleration, worst car"),
    "frame_accel_rms_m_s2": ("m/s^2", "RMS levitation-frame acceleration, worst frame (NaN without frames)"),
    "frame_accel_peak_m_s2": ("m/s^2", "peak |levitation-frame acceleration|, worst frame (NaN without frames)"),
    "frame_accel_peak_g": ("g", "frame_accel_peak_m_s2 in units of g (NaN without frames)"),
    "air_gap_variation_peak_m": ("m", "peak |air-gap variation z_i - y_i - s_i|, worst contact"),
}
"""Every per-run metric: ``name -> (unit, description)``."""

ALIASES = {
    "car_body_accel_rms": "car_body_accel_rms_m_s2",
    "car_body_accel_peak": "car_body_accel_peak_m_s2",
    "car_end_accel_rms": "car_end_accel_rms_m_s2",
    "car_end_accel_peak": "car_end_accel_peak_m_s2",
    "pitch_accel_rms": "pitch_accel_rms_rad_s2",
    "frame_accel_rms": "frame_accel_rms_m_s2",
    "frame_accel_peak": "frame_accel_peak_m_s2",
    "air_gap_variation_peak": "air_gap_variation_peak_m",
}
"""Former names (without units) that :func:`ride_metrics` still returns: ``old -> name``."""


def rms_from_integral(square_integral, duration):
    """Root mean square from the integral of the square, ``sqrt(∫ a² dt / T)``.

    Arguments:
        square_integral: ``∫ a² dt`` over the window (any shape).
        duration: the window's length ``T`` (s).

    Returns:
        The RMS, shaped like ``square_integral``.
    """
    return jnp.sqrt(square_integral / duration)


def rms(values, t, axis: int = 0):
    """Root mean square over the window by the trapezoidal rule,
    ``sqrt(∫ a² dt / T)`` (:func:`rms_from_integral`).

    Arguments:
        values: samples at the instants ``t`` along ``axis``.
        t: sample instants (s), ``(nt,)``.

    Returns:
        RMS with ``axis`` reduced.
    """
    v = jnp.moveaxis(jnp.asarray(values), axis, 0)
    dt = jnp.diff(t).reshape((-1,) + (1,) * (v.ndim - 1))
    sq = v**2
    integral = jnp.sum(0.5 * (sq[1:] + sq[:-1]) * dt, axis=0)
    return rms_from_integral(integral, t[-1] - t[0])


def ride_index_from_rms(body_rms, pitch_rms, lever_arms):
    r"""Ride index of eq. (30), as the paper writes it, from the RMS values:

    ``f_R = Σ_{n=1}^{N} (RMS[z̈_v] + |l_n| RMS[θ̈_v]) / N²
    = (N RMS[z̈_v] + Σ_n |l_n| RMS[θ̈_v]) / N²``

    per car body, with its ``N`` suspension locations ``l_n``; for a train the
    mean over the cars; for a sprung mass (``N = 1``, ``l = 0``) the RMS
    acceleration of the mass.

    Arguments:
        body_rms: RMS heave acceleration at the centre of gravity (m/s²),
            ``(n_bodies, ...)`` (trailing axes: e.g. a batch).
        pitch_rms: RMS pitch acceleration (rad/s²), same shape.
        lever_arms: suspension positions ``l_n`` ahead of each body's centre (m),
            ``(n_bodies, N)``.

    Returns:
        ``f_R`` (m/s²), the bodies axis reduced.
    """
    arms = jnp.abs(lever_arms)
    n = arms.shape[-1]
    moment = jnp.sum(arms, -1).reshape((arms.shape[0],) + (1,) * (jnp.ndim(body_rms) - 1))
    per_body = (n * body_rms + moment * pitch_rms) / n**2
    return jnp.mean(per_body, 0)


def ride_index(response):
    r"""Ride index of eq. (30) of a response (:func:`ride_index_from_rms` of the
    heave and pitch RMS over the simulation window).

    Arguments:
        response: a :class:`~maglev_jax.outputs.response.Response`.

    Returns:
        Scalar ``f_R`` (m/s²).
    """
    return ride_index_from_rms(rms(response.car_body_accel, response.t), rms(response.pitch_accel, response.t),
                               response.lever_arms)


def dynamic_amplification(max_dynamic, max_static):
    """Dynamic amplification factor, eq. (31): ``DAF = max dynamic / max static``
    deflection at the same probe.

    Arguments:
        max_dynamic: largest deflection over the window (m).
        max_static: largest quasi-static deflection (m), broadcastable.

    Returns:
        The DAF (dimensionless).
    """
    return max_dynamic / max_static


def to_g(accel):
    """An acceleration in units of ``g``: ``a / G`` (:data:`~maglev_jax.model.vehicle.G`).

    Arguments:
        accel: acceleration (m/s²).

    Returns:
        The acceleration in g.
    """
    return accel / G


def worst(values):
    """The worst channel: the largest value over axis 0 (cars, ends, frames or contacts).

    Arguments:
        values: per-channel values, channel axis first.

    Returns:
        ``values`` with axis 0 reduced.
    """
    return jnp.max(values, 0)


def channel_metrics(*, body_rms, pitch_rms, lever_arms, body_peak, end_rms, end_peak, frame_rms=None,
                    frame_peak=None, gap_peak=None):
    """The ride metrics of :data:`METRICS` from per-channel RMS values and peaks.

    Every argument has the channel axis first and any trailing axes (a batch)
    after it; the result reduces the channel axis with :func:`worst`.

    Arguments:
        body_rms, pitch_rms: RMS heave (m/s²) and pitch (rad/s²) acceleration per
            body, ``(n_bodies, ...)``.
        lever_arms: ``(n_bodies, N)``, for :func:`ride_index_from_rms`.
        body_peak: peak absolute heave acceleration per body (m/s²).
        end_rms, end_peak: RMS and peak absolute acceleration per car end
            (m/s²), ``(2 n_bodies, ...)``.
        frame_rms, frame_peak: per frame (m/s²), or ``None`` (no frames: NaN).
        gap_peak: peak absolute air-gap variation per contact (m), or ``None`` (NaN).

    Returns:
        Dict with the keys of :data:`METRICS` other than the deflection ones.
    """
    nan = jnp.full(jnp.shape(worst(body_rms)), jnp.nan)
    body_pk, end_pk = worst(body_peak), worst(end_peak)
    frame_pk = nan if frame_peak is None else worst(frame_peak)
    return {
        "ride_index": ride_index_from_rms(body_rms, pitch_rms, lever_arms),
        "car_body_accel_rms_m_s2": worst(body_rms),
        "car_body_accel_peak_m_s2": body_pk,
        "car_body_accel_peak_g": to_g(body_pk),
        "car_end_accel_rms_m_s2": worst(end_rms),
        "car_end_accel_peak_m_s2": end_pk,
        "car_end_accel_peak_g": to_g(end_pk),
        "pitch_accel_rms_rad_s2": worst(pitch_rms),
        "frame_accel_rms_m_s2": nan if frame_rms is None else worst(frame_rms),
        "frame_accel_peak_m_s2": frame_pk,
        "frame_accel_peak_g": nan if frame_peak is None else to_g(frame_pk),
        "air_gap_variation_peak_m": nan if gap_peak is None else worst(gap_peak),
    }


def select_metrics(metrics: dict, names, shape=()) -> dict:
    """The registry metrics ``names`` from ``metrics``, NaN of ``shape`` where a
    run has none (a vehicle without a body has no ride metrics).

    Arguments:
        metrics: a dict of metrics (keys of :data:`METRICS`).
        names: the names wanted, each a key of :data:`METRICS`.
        shape: the shape of a missing metric's NaN (e.g. the batch).

    Returns:
        Dict ``name -> value`` in the order of ``names``.

    Raises:
        KeyError: a name that is not in :data:`METRICS`.
    """
    unknown = [n for n in names if n not in METRICS]
    if unknown:
        raise KeyError(f"unknown metrics {unknown}; the registry has {sorted(METRICS)}")
    return {n: metrics[n] if n in metrics else jnp.full(shape, jnp.nan) for n in names}


def peak_abs(values, axis=None):
    """Largest absolute value, ``max |x|``.

    Arguments:
        values: the samples.
        axis: axis or axes reduced (all by default).

    Returns:
        The peak.
    """
    return jnp.max(jnp.abs(values), axis=axis)


def peaks_g(response):
    """Peak absolute accelerations in g (:func:`to_g`): car body at the centre of
    gravity, car ends and frames (the largest over cars / frames), MODEL.md section 1.

    Arguments:
        response: a :class:`~maglev_jax.outputs.response.Response`.

    Returns:
        Dict ``car_body_accel_peak_g``, ``car_end_accel_peak_g``,
        ``frame_accel_peak_g`` (``None`` without frames).
    """
    return {
        "car_body_accel_peak_g": to_g(peak_abs(response.car_body_accel)),
        "car_end_accel_peak_g": to_g(peak_abs(response.car_end_accel)),
        "frame_accel_peak_g": to_g(peak_abs(response.frame_accel)) if response.frame_accel.size else None,
    }


def ride_metrics(response, smooth_p: float | None = None):
    """The ride and interaction measures of MODEL.md section 6, all differentiable.

    Arguments:
        response: a :class:`~maglev_jax.outputs.response.Response` of a vehicle with a body.
        smooth_p: ``None`` for exact peaks (largest absolute sample; its gradient
            reaches one sample only), or an exponent ``p`` for smooth peaks
            ``(mean |x|^p)^{1/p}`` (:func:`~maglev_jax.outputs.comfort.smooth_max`), whose
            gradient reaches every sample and which tend to the peak as ``p`` grows.

    Returns:
        Dict of scalars with the keys of :func:`channel_metrics` (registry
        :data:`METRICS`; RMS over the window by the trapezoidal rule, largest
        over cars/ends/frames/contacts), and the former names of :data:`ALIASES`
        (``car_body_accel_rms``, ``car_body_accel_peak``, ``car_end_accel_rms``,
        ``car_end_accel_peak``, ``pitch_accel_rms``, ``frame_accel_rms``,
        ``frame_accel_peak``, ``air_gap_variation_peak``) with the same values.
    """
    t = response.t

    def channels(x):
        return x.reshape(x.shape[0], -1)

    def peak(x):
        if smooth_p is None:
            return jnp.max(jnp.abs(channels(x)), 0)
        return smooth_max(channels(x), p=smooth_p, axis=0)

    has_frames = bool(response.frame_accel.shape[-1])
    out = channel_metrics(
        body_rms=rms(channels(response.car_body_accel), t), pitch_rms=rms(channels(response.pitch_accel), t),
        lever_arms=response.lever_arms, body_peak=peak(response.car_body_accel),
        end_rms=rms(channels(response.car_end_accel), t), end_peak=peak(response.car_end_accel),
        frame_rms=rms(channels(response.frame_accel), t) if has_frames else None,
        frame_peak=peak(response.frame_accel) if has_frames else None,
        gap_peak=peak(response.air_gap) if response.air_gap.shape[-1] else None)
    out.update({old: out[new] for old, new in ALIASES.items()})
    return out
