r"""Vehicle block (MODEL.md section 3).

Every vehicle is a mechanical system

    M Ÿ + C Ẏ + K Y = −B F,    F_i = levitation law of (e_i, ė_i, ż_i),

attached to the guideway at contacts ``i`` (``B`` maps contact ``i`` to the DOF
it acts on; ``e_i = z_i − y_i − s_i`` is the air-gap variation). ``M``, ``C``,
``K`` are the vehicle's own inertia and secondary suspension; the levitation
(primary) force law lives in one place, :mod:`maglev_jax.model.levitation`. With
the paper's linear law ``F_i = k_p,i e_i + c_p,i ė_i`` this is exactly the paper's
``M Ÿ + C_p Ẏ + K_p Y = u``, ``u_i = k_p,i (y_i + s_i) + c_p,i (ẏ_i + ṡ_i)``
(eqs. 32–35; :meth:`VehicleSystem.rigid_track_matrices` gives ``C_p``, ``K_p``).
Vertical displacements are positive downward and measured from static
equilibrium, so no gravity term appears; the static weight ``W_i`` per contact
is applied to the guideway by the coupling. A vehicle is linear when its
levitation law is (:attr:`VehicleSystem.is_linear`).

Models:

* :class:`MovingForces` — constant forces, no DOF (the classic validation case);
* :class:`SprungMass` — one mass on a spring and damper (Biggs / Yang–Yau);
* :class:`MaglevCar` — the paper's 6-DOF car (4 levitation frames + body heave
  and pitch), or a train of ``n_cars`` such cars (6N DOF), each frame with its
  own suspension parameters if wanted.

:func:`state_space` gives the linear state-space form of eqs. (22)–(27).
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import _as_array, check_int, check_positive, is_concrete
from .levitation import AbstractLevitation, LinearPrimary, require_linear, zero_law

__all__ = [
    "AbstractVehicle",
    "G",
    "VehicleSystem",
    "MovingForces",
    "SprungMass",
    "Suspension",
    "MaglevCar",
    "FRAME_LEVER_ARMS",
    "GAP_RATES",
    "state_space",
    "assemble",
]

G = 9.81
"""Gravitational acceleration (m/s²), MODEL.md section 1."""

GAP_RATES = ("total", "partial")
"""How the primary damper sees the guideway's velocity at a contact (MODEL.md section 4):
``"total"`` (default) the total time derivative ``ẏ_i = Σ φ_k(x_i) q̇_k + V Σ φ_k'(x_i) q_k``,
``"partial"`` the paper's literal ``∂y/∂t = Σ φ_k(x_i) q̇_k`` (no convective term)."""


def _check_gap_rate(value):
    if value not in GAP_RATES:
        raise ValueError(f"gap_rate must be one of {', '.join(GAP_RATES)}, got {value!r}")
    return value

def _check_law(law):
    if law is not None and not isinstance(law, AbstractLevitation):
        raise TypeError(f"vehicle.levitation must be a maglev_jax.model.levitation.AbstractLevitation or None, "
                        f"got {type(law).__name__}")
    return law


FRAME_LEVER_ARMS = (3.0 / 8.0, 1.0 / 8.0, -1.0 / 8.0, -3.0 / 8.0)
"""Frame positions ``l_i / L_v`` ahead of the car's centre of gravity (frame 1 first)."""


class AbstractVehicle(eqx.Module):
    """Interface of a vehicle model: its parameters as fields (so ``jax.grad``
    reaches them) and :meth:`assemble`, which gives the matrices, contacts and
    levitation law the coupling uses."""

    @abc.abstractmethod
    def assemble(self) -> "VehicleSystem":
        """The :class:`VehicleSystem` of this vehicle (MODEL.md section 3)."""


