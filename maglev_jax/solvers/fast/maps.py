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
step, ``[z_k; r_k] -> [z_{k+1}; o_{k+1}; f_k]``, built once per speed and shared by
every roughness realization.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..._checks import check_positive, is_concrete
from ...model.coupling import accel_rows
from ...model.guideway import AbstractGuideway
from ...outputs.response import air_gap, output_channels, static_envelope
from ..resolution import beam_frequency_max
from .plan import StepPlan, default_dx, linear_vehicle, step_plan
from .tableaus import STABLE_THETA, TABLEAUS, _rk_map

__all__ = ["StepMaps", "build_maps", "MAX_MAP_BYTES"]

MAX_MAP_BYTES = 4 * 2**30  # refuse step maps larger than this


class StepMaps(eqx.Module):
    """Everything a run needs that does not depend on the irregularity.

    Fields:
        M: per step, the map of ``[z_k; r_k]`` to ``[z_{k+1}; o_{k+1}; f_k]``,
            ``(K', N + n_o + n_f, N + n_c·n_nodes·2)``: eq. (2) for the state, the
            outputs at the step's end ``o`` (deflection and its rate at the probes,
            body heave and pitch and frame accelerations, air-gap variations) and
            the frame accelerations at the step's start ``f`` (the one-sided value
            after a jump). ``r_k`` holds ``h``, ``h'`` at every node of the step,
            contact-major (contact, node, value).
        m: the constant part, ``(K', N + n_o + n_f)``.
        o_start, Ho_start: outputs at ``t = 0``, ``o = o_start + Ho_start r_0``.
        dts: time steps (s), ``(K',)``.
        xnodes: front-contact position of every node of every step (m), ``(K', n_nodes)``.
        offsets: contact offsets (m).
        static: maximum static deflection at the probes (m).
        lever_arms: suspension positions per body (m).
        body_length: car-body length per body, for the car-end accelerations (m).
        sizes: static ``(n_p, n_body, n_pitch, n_frames, n_gap, n_contacts)``.
        grid: static, for a uniform plan: ``(h, node fractions, offsets in steps)``;
            else ``None``.
    """

    M: jax.Array
    m: jax.Array
    o_start: jax.Array
    Ho_start: jax.Array
    dts: jax.Array
    xnodes: jax.Array
    offsets: jax.Array
    static: jax.Array
    lever_arms: jax.Array
    body_length: jax.Array
    sizes: tuple = eqx.field(static=True)
    grid: tuple | None = eqx.field(static=True, default=None)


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


def _check_size(plan, N, n, nv, nc, n_nodes):
    """Refuse step maps larger than :data:`MAX_MAP_BYTES` (about ``K' · rows · cols · 16`` bytes).

    Arguments:
        plan: the step plan.
        N: state size ``2 n + 2 n_v``.
        n, nv, nc: numbers of modes, vehicle DOFs and contacts.
        n_nodes: distinct nodes per step.
    """
    est = plan.n_steps * (N + 4 * n + nv + 2 * nc) * (N + 2 * nc * n_nodes) * 8 * 2
    if est > MAX_MAP_BYTES:
        raise ValueError(f"the fast engine's step maps for {plan.n_steps} steps would need about {est / 2**30:.1f} GiB "
                         f"(limit {MAX_MAP_BYTES / 2**30:.0f} GiB); raise dx or use the adaptive solver "
                         "(engine = 'diffrax')")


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


def _node_rows(guideway, veh, V, plan, cn):
    """The linear rows of :func:`~maglev_jax.model.coupling.accel_rows` at every node
    of every crossing step, and once for the tail (every contact off the beam).

    Arguments:
        guideway: the guideway.
        veh: the assembled, linear vehicle.
        V: speed (m/s).
        plan: the step plan.
        cn: the method's node fractions inside a step.

    Returns:
        ``(phi, (A_acc, b_acc, G_acc), (A_tail, b_tail, G_tail))``: the contact mode
        shapes ``(K, n_nodes, n_c, n)`` and the rows, ``(K, n_nodes, n + n_v, …)``
        and ``(n + n_v, …)``.
    """
    xk, d = plan.x, plan.offsets
    K, nn, nc = xk.shape[0] - 1, cn.shape[0], d.shape[0]
    xs = xk[:-1, None] + np.diff(xk)[:, None] * cn  # (K, nn)
    on = np.broadcast_to(plan.on[:, None, :], (K, nn, nc))
    phi, dphi = guideway.mode_shapes(jnp.asarray(xs[..., None] - d), jnp.asarray(on))  # (K, nn, nc, n)
    rows = jax.vmap(jax.vmap(lambda p, dp: accel_rows(guideway, veh, V, p, dp)))
    z0 = jnp.zeros((nc, guideway.n_modes))
    return phi, rows(phi, dphi), accel_rows(guideway, veh, V, z0, z0)


