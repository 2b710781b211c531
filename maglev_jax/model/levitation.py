r"""The levitation (primary) force law: the one place where the magnet meets the guideway.

At contact ``i`` the law sees the air-gap variation and its rate (MODEL.md sections 4, 6)

    e_i = z_i − y_i − s_i,        ė_i = ż_i − ẏ_i − ṡ_i,

(``z_i`` the DOF the contact acts on, ``y_i`` the guideway deflection, ``s_i`` the
irregularity; ``ẏ_i`` the total or the partial time derivative, see
:data:`~maglev_jax.model.vehicle.GAP_RATES`) and the contact DOF's own velocity
``ż_i``, and returns the force ``F_i`` over the static load: the guideway carries
``W_i + F_i`` at ``x_i``, the vehicle feels ``−F_i`` at ``z_i``.

The paper's law (:class:`LinearPrimary`) is the spring–damper

    F_i = k_p,i e_i + c_p,i ė_i,

linear in the state: the fast fixed-step engine, the frequency-domain transfer
function and the rigid-track state space use its coefficients
(:meth:`AbstractLevitation.linear_coefficients`), its guideway-side input ``u`` of
the paper's eq. (35) (:meth:`~AbstractLevitation.track_input`) and its frequency
response ``k + iωc`` (:meth:`~AbstractLevitation.frequency_response`), all defined
here from those coefficients. A nonlinear law (the
electromagnet of MODEL.md section 8) declares ``is_linear = False``; those tools
then refuse the vehicle (:func:`require_linear`) and the adaptive solver
(:func:`~maglev_jax.solvers.adaptive.simulate`) integrates it.

A law may carry internal states of its own (the coil currents of the
electromagnet, :mod:`maglev_jax.model.ems`): it declares how many
(:meth:`~AbstractLevitation.state_size`), their rate
(:meth:`~AbstractLevitation.state_rate`) and receives them in
:meth:`~AbstractLevitation.force`; the coupled state is then
``(q, q̇, Y, Ẏ, w)`` with ``w`` the laws' states (empty for the linear law). A law
that needs the static load of its contacts (the electromagnet's equilibrium
current) receives it when the vehicle is assembled (:meth:`~AbstractLevitation.bind`).

To add a law: subclass :class:`AbstractLevitation`, set ``is_linear`` and write
:meth:`~AbstractLevitation.force` (and, for a linear law,
:meth:`~AbstractLevitation.linear_coefficients`; for internal states,
:meth:`~AbstractLevitation.state_size` and :meth:`~AbstractLevitation.state_rate`);
pass it to a vehicle as ``levitation=`` (see docs/architecture.md).
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp

__all__ = ["AbstractLevitation", "LinearPrimary", "NonlinearVehicleError", "require_linear"]


class NonlinearVehicleError(ValueError):
    """A tool that needs a linear vehicle (the fast engine, the frequency domain)
    was given one with a nonlinear levitation law."""


class AbstractLevitation(eqx.Module):
    """Interface of a levitation (primary) force law, one value per contact.

    Class attribute (declare it ``is_linear: ClassVar[bool] = ...`` in a subclass):
        is_linear: whether :meth:`force` is linear in ``(gap, gap_rate, velocity)``
            with constant coefficients (then :meth:`linear_coefficients` gives them).
    """

    is_linear: eqx.AbstractClassVar[bool]

    @abc.abstractmethod
    def force(self, gap, gap_rate, velocity, state=None):
        """Force over the static load at each contact (N, positive: pulls the
        guideway down and the vehicle up, MODEL.md's sign of ``F_i``).

        Arguments:
            gap: air-gap variation ``e_i = z_i − y_i − s_i`` (m), ``(n_c,)``.
            gap_rate: its rate ``ė_i`` (m/s), ``(n_c,)``.
            velocity: the contact DOF's absolute velocity ``ż_i`` (m/s), ``(n_c,)``.
            state: the law's internal state ``(state_size,)``; ``None`` asks for the
                quasi-static force (internal states settled, e.g. a coil current
                equal to its reference), which is what :meth:`small_signal` linearises.

        Returns:
            ``F_i`` (N), ``(n_c,)``.
        """

    def state_size(self, n_contacts: int) -> int:
        """Number of internal states of the law for ``n_contacts`` contacts (static; 0 by default)."""
        return 0

    def state_rate(self, state, gap, gap_rate, velocity):
        """Time derivative of the internal state (same shape as ``state``); the
        arguments are those of :meth:`force`. A law without states returns ``state``."""
        return state

    def in_contact(self, gap):
        """Whether each contact touches the guideway at air-gap variation ``gap``
        (m, ``(n_c,)``): never for a law without a physical gap (the default); an
        electromagnet at or below its ``gap_min``. The fixed-step engine stops a run
        at the first contact (:func:`~maglev_jax.solvers.fast.nonlinear.run_fixed_step`)."""
        return jnp.zeros(jnp.shape(gap), bool)

    def bind(self, weights):
        """The law for contacts of static loads ``weights`` (N, ``(n_c,)``), called
        when the vehicle is assembled; a law that does not need them returns itself."""
        return self

    def outputs(self, state, gap, gap_rate, velocity) -> dict:
        """Extra per-contact histories of the law (name → ``(n_c,)`` array), e.g. the
        electromagnet's current and absolute gap; none by default."""
        return {}

    def linear_coefficients(self):
        """``(k, c)``: ``F = k e + c ė`` (N/m, N s/m), each ``(n_c,)``, for a linear law.

        Raises:
            NonlinearVehicleError: for a nonlinear law.
        """
        raise NonlinearVehicleError(f"{type(self).__name__} is a nonlinear levitation law: it has no constant "
                                    "stiffness and damping")

    def track_input(self, y, yd, s, sd):
        """A linear law's guideway-side part, ``u_i = k_i (y_i + s_i) + c_i (ẏ_i + ṡ_i)``
        (the paper's eq. 35): ``F_i = k_i z_i + c_i ż_i − u_i``.

        Arguments:
            y, yd: guideway deflection at the contacts and its rate (m, m/s).
            s, sd: irregularity at the contacts and its rate (m, m/s).

        Returns:
            ``u`` (N), ``(n_c,)``.
        """
        k, c = self.linear_coefficients()
        return k * (y + s) + c * (yd + sd)

    def frequency_response(self, omega):
        """A linear law's force per unit gap at circular frequency ``omega``: ``k + iω c``."""
        k, c = self.linear_coefficients()
        return k + 1j * omega * c

    def small_signal(self, n_contacts: int):
        """The law linearised at static equilibrium (``e = ė = ż = 0``):
        ``(∂F/∂e, ∂F/∂ė, ∂F/∂ż)`` per contact, by forward-mode differentiation
        (the law acts contact by contact, so each derivative is one JVP).

        Arguments:
            n_contacts: number of contacts the law acts on.

        Returns:
            ``(k, c, c_abs)`` (N/m, N s/m, N s/m), each ``(n_contacts,)``.
        """
        z = jnp.zeros(n_contacts)
        one = jnp.ones(n_contacts)
        f = lambda e, ed, v: self.force(e, ed, v)  # noqa: E731
        k = jax.jvp(lambda e: f(e, z, z), (z,), (one,))[1]
        c = jax.jvp(lambda ed: f(z, ed, z), (z,), (one,))[1]
        c_abs = jax.jvp(lambda v: f(z, z, v), (z,), (one,))[1]
        return k, c, c_abs

    def linearized(self, n_contacts: int) -> "LinearPrimary":
        """A :class:`LinearPrimary` with this law's small-signal stiffness and
        damping (the absolute-velocity term folded into the damping): what the
        resolution policy uses to estimate a nonlinear vehicle's frequencies."""
        if self.is_linear:
            return LinearPrimary(*self.linear_coefficients())
        k, c, c_abs = self.small_signal(n_contacts)
        return LinearPrimary(k, c + c_abs)


class LinearPrimary(AbstractLevitation):
    """The paper's primary suspension: ``F_i = k_p,i e_i + c_p,i ė_i`` (MODEL.md section 4).

    Fields:
        stiffness: ``k_p`` per contact (N/m), ``(n_c,)``.
        damping: ``c_p`` per contact (N s/m), ``(n_c,)``.
    """

    stiffness: jax.Array
    damping: jax.Array
    is_linear: ClassVar[bool] = True

    def force(self, gap, gap_rate, velocity, state=None):
        return self.stiffness * gap + self.damping * gap_rate

    def linear_coefficients(self):
        return self.stiffness, self.damping


def require_linear(vehicle, what: str, alternative: str):
    """Raise :class:`NonlinearVehicleError` unless the assembled vehicle's
    levitation law is linear.

    Arguments:
        vehicle: an assembled :class:`~maglev_jax.model.vehicle.VehicleSystem`.
        what: the tool that needs linearity (for the message).
        alternative: what to use instead (for the message).
    """
    if not vehicle.is_linear:
        raise NonlinearVehicleError(
            f"{what} needs a linear vehicle, but its levitation law {type(vehicle.levitation).__name__} is "
            f"nonlinear; use {alternative} instead")
    return vehicle


def zero_law(n: int) -> LinearPrimary:
    """The law of contacts that carry no levitation DOF (moving forces): ``F = 0``."""
    z = jnp.zeros(n)
    return LinearPrimary(z, z)