class VehicleSystem(eqx.Module):
    """A vehicle assembled for the coupling.

    Fields:
        M, C, K: mass, damping and stiffness matrices of the vehicle itself,
            ``(n_dof, n_dof)``: inertia and secondary suspension, *without* the
            levitation law (which acts between a contact DOF and the guideway;
            :meth:`rigid_track_matrices` adds a linear law's coefficients).
        offsets: distance of each contact behind the front contact (m), ``(n_c,)``.
        weights: static load of each contact on the guideway (N), ``(n_c,)``.
        levitation: the levitation (primary) force law of the contacts, an
            :class:`~maglev_jax.model.levitation.AbstractLevitation` (one value per contact).
        contact_dof: static index of the DOF each contact acts on (empty for
            moving forces).
        body_dof, pitch_dof: static indices of the body heave / pitch DOFs
            (``-1`` where a body has no pitch).
        body_length: car-body length for the end accelerations (m), ``(n_bodies,)``.
        lever_arms: suspension positions ``l_n`` ahead of each body's centre
            (m), ``(n_bodies, n_frames_per_body)`` for the ride index.
        gap_rate: static, ``"total"`` or ``"partial"`` (:data:`GAP_RATES`): whether
            the primary damper's gap rate carries the convective term ``V φ'(x_i) q``.
    """

    M: jax.Array
    C: jax.Array
    K: jax.Array
    offsets: jax.Array
    weights: jax.Array
    levitation: AbstractLevitation
    body_length: jax.Array
    lever_arms: jax.Array
    contact_dof: tuple[int, ...] = eqx.field(static=True)
    body_dof: tuple[int, ...] = eqx.field(static=True)
    pitch_dof: tuple[int, ...] = eqx.field(static=True)
    gap_rate: str = eqx.field(static=True, default="total")

    @property
    def convective_gap_rate(self) -> bool:
        """Whether ``ẏ_i`` includes ``V Σ φ_k'(x_i) q_k`` (``gap_rate == "total"``)."""
        return self.gap_rate == "total"

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def is_linear(self) -> bool:
        """Whether the levitation law is linear (the vehicle is then linear in its state)."""
        return bool(self.levitation.is_linear)

    @property
    def kp(self) -> jax.Array:
        """A linear law's stiffness per contact (N/m)."""
        return self.levitation.linear_coefficients()[0]

    @property
    def cp(self) -> jax.Array:
        """A linear law's damping per contact (N s/m)."""
        return self.levitation.linear_coefficients()[1]

    def linearized(self) -> "VehicleSystem":
        """This vehicle with its levitation law replaced by its small-signal linear
        law at static equilibrium (itself for a linear law), see
        :meth:`~maglev_jax.model.levitation.AbstractLevitation.linearized`."""
        if self.is_linear:
            return self
        return eqx.tree_at(lambda v: v.levitation, self, self.levitation.linearized(self.n_contacts))

    def rigid_track_matrices(self):
        """``(M, C, K)`` of the vehicle on a rigid, smooth guideway: the vehicle's
        own matrices with a linear law's ``c_p``, ``k_p`` on the contact DOFs'
        diagonal (the paper's eqs. 32–34).

        Raises:
            NonlinearVehicleError: for a nonlinear levitation law.
        """
        k, c = self.levitation.linear_coefficients()
        if not self.has_dofs:
            return self.M, self.C, self.K
        idx = np.asarray(self.contact_dof)
        return self.M, self.C.at[idx, idx].add(c), self.K.at[idx, idx].add(k)

    @property
    def n_contacts(self) -> int:
        return self.offsets.shape[0]

    @property
    def has_dofs(self) -> bool:
        return len(self.contact_dof) > 0

    def input_matrix(self) -> jax.Array:
        """``B`` (n_dof × n_c): contact ``i`` drives DOF ``contact_dof[i]``."""
        B = np.zeros((self.n_dof, len(self.contact_dof)))
        for i, d in enumerate(self.contact_dof):
            B[d, i] = 1.0
        return jnp.asarray(B)


