r"""One crossing, or a batch of them, with step maps: the profile inputs, the scan
of eq. (2) and the metrics accumulated in it.

The run is a ``lax.scan`` of ``[z_{k+1}; o_{k+1}; f_k] = M_k [z_k; r_k] + m_k``
(:mod:`.maps`, :mod:`.scan`), with the batch as the last (contiguous) dimension.
Instead of histories it accumulates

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

Memory: whole maps are built once and shared by every batch; maps in blocks
(:mod:`.blocks`) are built inside each run, block by block. A batch whose profile
inputs exceed :data:`~.blocks.INPUT_BUDGET_BYTES` runs in parts, one after the
other (:func:`run_batch`).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from ...model.guideway import AbstractGuideway
from ...model.irregularity import CosineSum, PeriodicProfile, Smooth
from ...outputs.metrics import METRICS, channel_metrics, dynamic_amplification, rms_from_integral
from .blocks import batch_split
from .inputs import fft_ready, profile_inputs, profile_inputs_batch
from .maps import StepMaps, build_maps
from .plan import StepPlan
from .scan import _hermite_max, integrate_steps  # noqa: F401  (_hermite_max: re-exported)

__all__ = ["run_maps", "run_batch", "run_smooth", "run_fast", "FAST_METRICS"]

FAST_METRICS = tuple(METRICS)
"""The metrics a run returns for a vehicle with a body (the names of
:data:`~maglev_jax.outputs.metrics.METRICS`); without a body, the deflection ones."""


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


def _integrate(maps: StepMaps, source, B: int, histories: bool):
    """The scan of eq. (2) with the batch as the last (contiguous) dimension.

    Arguments:
        maps: the step maps.
        source: the profile inputs (:func:`~.scan.integrate_steps`).
        B: batch size.
        histories: also return the histories of :func:`run_fast`.

    Returns:
        The metrics dict, every entry with a trailing batch axis.
    """
    nb, npi = maps.sizes[1], maps.sizes[2]
    Kp = maps.dts.shape[0]
    acc, (w_prev, a_prev), hist = integrate_steps(maps, source, B, histories)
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
    """Integrate one crossing with step maps; see :func:`run_fast`.

    Under ``jax.vmap`` over the irregularity the maps stay shared (unbatched);
    :func:`run_batch` lays a batch out more efficiently.

    Arguments:
        maps: :class:`~.maps.StepMaps` from :func:`~.maps.build_maps` (whole or in blocks).
        irregularity: the profile (``None``: smooth).
        histories: as :func:`run_fast`.

    Returns:
        The metrics of :func:`run_fast`.
    """
    if irregularity is None or isinstance(irregularity, Smooth):
        src = ("zeros", 1)
    else:
        R = profile_inputs(maps, irregularity)
        src = ("nodes", R.reshape(R.shape[0], -1, 1))
    out = _integrate(maps, src, 1, histories)
    return jax.tree_util.tree_map(lambda a: a[..., 0], out)


def _harmonics(profile) -> int:
    """Terms a sum-of-harmonics profile evaluates at every point (1 for any other)."""
    if isinstance(profile, PeriodicProfile):
        return int(profile.coef_re.shape[-1])
    if isinstance(profile, CosineSum):
        return int(profile.amplitudes.shape[-1])
    return 1


def _input_bytes(maps: StepMaps, profiles) -> float:
    """Bytes of one run's profile inputs and their sampling's temporaries: for the
    FFT grid three arrays of ``(n_nodes − 1) · 2 · N_fft`` numbers (spectra, samples,
    the batch-last grid), else the ``K' · n_c · n_nodes`` points' two values and, for a
    sum of ``n_h`` harmonics evaluated at them, its four temporaries of ``n_h`` terms
    per point (phase, cosine, sine, product)."""
    one = jax.tree_util.tree_map(lambda a: a[0], profiles)
    item = jnp.zeros(()).dtype.itemsize
    nn = maps.xnodes.shape[-1]
    if fft_ready(maps, one):
        return 3.0 * (nn - 1) * 2 * (one.period / maps.grid[0]) * item
    points = maps.dts.shape[0] * maps.sizes[-1] * nn
    n_h = _harmonics(one)
    return float(points * (2 + (4 * n_h if n_h > 1 else 0)) * item)


def _batch_first(out):
    return jax.tree_util.tree_map(lambda a: jnp.moveaxis(a, -1, 0), out)


def _run_part(maps: StepMaps, profiles, histories: bool):
    """:func:`run_batch` for one part of a batch (batch first)."""
    B = jax.tree_util.tree_leaves(profiles)[0].shape[0]
    src = profile_inputs_batch(maps, profiles, lazy=maps.blocked)
    return _batch_first(_integrate(maps, src, B, histories))


def _run_blocked_parts(maps: StepMaps, parts, part: int):
    """:func:`run_batch` over maps in blocks for a batch in parts (leading part
    axis): every block's maps are built once and run for each part in turn.

    Returns:
        The metrics, ``(n_parts, part, …)``.
    """
    kind = "grid" if fft_ready(maps, jax.tree_util.tree_map(lambda a: a[0, 0], parts)) else "profiles"
    data = jax.lax.map(lambda p: profile_inputs_batch(maps, p)[1], parts) if kind == "grid" else parts
    acc, _, _ = integrate_steps(maps, (kind, data), part, False, parted=True)
    return jax.vmap(lambda a: _batch_first(_finish(maps, a, part)))(acc)


def run_batch(maps: StepMaps, profiles, *, histories: bool = False, input_budget: float | None = None):
    """Integrate a batch of crossings, one per profile, with shared step maps.

    A batch whose profile inputs exceed ``input_budget`` (:func:`~.blocks.batch_split`:
    nearly equal parts) runs in parts, one after the other, so that the
    inputs of one part stay in the processor's cache: over whole maps each part
    is sampled and run in turn (``lax.map``); over maps in blocks every block's
    maps are built once and the parts run through them in turn.

    Arguments:
        maps: :class:`~.maps.StepMaps` from :func:`~.maps.build_maps`.
        profiles: a batch of profiles (an ``Irregularity`` pytree whose leaves
            have a leading batch axis, e.g. ``jax.vmap(generator)(keys)``).
        histories: as :func:`run_fast` (the batch then runs in one part).
        input_budget: bytes for the profile inputs of one part (default
            :data:`~.blocks.INPUT_BUDGET_BYTES`).

    Returns:
        The metrics of :func:`run_fast`, each with a leading batch axis
        (histories: batch first, then time).
    """
    B = jax.tree_util.tree_leaves(profiles)[0].shape[0]
    part = B if histories else batch_split(B, _input_bytes(maps, profiles), input_budget)
    if part >= B:
        return _run_part(maps, profiles, histories)
    n = math.ceil(B / part)
    pad = n * part - B
    parts = jax.tree_util.tree_map(
        lambda a: jnp.concatenate([a, jnp.broadcast_to(a[-1:], (pad,) + a.shape[1:])]).reshape((n, part) + a.shape[1:]),
        profiles)
    if maps.blocked:
        out = _run_blocked_parts(maps, parts, part)
    else:
        out = jax.lax.map(lambda p: _run_part(maps, p, False), parts)
    return jax.tree_util.tree_map(lambda a: a.reshape((n * part,) + a.shape[2:])[:B], out)


def run_smooth(maps: StepMaps, n: int, *, histories: bool = False):
    """:func:`run_batch` for ``n`` crossings of the smooth guideway (all alike).

    Arguments:
        maps: :class:`~.maps.StepMaps` from :func:`~.maps.build_maps`.
        n: batch size (static).
        histories: as :func:`run_fast`.

    Returns:
        The metrics of :func:`run_fast`, each with a leading batch axis of ``n``.
    """
    return _batch_first(_integrate(maps, ("zeros", n), n, histories))


def run_fast(guideway: AbstractGuideway, vehicle, speed, irregularity=None, *, tail_s: float = 0.5, probes=None,
             dx: float | None = None, plan: StepPlan | None = None, method: str = "gl6", histories: bool = False,
             blocks="auto", budget: float | None = None):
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
        blocks, budget: whole step maps or maps in blocks (:func:`~.maps.build_maps`,
            :mod:`.blocks`; default: whole maps when they fit the budget).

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
                      irregularity=irregularity, blocks=blocks, budget=budget)
    return run_maps(maps, irregularity, histories=histories)
