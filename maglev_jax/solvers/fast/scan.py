r"""The scan of eq. (2), ``[z_{k+1}; o_{k+1}; f_k] = M_k [z_k; r_k] + m_k``, with the
batch as the last (contiguous) dimension and the metrics accumulated in it.

Per step the accumulators take

* ``w_max ← max(w_max, max_{[t_k, t_{k+1}]} p)``, ``p`` the cubic Hermite interpolant
  of the deflection ``w`` and its rate ``ẇ`` at the step's ends (:func:`_hermite_max`);
* ``∫ a² dt ← ∫ a² dt + Δt (a_k² + a_{k+1}²)/2`` for the body heave and pitch, the
  car ends and the frames (the frames with their one-sided values ``f_k`` after a
  jump);
* the peaks ``max |a|``, ``max |f|`` and of the air-gap variation at the step nodes.

The crossing's steps run either over whole maps (one scan) or over maps in blocks
(:mod:`.blocks`): a ``lax.scan`` over the blocks builds each block's maps
(:func:`~.maps._step_maps`) and scans its steps, the padded steps masked out of
the outputs and the accumulators (their state map is the identity). The tail's
steps share one map, and with every contact off the beam it splits into the beam's
free vibration ``(q, q̇) -> (q, q̇, w, ẇ)`` and the vehicle's ride on the
irregularity ``(Y, Ẏ, r) -> (Y, Ẏ, a, f, gap)`` (the other blocks are zero), two
products instead of one of the full size.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ...outputs.response import car_end_accel
from .inputs import grid_inputs, node_inputs_batch
from .maps import StepMaps, _step_maps

__all__ = ["integrate_steps"]


def _hermite_max(w0, v0, w1, v1, dt):
    """Largest value on ``[0, dt]`` of the cubic Hermite interpolant
    ``p(s) = (2s³ − 3s² + 1) w0 + (s³ − 2s² + s) dt v0 + (3s² − 2s³) w1 + (s³ − s²) dt v1``
    (``s = t/dt``), from its end values and the roots of ``p'`` inside the step.

    Arguments:
        w0, v0: value and slope at the step's start (elementwise arrays).
        w1, v1: value and slope at its end.
        dt: the step (s).

    Returns:
        The maximum, elementwise.
    """
    m0, m1 = dt * v0, dt * v1
    dw = w0 - w1
    a = 6.0 * dw + 3.0 * (m0 + m1)
    b = -6.0 * dw - 4.0 * m0 - 2.0 * m1
    c = m0
    disc = jnp.maximum(b * b - 4.0 * a * c, 0.0)
    sq = jnp.sqrt(jnp.where(disc > 0, disc, 1.0)) * (disc > 0)
    qq = -0.5 * (b + jnp.where(b >= 0, sq, -sq))
    safe_a = jnp.where(jnp.abs(a) > 1e-300, a, 1.0)
    safe_q = jnp.where(jnp.abs(qq) > 1e-300, qq, 1.0)
    r1 = jnp.where(jnp.abs(a) > 1e-300, qq / safe_a, 0.0)
    r2 = jnp.where(jnp.abs(qq) > 1e-300, c / safe_q, 0.0)
    lin = jnp.where(jnp.abs(b) > 1e-300, -c / jnp.where(jnp.abs(b) > 1e-300, b, 1.0), 0.0)
    r1 = jnp.where(jnp.abs(a) > 1e-300, r1, lin)

    def p(s):
        s = jnp.clip(s, 0.0, 1.0)
        s2, s3 = s * s, s * s * s
        return (2 * s3 - 3 * s2 + 1) * w0 + (s3 - 2 * s2 + s) * m0 + (3 * s2 - 2 * s3) * w1 + (s3 - s2) * m1

    return jnp.maximum(jnp.maximum(w0, w1), jnp.maximum(p(r1), p(r2)))


def _car_ends(maps, a, nb, npi):
    """Car-end accelerations ``z̈ ± (L_v/2) θ̈`` (:func:`~maglev_jax.outputs.response.car_end_accel`).

    Arguments:
        maps: the step maps (body lengths).
        a: the acceleration outputs, heave ``(n_bodies, B)`` then pitch.
        nb, npi: numbers of heave and pitch rows (no pitch: ``θ̈ = 0``).

    Returns:
        ``(n_bodies, B, 2)``: front end, rear end.
    """
    body = a[:nb]
    pitch = a[nb:nb + npi] if npi else jnp.zeros_like(body)
    return car_end_accel(body, pitch, maps.body_length[:, None])


def _ends(maps, a, nb, npi):
    """Car-end accelerations as rows ``(body, end)``: ``(2 n_bodies, B)``."""
    return jnp.moveaxis(_car_ends(maps, a, nb, npi), -1, 1).reshape(2 * nb, a.shape[-1])


def _acc_rows(sizes):
    """The accumulators packed as rows of one array: ``(name, rows)`` in order."""
    n_p, nb, npi, nf, ng, _ = sizes
    return (("wmax", n_p), ("sq", nb + npi), ("end_sq", 2 * nb), ("frame_sq", nf), ("apeak", nb + npi),
            ("end_peak", 2 * nb), ("fpeak", nf), ("gpeak", ng))


def _update(maps, A, P, o, fs, dt):
    """The accumulators of the module docstring after one step, packed (one array for
    the accumulators, one for the outputs at the step's start, so that the update is
    a few fused kernels).

    Arguments:
        maps: the step maps.
        A: the accumulators, rows of :func:`_acc_rows`, ``(n_acc, B)``.
        P: ``[w; ẇ; a]`` at the step's start.
        o: the outputs at its end ``[w; ẇ; a; f; gap]``.
        fs: frame accelerations at its start (after a jump).
        dt: the step (s).

    Returns:
        ``(A, P)`` after the step (``P = [w; ẇ; a]`` at its end).
    """
    n_p, nb, npi, nf, ng, _ = maps.sizes
    na = nb + npi
    w0, v0, a0 = P[:n_p], P[n_p:2 * n_p], P[2 * n_p:]
    w1, v1, a1 = o[:n_p], o[n_p:2 * n_p], o[2 * n_p:2 * n_p + na]
    f1, g1 = o[2 * n_p + na:2 * n_p + na + nf], o[2 * n_p + na + nf:]
    e0, e1 = _ends(maps, a0, nb, npi), _ends(maps, a1, nb, npi)
    wmax, sq, end_sq, frame_sq, apeak, end_peak, fpeak, gpeak = jnp.split(
        A, np.cumsum([k for _, k in _acc_rows(maps.sizes)])[:-1])
    A1 = jnp.concatenate([
        jnp.maximum(wmax, _hermite_max(w0, v0, w1, v1, dt)),
        sq + 0.5 * dt * (a0**2 + a1**2),
        end_sq + 0.5 * dt * (e0**2 + e1**2),
        frame_sq + 0.5 * dt * (fs**2 + f1**2),
        jnp.maximum(apeak, jnp.abs(a1)),
        jnp.maximum(end_peak, jnp.abs(e1)),
        jnp.maximum(fpeak, jnp.maximum(jnp.abs(fs), jnp.abs(f1))),
        jnp.maximum(gpeak, jnp.abs(g1)),
    ])
    return A1, o[:2 * n_p + na]


def _layout(maps):
    """Where a step's result ``[z_{k+1}; o_{k+1}; f_k]`` splits.

    Arguments:
        maps: the step maps.

    Returns:
        ``(N, n_o, split)``: the state size ``N = cols − 2 n_c n_nodes``, the outputs
        per step ``n_o = 2 n_p + n_body + n_pitch + n_frames + n_gap`` and the
        offsets splitting them into deflection, rate, accelerations, frames and air gaps.
    """
    n_p, nb, npi, nf, ng, nc = maps.sizes
    N = maps.shape[1] - nc * maps.xnodes.shape[-1] * 2
    return N, 2 * n_p + nb + npi + nf + ng, np.cumsum([n_p, n_p, nb + npi, nf])


def _inputs(maps, src, k, j):
    """Step ``k``'s profile inputs (``j``: its index in a block's own inputs).

    Arguments:
        maps: the step maps.
        src: ``("grid", G)``, ``("nodes", R)`` (every step), ``("local", R)`` (a
            block's steps) or ``("zeros", B)``.
        k, j: the step, globally and in its block.

    Returns:
        ``(n_c·n_nodes·2, B)``.
    """
    kind, data = src
    if kind == "grid":
        return grid_inputs(maps, data, k)
    if kind == "nodes":
        return jax.lax.dynamic_index_in_dim(data, k, 0, keepdims=False)
    if kind == "local":
        return jax.lax.dynamic_index_in_dim(data, j, 0, keepdims=False)
    return jnp.zeros((maps.shape[1] - _layout(maps)[0], data))


def _keep(ok, new, old):
    """``new`` where the step is real, ``old`` for a padded one.

    Arguments:
        ok: whether the step is real (traced boolean), or ``None``: no padding.
        new, old: pytrees of the same structure.

    Returns:
        ``where(ok, new, old)`` leaf by leaf.
    """
    if ok is None:
        return new
    return jax.tree_util.tree_map(lambda a, b: jnp.where(ok, a, b), new, old)


def _cross_step(maps, src, masked, histories):
    """The scan body of a crossing step, ``y = M_k [z_k; r_k] + m_k`` (eq. 2) and the
    accumulators of the module docstring.

    Arguments:
        maps: the step maps.
        src: the profile inputs (:func:`_inputs`).
        masked: padded steps may occur (their outputs and accumulators are dropped).
        histories: also return ``(w_{k+1}, a_{k+1})``.

    Returns:
        ``step(carry, (M_k, m_k, k, j, Δt_k, ok_k)) -> (carry, history)``, the carry
        ``(z, P, A)`` (:func:`_update`).
    """
    N, n_o, _ = _layout(maps)
    n_p, na = maps.sizes[0], maps.sizes[1] + maps.sizes[2]

    def step(carry, inp):
        z, P, A = carry
        M, m, k, j, dt, ok = inp
        y = M @ jnp.concatenate([z, _inputs(maps, src, k, j)]) + m[:, None]
        o1 = y[N:N + n_o]
        A1, P1 = _update(maps, A, P, o1, y[N + n_o:], dt)
        if masked:
            P1, A1 = _keep(ok, (P1, A1), (P, A))
        return (y[:N], P1, A1), ((o1[:n_p], o1[2 * n_p:2 * n_p + na]) if histories else None)

    return step


def _tail_parts(maps):
    """The tail map split into its beam and vehicle blocks (module docstring): with
    every contact off the beam, ``φ_i = 0``, the beam's rows read only ``(q, q̇)`` and
    the vehicle's only ``(Y, Ẏ, r)``.

    Arguments:
        maps: the step maps.

    Returns:
        ``(M_b, m_b, M_v, m_v)``: ``(2n + 2n_p, 2n)``, ``(2n + 2n_p,)``,
        ``(2n_v + n_o − 2n_p + n_f, 2n_v + n_c·n_nodes·2)`` and its constant.
    """
    N, n_o, _ = _layout(maps)
    n2, n_p = 2 * maps.n_modes, maps.sizes[0]
    rows_b = np.concatenate([np.arange(n2), N + np.arange(2 * n_p)])
    rows_v = np.concatenate([np.arange(n2, N), np.arange(N + 2 * n_p, maps.shape[0])])
    Mt, mt = maps.M_tail, maps.m_tail
    return Mt[rows_b][:, :n2], mt[rows_b], Mt[rows_v][:, n2:], mt[rows_v]


def _tail_step(maps, src, masked, histories):
    """The scan body of a tail step on the split map: ``[q, q̇, w, ẇ]⁺ = M_b [q; q̇] + m_b``
    and ``[Y, Ẏ, a, f, gap, f_k]⁺ = M_v [Y; Ẏ; r_k] + m_v`` (:func:`_tail_parts`).

    Arguments:
        maps, src, masked, histories: as :func:`_cross_step`.

    Returns:
        ``step(carry, (k, j, Δt, ok)) -> (carry, history)``, the state carried as
        ``((q, q̇), (Y, Ẏ))``.
    """
    N, n_o, _ = _layout(maps)
    n_p, na = maps.sizes[0], maps.sizes[1] + maps.sizes[2]
    n2 = 2 * maps.n_modes
    Mb, mb, Mv, mv = _tail_parts(maps)
    nv2, n_rest = N - n2, n_o - 2 * n_p

    def step(carry, inp):
        (zb, zv), P, A = carry
        k, j, dt, ok = inp
        yb = Mb @ zb + mb[:, None]
        yv = Mv @ jnp.concatenate([zv, _inputs(maps, src, k, j)]) + mv[:, None]
        o1 = jnp.concatenate([yb[n2:], yv[nv2:nv2 + n_rest]])
        A1, P1 = _update(maps, A, P, o1, yv[nv2 + n_rest:], dt)
        new = ((yb[:n2], yv[:nv2]), P1, A1)
        if masked:
            new = _keep(ok, new, carry)
        return new, ((o1[:n_p], o1[2 * n_p:2 * n_p + na]) if histories else None)

    return step


def _local(src, offsets, x):
    """A block's own inputs when the profiles are evaluated at the nodes block by block.

    Arguments:
        src: the profile inputs; ``("profiles", p)`` is evaluated here.
        offsets: contact offsets (m).
        x: the block's nodes, ``(S, n_nodes)``.

    Returns:
        ``("local", R)`` with ``R`` ``(S, n_c·n_nodes·2, B)``, or ``src`` unchanged.
    """
    if src[0] != "profiles":
        return src
    return "local", node_inputs_batch(x, offsets, src[1])


def _scan_parts(make_step, carry, src, xs, parted):
    """``lax.scan`` of ``make_step(src)`` over ``xs``; for a batch in parts (the
    carry and the inputs with a leading part axis), one scan per part, one after
    the other (``lax.map``).

    Arguments:
        make_step: inputs ``->`` scan body.
        carry: the carry (per part: a leading part axis).
        src: the profile inputs (per part: data with a leading part axis).
        xs: the scanned per-step values, shared by the parts.
        parted: whether the batch is in parts.

    Returns:
        ``(carry, history)``.
    """
    if not parted:
        return jax.lax.scan(make_step(src), carry, xs)
    kind, data = src
    return jax.lax.map(lambda cd: jax.lax.scan(make_step((kind, cd[1])), cd[0], xs), (carry, data))


def _crossing(maps: StepMaps, carry, src, histories, parted):
    """The crossing's steps: one scan over whole maps, or a scan over blocks that
    builds each block's maps (:func:`~.maps._step_maps`) and scans its steps (padded
    steps masked), for every part of the batch.

    Arguments:
        maps: the step maps.
        carry: the carry at ``t = 0`` (:func:`_init`).
        src: the profile inputs.
        histories: also return the histories.
        parted: the batch is in parts (:func:`_scan_parts`).

    Returns:
        ``(carry, history)`` (history ``(K, …)`` or ``None``).
    """
    K = maps.n_cross
    ks = jnp.arange(K)
    if not maps.blocked:
        make = lambda s: _cross_step(maps, _local(s, maps.offsets, maps.xnodes[:K]), False, histories)  # noqa: E731
        return _scan_parts(make, carry, src, (maps.M, maps.m, ks, ks, maps.dts[:K], ks), parted)
    bx, bon, bh = maps.blocks
    nb, Kb = bh.shape
    idx = np.arange(nb * Kb)
    kk, ok = np.minimum(idx, K - 1).reshape(nb, Kb), (idx < K).reshape(nb, Kb)

    def block(carry, blk):
        x, on, h, k, valid = blk
        M, m = _step_maps(maps.builder, x, on, h)
        make = lambda s: _cross_step(maps, _local(s, maps.offsets, x), True, histories)  # noqa: E731
        return _scan_parts(make, carry, src, (M, m, k, jnp.arange(Kb), h, valid), parted)

    carry, hist = jax.lax.scan(block, carry, (bx, bon, bh, jnp.asarray(kk), jnp.asarray(ok)))
    if histories:
        hist = jax.tree_util.tree_map(lambda a: a.reshape((nb * Kb,) + a.shape[2:])[:K], hist)
    return carry, hist


def _tail(maps: StepMaps, carry, src, histories, parted):
    """The tail's steps on the split map; with profiles evaluated block by block,
    in blocks of the crossing's length.

    Arguments: as :func:`_crossing` (the carry at the crossing's end).

    Returns:
        ``(carry, history)``.
    """
    K, nt = maps.n_cross, maps.n_tail
    n2 = 2 * maps.n_modes
    z = carry[0]
    carry = ((z[..., :n2, :], z[..., n2:, :]),) + tuple(carry[1:])
    ks = K + jnp.arange(nt)
    dts = maps.dts[K:]
    if src[0] != "profiles" or not maps.blocked:
        make = lambda s: _tail_step(maps, _local(s, maps.offsets, maps.xnodes[K:]), False, histories)  # noqa: E731
        carry, hist = _scan_parts(make, carry, src, (ks, ks - K, dts, ks), parted)
    else:
        Kb = maps.blocks[2].shape[1]
        nb = -(-nt // Kb)
        idx = np.arange(nb * Kb)
        kk = jnp.asarray(K + np.minimum(idx, nt - 1)).reshape(nb, Kb)
        ok = jnp.asarray(idx < nt).reshape(nb, Kb)
        dtb = jnp.where(ok, jnp.concatenate([dts, jnp.zeros(nb * Kb - nt)]).reshape(nb, Kb), 0.0)

        def block(carry, blk):
            k, dt, valid = blk
            make = lambda s: _tail_step(maps, _local(s, maps.offsets, maps.xnodes[k]), True, histories)  # noqa: E731
            return _scan_parts(make, carry, src, (k, jnp.arange(Kb), dt, valid), parted)

        carry, hist = jax.lax.scan(block, carry, (kk, dtb, ok))
        if histories:
            hist = jax.tree_util.tree_map(lambda a: a.reshape((nb * Kb,) + a.shape[2:])[:nt], hist)
    zb, zv = carry[0]
    return (jnp.concatenate([zb, zv], -2),) + tuple(carry[1:]), hist


def _init(maps: StepMaps, src, B: int):
    """The carry at ``t = 0``: zero state, the outputs there
    (``o = o_start + Ho_start r_0``) and the accumulators.

    Arguments:
        maps: the step maps.
        src: the profile inputs.
        B: batch size.

    Returns:
        ``(z, P, A)`` (:func:`_update`).
    """
    n_p, nb, npi, nf, ng, nc = maps.sizes
    N, n_o, split = _layout(maps)
    src0 = _local(src, maps.offsets, maps.xnodes[:1])
    o0 = maps.o_start[:, None] + maps.Ho_start @ _inputs(maps, src0, 0, 0)
    w, v, a, f, g = jnp.split(o0, split)
    A0 = jnp.concatenate([jnp.full((n_p, B), -jnp.inf), jnp.zeros((nb + npi + 2 * nb + nf, B)), jnp.abs(a),
                          jnp.abs(_ends(maps, a, nb, npi)), jnp.abs(f), jnp.abs(g)])
    return jnp.zeros((N, B)), o0[:2 * n_p + nb + npi], A0


def _unpack(maps, A):
    """The accumulators as the dict :func:`~.run._finish` reads (``end_*``: ``(n_bodies, B, 2)``)."""
    acc, r = {}, 0
    nb = maps.sizes[1]
    for name, k in _acc_rows(maps.sizes):
        a = A[..., r:r + k, :]
        if name.startswith("end_"):
            a = jnp.moveaxis(a.reshape(a.shape[:-2] + (nb, 2, a.shape[-1])), -2, -1)
        acc[name] = a
        r += k
    return acc


def integrate_steps(maps: StepMaps, src, B: int, histories: bool, parted: bool = False):
    """Every step of the run with the accumulators of the module docstring.

    Arguments:
        maps: the step maps (whole or in blocks).
        src: the profile inputs (see :func:`_inputs`; ``("profiles", p)``: the
            batch of profiles, evaluated at the nodes block by block).
        B: batch size (of one part).
        histories: also return the deflection and accelerations at every step end.
        parted: the batch is in parts: ``src``'s data has a leading part axis, and
            so do the results (each part runs through every block in turn).

    Returns:
        ``(acc, first, hist)``: the accumulators (dict, with ``finite``), the
        outputs at ``t = 0`` (deflection, accelerations) and the histories ``(K', …)``
        (or ``None``).
    """
    n_p = maps.sizes[0]
    if parted:
        kind, data = src
        carry = jax.lax.map(lambda d: _init(maps, (kind, d), B), data)
    else:
        carry = _init(maps, src, B)
    w_prev, a_prev = carry[1][..., :n_p, :], carry[1][..., 2 * n_p:, :]
    carry, h_cross = _crossing(maps, carry, src, histories, parted)
    hist = h_cross
    if maps.n_tail:
        carry, h_tail = _tail(maps, carry, src, histories, parted)
        if histories:
            hist = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a, b]), h_cross, h_tail)
    zT, acc = carry[0], _unpack(maps, carry[-1])
    acc["finite"] = jnp.all(jnp.isfinite(zT), -2) & jnp.all(jnp.isfinite(acc["wmax"]), -2) & \
        jnp.all(jnp.isfinite(acc["sq"]), -2)
    return acc, (w_prev, a_prev), hist
