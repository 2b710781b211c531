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
    """The paper's 6-DOF maglev car, or a train of ``n_cars`` of them; more generally a
    car body with heave and pitch (or heave only) on any number of levitation frames.

    DOFs per car: ``[z_f,1, …, z_f,n, z_v, θ_v]`` (eq. 21; no ``θ_v`` with ``pitch=False``).
    Frame ``i`` stands ``d_i`` behind the front frame (``frame_offsets``, default
    ``(i − 1) L_v/n``: ``0, L_v/4, L_v/2, 3L_v/4`` for the paper's four) and ``l_i = c − d_i``
    ahead of the body's centre of gravity (``c = cg_offset`` behind the front frame, default the centroid of the
    offsets: ``3L_v/8``, so ``l = +3/8, +1/8, −1/8, −3/8 L_v`` for the paper's car); the
    contact of frame ``i`` of car ``j`` is ``j · car_spacing + d_i`` behind the front contact.

    Static load per frame ``W_i`` (what the guideway carries at rest, MODEL.md sections 4
    and 8): for the paper's geometry eq. (28)'s ``(m_v + m_f,total) g / 4``; otherwise the
    frame's own weight plus its share of the body's, by statics of the body on its
    secondary springs with the frames held (:meth:`static_loads`).

    Fields:
        length: car length ``L_v`` (m).
        car_mass: car-body mass ``m_v`` (kg).
        pitch_inertia: car-body pitch inertia ``I_v`` (kg m², unused with ``pitch=False``).
        frame_mass_total: mass of the frames together (kg), split equally unless
            ``frame_masses`` is given (then it is their sum).
        suspension: :class:`Suspension`, per frame.
        car_spacing: distance between the front frames of consecutive cars (m).
        frame_masses: mass of each frame of a car (kg), ``(n_frames_per_car,)``, or ``None``.
        frame_offsets: each frame's distance behind the front frame (m), or ``None``.
        cg_offset: the body's centre of gravity behind the front frame (m), or ``None``.
        n_cars: static number of cars.
        pitch: static, whether the body pitches (``False``: heave only).
        gap_rate: static, ``"total"`` (default: the total derivative of MODEL.md
            section 4) or ``"partial"`` (the paper's literal ``∂y/∂t``), see :data:`GAP_RATES`.
        levitation: optional levitation law of the frames (an
            :class:`~maglev_jax.model.levitation.AbstractLevitation`, one value per
            frame, e.g. :class:`~maglev_jax.model.ems.EMSLevitation`); ``None``
            (default) is the paper's linear primary ``(k_p, c_p)`` of ``suspension``.
    """

    length: jax.Array
    car_mass: jax.Array
    pitch_inertia: jax.Array
    frame_mass_total: jax.Array
    suspension: Suspension
    car_spacing: jax.Array
    frame_masses: jax.Array | None
    frame_offsets: jax.Array | None
    cg_offset: jax.Array | None
    n_cars: int = eqx.field(static=True)
    frames_per_car: int = eqx.field(static=True)
    pitch: bool = eqx.field(static=True)
    gap_rate: str = eqx.field(static=True)
    levitation: AbstractLevitation | None

    def __init__(self, length, car_mass, pitch_inertia, frame_mass_total=None, suspension=None, n_cars=1,
                 car_spacing=None, gap_rate="total", levitation=None, *, frame_masses=None, frame_offsets=None,
                 cg_offset=None, pitch=True):
        self.n_cars = check_int("vehicle.n_cars", n_cars, 1, 64)
        self.gap_rate = _check_gap_rate(gap_rate)
        self.pitch = _check_bool("vehicle.pitch", pitch)
        self.frames_per_car = _frame_count(frame_masses, frame_offsets, self.pitch)
        for name, value in (("length", length), ("car_mass", car_mass), ("pitch_inertia", pitch_inertia),
                            ("car_spacing", car_spacing)):
            if value is not None or name != "car_spacing":
                check_positive(f"vehicle.{name}", value)
        self.length = jnp.asarray(length, float)
        self.car_mass = jnp.asarray(car_mass, float)
        self.pitch_inertia = jnp.asarray(pitch_inertia, float)
        self.frame_masses = _frame_array("vehicle.frame_masses", frame_masses, self.frames_per_car)
        self.frame_offsets = _frame_array("vehicle.frame_offsets", frame_offsets, self.frames_per_car,
                                          allow_zero=True)
        if frame_mass_total is None:
            if self.frame_masses is None:
                raise ValueError("vehicle.frame_mass_total or vehicle.frame_masses must be given (kg)")
            frame_mass_total = jnp.sum(self.frame_masses)
        check_positive("vehicle.frame_mass_total", frame_mass_total)
        self.frame_mass_total = (jnp.sum(self.frame_masses) if self.frame_masses is not None
                                 else jnp.asarray(frame_mass_total, float))
        self.cg_offset = None if cg_offset is None else jnp.asarray(cg_offset, float)
        if cg_offset is not None:
            check_positive("vehicle.cg_offset", cg_offset, allow_zero=True)
        self.suspension = suspension
        self.car_spacing = self.length if car_spacing is None else jnp.asarray(car_spacing, float)
        check_positive("vehicle.car_spacing", self.car_spacing)
        _check_geometry(self)
        if not isinstance(suspension, Suspension):
            raise TypeError("suspension must be a maglev_jax.Suspension")
        suspension.per_frame(self.n_frames)
        self.levitation = _check_law(levitation)

    @property
    def n_frames(self) -> int:
        return self.frames_per_car * self.n_cars

    @property
    def dofs_per_car(self) -> int:
        return self.frames_per_car + (2 if self.pitch else 1)

    @property
    def paper_geometry(self) -> bool:
        """Whether the car has the paper's four equal frames at the paper's positions."""
        return self.frame_masses is None and self.frame_offsets is None and self.cg_offset is None \
            and self.frames_per_car == 4

    def offsets_in_car(self) -> jax.Array:
        """``d_i`` (m): each frame's distance behind the car's front frame."""
        if self.frame_offsets is not None:
            return self.frame_offsets
        return jnp.arange(self.frames_per_car) * self.length / self.frames_per_car

    def masses_in_car(self) -> jax.Array:
        """``m_f,i`` (kg) of the frames of one car."""
        if self.frame_masses is not None:
            return self.frame_masses
        return jnp.full((self.frames_per_car,), 1.0) * self.frame_mass_total / self.frames_per_car

    def lever_arms(self) -> jax.Array:
        """``l_i = c − d_i`` (m) of the frames of one car, ahead of the centre of gravity."""
        if self.frames_per_car == 4 and self.frame_offsets is None and self.cg_offset is None:
            return jnp.asarray(FRAME_LEVER_ARMS) * self.length
        d = self.offsets_in_car()
        c = jnp.mean(d) if self.cg_offset is None else self.cg_offset
        return c - d

    def _coupling_rows(self):
        """``u_i`` of every frame: frame DOF minus the body point ``z_v + l_i θ_v``, ``(n_frames, n_dof)``."""
        nf, nd = self.frames_per_car, self.dofs_per_car
        n = nd * self.n_cars
        U = np.zeros((self.n_frames, n))
        Ul = np.zeros((self.n_frames, n))
        for j in range(self.n_cars):
            for i in range(nf):
                f = nf * j + i
                U[f, nd * j + i] = 1.0
                U[f, nd * j + nf] = -1.0
                if self.pitch:
                    Ul[f, nd * j + nf + 1] = -1.0
        return jnp.asarray(U) + jnp.asarray(Ul) * jnp.tile(self.lever_arms(), self.n_cars)[:, None]

    def frame_dofs(self) -> tuple[int, ...]:
        nf, nd = self.frames_per_car, self.dofs_per_car
        return tuple(nd * j + i for j in range(self.n_cars) for i in range(nf))

    def matrices(self, primary: bool = True):
        """Mass, damping and stiffness matrices (eqs. 32–34, generalised to one
        set of parameters per frame, any frame layout and to a train, block-diagonal per car).

        A secondary element of frame ``i`` joins the frame to the body point
        ``z_v + l_i θ_v``: with ``u_i = e_{f,i} − e_{z_v} − l_i e_{θ_v}`` it adds
        ``k_s,i u_i u_iᵀ`` to ``K`` and ``c_s,i u_i u_iᵀ`` to ``C``; the primary
        adds ``k_p,i``, ``c_p,i`` on the frame diagonal.

        Arguments:
            primary: include the suspension's linear primary (the paper's
                matrices); ``False`` gives the vehicle's own matrices that
                :meth:`assemble` uses beside the levitation law.

        Returns:
            ``(M, C, K)``, each ``(n_dof, n_dof)``.
        """
        kp, cp, ks, cs = self.suspension.per_frame(self.n_frames)
        u = self._coupling_rows()
        K = (u.T * ks) @ u
        C = (u.T * cs) @ u
        if primary:
            fi = np.asarray(self.frame_dofs())
            K = K.at[fi, fi].add(kp)
            C = C.at[fi, fi].add(cp)
        body = [self.car_mass, self.pitch_inertia] if self.pitch else [self.car_mass]
        diag = jnp.tile(jnp.concatenate([self.masses_in_car(), jnp.stack(body)]), self.n_cars)
        return jnp.diag(diag), C, K

    def static_loads(self) -> jax.Array:
        """``W_i`` (N) per frame: eq. (28)'s ``(m_v + m_f,total) g/4`` for the paper's geometry;
        otherwise ``m_f,i g`` plus the body's share, ``k_s,i (z_v + l_i θ_v)`` with the body's
        static displacement ``(z_v, θ_v)`` on its secondary springs under ``m_v g``, frames held."""
        if self.paper_geometry:
            W = (self.car_mass + self.frame_mass_total) * G / 4.0
            return jnp.full((self.n_frames,), 1.0) * W
        _, _, ks, _ = self.suspension.per_frame(self.n_frames)
        nf = self.frames_per_car
        l = self.lever_arms()
        a = jnp.stack([jnp.ones(nf), l], 1) if self.pitch else jnp.ones((nf, 1))  # body point of frame i
        loads = []
        for j in range(self.n_cars):
            k = ks[nf * j: nf * (j + 1)]
            Kb = (a.T * k) @ a
            rhs = jnp.zeros(a.shape[1]).at[0].set(self.car_mass * G)
            share = k * (a @ jnp.linalg.solve(Kb, rhs))
            loads.append(self.masses_in_car() * G + share)
        return jnp.concatenate(loads)

    def assemble(self) -> VehicleSystem:
        M, C, K = self.matrices(primary=False)
        W = self.static_loads()
        if self.levitation is None:
            kp, cp, _, _ = self.suspension.per_frame(self.n_frames)
            law = LinearPrimary(kp, cp)
        else:
            law = self.levitation.bind(W)
        nf, nd = self.frames_per_car, self.dofs_per_car
        j = jnp.repeat(jnp.arange(self.n_cars), nf)
        offsets = j * self.car_spacing + jnp.tile(self.offsets_in_car(), self.n_cars)
        return VehicleSystem(
            M=M, C=C, K=K, offsets=offsets, weights=W,
            levitation=law,
            body_length=jnp.full((self.n_cars,), 1.0) * self.length,
            lever_arms=jnp.broadcast_to(self.lever_arms(), (self.n_cars, nf)),
            contact_dof=self.frame_dofs(),
            body_dof=tuple(nd * jj + nf for jj in range(self.n_cars)),
            pitch_dof=tuple((nd * jj + nf + 1) if self.pitch else -1 for jj in range(self.n_cars)),
            gap_rate=self.gap_rate,
        )


