r"""Response of a simulation and its basic measures (MODEL.md section 6).

* guideway deflection at probes (default: each midspan) and its maximum over
  the window;
* static deflection: the quasi-static influence of the vehicle's static loads
  at the probe, maximised over vehicle position;
* DAF = max dynamic / max static deflection at the same probe (eq. 31);
* car-body acceleration at the centre of gravity and at the ends
  (``z̈_v ± (L_v/2) θ̈_v``), pitch acceleration, frame accelerations, air-gap
  variation ``z_f,i − y_i − s_i`` and contact forces ``W_i + F_i``.

Which vehicle DOFs these outputs read (:func:`output_channels`), the car-end
accelerations (:func:`car_end_accel`) and the air-gap variation (:func:`air_gap`)
are defined here once, for the adaptive solver's histories and for the fast
engine's output rows alike.

Maxima over a sampled history are refined by a parabola through the largest
sample and its neighbours, so they do not depend on the sampling to first order.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .metrics import dynamic_amplification

__all__ = ["Response", "Channels", "air_gap", "car_end_accel", "grid_max", "output_channels", "static_envelope",
           "response_from_states"]


class Channels(NamedTuple):
    """Static indices of the vehicle DOFs behind the ride outputs.

    Fields:
        body: heave DOF of each car body (the mass of a sprung mass), ``(n_bodies,)``;
            empty for moving forces.
        pitch: pitch DOF of each body, or ``None`` when the bodies have no pitch
            (a sprung mass, moving forces).
        frames: levitation-frame DOFs (the contact DOFs that are not a body's), ``(n_frames,)``.
    """

    body: np.ndarray
    pitch: np.ndarray | None
    frames: np.ndarray


def output_channels(veh) -> Channels:
    """The DOFs whose accelerations are the car-body heave, pitch and frame outputs.

    A car has a body with heave (and pitch, unless it is a heave-only body) and its
    frames; a sprung mass is a body without pitch or frames; moving forces have no body.

    Arguments:
        veh: an assembled :class:`~maglev_jax.model.vehicle.VehicleSystem`.

    Returns:
        :class:`Channels`.
    """
    body = np.asarray(veh.body_dof, dtype=int) if veh.has_dofs else np.zeros(0, int)
    pitch = np.asarray(veh.pitch_dof, dtype=int)
    has_pitch = body.size > 0 and pitch.size > 0 and bool(np.all(pitch >= 0))
    frames = np.asarray([d for d in veh.contact_dof if d not in set(veh.body_dof)], dtype=int)
    return Channels(body=body, pitch=pitch if has_pitch else None, frames=frames)


def car_end_accel(body_accel, pitch_accel, body_length):
    """Acceleration at the front and rear car ends, ``z̈_v ± (L_v/2) θ̈_v`` (MODEL.md section 6).

    Arguments:
        body_accel: heave acceleration at the centre of gravity (m/s²).
        pitch_accel: pitch acceleration (rad/s²), same shape.
        body_length: car-body length ``L_v`` (m), broadcastable to them.

    Returns:
        ``(..., 2)``: front end, rear end (m/s²).
    """
    half = 0.5 * body_length
    return jnp.stack([body_accel + half * pitch_accel, body_accel - half * pitch_accel], -1)


def air_gap(z, y, s):
    """Air-gap variation ``e_i = z_i − y_i − s_i`` (MODEL.md section 6): the contact
    DOF's displacement minus the guideway deflection and the irregularity there.

    Linear, so it applies equally to values and to the rows of a linear map that
    give them.

    Arguments:
        z: contact-DOF displacement (m).
        y: guideway deflection at the contact (m).
        s: irregularity at the contact (m).

    Returns:
        ``z − y − s`` (m).
    """
    return z - y - s


def grid_max(values, axis: int = 0):
    """Maximum of sampled values along ``axis``, refined by a parabola through
    the largest sample and its two neighbours (uniform sampling assumed).

    The vertex offset is limited to half a sample, so a kink or an end-point
    maximum returns the sample value. Differentiable almost everywhere.

    Arguments:
        values: samples; ``axis`` is the sampled dimension.

    Returns:
        The refined maximum, ``values`` reduced over ``axis``.
    """
    v = jnp.moveaxis(jnp.asarray(values), axis, 0)
    n = v.shape[0]
    j = jax.lax.stop_gradient(jnp.argmax(v, axis=0))
    jc = jnp.clip(j, 1, n - 2)
    take = lambda k: jnp.take_along_axis(v, k[None], axis=0)[0]  # noqa: E731
    ym, y0, yp = take(jc - 1), take(jc), take(jc + 1)
    curv = ym - 2.0 * y0 + yp
    interior = (j >= 1) & (j <= n - 2) & (curv < 0)
    safe = jnp.where(interior, curv, -1.0)
    delta = jnp.clip(0.5 * (ym - yp) / safe, -0.5, 0.5)
    refined = y0 - 0.25 * (ym - yp) * delta
    return jnp.where(interior, refined, take(j))


def static_envelope(guideway, vehicle, probes, n_positions: int = 2001):
    """Maximum quasi-static deflection at each probe over all vehicle positions.

    The static loads ``W_i`` (at offsets ``d_i``) are placed with the front
    contact at ``X`` for ``n_positions`` values of ``X`` from 0 to
    ``L_total + max d_i``; the exact static deflection (flexibility method) is
    maximised over ``X`` with :func:`grid_max`.

    Arguments:
        guideway: a guideway module.
        vehicle: an assembled vehicle (:class:`~maglev_jax.model.vehicle.VehicleSystem`).
        probes: probe positions (m), ``(n_p,)``.
        n_positions: number of vehicle positions sampled.

    Returns:
        ``(n_p,)`` maximum static deflection (m, positive downward).
    """
    if guideway.n_modes == 0:
        return jnp.zeros(jnp.shape(probes))
    span = guideway.total_length() + jnp.max(vehicle.offsets)
    X = jnp.linspace(0.0, 1.0, n_positions) * span
    ys = jax.vmap(lambda x0: guideway.static_deflection(probes, x0 - vehicle.offsets, vehicle.weights))(X)
    return grid_max(ys, axis=0)


class Response(eqx.Module):
    """Time histories of one run (``nt`` saved instants).

    Fields:
        t: time (s), ``(nt,)``.
        speed: vehicle speed (m/s).
        probes: probe positions (m), ``(n_p,)``.
        deflection: guideway deflection at the probes (m, down), ``(nt, n_p)``.
        static_deflection: maximum static deflection at the probes (m), ``(n_p,)``.
        q, qd, qdd: modal coordinates and their rates, ``(nt, n_modes)``.
        Y, Yd, Ydd: vehicle DOFs, velocities, accelerations, ``(nt, n_dof)``.
        contact_x: contact positions (m), ``(nt, n_c)``.
        contact_force: load on the track at each contact, ``W_i + F_i`` (N), ``(nt, n_c)``.
        air_gap: air-gap variation ``z_i − y_i − s_i`` (m), ``(nt, n_c)``
            (zero width for moving forces).
        car_body_accel: body heave acceleration at the centre of gravity (m/s²),
            ``(nt, n_bodies)``; for a sprung mass, the mass.
        pitch_accel: body pitch acceleration (rad/s²), ``(nt, n_bodies)``.
        car_end_accel: body acceleration at the front and rear ends (m/s²),
            ``(nt, n_bodies, 2)``.
        frame_accel: levitation-frame accelerations (m/s²), ``(nt, n_frames)``.
        lever_arms: suspension positions ``l_n`` ahead of each body's centre (m).
        w: the levitation law's internal states (an electromagnet's coil-current
            deviations ``i − i₀``, A), ``(nt, n_w)``; zero width for the linear law.
        levitation: the law's extra per-contact histories, name → ``(nt, n_c)``
            (an electromagnet: ``"current"`` in A and ``"gap"``, the absolute gap ``δ`` in m);
            empty for the linear law.
        n_steps: accepted solver steps.
        success: ``True`` when the solver reached the end of the window with a
            finite state (see :func:`~maglev_jax.solvers.adaptive.ensure_success`).
    """

    t: jax.Array
    speed: jax.Array
    probes: jax.Array
    deflection: jax.Array
    static_deflection: jax.Array
    q: jax.Array
    qd: jax.Array
    qdd: jax.Array
    Y: jax.Array
    Yd: jax.Array
    Ydd: jax.Array
    contact_x: jax.Array
    contact_force: jax.Array
    air_gap: jax.Array
    car_body_accel: jax.Array
    pitch_accel: jax.Array
    car_end_accel: jax.Array
    frame_accel: jax.Array
    lever_arms: jax.Array
    w: jax.Array
    levitation: dict
    n_steps: jax.Array
    success: jax.Array

    def max_deflection(self):
        """Maximum deflection at each probe over the window (m), ``(n_p,)``."""
        return grid_max(self.deflection, axis=0)

    def daf(self):
        """Dynamic amplification factor per probe, eq. (31): max dynamic over max static.

        Raises:
            ValueError: for a rigid guideway (no deflection to amplify).
        """
        if self.q.shape[-1] == 0:
            raise ValueError("DAF is undefined on a rigid guideway (guideway.rigid = true)")
        return dynamic_amplification(self.max_deflection(), self.static_deflection)


def _body_outputs(veh, Ydd):
    """Car-body heave and pitch accelerations, end accelerations ``z̈ ± (L_v/2) θ̈``
    and frame accelerations from the vehicle accelerations ``Ydd`` ``(nt, n_dof)``
    (the channels of :func:`output_channels`)."""
    ch = output_channels(veh)
    zdd = Ydd[:, ch.body]
    thdd = Ydd[:, ch.pitch] if ch.pitch is not None else jnp.zeros_like(zdd)
    return zdd, thdd, car_end_accel(zdd, thdd, veh.body_length), Ydd[:, ch.frames]


def response_from_states(sys, ts, states, on, probes, n_steps, success, profile=None) -> Response:
    """The :class:`Response` of a run from its states at the saved instants: every
    output channel evaluated from the coupled equations at each instant.

    Arguments:
        sys: the :class:`~maglev_jax.model.coupling.CoupledSystem` of the run.
        ts: saved instants (s), ``(nt,)``.
        states: ``(q, q̇, Y, Ẏ, w)`` at ``ts``, each with a leading ``nt`` axis.
        on: which contacts are on the beam at each instant (the one-sided value of the
            segment or step the instant belongs to), ``(nt, n_c)``.
        probes: deflection probes (m).
        n_steps, success: the solver's step count and success flag.
        profile: optional ``(h, h')`` at the contacts, ``(nt, n_c)`` each, instead of
            evaluating the irregularity (a fixed-step engine's node values).

    Returns:
        :class:`Response`.
    """
    def post(t, on_t, state, prof):
        qdd, Ydd, aux = sys.accelerations_at(sys.contact_positions(t), state, on_t, prof)
        return qdd, Ydd, aux, sys.law_outputs(state, aux["y"], aux["yd"], aux["s"], aux["sd"])

    qdd, Ydd, aux, law_out = jax.vmap(post)(ts, on, states, profile)
    q, qd, Y, Yd, w = states
    veh = sys.vehicle
    guideway = sys.guideway
    phi_p, _ = guideway.mode_shapes(probes)
    if veh.has_dofs:
        gap = air_gap(Y[:, np.asarray(veh.contact_dof)], aux["y"], aux["s"])
    else:
        gap = jnp.zeros((ts.shape[0], 0))
    zdd, thdd, ends, frames = _body_outputs(veh, Ydd)
    return Response(
        t=ts, speed=sys.speed, probes=probes, deflection=q @ phi_p.T,
        static_deflection=static_envelope(guideway, veh, probes),
        q=q, qd=qd, qdd=qdd, Y=Y, Yd=Yd, Ydd=Ydd,
        contact_x=jax.vmap(sys.contact_positions)(ts), contact_force=veh.weights + aux["F"], air_gap=gap,
        car_body_accel=zdd, pitch_accel=thdd, car_end_accel=ends, frame_accel=frames,
        lever_arms=veh.lever_arms, w=w, levitation=law_out, n_steps=n_steps, success=success,
    )
