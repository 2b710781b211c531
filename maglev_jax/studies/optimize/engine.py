r"""The engines that evaluate the ride objective, and the fast engine's share of it.

Two engines integrate the runs of :class:`~maglev_jax.studies.optimize.objective.RideObjective`
(:data:`ENGINES`; ``engine=None`` picks ``"fast"`` for a linear vehicle and
``"diffrax"`` for a nonlinear levitation law, which the fast engine refuses):

* ``"fast"``: :mod:`maglev_jax.solvers.fast`. The step plan is fixed once from
  the concrete geometry, the speed and the window (:class:`FastEngine`, static);
  each evaluation of the objective builds the step maps of the design (a pytree
  of the traced suspension parameters, so ``jax.grad`` and ``jax.jvp`` go
  through them) and runs all ``K`` profiles through them as one batch
  (:func:`~maglev_jax.solvers.fast.run_batch`). On a uniform plan (the paper's
  car and guideway) the rough profiles are
  :func:`~maglev_jax.model.irregularity.periodic_profile` realizations on the
  harmonics of a period of a whole number of steps, sampled exactly by FFT — the
  profiles of a Monte Carlo study on the fast engine
  (:func:`~maglev_jax.studies.montecarlo.fast_chunk_runner`), realization ``k``
  from the key ``fold_in(PRNGKey(seed), k)``; otherwise the configuration's
  generator profiles, evaluated at the step nodes. The free-vibration tail is
  then a whole number of steps (within half a step of ``tail_s``).
* ``"diffrax"``: :func:`~maglev_jax.solvers.adaptive.simulate` per run (adaptive
  steps; the configuration's generator profiles, the ones ``maglev-jax simulate``
  uses for realization 0).

The metrics of either engine have the names and formulas of
:mod:`maglev_jax.outputs.metrics`.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from ...solvers.fast import TABLEAUS, StepPlan, build_maps, default_dx, run_batch, run_maps, step_plan
from ..engines import pick_engine, profile_source
from ._choices import check_choice

__all__ = ["ENGINES", "FastEngine", "objective_engine", "build_fast_engine", "fast_profiles", "fast_runs"]

ENGINES = ("fast", "diffrax")
"""The engines of the ride objective: the fast step-map engine and the adaptive solver."""


def objective_engine(vehicle, engine: str | None) -> str:
    """The engine of an objective, by the rule of every study
    (:func:`~maglev_jax.studies.engines.pick_engine`).

    Arguments:
        vehicle: the vehicle model (or assembled system).
        engine: ``"fast"``, ``"diffrax"`` or ``None`` (``"fast"`` for a linear
            vehicle, ``"diffrax"`` for a nonlinear levitation law).

    Returns:
        ``"fast"`` or ``"diffrax"``.

    Raises:
        ValueError: an engine not in :data:`ENGINES`.
        NonlinearVehicleError: ``"fast"`` asked for a nonlinear levitation law.
    """
    return pick_engine(vehicle, engine, ENGINES, "diffrax")


@dataclasses.dataclass(frozen=True, eq=False)
class FastEngine:
    """The fast engine's static set-up of one objective (plain numbers, never traced).

    Fields:
        plan: the :class:`~maglev_jax.solvers.fast.StepPlan` of the window.
        method: the integration method (``"gl6"``, ``"rk6"`` or ``"rk4"``).
        dx: the largest step in position asked for (m); a uniform plan takes the
            geometry's common step ``plan.uniform_h <= dx``.
        tail_s: the free-vibration tail asked for (s); the plan integrates
            ``plan.tail_duration(speed, tail_s)``.
        profile_kind: how the rough profiles are sampled, in words (``"smooth"``
            without profiles).
        period: the period of periodic spectral profiles (m), else ``None``.
    """

    plan: StepPlan
    method: str
    dx: float
    tail_s: float
    profile_kind: str = "smooth"
    period: float | None = None

    def _key(self) -> tuple:
        """Everything that fixes the runs, as plain values: two set-ups with equal
        keys compile to the same program (a static field of the objective)."""
        p = self.plan
        return (p.x.tobytes(), p.on.tobytes(), p.n_tail, p.offsets.tobytes(), p.total_length, p.max_speed,
                p.uniform_h, self.method, self.dx, self.tail_s, self.profile_kind, self.period)

    def __eq__(self, other) -> bool:
        return isinstance(other, FastEngine) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def info(self, speed) -> dict:
        """JSON-ready description: ``method``, ``dx_m`` (the step taken), ``n_steps``,
        ``tail_s`` (the tail integrated, s), ``profiles`` and ``period_m``.

        Arguments:
            speed: the speed (m/s), concrete.

        Returns:
            Dict of plain numbers and strings.
        """
        h = self.plan.uniform_h
        return {"method": self.method, "dx_m": float(self.dx if h is None else h), "n_steps": int(self.plan.n_steps),
                "tail_s": float(self.plan.tail_duration(float(speed), self.tail_s)), "profiles": self.profile_kind,
                "period_m": None if self.period is None else float(self.period)}


def build_fast_engine(guideway, vehicle, speed, tail_s, *, dx=None, method="gl6", wavelength_min=None,
                      profile_kind="smooth", period=None) -> FastEngine:
    """The step plan of a window, fixed from the concrete geometry.

    Arguments:
        guideway, vehicle: the models (concrete geometry; a linear levitation law).
        speed: m/s, concrete.
        tail_s: free-vibration tail (s), >= 0.
        dx: largest step in position (m); default
            :func:`~maglev_jax.solvers.fast.default_dx` at ``speed`` for
            ``method``, no longer than ``λ_min/10`` when ``wavelength_min`` is given.
        method: ``"gl6"`` (default), ``"rk6"`` or ``"rk4"``.
        wavelength_min: the shortest roughness wavelength to resolve (m), or ``None``.
        profile_kind, period: the description of the profiles (see :class:`FastEngine`).

    Returns:
        A :class:`FastEngine`.

    Raises:
        ValueError: an unknown method or a bad step.
        NonlinearVehicleError: for a nonlinear levitation law.
    """
    check_choice("method", method, tuple(TABLEAUS))
    V, tail = float(speed), float(tail_s)
    if dx is None:
        dx = default_dx(guideway, V, method=method, wavelength_min=wavelength_min)
    plan = step_plan(guideway, vehicle, float(dx), tail_s=tail, max_speed=V if tail > 0 else None)
    return FastEngine(plan=plan, method=method, dx=float(dx), tail_s=tail, profile_kind=profile_kind,
                      period=period)


def fast_profiles(generator, plan: StepPlan, keys):
    """The fast engine's profiles of the keys: periodic spectral realizations sampled
    by FFT on a uniform plan (a spectral PSD), else the generator's own.

    Arguments:
        generator: the configuration's
            :class:`~maglev_jax.model.profiles.ProfileGenerator` (its PSD and
            amplitude rule).
        plan: the step plan.
        keys: ``(K,)`` keys (``realization_keys(seed, K)``).

    Returns:
        ``(profiles, description, period)``: the batched profiles (leading axis
        ``K``), their description in words and the period (m, or ``None``).
    """
    kind, profile_of, period = profile_source(generator, plan)
    if period is not None:  # one compiled program instead of op-by-op dispatch
        return jax.jit(jax.vmap(profile_of))(keys), kind, period
    return jax.vmap(generator)(keys), kind, None


def fast_runs(guideway, car, speed, fast: FastEngine, profiles, probes) -> dict:
    """The objective's per-run terms by the fast engine: the step maps of ``car``
    built once, every profile run through them as one batch.

    Arguments:
        guideway, car, speed: the models (the parameters may be traced).
        fast: the static :class:`FastEngine`.
        profiles: batched profiles (leading axis ``K``) or ``None`` (smooth).
        probes: deflection probes (m), a tuple, or ``None`` (midspans).

    Returns:
        Dict: ``ride_index``, ``car_end_peak``, ``car_end_rms``, ``air_gap_peak``,
        ``max_deflection`` and ``success``; each ``(K,)`` (scalars when smooth).
    """
    maps = build_maps(guideway, car, speed, tail_s=fast.tail_s,
                      probes=None if probes is None else jnp.asarray(probes), plan=fast.plan, method=fast.method)
    o = run_maps(maps, None) if profiles is None else run_batch(maps, profiles)
    return {
        "ride_index": o["ride_index"],
        "car_end_peak": o["car_end_accel_peak_m_s2"],
        "car_end_rms": o["car_end_accel_rms_m_s2"],
        "air_gap_peak": o["air_gap_variation_peak_m"],
        "max_deflection": jnp.max(o["max_deflection_m"], axis=-1),
        "success": o["success"],
    }
