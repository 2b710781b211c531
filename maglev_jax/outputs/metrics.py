r"""Ride and response metrics (MODEL.md section 6).

All metrics are pure functions of a :class:`~maglev_jax.outputs.response.Response`
and differentiable, so they can sit inside ``jax.grad``.
"""

from __future__ import annotations

import jax.numpy as jnp

from ..model.vehicle import G

__all__ = ["rms", "ride_index", "peak_abs", "peaks_g", "ride_metrics"]


def rms(values, t, axis: int = 0):
    """Root mean square over the window by the trapezoidal rule,
    ``sqrt(∫ a² dt / T)``.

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
    return jnp.sqrt(integral / (t[-1] - t[0]))


def ride_index(response):
    r"""Ride index of eq. (30), as the paper writes it:

    ``f_R = Σ_{n=1}^{N} (RMS[z̈_v] + |l_n| RMS[θ̈_v]) / N²``

    with the ``N`` suspension locations ``l_n`` of each car body and RMS over
    the simulation window. For a train, the mean over the cars; for a sprung
    mass (``N = 1``, ``l = 0``), the RMS acceleration of the mass.

    Arguments:
        response: a :class:`~maglev_jax.outputs.response.Response`.

    Returns:
        Scalar ``f_R`` (m/s²).
    """
    arms = jnp.abs(response.lever_arms)  # (n_bodies, N)
    n = arms.shape[-1]
    a_rms = rms(response.car_body_accel, response.t)  # (n_bodies,)
    th_rms = rms(response.pitch_accel, response.t)
    per_body = (n * a_rms + jnp.sum(arms, -1) * th_rms) / n**2
    return jnp.mean(per_body)


def peak_abs(values, axis=None):
    """Largest absolute value."""
    return jnp.max(jnp.abs(values), axis=axis)


def peaks_g(response):
    """Peak absolute accelerations in g: car body at the centre of gravity, car
    ends and frames (the largest over cars / frames), MODEL.md section 1."""
    return {
        "car_body_accel_peak_g": peak_abs(response.car_body_accel) / G,
        "car_end_accel_peak_g": peak_abs(response.car_end_accel) / G,
        "frame_accel_peak_g": peak_abs(response.frame_accel) / G if response.frame_accel.size else None,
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
        Dict of scalars (largest over cars/frames/contacts where several):
        ``ride_index``; ``car_body_accel_rms``, ``car_body_accel_peak`` (centre of
        gravity, m/s²); ``car_end_accel_rms``, ``car_end_accel_peak`` (ends, m/s²);
        ``pitch_accel_rms`` (rad/s²); ``frame_accel_rms``, ``frame_accel_peak`` (m/s²);
        ``air_gap_variation_peak`` (m).
    """
    from .comfort import smooth_max

    t = response.t

    def peak(x):
        x = x.reshape(x.shape[0], -1)
        if smooth_p is None:
            return jnp.max(jnp.abs(x))
        return jnp.max(smooth_max(x, p=smooth_p, axis=0))

    def worst_rms(x):
        return jnp.max(rms(x.reshape(x.shape[0], -1), t))

    out = {
        "ride_index": ride_index(response),
        "car_body_accel_rms": worst_rms(response.car_body_accel),
        "car_body_accel_peak": peak(response.car_body_accel),
        "car_end_accel_rms": worst_rms(response.car_end_accel),
        "car_end_accel_peak": peak(response.car_end_accel),
        "pitch_accel_rms": worst_rms(response.pitch_accel),
    }
    if response.frame_accel.shape[-1]:
        out["frame_accel_rms"] = worst_rms(response.frame_accel)
        out["frame_accel_peak"] = peak(response.frame_accel)
    if response.air_gap.shape[-1]:
        out["air_gap_variation_peak"] = peak(response.air_gap)
    return out
