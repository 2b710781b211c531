r"""Fixed-step integration of the coupled system with *any* levitation law: the
batched engine of Monte Carlo studies of nonlinear vehicles (the electromagnet of
MODEL.md section 8).

The linear engine of this package precomputes each step as an affine map; a
nonlinear law (``F_m = C_e i²/δ²``, the coil current's equation) has no such map.
This engine takes the classic fourth-order Runge–Kutta step of the full vector
field :meth:`~maglev_jax.model.coupling.CoupledSystem.vector_field_at` instead, on
the same step plan in position (:func:`~.plan.step_plan`: every step ends where a
contact enters or leaves the beam, so none straddles a jump of ``φ'``), with the
profile sampled at the step nodes exactly as the linear engine samples it (by FFT
for a periodic profile on a uniform plan, :func:`~.inputs.profile_inputs`). Under
``jax.vmap`` over realizations the mode shapes at the nodes stay shared and each
stage is one batched evaluation.

The states at every step end make a :class:`~maglev_jax.outputs.response.Response`
(:func:`~maglev_jax.outputs.response.response_from_states`, the adaptive solver's
output path), so every metric has the formulas of the adaptive runs.

The step is explicit: the highest beam mode limits it (``ω_max Δt ≤ 2.5``, checked),
and by default ``ω_max Δt = 0.35`` and no longer than ``λ_min/10`` for a rough profile
(:func:`~.plan.default_dx` with ``method="rk4"``).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..._checks import check_positive, is_concrete
from ...model.coupling import CoupledSystem
from ...model.irregularity import Smooth
from ...model.vehicle import assemble
from ...outputs.response import Response, response_from_states
from ..resolution import beam_frequency_max
from .plan import StepPlan, default_dx, step_plan
from .inputs import profile_inputs
from .tableaus import RK4, STABLE_THETA

__all__ = ["NodeLayout", "fixed_step_plan", "node_layout", "run_fixed_step"]


class NodeLayout(eqx.Module):
    """Where the profile is sampled: the nodes of every step (the fields the profile
    sampler of :mod:`.run` reads; :class:`~.maps.StepMaps` has the same ones).

    Fields:
        dts: time steps (s), ``(K',)``.
        xnodes: front-contact position of every node of every step (m), ``(K', 3)``
            (the RK4 nodes 0, 1/2, 1).
        offsets: contact offsets (m), ``(n_c,)``.
        sizes: static, ``(n_c,)`` (its last entry is the contact count).
        grid: static, for a uniform plan ``(h, node fractions, offsets in steps)``; else ``None``.
    """

    dts: jax.Array
    xnodes: jax.Array
    offsets: jax.Array
    sizes: tuple = eqx.field(static=True)
    grid: tuple | None = eqx.field(static=True, default=None)


def fixed_step_plan(guideway, vehicle, speed, *, tail_s=0.5, dx=None, wavelength_min=None) -> StepPlan:
    """The step plan of the nonlinear engine at ``speed`` (concrete): default step
    ``ω_max Δt = 0.35`` and ``≤ λ_min/10`` (see the module docstring)."""
    V = float(speed)
    if dx is None:
        dx = default_dx(guideway, V, theta=0.35, method="rk4", wavelength_min=wavelength_min)
    lin = assemble(vehicle).linearized()  # the geometry only: offsets and contacts
    return step_plan(guideway, lin, dx, tail_s=tail_s, max_speed=V if tail_s > 0 else None)


def node_layout(plan: StepPlan, speed, tail_s) -> NodeLayout:
    """The RK4 nodes of every step of ``plan`` at ``speed`` (m/s; may be traced)."""
    V = jnp.asarray(speed, float)
    nt = plan.n_tail
    tail_dx = jnp.asarray(plan.uniform_h) if plan.uniform_h is not None else V * tail_s / max(nt, 1)
    xk = jnp.asarray(plan.x)
    x_front = jnp.concatenate([xk, xk[-1] + tail_dx * jnp.arange(1, nt + 1)])
    cn = RK4.nodes
    xnodes = x_front[:-1, None] + jnp.diff(x_front)[:, None] * jnp.asarray(cn)
    d = plan.offsets
    grid = None if plan.uniform_h is None else (float(plan.uniform_h), tuple(float(v) for v in cn),
                                                tuple(int(round(v / plan.uniform_h)) for v in d))
    return NodeLayout(dts=jnp.diff(x_front) / V, xnodes=xnodes, offsets=jnp.asarray(d), sizes=(len(d),), grid=grid)


def _check_step(guideway, plan, speed, tail_s):
    if not is_concrete((guideway, speed)):
        return
    w = beam_frequency_max(guideway)
    if w is None or w == 0:
        return
    dts = np.diff(plan.x) / float(speed)
    h = float(np.max(dts)) if dts.size else 0.0
    if plan.n_tail:
        h = max(h, float(plan.tail_duration(float(speed), tail_s)) / plan.n_tail)
    if w * h > STABLE_THETA["rk4"]:
        raise ValueError(f"the fixed-step engine's step is too long for the highest beam mode: ω_max Δt = "
                         f"{w * h:.3g} > {STABLE_THETA['rk4']} (rk4); use a smaller engine.dx or fewer modes")


def run_fixed_step(guideway, vehicle, speed, irregularity=None, *, plan: StepPlan, tail_s: float = 0.5,
                   probes=None) -> Response:
    """One crossing by fixed RK4 steps of the full (nonlinear) coupled vector field.

    Arguments:
        guideway: any guideway (concrete geometry).
        vehicle: any vehicle, linear or nonlinear levitation law.
        speed: ``V`` (m/s); may be traced (the plan is fixed).
        irregularity: the profile (``None``: smooth); under ``jax.vmap`` over it the
            node geometry is shared.
        plan: the step plan (:func:`fixed_step_plan`).
        tail_s: free-vibration tail (s), the one the plan was made for.
        probes: deflection probes (m); default each midspan.

    Returns:
        :class:`~maglev_jax.outputs.response.Response` at every step end (``K' + 1``
        instants from ``t = 0``). ``success`` is ``False`` when a step gave a non-finite
        state: the run keeps its last finite state from there on, so its histories stay
        finite and the failure is reported, not hidden in NaN.

    **Contact.** At the first step end where the levitation law reports a contact
    (:meth:`~maglev_jax.model.levitation.AbstractLevitation.in_contact`: an
    electromagnet's gap at or below ``gap_min``), the run stops: the state is held at
    that step end for the rest of the plan. A contact is where the model ends (the
    magnet strikes the guideway); past it an explicit step of the coil equation with
    the gap held at its floor runs away (docs/ems.md). The contact and its time are
    read from the held gap (:func:`~maglev_jax.outputs.levitation.levitation_metrics`);
    the run is not a failure. Past the contact the histories are those of the held
    state (constant), not physics: a stopped run's metrics are only good for saying
    that, and when, it touched.
    """
    check_positive("simulation.speed", speed)
    _check_step(guideway, plan, speed, tail_s)
    sys = CoupledSystem(guideway, vehicle, speed)
    probes = guideway.midspans() if probes is None else jnp.atleast_1d(jnp.asarray(probes, float))
    lay = node_layout(plan, sys.speed, tail_s)
    nc = sys.vehicle.n_contacts
    R = profile_inputs(lay, Smooth() if irregularity is None else irregularity)  # (K', nc, 3, 2)
    on = jnp.asarray(np.concatenate([plan.on, np.zeros((plan.n_tail, nc), bool)]))
    d = sys.vehicle.offsets

    def field(x, s, r, on_k):
        return sys.vector_field_at(x - d, s, on_k, (r[:, 0], r[:, 1]))

    law = sys.vehicle.levitation
    select = lambda c, a, b: jax.tree_util.tree_map(lambda u, v: jnp.where(c, u, v), a, b)  # noqa: E731
    s0 = sys.initial_state()

    def step(carry, inp):
        s, src, stopped, failed = carry
        k, xn, dt, r, on_k = inp
        r = jnp.moveaxis(r, 1, 0)  # (3 nodes, nc, 2)
        # a stopped run steps from the equilibrium instead (and discards it), so that
        # neither its values nor its derivatives see a state past the contact
        s_in = select(stopped, s0, s)
        add = lambda a, b, c: jax.tree_util.tree_map(lambda u, v: u + c * v, a, b)  # noqa: E731
        k1 = field(xn[0], s_in, r[0], on_k)
        k2 = field(xn[1], add(s_in, k1, 0.5 * dt), r[1], on_k)
        k3 = field(xn[1], add(s_in, k2, 0.5 * dt), r[1], on_k)
        k4 = field(xn[2], add(s_in, k3, dt), r[2], on_k)
        s1 = jax.tree_util.tree_map(lambda y, a, b, c, e: y + dt / 6.0 * (a + 2.0 * b + 2.0 * c + e),
                                    s_in, k1, k2, k3, k4)
        ok = jnp.all(jnp.stack([jnp.all(jnp.isfinite(y)) for y in jax.tree_util.tree_leaves(s1)]))
        keep = stopped | ~ok
        s_next = select(keep, s, s1)
        src = jnp.where(keep, src, k + 1)  # the saved instant whose state the run holds
        if sys.vehicle.has_dofs:
            _, y, _, h, _ = sys.kinematics_at(xn[2] - d, s1, on_k, (r[2][:, 0], r[2][:, 1]))
            e = s1[2][np.asarray(sys.vehicle.contact_dof)] - y - h
            touch = ~keep & jnp.any(law.in_contact(e))
        else:
            touch = jnp.asarray(False)
        failed = failed | (~stopped & ~ok)
        return (s_next, src, keep | touch, failed), (s_next, src)

    n_k = lay.dts.shape[0]
    carry0 = (s0, jnp.asarray(0), jnp.asarray(False), jnp.asarray(False))
    (_, _, _, failed), (S, src) = jax.lax.scan(step, carry0, (jnp.arange(n_k), lay.xnodes, lay.dts, R, on))
    states = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b]), s0, S)
    ts = jnp.concatenate([jnp.zeros(1), jnp.cumsum(lay.dts)])
    on_t = jnp.concatenate([on[:1], on])
    prof = (jnp.concatenate([R[:1, :, 0, 0], R[:, :, -1, 0]]), jnp.concatenate([R[:1, :, 0, 1], R[:, :, -1, 1]]))
    # a held state is evaluated where it was reached: the vehicle stays at its contact
    held = jnp.concatenate([jnp.zeros(1, int), src])
    r = response_from_states(sys, ts[held], states, on_t[held], probes, jnp.asarray(n_k), ~failed,
                             profile=(prof[0][held], prof[1][held]))
    return eqx.tree_at(lambda o: o.t, r, ts)
