r"""The step maps of one speed and parameter set: eq. (2) for every step, with the
outputs the run accumulates.

At every node of every step the coupled system is the linear system of
:func:`~maglev_jax.model.coupling.accel_rows`,

    (q̈, Ÿ) = A_acc(x) z + b_acc(x) + G_acc(x) r,      r = (h(x_i), h'(x_i))_i,

and one Runge–Kutta step (:mod:`.tableaus`) is the affine map
``z_{k+1} = P_k z_k + Q_k r_k + c_k``. The outputs are linear in the state and the
profile too, ``o = H z + H_r r + h_o``: deflection and its rate at the probes,
the car-body heave, pitch and frame accelerations (the DOFs of
:func:`~maglev_jax.outputs.response.output_channels`) and the air-gap variations
(:func:`~maglev_jax.outputs.response.air_gap`). Composing both gives one matrix per
step, ``[z_k; r_k] -> [z_{k+1}; o_{k+1}; f_k]``, shared by every roughness
realization.

The crossing's steps each have their own map; the free-vibration tail (every
contact off the beam, the same step length) has one map for all its steps. The
crossing's maps are either stored whole, built once per speed and parameter set,
or, when they would exceed the memory budget (:mod:`.blocks`), built block by
block inside the run from the blocks' step geometry (:class:`MapBuilder`).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..._checks import check_positive, is_concrete
from ...model.coupling import accel_rows
from ...model.guideway import AbstractGuideway
from ...outputs.response import air_gap, output_channels, static_envelope
from ..resolution import beam_frequency_max
from .blocks import MAX_MAP_BYTES, block_geometry, block_plan, map_layout
from .plan import StepPlan, default_dx, linear_vehicle, step_plan
from .tableaus import STABLE_THETA, TABLEAUS, _rk_map

__all__ = ["StepMaps", "MapBuilder", "build_maps", "MAX_MAP_BYTES"]


class MapBuilder(eqx.Module):
    """What the step maps of any set of steps are built from (a pytree: the
    physical parameters and the speed are differentiable).

    Fields:
        guideway: the guideway.
        veh: the assembled, linear vehicle.
        V: speed (m/s).
        phi_p: mode shapes at the probes, ``(n_p, n)``.
        offsets: static contact offsets ``d_i`` (m).
        method: static name of the Runge–Kutta method (:data:`~.tableaus.TABLEAUS`).
        accd: static acceleration DOFs of the outputs (:func:`_output_layout`).
    """

    guideway: AbstractGuideway
    veh: eqx.Module
    V: jax.Array
    phi_p: jax.Array
    offsets: tuple = eqx.field(static=True)
    method: str = eqx.field(static=True)
    accd: tuple = eqx.field(static=True)


class StepMaps(eqx.Module):
    """Everything a run needs that does not depend on the irregularity.

    Fields:
        M: per crossing step, the map of ``[z_k; r_k]`` to ``[z_{k+1}; o_{k+1}; f_k]``,
            ``(K, N + n_o + n_f, N + n_c·n_nodes·2)``: eq. (2) for the state, the
            outputs at the step's end ``o`` (deflection and its rate at the probes,
            body heave and pitch and frame accelerations, air-gap variations) and
            the frame accelerations at the step's start ``f`` (the one-sided value
            after a jump). ``r_k`` holds ``h``, ``h'`` at every node of the step,
            contact-major (contact, node, value). ``None`` for maps in blocks.
        m: the constant part, ``(K, N + n_o + n_f)``, or ``None``.
        M_tail, m_tail: the one map of every tail step (zeros without a tail).
        o_start, Ho_start: outputs at ``t = 0``, ``o = o_start + Ho_start r_0``.
        dts: time steps (s) of the crossing and the tail, ``(K',)``.
        xnodes: front-contact position of every node of every step (m), ``(K', n_nodes)``.
        offsets: contact offsets (m).
        static: maximum static deflection at the probes (m).
        lever_arms: suspension positions per body (m).
        body_length: car-body length per body, for the car-end accelerations (m).
        builder: for maps in blocks, the :class:`MapBuilder`; else ``None``.
        blocks: for maps in blocks, the step geometry ``(x, on, h)`` of every
            block, ``(n_b, K_b, n_nodes)``, ``(n_b, K_b, n_c)``, ``(n_b, K_b)``
            (:func:`~.blocks.block_geometry`, padded with empty steps); else ``None``.
        sizes: static ``(n_p, n_body, n_pitch, n_frames, n_gap, n_contacts)``.
        grid: static, for a uniform plan: ``(h, node fractions, offsets in steps)``;
            else ``None``.
        n_cross: static number of crossing steps ``K``.
        n_modes: static number of beam modes ``n``.
    """

    M: jax.Array | None
    m: jax.Array | None
    M_tail: jax.Array
    m_tail: jax.Array
    o_start: jax.Array
    Ho_start: jax.Array
    dts: jax.Array
    xnodes: jax.Array
    offsets: jax.Array
    static: jax.Array
    lever_arms: jax.Array
    body_length: jax.Array
    builder: MapBuilder | None
    blocks: tuple | None
    sizes: tuple = eqx.field(static=True)
    grid: tuple | None = eqx.field(static=True, default=None)
    n_cross: int = eqx.field(static=True, default=0)
    n_modes: int = eqx.field(static=True, default=0)

    @property
    def n_tail(self) -> int:
        """Number of tail steps."""
        return self.dts.shape[0] - self.n_cross

    @property
    def blocked(self) -> bool:
        """Whether the crossing's maps are built block by block inside the run."""
        return self.blocks is not None

    @property
    def shape(self) -> tuple:
        """``(rows, cols)`` of one step's map."""
        return tuple(self.M_tail.shape)


def _resolve_plan(guideway, vehicle, speed, irregularity, tail_s, dx, plan, method):
    """The step plan of a run.

    Arguments: as :func:`build_maps`.

    Returns:
        The given plan (checked against ``tail_s``), or one at ``dx`` (default
        :func:`~.plan.default_dx`) for a concrete speed.
    """
    if plan is not None:
        if plan.n_tail and tail_s == 0:
            raise ValueError("the plan has tail steps but simulation.tail_s = 0")
        if tail_s > 0 and not plan.n_tail:
            raise ValueError("the plan has no tail steps but simulation.tail_s > 0")
        return plan
    if not is_concrete(speed):
        raise ValueError("pass a step plan (see step_plan) when the speed is traced")
    if dx is None:
        if not is_concrete(guideway):
            raise ValueError("pass dx or a step plan when the guideway is traced")
        dx = default_dx(guideway, speed, irregularity, method=method)
    return step_plan(guideway, vehicle, dx, tail_s=tail_s, max_speed=float(speed) if tail_s > 0 else None)


def _check_stability(guideway, V, plan, tail_s, method):
    """Refuse a step too long for the highest beam mode (concrete values only).

    Arguments:
        guideway: the guideway.
        V: speed (m/s).
        plan: the step plan.
        tail_s: free-vibration tail (s).
        method: the integration method.

    Raises:
        ValueError: ``ω_max Δt`` above the method's :data:`~.tableaus.STABLE_THETA`.
    """
    w_max = beam_frequency_max(guideway)
    if not w_max or not is_concrete(V):
        return
    Vf = float(V)
    dt = float(np.max(np.diff(plan.x))) / Vf
    if plan.n_tail:
        dt = max(dt, (plan.uniform_h / Vf) if plan.uniform_h is not None else tail_s / plan.n_tail)
    theta = w_max * dt
    limit = STABLE_THETA[method]
    if theta > limit:
        raise ValueError(f"engine.dx gives ω_max Δt = {theta:.3g} for the highest mode ({w_max / (2 * np.pi):.4g} Hz) "
                         f"at {Vf:g} m/s; the {method} method needs <= {limit} (dx <= {limit * Vf / w_max:.4g} m)")


def _forcing(ba_, Ga_, n, nv):
    """The forcing columns ``[b | G]`` of ``ż = A z + b + G r`` in full state rows.

    Arguments:
        ba_: ``b_acc``, ``(…, n + n_v)``.
        Ga_: ``G_acc``, ``(…, n + n_v, 2 n_c)``.
        n, nv: numbers of modes and vehicle DOFs.

    Returns:
        ``(N, …, 1 + 2 n_c)``: the acceleration rows in the order ``(q, q̇, Y, Ẏ)``,
        zero on the kinematic rows of ``q`` and ``Y``.
    """
    acc = jnp.concatenate([ba_[..., None], Ga_], -1)
    lead = acc.shape[:-2]
    acc = jnp.moveaxis(acc, -2, 0)
    zq, zy = jnp.zeros((n,) + lead + (acc.shape[-1],)), jnp.zeros((nv,) + lead + (acc.shape[-1],))
    return jnp.concatenate([zq, acc[:n], zy, acc[n:]])


def _output_layout(veh, n_p, nc):
    """Which accelerations the outputs read (:func:`~maglev_jax.outputs.response.output_channels`).

    Arguments:
        veh: the assembled vehicle.
        n_p: number of probes.
        nc: number of contacts.

    Returns:
        ``(dofs, sizes)``: the heave, pitch and frame DOFs, and the static output
        sizes ``(n_p, n_body, n_pitch, n_frames, n_gap, n_contacts)``.
    """
    ch = output_channels(veh)
    nb = ch.body.size
    pitch = ch.pitch if ch.pitch is not None else np.zeros(0, int)
    accd = np.concatenate([ch.body, pitch, ch.frames])
    return accd, (n_p, nb, pitch.size, ch.frames.size, nc if veh.has_dofs else 0, nc)


def _output_rows(veh, phi_p, accd, n, nv, nc, acc_rows, phi_c):
    """The outputs at one node as ``o = H z + H_r r + h_o``.

    Arguments:
        veh: the assembled vehicle.
        phi_p: mode shapes at the probes, ``(n_p, n)``.
        accd: the acceleration DOFs of :func:`_output_layout`.
        n, nv, nc: numbers of modes, vehicle DOFs and contacts.
        acc_rows: ``(A_acc, b_acc, G_acc)`` at the node.
        phi_c: contact mode shapes at the node, ``(n_c, n)``.

    Returns:
        ``(H, H_r, h_o)``: deflection and rate at the probes, the heave, pitch and
        frame accelerations, the air-gap variations ``z_i − y_i − s_i``.
    """
    Aa_, ba_, Ga_ = acc_rows
    n_p = phi_p.shape[0]
    Hw = jnp.concatenate([phi_p, jnp.zeros((n_p, n + 2 * nv))], 1)
    Hv = jnp.concatenate([jnp.zeros((n_p, n)), phi_p, jnp.zeros((n_p, 2 * nv))], 1)
    r_acc = n + accd
    H = [Hw, Hv, Aa_[r_acc]]
    Hr = [jnp.zeros((2 * n_p, 2 * nc)), Ga_[r_acc]]
    h = [jnp.zeros(2 * n_p), ba_[r_acc]]
    if veh.has_dofs:
        z_rows = jnp.concatenate([jnp.zeros((nc, 2 * n)), veh.input_matrix().T, jnp.zeros((nc, nv))], 1)
        y_rows = jnp.concatenate([phi_c, jnp.zeros((nc, n + 2 * nv))], 1)
        s_rows = jnp.concatenate([jnp.eye(nc), jnp.zeros((nc, nc))], 1)  # s_i = h(x_i), a profile column
        H.append(air_gap(z_rows, y_rows, 0.0))
        Hr.append(air_gap(0.0, 0.0, s_rows))
        h.append(jnp.zeros(nc))
    return jnp.concatenate(H), jnp.concatenate(Hr), jnp.concatenate(h)


def _at_node(Hr_, node, nc, nn):
    """Profile columns acting on one node spread to the columns of a step.

    Arguments:
        Hr_: columns on ``(h, h')`` of every contact at one node, ``(…, rows, 2 n_c)``.
        node: the node's index in the step.
        nc, nn: numbers of contacts and nodes.

    Returns:
        ``(…, rows, n_c·n_nodes·2)``, contact-major (contact, node, ``h``/``h'``).
    """
    lead = Hr_.shape[:-1]
    blk = jnp.moveaxis(Hr_.reshape(lead + (2, nc)), -1, -2)  # (…, nc, 2)
    full = jnp.zeros(lead + (nc, nn, 2)).at[..., node, :].set(blk)
    return full.reshape(lead + (nc * nn * 2,))


def _rows_at(b: MapBuilder, x, on):
    """Contact mode shapes and the linear rows of
    :func:`~maglev_jax.model.coupling.accel_rows` at given nodes.

    Arguments:
        b: the builder.
        x: front-contact positions (m), ``(S, n_nodes)``.
        on: on-beam mask per step and contact, ``(S, n_c)``.

    Returns:
        ``(phi, (A_acc, b_acc, G_acc))``: ``(S, n_nodes, n_c, n)`` and the rows,
        ``(S, n_nodes, n + n_v, …)``.
    """
    g, veh = b.guideway, b.veh
    nc = veh.n_contacts
    onn = jnp.broadcast_to(jnp.asarray(on)[:, None, :], x.shape + (nc,))
    phi, dphi = g.mode_shapes(jnp.asarray(x)[..., None] - jnp.asarray(b.offsets), onn)  # (S, nn, nc, n)
    rows = jax.vmap(jax.vmap(lambda p, dp: accel_rows(g, veh, b.V, p, dp)))
    return phi, rows(phi, dphi)


def _step_maps(b: MapBuilder, x, on, h, start: bool = False):
    """Eq. (2) composed with the outputs, ``[z_k; r_k] -> [z_{k+1}; o_{k+1}; f_k]``,
    for a set of steps (vectorised over them).

    With ``z⁺ = P z + Q_r r + c`` (:func:`~.tableaus._rk_map`), the outputs at the
    step's end ``o = H_e z⁺ + H_re r + h_e`` and the frame accelerations at its start
    ``f = H_f z + H_rf r + h_f`` (:func:`_output_rows` at its last and first node),
    the map is ``[[P, Q_r], [H_e P, H_e Q_r + H_re], [H_f, H_rf]]`` with the
    constant ``[c; H_e c + h_e; h_f]``.

    Arguments:
        b: the builder.
        x: front-contact position of every node of every step (m), ``(S, n_nodes)``.
        on: which contacts are on the beam during each step, ``(S, n_c)``.
        h: time steps (s), ``(S,)``.
        start: also return the outputs at the first node of the first step,
            ``(o_start, Ho_start)`` as :func:`_start_outputs`.

    Returns:
        ``(M, m)``: ``(S, rows, cols)`` and ``(S, rows)``; with ``start``,
        ``(M, m, (o_start, Ho_start))``.
    """
    tab = TABLEAUS[b.method]
    g, veh = b.guideway, b.veh
    n, nv, nc = g.n_modes, veh.n_dof, veh.n_contacts
    nn = tab.nodes.shape[0]
    accd = np.asarray(b.accd, int)
    phi, (Aa, ba, Ga) = _rows_at(b, x, on)
    Fk = jnp.moveaxis(_forcing(ba, Ga, n, nv), 0, -2)  # (S, nn, N, W)
    mk = jax.vmap(lambda A_, F_, h_: _rk_map(tab, A_, F_, h_, n, nv))(Aa, Fk, h)  # (S, N, N + nn W)
    S, N = mk.shape[0], mk.shape[1]
    W = 1 + 2 * nc
    QF = mk[:, :, N:].reshape(S, N, nn, W)
    P = mk[:, :, :N]
    Qr = jnp.moveaxis(QF[..., 1:].reshape(S, N, nn, 2, nc), -1, 2).reshape(S, N, nc * nn * 2)
    c = jnp.sum(QF[..., 0], -1)
    orow = jax.vmap(lambda a, b_, g_, p: _output_rows(veh, b.phi_p, accd, n, nv, nc, (a, b_, g_), p))
    He, Hre, he = orow(Aa[:, -1], ba[:, -1], Ga[:, -1], phi[:, -1])
    Hs, Hrs, hs = orow(Aa[:, 0], ba[:, 0], Ga[:, 0], phi[:, 0])
    n_p, nb, npi, nf = _output_layout(veh, b.phi_p.shape[0], nc)[1][:4]
    fsl = slice(2 * n_p + nb + npi, 2 * n_p + nb + npi + nf)
    Hf_z, Hf_r, hf = Hs[:, fsl], _at_node(Hrs[:, fsl], 0, nc, nn), hs[:, fsl]
    Ho_r = _at_node(Hre, nn - 1, nc, nn)
    rows_state = jnp.concatenate([P, Qr], -1)
    rows_out = jnp.concatenate([He @ P, He @ Qr + Ho_r], -1)
    rows_frame = jnp.concatenate([Hf_z, Hf_r], -1)
    M = jnp.concatenate([rows_state, rows_out, rows_frame], 1)
    m = jnp.concatenate([c, jnp.einsum("kon,kn->ko", He, c) + he, hf], 1)
    if start:
        return M, m, (hs[0], _at_node(Hrs[0], 0, nc, nn))
    return M, m


def _start_outputs(b: MapBuilder, x0, on0):
    """The outputs at ``t = 0`` as ``o = o_start + Ho_start r_0`` (rows at the first
    node of the first step).

    Arguments:
        b: the builder.
        x0: the first node, ``(1, 1)``.
        on0: the first step's on-beam mask, ``(1, n_c)``.

    Returns:
        ``(o_start, Ho_start)``: ``(n_o,)``, ``(n_o, n_c·n_nodes·2)``.
    """
    g, veh = b.guideway, b.veh
    n, nv, nc = g.n_modes, veh.n_dof, veh.n_contacts
    nn = TABLEAUS[b.method].nodes.shape[0]
    phi, (Aa, ba, Ga) = _rows_at(b, x0, on0)
    Hs, Hrs, hs = _output_rows(veh, b.phi_p, np.asarray(b.accd, int), n, nv, nc, (Aa[0, 0], ba[0, 0], Ga[0, 0]),
                               phi[0, 0])
    return hs, _at_node(Hrs, 0, nc, nn)


def _build_whole(b: MapBuilder, x, on, h, Kb: int, shape: tuple):
    """The maps of every crossing step, built ``Kb`` steps at a time into one buffer
    (the last block ends at the last step and overlaps its predecessor: a step's
    map does not depend on the block it is built in).

    Arguments:
        b: the builder.
        x, on, h: the crossing's geometry, ``(K, n_nodes)``, ``(K, n_c)``, ``(K,)``.
        Kb: steps per build block.
        shape: ``(rows, cols)`` of one step's map (:func:`~.blocks.map_layout`).

    Returns:
        ``(M, m)``, ``(K, rows, cols)`` and ``(K, rows)``.
    """
    K = x.shape[0]
    if Kb >= K:
        return _step_maps(b, x, on, h)
    starts = np.minimum(np.arange(math.ceil(K / Kb)) * Kb, K - Kb)
    x, on = jnp.asarray(x), jnp.asarray(on)

    def block(carry, s):
        M, m = carry
        sl = lambda a: jax.lax.dynamic_slice_in_dim(a, s, Kb)  # noqa: E731
        Mb, mb = _step_maps(b, sl(x), sl(on), sl(h))
        put = jax.lax.dynamic_update_slice_in_dim
        return (put(M, Mb.astype(dtype), s, 0), put(m, mb.astype(dtype), s, 0)), None

    dtype = jnp.result_type(h, *(a for a in jax.tree_util.tree_leaves(b) if eqx.is_inexact_array(a)))
    init = (jnp.zeros((K,) + tuple(shape), dtype), jnp.zeros((K, shape[0]), dtype))
    return jax.lax.scan(block, init, jnp.asarray(starts))[0]


def build_maps(guideway: AbstractGuideway, vehicle, speed, *, tail_s: float = 0.5, probes=None,
               dx: float | None = None, plan: StepPlan | None = None, method: str = "gl6",
               irregularity=None, blocks="auto", budget: float | None = None) -> StepMaps:
    """Build the step maps of eq. (2) for one speed and parameter set, whole or in
    blocks (:mod:`.blocks`).

    Arguments: as :func:`~maglev_jax.solvers.fast.run.run_fast` (``irregularity``
    only sets the default step), and

        blocks: ``"auto"`` (default: whole maps when they fit ``budget``, else
            blocks from it), ``"whole"`` or a number of steps per block.
        budget: the maps' memory budget in bytes (default
            :data:`~.blocks.MAP_BUDGET_BYTES`).

    Returns:
        :class:`StepMaps` (a pytree: differentiable in every physical parameter and
        the speed); in blocks, the crossing's maps are built inside the run.

    Raises:
        NonlinearVehicleError: for a nonlinear levitation law.
        ValueError: an unknown method, a step too long for the method's
            stability, or ``"whole"`` maps larger than :data:`~.blocks.MAX_MAP_BYTES`.
    """
    if method not in TABLEAUS:
        raise ValueError(f"engine.method must be one of {sorted(TABLEAUS)}, got {method!r}")
    cn = TABLEAUS[method].nodes
    check_positive("simulation.speed", speed)
    check_positive("simulation.tail_s", tail_s, allow_zero=True)
    plan = _resolve_plan(guideway, vehicle, speed, irregularity, tail_s, dx, plan, method)
    veh = linear_vehicle(vehicle)
    d = plan.offsets
    if d.shape[0] != veh.n_contacts:
        raise ValueError(f"the step plan has {d.shape[0]} contacts but the vehicle has {veh.n_contacts}")
    _check_stability(guideway, speed, plan, tail_s, method)
    V = jnp.asarray(speed, float)
    probes = guideway.midspans() if probes is None else jnp.atleast_1d(jnp.asarray(probes, float))
    n, nc, nn, nt = guideway.n_modes, veh.n_contacts, cn.shape[0], plan.n_tail
    phi_p, _ = guideway.mode_shapes(probes)  # (n_p, n)
    accd, sizes = _output_layout(veh, phi_p.shape[0], nc)
    b = MapBuilder(guideway, veh, V, phi_p, tuple(float(v) for v in d), method, tuple(int(i) for i in accd))
    xk = plan.x
    K = xk.shape[0] - 1
    x = xk[:-1, None] + np.diff(xk)[:, None] * cn  # (K, nn)
    h = jnp.asarray(np.diff(xk)) / V
    rows, cols = map_layout(2 * n + 2 * veh.n_dof, sizes, nn)
    blocked, Kb = block_plan(K, rows, cols, blocks, budget)
    tail_dx = jnp.asarray(plan.uniform_h) if plan.uniform_h is not None else V * tail_s / max(nt, 1)
    ht = tail_dx / V
    geometry = M = m = None
    if not blocked and Kb >= K:
        # one build of every map: the crossing's steps, then the tail's (every contact off the
        # beam), and the outputs at t = 0 from the first step's first node (one trace, one program)
        xs = np.concatenate([x, np.zeros((1, nn))]) if nt else x
        ons = np.concatenate([plan.on, np.zeros((1, nc), bool)]) if nt else plan.on
        hs = jnp.concatenate([h, jnp.reshape(ht, (1,)).astype(h.dtype)]) if nt else h
        M, m, (o_start, Ho_start) = _step_maps(b, xs, ons, hs, start=True)
        M_t, m_t = (M[K], m[K]) if nt else (jnp.zeros((rows, cols)), jnp.zeros(rows))
        M, m = M[:K], m[:K]
    else:
        if nt:
            M_t, m_t = _step_maps(b, np.zeros((1, nn)), np.zeros((1, nc), bool), jnp.reshape(ht, (1,)))
            M_t, m_t = M_t[0], m_t[0]
        else:
            M_t, m_t = jnp.zeros((rows, cols)), jnp.zeros(rows)
        o_start, Ho_start = _start_outputs(b, x[:1, :1], plan.on[:1])
        if blocked:
            geometry = block_geometry(x, plan.on, h, Kb)
        else:
            M, m = _build_whole(b, x, plan.on, h, Kb, (rows, cols))
    x_front = jnp.concatenate([jnp.asarray(xk), xk[-1] + tail_dx * jnp.arange(1, nt + 1)])
    return StepMaps(
        M=M, m=m, M_tail=M_t, m_tail=m_t, o_start=o_start, Ho_start=Ho_start,
        dts=jnp.concatenate([h, jnp.full((nt,), ht)]),
        xnodes=x_front[:-1, None] + jnp.diff(x_front)[:, None] * jnp.asarray(cn), offsets=jnp.asarray(d),
        static=static_envelope(guideway, veh, probes), lever_arms=veh.lever_arms, body_length=veh.body_length,
        builder=b if blocked else None, blocks=geometry, sizes=sizes,
        grid=None if plan.uniform_h is None else (float(plan.uniform_h), tuple(float(v) for v in cn),
                                                  tuple(int(round(v / plan.uniform_h)) for v in d)),
        n_cross=K, n_modes=n)
