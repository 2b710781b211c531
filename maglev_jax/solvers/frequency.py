r"""Frequency-domain response of the vehicle on rigid track (MODEL.md sections 3, 5).

On a rigid guideway the vehicle is linear and time-invariant, driven at contact
``i`` by the profile delayed by ``d_i / V``: ``s_i(t) = h(V t − d_i)``. With
``Y(ω) = Z(ω)⁻¹ B [(k_p + iω c_p) e^{−iω d_i/V}] h(ω)`` and
``Z(ω) = K − ω² M + iω C``, the car-body acceleration at the centre of gravity is

    a(ω) = H(ω) h(ω),   H(ω) = −ω² e_{z_v}ᵀ Z(ω)⁻¹ B diag(k_p + iω c_p) e^{−iω d/V},

so its one-sided PSD is ``|H(ω)|² S_t(ω)`` with ``S_t(ω) = S(ω/V)/V`` the time-domain
profile spectrum, and its variance the integral of that over the excited band
``[V Ω_min, V Ω_max]``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..model.levitation import require_linear
from ..model.vehicle import assemble

__all__ = ["body_accel_transfer", "body_accel_psd", "body_accel_rms"]


def body_accel_transfer(vehicle, omega, speed, body: int = 0):
    """``H(ω)`` from the profile ``h`` to the car-body acceleration at the CG.

    Arguments:
        vehicle: a vehicle model or an assembled :class:`~maglev_jax.model.vehicle.VehicleSystem`.
        omega: circular frequencies (rad/s), ``(n,)``.
        speed: ``V`` (m/s).
        body: which car body (for a train).

    Returns:
        Complex ``(n,)`` transfer function (m/s² per m).

    Raises:
        NonlinearVehicleError: for a vehicle with a nonlinear levitation law.
    """
    sys = require_linear(assemble(vehicle), "the frequency-domain transfer function",
                         "the adaptive solver (maglev_jax.simulate) with a sampled profile")
    M, C, K = sys.rigid_track_matrices()
    omega = jnp.asarray(omega, float)
    B = sys.input_matrix()
    out = np.zeros(sys.n_dof)
    out[sys.body_dof[body]] = 1.0

    def one(w):
        Z = K - w**2 * M + 1j * w * C
        u = sys.levitation.frequency_response(w) * jnp.exp(-1j * w * sys.offsets / speed)
        Y = jnp.linalg.solve(Z, B @ u)
        return -(w**2) * (jnp.asarray(out) @ Y)

    return jax.vmap(one)(omega)


def body_accel_psd(vehicle, psd, omega, speed, body: int = 0):
    """One-sided PSD of the car-body acceleration, ``|H(ω)|² S(ω/V)/V`` (m²/s⁴ per rad/s),
    zero outside the profile's band ``[V Ω_min, V Ω_max]``."""
    omega = jnp.asarray(omega, float)
    om_min, om_max = psd.band()
    inside = (omega >= speed * om_min) & (omega <= speed * om_max)
    St = jnp.where(inside, psd(jnp.where(inside, omega / speed, om_min)) / speed, 0.0)
    return jnp.abs(body_accel_transfer(vehicle, omega, speed, body)) ** 2 * St


def body_accel_rms(vehicle, psd, speed, n: int = 20001, body: int = 0):
    """RMS car-body acceleration (m/s²) from the PSD, integrated over the excited
    band on a logarithmic grid of ``n`` points (trapezoidal rule)."""
    om_min, om_max = psd.band()
    w = speed * jnp.exp(jnp.linspace(jnp.log(om_min), jnp.log(om_max), n))
    p = body_accel_psd(vehicle, psd, w, speed, body)
    return jnp.sqrt(jnp.trapezoid(p, w))
