r"""Coupling of guideway and vehicle (MODEL.md section 4).

Contact ``i`` sits at ``x_i(t) = V t − d_i``. With ``y_i = Σ φ_k(x_i) q_k`` and
the *total* time derivative ``ẏ_i = Σ φ_k(x_i) q̇_k + V Σ φ_k'(x_i) q_k``, the
primary (magnet) force is the levitation law (:mod:`maglev_jax.model.levitation`)
of the air-gap variation ``e_i = z_i − y_i − s_i``, its rate and ``ż_i``; for the
paper's linear law

    F_i = k_p (z_i − y_i − s_i) + c_p (ż_i − ẏ_i − ṡ_i),

where ``z_i`` is the DOF the contact acts on. The vehicle feels ``−F_i`` (through
``M Ÿ + C Ẏ + K Y = B u``), the guideway feels ``W_i + F_i`` at ``x_i``:

    q̈_k + 2 ξ ω_k q̇_k + ω_k² q_k = (1/M_k) Σ_i (W_i + F_i) φ_k(x_i)      (eq. 28)

Since ``φ = 0`` off the beam, a contact loads the beam only while on it.

With ``vehicle.gap_rate == "partial"`` (the paper's literal notation ``ẏ(x_i, t)``)
the convective term ``V Σ φ_k'(x_i) q_k`` is left out of ``ẏ_i``: the primary
damper then sees no force step ``c_p V y'`` when a frame enters or leaves the beam.
The total derivative is the default (it is the rate of the air gap).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._eval import concrete_program
from .guideway import AbstractGuideway
from .irregularity import Irregularity, Smooth
from .levitation import require_linear
from .vehicle import VehicleSystem, assemble

__all__ = ["CoupledSystem", "State", "accel_rows", "crossing_length"]

State = tuple  # (q, q̇, Y, Ẏ, w): modes, vehicle DOFs, the levitation law's internal states


class CoupledSystem(eqx.Module):
    """The coupled guideway–vehicle ODE at one speed.

    Fields:
        guideway: any guideway module.
        vehicle: an assembled :class:`~maglev_jax.model.vehicle.VehicleSystem`.
        speed: vehicle speed ``V`` (m/s).
        irregularity: the profile ``h`` (default smooth).
    """

    guideway: AbstractGuideway
    vehicle: VehicleSystem
    speed: jax.Array
    irregularity: Irregularity
    mass_inverse: jax.Array
    damping_matrix: jax.Array
    stiffness_matrix: jax.Array

    def __init__(self, guideway, vehicle, speed, irregularity=None):
        self.guideway = guideway
        self.vehicle = assemble(vehicle)
        self.speed = jnp.asarray(speed, float)
        self.irregularity = Smooth() if irregularity is None else irregularity
        M = self.vehicle.M
        self.mass_inverse = jnp.linalg.inv(M) if M.shape[0] else M
        # a linear law's k_p, c_p sit in the matrices (the paper's eqs. 32-34), its u in eq. (35)
        _, self.damping_matrix, self.stiffness_matrix = (self.vehicle.rigid_track_matrices() if self.vehicle.is_linear
                                                         else (M, self.vehicle.C, self.vehicle.K))

    # -- bookkeeping -------------------------------------------------------
    @property
    def n_modes(self) -> int:
        return self.guideway.n_modes

    @property
    def n_law_states(self) -> int:
        """Internal states of the levitation law (the coil currents of a finite current loop; 0 for the linear law)."""
        veh = self.vehicle
        return veh.levitation.state_size(veh.n_contacts) if veh.has_dofs else 0

    def initial_state(self) -> State:
        """Everything at rest in static equilibrium (MODEL.md section 4): ``(q, q̇, Y, Ẏ, w)`` all zero."""
        n, nv = self.n_modes, self.vehicle.n_dof
        return (jnp.zeros(n), jnp.zeros(n), jnp.zeros(nv), jnp.zeros(nv), jnp.zeros(self.n_law_states))

    def contact_positions(self, t):
        return self.speed * t - self.vehicle.offsets

    def jump_times(self):
        """Times at which a contact enters or leaves the beam (``φ'`` jumps there)."""
        d = self.vehicle.offsets
        return jnp.sort(jnp.concatenate([d, self.guideway.total_length() + d]) / self.speed)

    def crossing_time(self):
        """Time until the last contact leaves the guideway."""
        return (self.guideway.total_length() + jnp.max(self.vehicle.offsets)) / self.speed

    # -- physics -----------------------------------------------------------
    def on_guideway(self, t):
        """Which contacts are on the beam at ``t`` (use an instant strictly
        between two jump times, see :meth:`jump_times`)."""
        x = self.contact_positions(t)
        return (x > 0.0) & (x < self.guideway.total_length())

    def contact_kinematics(self, t, state, on=None):
        """Guideway and profile at each contact.

        Arguments:
            t: time (s).
            state: ``(q, q̇, Y, Ẏ, w)``.
            on: optional on-beam mask per contact (see :meth:`on_guideway`).

        Returns:
            ``(phi, y, yd, s, sd)``: mode shapes ``(n_c, n_modes)``, deflection,
            its time derivative (total, or partial with ``gap_rate == "partial"``),
            irregularity and its time derivative, each ``(n_c,)``.
        """
        return self.kinematics_at(self.contact_positions(t), state, on)

    def kinematics_at(self, x, state, on=None, profile=None):
        """:meth:`contact_kinematics` with the contacts at given positions ``x`` (m), ``(n_c,)``
        (the speed still enters the rates: ``ẏ_i`` and ``ṡ_i = V h'``); ``profile``, if given,
        is ``(h, h')`` at the contacts, used instead of evaluating the irregularity."""
        q, qd = state[0], state[1]
        phi, dphi = self.guideway.mode_shapes(x, on)
        y = phi @ q
        yd = phi @ qd
        if self.vehicle.convective_gap_rate:
            yd = yd + self.speed * (dphi @ q)
        h, dh = self.irregularity(x) if profile is None else profile
        return phi, y, yd, h, self.speed * dh

    def law_inputs(self, state, y, yd, s, sd):
        """What the levitation law sees at each contact: ``(e, ė, ż, w)`` with
        ``e_i = z_i − y_i − s_i``, its rate, the contact DOF's velocity and the law's state."""
        Y, Yd, w = state[2], state[3], state[4]
        idx = np.asarray(self.vehicle.contact_dof)
        z, zd = Y[idx], Yd[idx]
        return z - y - s, zd - yd - sd, zd, w

    def primary_force(self, state, y, yd, s, sd):
        """The levitation law at each contact, ``F_i(e_i, ė_i, ż_i; w)`` (0 for moving forces)."""
        veh = self.vehicle
        if not veh.has_dofs:
            return jnp.zeros_like(y)
        e, ed, zd, w = self.law_inputs(state, y, yd, s, sd)
        # a law without internal states may define force(gap, gap_rate, velocity) only
        return veh.levitation.force(e, ed, zd, w) if self.n_law_states else veh.levitation.force(e, ed, zd)

    def law_rate(self, state, y, yd, s, sd):
        """Time derivative of the levitation law's internal state ``w`` (empty without states)."""
        if not self.n_law_states:
            return state[4]
        e, ed, zd, w = self.law_inputs(state, y, yd, s, sd)
        return self.vehicle.levitation.state_rate(w, e, ed, zd)

    def law_outputs(self, state, y, yd, s, sd) -> dict:
        """The law's extra per-contact histories (an electromagnet's current and gap; none for the linear law)."""
        if not self.vehicle.has_dofs:
            return {}
        e, ed, zd, w = self.law_inputs(state, y, yd, s, sd)
        return self.vehicle.levitation.outputs(w if self.n_law_states else None, e, ed, zd)

    def accelerations(self, t, state, on=None):
        """Modal and vehicle accelerations, and the contact quantities behind them.

        Arguments:
            t, state, on: as :meth:`contact_kinematics`.

        Returns:
            ``(qdd, Ydd, aux)`` with ``aux`` a dict of ``y``, ``yd``, ``s``, ``sd``, ``F``
            and ``w_rate`` (the law's state rate).
        """
        return self.accelerations_at(self.contact_positions(t), state, on)

    def accelerations_at(self, x, state, on=None, profile=None):
        """:meth:`accelerations` with the contacts at given positions ``x`` (m): the
        vehicle frozen there (the stability analysis, :mod:`maglev_jax.solvers.stability`),
        or a fixed-step engine's node (``profile`` as :meth:`kinematics_at`)."""
        q, qd, Y, Yd = state[:4]
        veh = self.vehicle
        phi, y, yd, s, sd = self.kinematics_at(x, state, on, profile)
        F = self.primary_force(state, y, yd, s, sd)
        g = self.guideway
        omega = g.frequencies()
        qdd = (phi.T @ (veh.weights + F)) / g.modal_masses() - 2.0 * g.damping_ratios() * omega * qd - omega**2 * q
        if veh.has_dofs:
            idx = np.asarray(veh.contact_dof)
            if veh.is_linear:  # −B F = B u − B diag(k_p, c_p) Bᵀ (Y, Ẏ), u of eq. (35)
                u = veh.levitation.track_input(y, yd, s, sd)
            else:  # M Ÿ + C Ẏ + K Y = −B F
                u = -F
            rhs = jnp.zeros(veh.n_dof).at[idx].add(u) - self.damping_matrix @ Yd - self.stiffness_matrix @ Y
            Ydd = self.mass_inverse @ rhs
        else:
            Ydd = jnp.zeros(0)
        wd = self.law_rate(state, y, yd, s, sd)
        return qdd, Ydd, {"y": y, "yd": yd, "s": s, "sd": sd, "F": F, "w_rate": wd}

    def vector_field(self, t, state, on=None):
        """``d/dt (q, q̇, Y, Ẏ, w)`` for diffrax (``args`` is the on-beam mask)."""
        return self.vector_field_at(self.contact_positions(t), state, on)

    def vector_field_at(self, x, state, on=None, profile=None):
        """:meth:`vector_field` with the contacts at positions ``x`` (m) (``profile`` as
        :meth:`kinematics_at`)."""
        qdd, Ydd, aux = self.accelerations_at(x, state, on, profile)
        return (state[1], qdd, state[3], Ydd, aux["w_rate"])


@concrete_program
def crossing_length(guideway, vehicle):
    """Front-contact travel until the last contact leaves the guideway (m): the
    crossing time of :class:`CoupledSystem` at unit speed, ``L_total + max d_i``
    (one compiled program on concrete values).

    Arguments:
        guideway, vehicle: the system.

    Returns:
        The length (m), a scalar array.
    """
    return CoupledSystem(guideway, vehicle, 1.0).crossing_time()


def accel_rows(guideway, veh: VehicleSystem, V, phi, dphi):
    r"""The same equations (eq. 28 and eq. 35 with the primary force above) as a
    linear system in the state, for contact mode shapes ``phi``, ``dphi`` ``(n_c, n)``
    (zero off the beam) — the form the fast engine (:mod:`maglev_jax.solvers.fast`) steps.

    The state is ``z = (q, q̇, Y, Ẏ)``; the rows of ``q`` and ``Y`` are the identity
    on ``q̇`` and ``Ẏ``, the others are ``(q̈, Ÿ) = A_acc z + b_acc + G_acc r`` with
    ``r = (h(x_i), h'(x_i))_i``. :meth:`CoupledSystem.accelerations` evaluates them
    directly; tests/model/test_coupled.py checks that both agree. Only for a linear
    levitation law (its coefficients ``k_p``, ``c_p``).

    Raises:
        NonlinearVehicleError: for a vehicle with a nonlinear levitation law.

    Returns:
        ``(A_acc, b_acc, G_acc)``: ``(n + n_v, N)``, ``(n + n_v,)``, ``(n + n_v, 2 n_c)``.
    """
    n = guideway.n_modes
    nv = veh.n_dof
    nc = veh.n_contacts
    omega = guideway.frequencies()
    inv_m = 1.0 / guideway.modal_masses()
    zeta = guideway.damping_ratios()
    zq = jnp.zeros((n, 2 * nv))
    Aq = jnp.concatenate([-jnp.diag(omega**2), -jnp.diag(2.0 * zeta * omega), zq], 1)  # (n, N)
    bq = inv_m * (phi.T @ veh.weights)
    Gq = jnp.zeros((n, 2 * nc))
    if not veh.has_dofs:
        return Aq, bq, Gq
    kp, cp = require_linear(veh, "the linear coupled rows (fast engine)", "the adaptive solver (maglev_jax.simulate)"
                            ).levitation.linear_coefficients()
    E = veh.input_matrix()  # (nv, nc)
    z_nc = jnp.zeros((nc, nv))
    Jy = jnp.concatenate([phi, jnp.zeros((nc, n)), z_nc, z_nc], 1)  # y_i
    conv = V * dphi if veh.convective_gap_rate else jnp.zeros_like(dphi)
    Jyd = jnp.concatenate([conv, phi, z_nc, z_nc], 1)  # ẏ_i (total, or partial: no V φ' q)
    JY = jnp.concatenate([jnp.zeros((nc, 2 * n)), E.T, z_nc], 1)
    JYd = jnp.concatenate([jnp.zeros((nc, 2 * n)), z_nc, E.T], 1)
    Fz = kp[:, None] * (JY - Jy) + cp[:, None] * (JYd - Jyd)  # F_i = Fz z + Fr r
    Fr = jnp.concatenate([-jnp.diag(kp), -V * jnp.diag(cp)], 1)
    Minv = jnp.linalg.inv(veh.M)
    Aq = Aq + inv_m[:, None] * (phi.T @ Fz)
    Gq = inv_m[:, None] * (phi.T @ Fr)
    AY = -Minv @ (E @ Fz) - jnp.concatenate([jnp.zeros((nv, 2 * n)), Minv @ veh.K, Minv @ veh.C], 1)  # −B F
    GY = -Minv @ (E @ Fr)
    return (jnp.concatenate([Aq, AY]), jnp.concatenate([bq, jnp.zeros(nv)]), jnp.concatenate([Gq, GY]))
