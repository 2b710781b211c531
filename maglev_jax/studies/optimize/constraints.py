r"""Constraints of the levitation co-design (MODEL.md section 8), each a smooth
function ``g(x) ≤ 0`` of the design, differentiable through the solver and the
eigenvalue analysis.

* **Stability**: the growth rate ``max Re λ`` of the coupled system linearised at
  standstill (:func:`~maglev_jax.solvers.stability.stability_along`) at ``M``
  positions along the guideway, at most ``−σ_min``:
  ``g_σ = smax_m(σ_m) + σ_min``, in 1/s.
* **Air gap**: the gap variation ``|δ − δ₀|`` within ``f·δ₀`` over every frame,
  instant and profile: ``g_δ = smax(|δ − δ₀|)/(f δ₀) − 1``.
* **Current**: the coil current within ``[0, i_max]``:
  ``g_i = smax(i)/i_max − 1`` and ``g_0 = smax(−i)/i₀``, ``i₀`` the largest
  equilibrium current.

``smax`` is the log-sum-exp maximum ``smax(v) = s · log Σ exp(v/s)`` with a scale
``s`` in the units of ``v``: it is smooth and never below the true maximum (and at
most ``s · log n`` above it), so a design whose smooth constraints hold satisfies
the true ones: the result is feasible, not merely close to it. ``|e|`` is smoothed
as ``sqrt(e² + ε²)`` (also an upper bound).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ...solvers.stability import stability_along

__all__ = ["smooth_max", "smooth_abs", "growth_constraint", "gap_constraint", "current_constraints"]


def smooth_max(values, scale):
    """``scale · log Σ exp(values/scale)`` over every entry: ``max ≤ smax ≤ max + scale · log n``.

    Arguments:
        values: any array.
        scale: the smoothing scale (> 0, in the units of ``values``).

    Returns:
        A scalar.
    """
    v = jnp.ravel(jnp.asarray(values))
    return scale * jax.scipy.special.logsumexp(v / scale)


def smooth_abs(values, eps):
    """``sqrt(values² + eps²)``: smooth, and ``≥ |values|`` (at most ``eps`` above)."""
    return jnp.sqrt(jnp.square(values) + eps * eps)


def growth_constraint(guideway, vehicle, positions, *, sigma_min=0.5, scale=0.05):
    """``g_σ = smax_m(σ_m) + σ_min`` (1/s): negative when every growth rate at ``positions``
    is below ``−σ_min`` (module docstring).

    Arguments:
        guideway, vehicle: the system (the vehicle may be traced).
        positions: front-contact positions (m), ``(M,)``.
        sigma_min: required margin ``σ_min`` (1/s).
        scale: the smooth maximum's scale (1/s).

    Returns:
        ``(g, rates)``: the constraint value and the growth rates ``(M,)``.
    """
    rates = stability_along(guideway, vehicle, positions).growth_rate
    return smooth_max(rates, scale) + sigma_min, rates


def gap_constraint(gap, nominal_gap, fraction=0.5, *, scale=0.01, eps=1e-6):
    """``g_δ = smax(|δ − δ₀|)/(f δ₀) − 1`` over every entry of ``gap``.

    Arguments:
        gap: absolute air gaps (m), any shape (profiles × instants × frames).
        nominal_gap: ``δ₀`` (m).
        fraction: ``f``, the allowed variation as a fraction of ``δ₀``.
        scale: the smooth maximum's scale, relative to ``f δ₀``.
        eps: the smooth absolute value's ``ε`` (m).

    Returns:
        The constraint value (dimensionless).
    """
    limit = fraction * jnp.max(jnp.asarray(nominal_gap))
    return smooth_max(smooth_abs(gap - nominal_gap, eps) / limit, scale) - 1.0


def current_constraints(current, current_max, current_eq, *, scale=0.01):
    """``(g_i, g_0) = (smax(i)/i_max − 1, smax(−i)/i₀)`` over every entry of ``current``.

    Arguments:
        current: coil currents (A), any shape.
        current_max: ``i_max`` (A).
        current_eq: the equilibrium current(s) ``i₀`` (A), the scale of the lower bound.
        scale: the smooth maxima's scale, relative to ``i_max`` and ``i₀``.

    Returns:
        ``(g_i, g_0)``, dimensionless.
    """
    i0 = jnp.max(jnp.asarray(current_eq))
    return smooth_max(current / current_max, scale) - 1.0, smooth_max(-current / i0, scale)
