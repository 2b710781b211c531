"""Which engine a study runs on: one rule for every study.

A study names an engine or leaves it to the default: the fast step-map engine
(:mod:`maglev_jax.solvers.fast`) for a vehicle with a linear levitation law, the
study's own engine for a nonlinear one (which the fast engine refuses).
"""

from __future__ import annotations

from ..model.levitation import NonlinearVehicleError
from ..model.vehicle import assemble

__all__ = ["pick_engine"]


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