class MovingForces(AbstractVehicle):
    """Constant vertical forces moving at the vehicle speed.

    Fields:
        loads: force of each contact (N, positive downward), ``(n,)``.
        offsets: distance of each force behind the first (m, >= 0), ``(n,)``.
    """

    loads: jax.Array
    offsets: jax.Array

    def __init__(self, loads, offsets=None):
        if is_concrete((loads, offsets)):
            _as_array("vehicle.loads", loads)
            if offsets is not None:
                _as_array("vehicle.offsets", offsets)
        loads = jnp.atleast_1d(jnp.asarray(loads, float))
        offsets = jnp.zeros_like(loads) if offsets is None else jnp.atleast_1d(jnp.asarray(offsets, float))
        if is_concrete((loads, offsets)):
            if loads.size == 0:
                raise ValueError("vehicle.loads must list at least one force (N)")
            if loads.ndim != 1:
                raise ValueError(f"vehicle.loads must be a 1-D list of forces (N), got shape {loads.shape}")
            if offsets.shape != loads.shape:
                raise ValueError(
                    f"vehicle.offsets must have one entry per load ({loads.shape[0]}), got {offsets.shape[0]}"
                )
            check_positive("vehicle.loads", np.asarray(loads))
            check_positive("vehicle.offsets", np.asarray(offsets), allow_zero=True)
        self.loads = loads
        self.offsets = offsets

    def assemble(self) -> VehicleSystem:
        z = jnp.zeros((0, 0))
        n = self.loads.shape[0]
        return VehicleSystem(
            M=z, C=z, K=z, offsets=self.offsets, weights=self.loads,
            levitation=zero_law(n), body_length=jnp.zeros(0), lever_arms=jnp.zeros((0, 1)),
            contact_dof=(), body_dof=(), pitch_dof=(),
        )


class SprungMass(AbstractVehicle):
    """One mass on a spring and damper, moving over the guideway.

    ``m z̈ = −F``, ``F = k (z − y − s) + c (ż − ẏ − ṡ)``; the guideway carries
    ``m g + F``.

    Fields:
        mass (kg), stiffness (N/m), damping (N s/m, >= 0).
        gap_rate: static, ``"total"`` (default) or ``"partial"`` (:data:`GAP_RATES`).
        levitation: optional force law replacing the spring–damper ``(k, c)``
            (an :class:`~maglev_jax.model.levitation.AbstractLevitation` for one contact).
    """

    mass: jax.Array
    stiffness: jax.Array
    damping: jax.Array
    gap_rate: str = eqx.field(static=True, default="total")
    levitation: AbstractLevitation | None = None

    def __check_init__(self):
        _check_gap_rate(self.gap_rate)
        check_positive("vehicle.mass", self.mass)
        check_positive("vehicle.stiffness", self.stiffness)
        check_positive("vehicle.damping", self.damping, allow_zero=True)
        _check_law(self.levitation)

    def assemble(self) -> VehicleSystem:
        m, k, c = (jnp.asarray(v, float) for v in (self.mass, self.stiffness, self.damping))
        law = LinearPrimary(k.reshape(1), c.reshape(1)) if self.levitation is None else self.levitation
        z = jnp.zeros((1, 1))
        return VehicleSystem(
            M=m.reshape(1, 1), C=z, K=z,
            offsets=jnp.zeros(1), weights=(m * G).reshape(1), levitation=law,
            body_length=jnp.zeros(1), lever_arms=jnp.zeros((1, 1)),
            contact_dof=(0,), body_dof=(0,), pitch_dof=(-1,), gap_rate=self.gap_rate,
        )


class Suspension(eqx.Module):
    """Suspension parameters per levitation frame (MODEL.md section 3).

    Each field is a scalar (every frame alike) or an array with one entry per
    frame (``4 × n_cars``, frame 1 of car 1 first).

    Fields:
        kp: primary (magnet) stiffness (N/m).
        cp: primary damping (N s/m).
        ks: secondary stiffness (N/m).
        cs: secondary damping (N s/m).
    """

    kp: jax.Array
    cp: jax.Array
    ks: jax.Array
    cs: jax.Array

    def __check_init__(self):
        check_positive("suspension.kp", self.kp)
        check_positive("suspension.cp", self.cp, allow_zero=True)
        check_positive("suspension.ks", self.ks)
        check_positive("suspension.cs", self.cs, allow_zero=True)

    def per_frame(self, n_frames: int):
        """The four parameters broadcast to ``(n_frames,)`` each."""
        out = []
        for name in ("kp", "cp", "ks", "cs"):
            v = jnp.asarray(getattr(self, name), float)
            if v.ndim > 0 and v.shape != (n_frames,) and is_concrete(v):
                raise ValueError(f"suspension.{name} must be a scalar or have {n_frames} entries, got {v.shape}")
            out.append(jnp.broadcast_to(v, (n_frames,)))
        return tuple(out)


