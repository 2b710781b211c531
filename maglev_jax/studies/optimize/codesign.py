r"""The levitation co-design problem (MODEL.md section 8): controller gains and
secondary suspension of a car on electromagnets, for ride comfort on a rough
guideway, under stability and air-gap constraints.

    minimise   f(x) = mean over speeds and K profiles of the ride metric
    subject to g_σ(x) ≤ 0,  g_δ(x) ≤ 0,  g_i(x) ≤ 0,  g_0(x) ≤ 0,  x in the box,

with the constraints of :mod:`~maglev_jax.studies.optimize.constraints` (the growth
rate at standstill at ``M`` positions at most ``−σ_min``, the gap variation within
``f δ₀`` and the current within ``[0, i_max]`` over every profile; ``g_i`` only
when the law has a current limit). The runs are the fixed-step engine's
(:mod:`maglev_jax.solvers.fast.nonlinear`: RK4 steps of the full nonlinear field),
on one step plan per speed, over ``K`` fixed profiles drawn once (common random
numbers: the same profiles at every design, so ``f`` and the ``g`` are
deterministic functions of ``x``), sampled as the Monte Carlo study samples them
(:func:`~maglev_jax.studies.engines.profile_source`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ...model.profiles import ProfileGenerator, realization_keys
from ...model.vehicle import assemble
from ...outputs.metrics import rms, ride_index
from ...solvers.fast.nonlinear import fixed_step_plan, run_fixed_step
from ..engines import profile_source
from .constraints import current_constraints, gap_constraint, growth_constraint
from .ems_design import EMSDesign

__all__ = ["CODESIGN_METRICS", "CoDesignProblem", "default_positions"]

CODESIGN_METRICS = ("ride_index", "car_end_rms", "car_end_peak")
"""What the objective averages per run: the ride index of eq. (30), the RMS or the
peak car-end acceleration (m/s², the worse end of the worse car)."""


def default_positions(guideway, vehicle, n: int = 5) -> np.ndarray:
    """``n`` front-contact positions from the whole vehicle on the guideway to its
    front contact at the far end, evenly spaced (m)."""
    d_max = float(np.max(np.asarray(assemble(vehicle).offsets)))
    total = float(guideway.total_length())
    lo, hi = d_max + 0.02 * total, total * 0.98
    if lo >= hi:
        raise ValueError(f"the vehicle ({d_max:.4g} m of contacts) does not fit on the guideway ({total:.4g} m)")
    return np.linspace(lo, hi, int(n))


class CoDesignProblem:
    """The problem of the module docstring, its terms as one compiled function of ``x``.

    Arguments:
        guideway: the guideway.
        vehicle: the base car (an EMS law; the free parameters come from ``x``).
        design: the :class:`~maglev_jax.studies.optimize.ems_design.EMSDesign`.
        psd: the roughness PSD of the profiles.
        speeds: the speeds (m/s).
        n_profiles: ``K``.
        seed: the profiles' seed (realizations ``0 … K−1``).
        tail_s: free-vibration tail of each run (s).
        positions: the stability check's front-contact positions (m); default
            :func:`default_positions` (5).
        sigma_min: required growth-rate margin (1/s).
        gap_fraction: allowed gap variation as a fraction of ``δ₀``.
        metric: one of :data:`CODESIGN_METRICS`.
        amplitudes: the profiles' amplitude rule (``"gaussian"`` or ``"deterministic"``).
    """

    def __init__(self, guideway, vehicle, design: EMSDesign, psd, *, speeds=(150.0,), n_profiles: int = 8,
                 seed: int = 0, tail_s: float = 0.5, positions=None, sigma_min: float = 0.5,
                 gap_fraction: float = 0.5, metric: str = "ride_index", amplitudes: str = "gaussian"):
        if metric not in CODESIGN_METRICS:
            raise ValueError(f"metric must be one of {CODESIGN_METRICS}, got {metric!r}")
        if not 0.0 < float(gap_fraction) < 1.0:
            raise ValueError(f"gap_fraction must lie in (0, 1), got {gap_fraction}")
        if not float(sigma_min) >= 0.0:
            raise ValueError(f"sigma_min must be >= 0 (1/s), got {sigma_min}")
        self.guideway, self.vehicle, self.design = guideway, vehicle, design
        self.speeds = tuple(float(v) for v in np.atleast_1d(speeds))
        self.tail_s, self.metric = float(tail_s), metric
        self.sigma_min, self.gap_fraction = float(sigma_min), float(gap_fraction)
        self.positions = np.asarray(default_positions(guideway, vehicle) if positions is None else positions, float)
        gen = ProfileGenerator.covering(psd, guideway, vehicle, max(self.speeds), self.tail_s, amplitudes=amplitudes)
        keys = realization_keys(int(seed), int(n_profiles))
        self.runs = []
        for V in self.speeds:
            plan = fixed_step_plan(guideway, vehicle, V, tail_s=self.tail_s, wavelength_min=psd.wavelength_min)
            _, profile_of, _ = profile_source(gen, plan)
            self.runs.append((V, plan, jax.vmap(profile_of)(keys)))
        lev = assemble(vehicle).levitation
        self.nominal_gap = float(np.max(np.asarray(lev.nominal_gap)))
        self.current_max = None if lev.current_max is None else float(np.min(np.asarray(lev.current_max)))
        self.current_eq = float(np.max(np.asarray(lev.equilibrium_current())))
        self.constraint_names = ("growth", "gap") + (("current_max",) if self.current_max else ()) + ("current_min",)
        self.terms = jax.jit(self._terms)

    def _run(self, car, V, plan, profile):
        r = run_fixed_step(self.guideway, car, V, profile, plan=plan, tail_s=self.tail_s)
        ends = r.car_end_accel.reshape(r.car_end_accel.shape[0], -1)
        m = {"ride_index": ride_index(r), "car_end_rms": jnp.max(rms(ends, r.t)),
             "car_end_peak": jnp.max(jnp.abs(ends))}[self.metric]
        return m, r.levitation["gap"], r.levitation["current"], r.success

    def _terms(self, x):
        """``{"objective", "constraints" (in constraint_names order), "growth_rates",
        "per_speed", "gap_min", "current_peak", "success"}`` at ``x``."""
        car = self.design.vehicle(x, self.vehicle)
        per_speed, gaps, currents, ok = [], [], [], []
        for V, plan, profiles in self.runs:
            m, gap, cur, s = jax.vmap(lambda p, V=V, plan=plan: self._run(car, V, plan, p))(profiles)
            per_speed.append(jnp.mean(m))
            gaps.append(jnp.ravel(gap))
            currents.append(jnp.ravel(cur))
            ok.append(jnp.all(s))
        gap, cur = jnp.concatenate(gaps), jnp.concatenate(currents)
        g_sigma, rates = growth_constraint(self.guideway, car, jnp.asarray(self.positions), sigma_min=self.sigma_min)
        g_hi, g_lo = current_constraints(cur, self.current_max or 1.0, self.current_eq)
        g = [g_sigma, gap_constraint(gap, self.nominal_gap, self.gap_fraction)]
        g += ([g_hi] if self.current_max else []) + [g_lo]
        per = jnp.stack(per_speed)
        return {"objective": jnp.mean(per), "constraints": jnp.stack(g), "growth_rates": rates, "per_speed": per,
                "gap_min": jnp.min(gap), "current_peak": jnp.max(cur), "success": jnp.all(jnp.stack(ok))}