def _step_matrices(tab, plan, V, tail_s, node_rows, tail_rows, n, nv, nc):
    """Eq. (2) for every step: ``P``, the profile columns ``Q_r`` and the constant ``c``.

    Arguments:
        tab: the tableau.
        plan: the step plan.
        V: speed (m/s).
        tail_s: free-vibration tail (s).
        node_rows, tail_rows: from :func:`_node_rows`.
        n, nv, nc: numbers of modes, vehicle DOFs and contacts.

    Returns:
        ``(P, Q_r, c, dts, tail_dx)``: ``(K', N, N)``, ``(K', N, n_c·n_nodes·2)``
        (contact-major: contact, node, ``h``/``h'``), ``(K', N)``, the time steps
        ``(K',)`` and the tail's step in position (m).
    """
    Aa, ba, Ga = node_rows
    Aat, bat, Gat = tail_rows
    nn, nt, xk = tab.nodes.shape[0], plan.n_tail, plan.x
    Fk = jnp.moveaxis(_forcing(ba, Ga, n, nv), 0, -2)  # (K, nn, N, W)
    dt_cross = jnp.asarray(np.diff(xk)) / V
    mk = jax.vmap(lambda A_, F_, h_: _rk_map(tab, A_, F_, h_, n, nv))(Aa, Fk, dt_cross)
    W = 1 + 2 * nc
    parts = [mk]
    dts = [dt_cross]
    if plan.uniform_h is not None:
        tail_dx = jnp.asarray(plan.uniform_h)
    else:
        tail_dx = V * tail_s / max(nt, 1)
    if nt:
        Ft = jnp.moveaxis(_forcing(bat, Gat, n, nv), 0, -2)  # (N, W)
        ht = tail_dx / V
        mt = _rk_map(tab, jnp.broadcast_to(Aat, (nn,) + Aat.shape), jnp.broadcast_to(Ft, (nn,) + Ft.shape),
                     jnp.asarray(ht), n, nv)
        parts.append(jnp.broadcast_to(mt, (nt,) + mt.shape))
        dts.append(jnp.full((nt,), ht))
    M = jnp.concatenate(parts)  # (K', N, N + nn W)
    dts = jnp.concatenate(dts)
    Kp, N = M.shape[0], M.shape[1]
    QF = M[:, :, N:].reshape(Kp, N, nn, W)
    P = M[:, :, :N]
    Qr = jnp.moveaxis(QF[..., 1:].reshape(Kp, N, nn, 2, nc), -1, 2).reshape(Kp, N, nc * nn * 2)
    c = jnp.sum(QF[..., 0], -1)
    return P, Qr, c, dts, tail_dx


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


def _step_outputs(veh, phi_p, accd, dims, node_rows, tail_rows, phi, nt):
    """The output rows at the end and at the start of every step (tail included).

    Arguments:
        veh, phi_p, accd: as :func:`_output_rows`.
        dims: ``(n, n_v, n_c)``.
        node_rows, tail_rows, phi: from :func:`_node_rows`.
        nt: tail steps.

    Returns:
        ``((H_e, H_re, h_e), (H_s, H_rs, h_s))``, each ``(K', n_o, …)``.
    """
    n, nv, nc = dims
    Aa, ba, Ga = node_rows
    orow = jax.vmap(lambda a, b, g, p: _output_rows(veh, phi_p, accd, n, nv, nc, (a, b, g), p))
    end = orow(Aa[:, -1], ba[:, -1], Ga[:, -1], phi[:, -1])
    start = orow(Aa[:, 0], ba[:, 0], Ga[:, 0], phi[:, 0])
    if nt:
        tail = _output_rows(veh, phi_p, accd, n, nv, nc, tail_rows, jnp.zeros((nc, n)))
        widen = lambda a, b: jnp.concatenate([a, jnp.broadcast_to(b, (nt,) + b.shape)])  # noqa: E731
        end = tuple(widen(a, b) for a, b in zip(end, tail))
        start = tuple(widen(a, b) for a, b in zip(start, tail))
    return end, start