class MaglevCar(AbstractVehicle):
    """The paper's 6-DOF maglev car, or a train of ``n_cars`` of them.

    DOFs per car: ``[z_f,1, z_f,2, z_f,3, z_f,4, z_v, θ_v]`` (eq. 21). Frames
    sit at ``l = +3/8, +1/8, −1/8, −3/8 L_v`` from the car's centre of gravity;
    the contact of frame ``i`` of car ``j`` is ``j · car_spacing + (i−1) L_v/4``
    behind the front contact.

    Fields:
        length: car length ``L_v`` (m).
        car_mass: car-body mass ``m_v`` (kg).
        pitch_inertia: car-body pitch inertia ``I_v`` (kg m²).
        frame_mass_total: mass of the four frames together (kg); ``m_f`` is a quarter.
        suspension: :class:`Suspension`, per frame.
        car_spacing: distance between the front frames of consecutive cars (m).
        n_cars: static number of cars.
        gap_rate: static, ``"total"`` (default: the total derivative of MODEL.md
            section 4) or ``"partial"`` (the paper's literal ``∂y/∂t``), see :data:`GAP_RATES`.
        levitation: optional levitation law of the frames (an
            :class:`~maglev_jax.model.levitation.AbstractLevitation`, one value per
            frame); ``None`` (default) is the paper's linear primary
            ``(k_p, c_p)`` of ``suspension``.
    """

    length: jax.Array
    car_mass: jax.Array
    pitch_inertia: jax.Array
    frame_mass_total: jax.Array
    suspension: Suspension
    car_spacing: jax.Array
    n_cars: int = eqx.field(static=True)
    gap_rate: str = eqx.field(static=True)
    levitation: AbstractLevitation | None

    def __init__(self, length, car_mass, pitch_inertia, frame_mass_total, suspension, n_cars=1, car_spacing=None,
                 gap_rate="total", levitation=None):
        self.n_cars = check_int("vehicle.n_cars", n_cars, 1, 64)
        self.gap_rate = _check_gap_rate(gap_rate)
        for name, value in (("length", length), ("car_mass", car_mass), ("pitch_inertia", pitch_inertia),
                            ("frame_mass_total", frame_mass_total), ("car_spacing", car_spacing)):
            if value is not None or name != "car_spacing":
                check_positive(f"vehicle.{name}", value)
        self.length = jnp.asarray(length, float)
        self.car_mass = jnp.asarray(car_mass, float)
        self.pitch_inertia = jnp.asarray(pitch_inertia, float)
        self.frame_mass_total = jnp.asarray(frame_mass_total, float)
        self.suspension = suspension
        self.car_spacing = self.length if car_spacing is None else jnp.asarray(car_spacing, float)
        check_positive("vehicle.length", self.length)
        check_positive("vehicle.car_mass", self.car_mass)
        check_positive("vehicle.pitch_inertia", self.pitch_inertia)
        check_positive("vehicle.frame_mass_total", self.frame_mass_total)
        check_positive("vehicle.car_spacing", self.car_spacing)
        if is_concrete((self.car_spacing, self.length)) and self.n_cars > 1:
            if float(self.car_spacing) < 0.75 * float(self.length):
                raise ValueError(
                    f"vehicle.car_spacing must be >= 3/4 of vehicle.length ({0.75 * float(self.length):.4g} m) "
                    f"so that frames of consecutive cars do not overlap, got {float(self.car_spacing):.4g}"
                )
        if not isinstance(suspension, Suspension):
            raise TypeError("suspension must be a maglev_jax.Suspension")
        suspension.per_frame(4 * self.n_cars)
        self.levitation = _check_law(levitation)

    @property
    def n_frames(self) -> int:
        return 4 * self.n_cars

    def lever_arms(self) -> jax.Array:
        """``l_i`` (m) of the four frames ahead of the centre of gravity."""
        return jnp.asarray(FRAME_LEVER_ARMS) * self.length

    def matrices(self, primary: bool = True):
        """Mass, damping and stiffness matrices (eqs. 32–34, generalised to one
        set of parameters per frame and to a train, block-diagonal per car).

        A secondary element of frame ``i`` joins the frame to the body point
        ``z_v + l_i θ_v``: with ``u_i = e_{f,i} − e_{z_v} − l_i e_{θ_v}`` it adds
        ``k_s,i u_i u_iᵀ`` to ``K`` and ``c_s,i u_i u_iᵀ`` to ``C``; the primary
        adds ``k_p,i``, ``c_p,i`` on the frame diagonal.

        Arguments:
            primary: include the suspension's linear primary (the paper's
                matrices); ``False`` gives the vehicle's own matrices that
                :meth:`assemble` uses beside the levitation law.

        Returns:
            ``(M, C, K)``, each ``(6 n_cars, 6 n_cars)``.
        """
        kp, cp, ks, cs = self.suspension.per_frame(self.n_frames)
        n = 6 * self.n_cars
        mf = self.frame_mass_total / 4.0
        l = self.lever_arms()
        U = np.zeros((self.n_frames, n))  # structure of u_i without the lever arm
        Ul = np.zeros((self.n_frames, n))  # the θ entries, to multiply by l_i
        frame_idx = []
        for j in range(self.n_cars):
            for i in range(4):
                f = 4 * j + i
                U[f, 6 * j + i] = 1.0
                U[f, 6 * j + 4] = -1.0
                Ul[f, 6 * j + 5] = -1.0
                frame_idx.append(6 * j + i)
        u = jnp.asarray(U) + jnp.asarray(Ul) * jnp.tile(l, self.n_cars)[:, None]
        K = (u.T * ks) @ u
        C = (u.T * cs) @ u
        if primary:
            fi = np.asarray(frame_idx)
            K = K.at[fi, fi].add(kp)
            C = C.at[fi, fi].add(cp)
        diag = jnp.tile(jnp.stack([mf, mf, mf, mf, self.car_mass, self.pitch_inertia]), self.n_cars)
        return jnp.diag(diag), C, K

    def assemble(self) -> VehicleSystem:
        M, C, K = self.matrices(primary=False)
        if self.levitation is None:
            kp, cp, _, _ = self.suspension.per_frame(self.n_frames)
            law = LinearPrimary(kp, cp)
        else:
            law = self.levitation
        j = jnp.repeat(jnp.arange(self.n_cars), 4)
        i = jnp.tile(jnp.arange(4), self.n_cars)
        offsets = j * self.car_spacing + i * self.length / 4.0
        W = (self.car_mass + self.frame_mass_total) * G / 4.0
        return VehicleSystem(
            M=M, C=C, K=K, offsets=offsets, weights=jnp.full((self.n_frames,), 1.0) * W,
            levitation=law,
            body_length=jnp.full((self.n_cars,), 1.0) * self.length,
            lever_arms=jnp.broadcast_to(self.lever_arms(), (self.n_cars, 4)),
            contact_dof=tuple(6 * jj + ii for jj in range(self.n_cars) for ii in range(4)),
            body_dof=tuple(6 * jj + 4 for jj in range(self.n_cars)),
            pitch_dof=tuple(6 * jj + 5 for jj in range(self.n_cars)),
            gap_rate=self.gap_rate,
        )


