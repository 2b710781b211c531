"""Which engine a study runs on: one rule for every study.

A study names an engine or leaves it to the default: the fast step-map engine
(:mod:`maglev_jax.solvers.fast`) for a vehicle with a linear levitation law, the
study's own engine for a nonlinear one (which the fast engine refuses).
"""

from __future__ import annotations

import math

import numpy as np

from ..model.irregularity import periodic_profile
from ..model.levitation import NonlinearVehicleError
from ..model.spectra import FilterPSD
from ..model.vehicle import assemble

__all__ = ["pick_engine", "periodic_layout", "profile_source"]


def pick_engine(vehicle, engine: str | None, engines: tuple[str, ...], nonlinear_default: str,
                what: str = "engine") -> str:
    """The engine of a study: ``engine`` checked, or the default for ``None``.

    Arguments:
        vehicle: a vehicle model or assembled system.
        engine: the requested engine, or ``None``.
        engines: the engines the study offers (``"fast"`` among them).
        nonlinear_default: the default for a nonlinear levitation law.
        what: the parameter's name in messages.

    Returns:
        ``engine``, or ``"fast"`` (linear vehicle) / ``nonlinear_default``.

    Raises:
        ValueError: an engine not in ``engines``.
        NonlinearVehicleError: ``"fast"`` asked for a nonlinear vehicle.
    """
    linear = assemble(vehicle).is_linear
    if engine is None:
        return "fast" if linear else nonlinear_default
    if engine not in engines:
        raise ValueError(f"{what} must be one of {list(engines)}, got {engine!r}")
    if engine == "fast" and not linear:
        others = " or ".join(repr(e) for e in engines if e != "fast")
        raise NonlinearVehicleError(f"{what} 'fast' steps a linear vehicle only and this vehicle's levitation law is "
                                    f"nonlinear; use {others} (default {nonlinear_default!r} for it)")
    return engine


def periodic_layout(plan) -> tuple[float, int]:
    """The period and FFT size of the fixed-step engines' periodic profiles on a uniform
    plan: the shortest power-of-two number of steps ``h`` covering every node of every
    contact.

    Arguments:
        plan: a uniform :class:`~maglev_jax.solvers.fast.StepPlan`.

    Returns:
        ``(period, n_fft)``: the period (m) and the number of FFT points.
    """
    k_max = int(round(float(np.max(plan.offsets)) / plan.uniform_h))
    n_fft = 1 << int(math.ceil(math.log2(plan.n_steps + k_max + 2)))
    return n_fft * plan.uniform_h, n_fft


def profile_source(generator, plan):
    """How a fixed-step engine's runs sample their profiles (the Monte Carlo study and
    the fast objective alike): periodic spectral realizations sampled exactly by FFT on
    a uniform plan (a spectral PSD), else the generator's own profiles.

    Arguments:
        generator: a :class:`~maglev_jax.model.profiles.ProfileGenerator`.
        plan: the step plan.

    Returns:
        ``(kind, profile_of, period)``: the description in words, ``key -> profile``
        (``None`` for a smooth guideway) and the period (m; ``None`` unless periodic).
    """
    psd = generator.psd
    if psd is None:
        return "smooth", None, None
    if plan.uniform_h is not None and not isinstance(psd, FilterPSD):
        period, n_fft = periodic_layout(plan)
        kind = f"periodic spectral, {generator.amplitudes} amplitudes, period {period:.4g} m, FFT {n_fft}"
        return kind, (lambda k: periodic_profile(k, psd, period, amplitudes=generator.amplitudes)), float(period)
    if isinstance(psd, FilterPSD):
        return "generator, filter (exact Gaussian AR(1) path)", generator, None
    return f"generator, spectral, {generator.amplitudes} amplitudes", generator, None