def build_maps(guideway: AbstractGuideway, vehicle, speed, *, tail_s: float = 0.5, probes=None,
               dx: float | None = None, plan: StepPlan | None = None, method: str = "gl6",
               irregularity=None) -> StepMaps:
    """Build the step maps of eq. (2) for one speed and parameter set.

    Arguments: as :func:`~maglev_jax.solvers.fast.run.run_fast` (``irregularity``
    only sets the default step).

    Returns:
        :class:`StepMaps` (a pytree: differentiable in every physical parameter and
        the speed).

    Raises:
        NonlinearVehicleError: for a nonlinear levitation law.
        ValueError: an unknown method, a step too long for the method's
            stability, or maps larger than :data:`MAX_MAP_BYTES`.
    """
    if method not in TABLEAUS:
        raise ValueError(f"engine.method must be one of {sorted(TABLEAUS)}, got {method!r}")
    tab = TABLEAUS[method]
    check_positive("simulation.speed", speed)
    check_positive("simulation.tail_s", tail_s, allow_zero=True)
    plan = _resolve_plan(guideway, vehicle, speed, irregularity, tail_s, dx, plan, method)
    veh = linear_vehicle(vehicle)
    d = plan.offsets
    if d.shape[0] != veh.n_contacts:
        raise ValueError(f"the step plan has {d.shape[0]} contacts but the vehicle has {veh.n_contacts}")
    V = jnp.asarray(speed, float)
    probes = guideway.midspans() if probes is None else jnp.atleast_1d(jnp.asarray(probes, float))
    n, nv, nc = guideway.n_modes, veh.n_dof, veh.n_contacts
    N = 2 * n + 2 * nv
    cn = tab.nodes
    nn, nt = cn.shape[0], plan.n_tail
    _check_stability(guideway, speed, plan, tail_s, method)
    _check_size(plan, N, n, nv, nc, cn.size)

    phi, node_rows, tail_rows = _node_rows(guideway, veh, V, plan, cn)
    P, Qr, c, dts, tail_dx = _step_matrices(tab, plan, V, tail_s, node_rows, tail_rows, n, nv, nc)
    phi_p, _ = guideway.mode_shapes(probes)  # (n_p, n)
    accd, sizes = _output_layout(veh, phi_p.shape[0], nc)
    (He, Hre, he), (Hs, Hrs, hs) = _step_outputs(veh, phi_p, accd, (n, nv, nc), node_rows, tail_rows, phi, nt)
    n_p, nb, npi, nf = sizes[:4]
    fsl = slice(2 * n_p + nb + npi, 2 * n_p + nb + npi + nf)
    xk = plan.x
    x_front = jnp.concatenate([jnp.asarray(xk), xk[-1] + tail_dx * jnp.arange(1, nt + 1)])
    xnodes = x_front[:-1, None] + jnp.diff(x_front)[:, None] * jnp.asarray(cn)
    Hf_z, Hf_r, hf = Hs[:, fsl], _at_node(Hrs[:, fsl], 0, nc, nn), hs[:, fsl]
    Ho_r = _at_node(Hre, nn - 1, nc, nn)
    rows_state = jnp.concatenate([P, Qr], -1)
    rows_out = jnp.concatenate([He @ P, He @ Qr + Ho_r], -1)
    rows_frame = jnp.concatenate([Hf_z, Hf_r], -1)
    return StepMaps(
        M=jnp.concatenate([rows_state, rows_out, rows_frame], 1),
        m=jnp.concatenate([c, jnp.einsum("kon,kn->ko", He, c) + he, hf], 1),
        o_start=hs[0], Ho_start=_at_node(Hrs[0], 0, nc, nn),
        dts=dts, xnodes=xnodes, offsets=jnp.asarray(d),
        static=static_envelope(guideway, veh, probes),
        lever_arms=veh.lever_arms, body_length=veh.body_length,
        sizes=sizes,
        grid=None if plan.uniform_h is None else (float(plan.uniform_h), tuple(float(v) for v in cn),
                                                  tuple(int(round(v / plan.uniform_h)) for v in d)),
    )