def assemble(vehicle) -> VehicleSystem:
    """The assembled :class:`VehicleSystem` of a vehicle model (returned as is if it
    is one already)."""
    return vehicle if isinstance(vehicle, VehicleSystem) else vehicle.assemble()


def state_space(vehicle):
    """Linear state-space form of the vehicle, eqs. (22)–(27).

    ``ẋ = A x + B u``, ``y = C x + D u`` with ``x = [Y, Ẏ]`` and input ``u`` the
    force vector of eq. (35) (one entry per DOF).

    Arguments:
        vehicle: a vehicle model or an assembled :class:`VehicleSystem`.

    Returns:
        ``(A, B, C, D)`` with ``A = [[0, I], [−M⁻¹K, −M⁻¹G]]``,
        ``B = [0; M⁻¹]``, ``C = I``, ``D = 0``.
    """
    sys = require_linear(assemble(vehicle), "the vehicle's state space", "the adaptive solver (maglev_jax.simulate)")
    n = sys.n_dof
    M, C, K = sys.rigid_track_matrices()
    Minv = jnp.linalg.inv(M)
    A = jnp.block([[jnp.zeros((n, n)), jnp.eye(n)], [-Minv @ K, -Minv @ C]])
    B = jnp.concatenate([jnp.zeros((n, n)), Minv], axis=0)
    C = jnp.eye(2 * n)
    D = jnp.zeros((2 * n, n))
    return A, B, C, D
