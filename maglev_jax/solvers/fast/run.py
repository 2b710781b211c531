r"""One crossing, or a batch of them, with prebuilt step maps: the profile inputs,
the scan of eq. (2) and the metrics accumulated in it.

The run is a ``lax.scan`` of ``[z_{k+1}; o_{k+1}; f_k] = M_k [z_k; r_k] + m_k``
(:mod:`.maps`), with the batch as the last (contiguous) dimension. Instead of
histories it accumulates

* the maximum deflection at each probe, refined inside every step by the cubic
  Hermite interpolant of ``w = φ(x_p) q`` and ``ẇ = φ(x_p) q̇`` (error ``O(Δt⁴)``);
* ``∫ a² dt`` of the car-body heave and pitch accelerations, the car-end
  accelerations (:func:`~maglev_jax.outputs.response.car_end_accel`) and the frame
  accelerations, by the trapezoidal rule on the step nodes (with the one-sided
  limits of the frames at the jumps);
* the peak absolute accelerations and air-gap variation at the step nodes;

and finishes them with the formulas the adaptive solver's metrics use
(:func:`~maglev_jax.outputs.metrics.channel_metrics`): the same names, units and
equations (the RMS values, the ride index of eq. (30), the DAF of eq. (31)).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ...model.guideway import AbstractGuideway
from ...model.irregularity import PeriodicProfile, Smooth
from ...outputs.metrics import METRICS, channel_metrics, dynamic_amplification, rms_from_integral
from ...outputs.response import car_end_accel
from .maps import StepMaps, build_maps
from .plan import StepPlan

__all__ = ["run_maps", "run_batch", "run_smooth", "run_fast", "FAST_METRICS"]

FAST_METRICS = tuple(METRICS)
"""The metrics a run returns for a vehicle with a body (the names of
:data:`~maglev_jax.outputs.metrics.METRICS`); without a body, the deflection ones."""


def _fft_ready(maps, irregularity):
    """Whether the profile can be sampled at every node by FFT.

    Arguments:
        maps: the step maps.
        irregularity: the profile.

    Returns:
        ``True`` for a uniform plan and a :class:`PeriodicProfile` whose period is
        a whole number of steps covering every node and whose harmonics the FFT
        grid resolves.
    """
    if maps.grid is None or not isinstance(irregularity, PeriodicProfile):
        return False
    h, _, k_off = maps.grid
    n_fft = irregularity.period / h
    if abs(n_fft - round(n_fft)) > 1e-9 * n_fft:
        return False
    need = maps.dts.shape[0] + max(k_off) + 1
    m_hi = irregularity.m0 + irregularity.coef_re.shape[-1] - 1
    return round(n_fft) >= need and 2 * m_hi < round(n_fft)


def _profile_on_plan(maps, profile: PeriodicProfile):
    """The profile at every node of a uniform plan, by one inverse FFT per distinct
    node fraction (contact ``i`` at node ``x`` reads ``h(x − d_i)``, ``d_i`` a whole
    number of steps).

    Arguments:
        maps: the step maps (uniform plan).
        profile: a :class:`PeriodicProfile` (:func:`_fft_ready`).

    Returns:
        ``(h, h')`` at every node of every step and contact, ``(K', n_c, n_nodes, 2)``.
    """
    h, fr, k_off = maps.grid
    Kp = maps.dts.shape[0]
    k_max = max(k_off)
    n_fft = int(round(profile.period / h))
    need = Kp + k_max + 1
    grids = [jnp.stack(profile.on_grid((f - k_max) * h, n_fft, need), -1) for f in fr[:-1]]  # (need, 2) each
    per_contact = []
    for kc in k_off:  # node fraction 1 is the next step's 0
        j0 = k_max - kc
        nodes = [g[j0:j0 + Kp] for g in grids] + [grids[0][j0 + 1:j0 + 1 + Kp]]
        per_contact.append(jnp.stack(nodes, 1))  # (K', nn, 2)
    return jnp.stack(per_contact, 1)


def _profile_inputs(maps, irregularity):
    """Profile inputs of one run, ``h(x − d_i)`` and ``h'(x − d_i)`` at every node.

    Arguments:
        maps: the step maps.
        irregularity: the profile (smooth: zeros; FFT-ready: :func:`_profile_on_plan`).

    Returns:
        ``(K', n_c, n_nodes, 2)`` (contact, node, ``h``/``h'``).
    """
    nn = maps.xnodes.shape[-1]
    nc = maps.sizes[-1]
    if isinstance(irregularity, Smooth):
        return jnp.zeros((maps.dts.shape[0], nc, nn, 2))
    if _fft_ready(maps, irregularity):
        return _profile_on_plan(maps, irregularity)
    hh, dh = irregularity(maps.xnodes[..., None] - maps.offsets)  # (K', nn, nc)
    return jnp.moveaxis(jnp.stack([hh, dh], -1), 2, 1)  # (K', nc, nn, 2), contact-major


def _profile_inputs_batch(maps, profiles):
    """Profile inputs of a batch of runs, batch last.

    For :class:`PeriodicProfile` realizations on a uniform plan, the inverse FFTs
    of the whole batch are laid out once, ``(need, n_nodes − 1, 2, B)`` with the
    batch contiguous, and each step slices its inputs out of it inside the scan
    (no per-step array of every input is built); otherwise each realization is
    evaluated at the nodes and transposed to ``(K', n_nodes·2n_c, B)``.

    Arguments:
        maps: the step maps.
        profiles: the batch of profiles (leading batch axis on every leaf).

    Returns:
        ``("grid", G)`` or ``("nodes", R)``.
    """
    Kp = maps.dts.shape[0]
    one = jax.tree_util.tree_map(lambda a: a[0], profiles)
    if not _fft_ready(maps, one):
        R = jax.vmap(lambda p: _profile_inputs(maps, p))(profiles)  # (B, K', nc, nn, 2)
        return "nodes", jnp.moveaxis(R.reshape(R.shape[0], Kp, -1), 0, -1)
    h, fr, k_off = maps.grid
    k_max = max(k_off)
    n_fft = int(round(one.period / h))
    need = Kp + k_max + 1
    grid = jax.vmap(lambda p: jnp.stack([jnp.stack(p.on_grid((f - k_max) * h, n_fft, need)) for f in fr[:-1]]))
    G = jnp.moveaxis(grid(profiles), 0, -1)  # (nn−1, 2, need, B)
    return "grid", jnp.moveaxis(G, 2, 0)  # (need, nn−1, 2, B)


def _grid_inputs(maps, G, k):
    """Step ``k``'s profile inputs sliced from the FFT grid.

    Arguments:
        maps: the step maps (uniform plan).
        G: the grid of :func:`_profile_inputs_batch`, ``(need, n_nodes − 1, 2, B)``.
        k: the step (traced).

    Returns:
        ``(n_c·n_nodes·2, B)``, contact-major.
    """
    _, _, k_off = maps.grid
    k_max = max(k_off)
    cols = []
    for kc in k_off:
        blk = jax.lax.dynamic_slice_in_dim(G, k + (k_max - kc), 2, axis=0)  # (2, nn−1, 2, B)
        B = blk.shape[-1]
        cols += [blk[0].reshape(-1, B), blk[1, 0]]  # nodes 0 … nn−2, then the next step's node 0
    return jnp.concatenate(cols, 0)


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


def _scan(maps: StepMaps, inputs, xs_r, B, histories: bool):
    """The scan of eq. (2) with the accumulators of the module docstring.

    Arguments:
        maps: the step maps.
        inputs: step ``k``'s scanned profile data ``->`` its inputs ``(n_c·n_nodes·2, B)``.
        xs_r: the scanned profile data.
        B: batch size.
        histories: also return the deflection and accelerations at every step end.

    Returns:
        ``(acc, first, hist)``: the accumulators (dict), the outputs at ``t = 0``
        (deflection, accelerations) and the histories (or ``None``).
    """
    n_p, nb, npi, nf, ng, nc = maps.sizes
    N = maps.M.shape[-1] - nc * maps.xnodes.shape[-1] * 2
    n_o = 2 * n_p + nb + npi + nf + ng
    split = np.cumsum([n_p, n_p, nb + npi, nf])
    o0 = maps.o_start[:, None] + maps.Ho_start @ inputs(xs_r[0])
    w_prev, v_prev, a_prev, f_prev, g_prev = jnp.split(o0, split)
    e_prev = _car_ends(maps, a_prev, nb, npi)

    def step(carry, inp):
        z, w0, v0, a0, e0, acc = carry
        M, m, r_k, dt = inp
        y = M @ jnp.concatenate([z, inputs(r_k)]) + m[:, None]
        z1, o1, fs = y[:N], y[N:N + n_o], y[N + n_o:]
        w1, v1, a1, f1, g1 = jnp.split(o1, split)
        e1 = _car_ends(maps, a1, nb, npi)
        acc = {
            "wmax": jnp.maximum(acc["wmax"], _hermite_max(w0, v0, w1, v1, dt)),
            "sq": acc["sq"] + 0.5 * dt * (a0**2 + a1**2),
            "end_sq": acc["end_sq"] + 0.5 * dt * (e0**2 + e1**2),
            "frame_sq": acc["frame_sq"] + 0.5 * dt * (fs**2 + f1**2),
            "apeak": jnp.maximum(acc["apeak"], jnp.abs(a1)),
            "end_peak": jnp.maximum(acc["end_peak"], jnp.abs(e1)),
            "fpeak": jnp.maximum(acc["fpeak"], jnp.maximum(jnp.abs(fs), jnp.abs(f1))),
            "gpeak": jnp.maximum(acc["gpeak"], jnp.abs(g1)),
        }
        return (z1, w1, v1, a1, e1, acc), ((w1, a1) if histories else None)

    acc0 = {"wmax": jnp.full((n_p, B), -jnp.inf), "sq": jnp.zeros((nb + npi, B)), "end_sq": jnp.zeros_like(e_prev),
            "frame_sq": jnp.zeros((nf, B)), "apeak": jnp.abs(a_prev), "end_peak": jnp.abs(e_prev),
            "fpeak": jnp.abs(f_prev), "gpeak": jnp.abs(g_prev)}
    init = (jnp.zeros((N, B)), w_prev, v_prev, a_prev, e_prev, acc0)
    (zT, _, _, _, _, acc), hist = jax.lax.scan(step, init, (maps.M, maps.m, xs_r, maps.dts))
    acc["finite"] = jnp.all(jnp.isfinite(zT), 0) & jnp.all(jnp.isfinite(acc["wmax"]), 0) & \
        jnp.all(jnp.isfinite(acc["sq"]), 0)
    return acc, (w_prev, a_prev), hist


def _finish(maps: StepMaps, acc, B):
    """The metrics of :func:`run_fast` from the accumulators, by the shared formulas
    of :mod:`maglev_jax.outputs.metrics`: RMS ``sqrt(∫ a² dt / T)`` over the window
    ``T = Σ Δt``, the ride index of eq. (30), the DAF of eq. (31).

    Arguments:
        maps: the step maps.
        acc: the accumulators of :func:`_scan` (batch last).
        B: batch size.

    Returns:
        The metrics dict, every entry with a trailing batch axis.
    """
    n_p, nb, npi, nf, ng, nc = maps.sizes
    T = jnp.sum(maps.dts)
    wmax = acc["wmax"]
    static = maps.static[:, None]
    out = {"max_deflection_m": wmax, "static_deflection_m": jnp.broadcast_to(static, wmax.shape),
           "daf": dynamic_amplification(wmax, static), "n_steps": jnp.full((B,), maps.dts.shape[0])}
    if nb:
        per_end = lambda e: jnp.moveaxis(e, -1, 1).reshape(2 * nb, B)  # noqa: E731  (body, end) channels
        # every RMS from one division by T: heave and pitch, car ends, frames
        cut = np.cumsum([nb, npi, 2 * nb])
        body_rms, th_rms, end_rms, frame_rms = jnp.split(
            rms_from_integral(jnp.concatenate([acc["sq"], per_end(acc["end_sq"]), acc["frame_sq"]]), T), cut)
        th_rms = th_rms if npi else jnp.zeros((nb, B))
        out.update(channel_metrics(
            body_rms=body_rms, pitch_rms=th_rms, lever_arms=maps.lever_arms, body_peak=acc["apeak"][:nb],
            end_rms=end_rms, end_peak=per_end(acc["end_peak"]), frame_rms=frame_rms if nf else None,
            frame_peak=acc["fpeak"] if nf else None, gap_peak=acc["gpeak"]))
        out["pitch_accel_rms"] = th_rms  # former name, per body
    out["success"] = acc["finite"]
    return out


def _integrate(maps: StepMaps, source, histories: bool):
    """The scan of eq. (2) with the batch as the last (contiguous) dimension.

    Arguments:
        maps: the step maps.
        source: ``("nodes", R)`` with the profile inputs ``(K', n_nodes·2n_c, B)``
            (node-major, then ``h``/``h'``, then contact), or ``("grid", G)``
            (see :func:`_profile_inputs_batch`).
        histories: also return the histories of :func:`run_fast`.

    Returns:
        The metrics dict, every entry with a trailing batch axis.
    """
    n_p, nb, npi, nf, ng, nc = maps.sizes
    Kp = maps.dts.shape[0]
    kind, data = source
    B = data.shape[-1]
    if kind == "grid":
        inputs = lambda k: _grid_inputs(maps, data, k)  # noqa: E731
        xs_r = jnp.arange(Kp)
    else:
        inputs = lambda r: r  # noqa: E731
        xs_r = data
    acc, (w_prev, a_prev), hist = _scan(maps, inputs, xs_r, B, histories)
    out = _finish(maps, acc, B)
    if histories:
        w_hist, a_hist = hist  # (K', n_p, B), (K', n_acc, B)
        out["t"] = jnp.broadcast_to(jnp.concatenate([jnp.zeros(1), jnp.cumsum(maps.dts)])[:, None], (Kp + 1, B))
        out["deflection"] = jnp.concatenate([w_prev[None], w_hist])
        if nb:
            a_all = jnp.concatenate([a_prev[None], a_hist])
            out["car_body_accel"] = a_all[:, :nb]
            out["pitch_accel"] = a_all[:, nb:] if npi else jnp.zeros_like(a_all[:, :nb])
    return out


def run_maps(maps: StepMaps, irregularity=None, *, histories: bool = False):
    """Integrate one crossing with prebuilt step maps; see :func:`run_fast`.

    Under ``jax.vmap`` over the irregularity the maps stay shared (unbatched);
    :func:`run_batch` lays a batch out more efficiently.

    Arguments:
        maps: :class:`~.maps.StepMaps` from :func:`~.maps.build_maps`.
        irregularity: the profile (``None``: smooth).
        histories: as :func:`run_fast`.

    Returns:
        The metrics of :func:`run_fast`.
    """
    irregularity = Smooth() if irregularity is None else irregularity
    R = _profile_inputs(maps, irregularity)
    out = _integrate(maps, ("nodes", R.reshape(R.shape[0], -1, 1)), histories)
    return jax.tree_util.tree_map(lambda a: a[..., 0], out)


def run_batch(maps: StepMaps, profiles, *, histories: bool = False):
    """Integrate a batch of crossings, one per profile, with shared step maps.

    Arguments:
        maps: :class:`~.maps.StepMaps` from :func:`~.maps.build_maps`.
        profiles: a batch of profiles (an ``Irregularity`` pytree whose leaves
            have a leading batch axis, e.g. ``jax.vmap(generator)(keys)``).
        histories: as :func:`run_fast`.

    Returns:
        The metrics of :func:`run_fast`, each with a leading batch axis
        (histories: batch first, then time).
    """
    out = _integrate(maps, _profile_inputs_batch(maps, profiles), histories)
    return jax.tree_util.tree_map(lambda a: jnp.moveaxis(a, -1, 0), out)


def run_smooth(maps: StepMaps, n: int, *, histories: bool = False):
    """:func:`run_batch` for ``n`` crossings of the smooth guideway (all alike).

    Arguments:
        maps: :class:`~.maps.StepMaps` from :func:`~.maps.build_maps`.
        n: batch size (static).
        histories: as :func:`run_fast`.

    Returns:
        The metrics of :func:`run_fast`, each with a leading batch axis of ``n``.
    """
    nn = maps.xnodes.shape[-1]
    nc = maps.sizes[-1]
    out = _integrate(maps, ("nodes", jnp.zeros((maps.dts.shape[0], nc * nn * 2, n))), histories)
    return jax.tree_util.tree_map(lambda a: jnp.moveaxis(a, -1, 0), out)


def run_fast(guideway: AbstractGuideway, vehicle, speed, irregularity=None, *, tail_s: float = 0.5, probes=None,
             dx: float | None = None, plan: StepPlan | None = None, method: str = "gl6", histories: bool = False):
    r"""One crossing by fixed Runge–Kutta steps in position; the study's metrics.

    Arguments:
        guideway: any guideway with concrete geometry.
        vehicle: :class:`~maglev_jax.model.vehicle.MaglevCar`, ``SprungMass``,
            ``MovingForces`` or an assembled system, with a linear levitation law.
        speed: ``V`` (m/s); may be traced (then pass ``plan``).
        irregularity: the profile ``h`` (``None``: smooth). Under ``jax.vmap`` over
            realizations the step maps are built once and shared.
        tail_s: free-vibration tail (s), >= 0, concrete.
        probes: deflection probes (m); default each midspan.
        dx: largest position step (m); default :func:`~.plan.default_dx` at ``speed``.
        plan: a :class:`~.plan.StepPlan` (overrides ``dx``), e.g. one shared by a
            sweep over speeds up to its ``max_speed``.
        method: ``"gl6"`` (default: Gauss–Legendre collocation, order 6,
            A-stable, the step not limited by the highest beam mode; its maps cost
            a linear solve per step to build), ``"rk6"`` (Butcher's explicit
            sixth-order method, ``ω_max Δt <= 0.5``) or ``"rk4"``.
        histories: also return ``t`` and, at every step node, ``deflection``
            ``(K'+1, n_p)``, ``car_body_accel`` and ``pitch_accel`` ``(K'+1, n_bodies)``.

    Returns:
        Dict: ``max_deflection_m`` ``(n_p,)``, ``static_deflection_m`` ``(n_p,)``,
        ``daf`` ``(n_p,)``; for a vehicle with a body, every ride metric of
        :data:`~maglev_jax.outputs.metrics.METRICS` (``ride_index``,
        ``car_body_accel_rms_m_s2``, ``car_body_accel_peak_m_s2``,
        ``car_body_accel_peak_g``, ``car_end_accel_*``, ``pitch_accel_rms_rad_s2``,
        ``frame_accel_*`` (NaN without frames), ``air_gap_variation_peak_m``: the
        keys and formulas of :func:`~maglev_jax.outputs.metrics.ride_metrics`) and
        ``pitch_accel_rms`` (the former name: RMS pitch acceleration per body,
        ``(n_bodies,)``); ``n_steps``; ``success`` (the state stayed finite to the end).

    Raises:
        NonlinearVehicleError: for a nonlinear levitation law (use the adaptive
            solver, :func:`~maglev_jax.solvers.adaptive.simulate`).
    """
    maps = build_maps(guideway, vehicle, speed, tail_s=tail_s, probes=probes, dx=dx, plan=plan, method=method,
                      irregularity=irregularity)
    return run_maps(maps, irregularity, histories=histories)