def _check_bool(name, value):
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be true or false, got {value!r}")
    return bool(value)


def _frame_count(frame_masses, frame_offsets, pitch) -> int:
    sizes = {name: int(np.size(v)) for name, v in (("frame_masses", frame_masses), ("frame_offsets", frame_offsets))
             if v is not None}
    if len(set(sizes.values())) > 1:
        raise ValueError(f"vehicle.frame_masses and vehicle.frame_offsets must have one entry per frame each, got "
                         f"{sizes['frame_masses']} and {sizes['frame_offsets']}")
    n = next(iter(sizes.values()), 4)
    low = 2 if pitch else 1
    if not low <= n <= 64:
        raise ValueError(f"a car needs {low} to 64 levitation frames{' (with pitch)' if pitch else ''}, got {n} "
                         f"(vehicle.frame_masses / vehicle.frame_offsets)")
    return n


def _frame_array(name, value, n, allow_zero=False):
    if value is None:
        return None
    if is_concrete(value):
        arr = _as_array(name, value)
        if arr.ndim != 1 or arr.shape[0] != n:
            raise ValueError(f"{name} must be a list of {n} values, got shape {arr.shape}")
        check_positive(name, arr, allow_zero=allow_zero)
    return jnp.asarray(value, float)


def _check_geometry(car):
    """Concrete checks of the frame layout: offsets increasing from 0, the centre of
    gravity within the frames, cars of a train not overlapping."""
    if not is_concrete((car.frame_offsets, car.cg_offset, car.car_spacing, car.length)):
        return
    d = np.asarray(car.offsets_in_car())
    if car.frame_offsets is not None and (d[0] != 0.0 or np.any(np.diff(d) <= 0)):
        raise ValueError(f"vehicle.frame_offsets must start at 0 (the front frame) and increase, got {d}")
    if car.cg_offset is not None and not 0.0 <= float(car.cg_offset) <= float(d[-1]):
        raise ValueError(f"vehicle.cg_offset must lie within the frames, in [0, {float(d[-1]):.6g}] m, got "
                         f"{float(car.cg_offset):.6g}")
    if car.n_cars > 1 and float(car.car_spacing) < float(d[-1]):
        raise ValueError(f"vehicle.car_spacing must be at least the last frame's offset ({float(d[-1]):.4g} m) "
                         f"so that frames of consecutive cars do not overlap, got {float(car.car_spacing):.4g}")


def assemble(vehicle) -> VehicleSystem:
    """The assembled :class:`VehicleSystem` of a vehicle model (returned as is if it
    is one already); a concrete one by one compiled program, not some fifty array
    operations each compiled on first use (a traced one in the trace)."""
    if isinstance(vehicle, VehicleSystem):
        return vehicle
    return _assemble(vehicle) if is_concrete(vehicle) else vehicle.assemble()


@eqx.filter_jit
def _assemble(vehicle) -> VehicleSystem:
    return vehicle.assemble()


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
