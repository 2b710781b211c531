"""Which model a parameter file's names build: one registry per kind of model.

``guideway.type``, ``vehicle.type``, ``levitation.type`` and ``roughness.model`` name an
entry of :data:`GUIDEWAY_TYPES`, :data:`VEHICLE_TYPES`, :data:`LEVITATION_TYPES` and
:data:`ROUGHNESS_MODELS`;
:class:`~maglev_jax.io.config.Config` validates the names and builds the models
through these tables instead of string switches of its own. A new guideway or
vehicle type becomes selectable from a parameter file with one
:func:`register_guideway` / :func:`register_vehicle` call (docs/architecture.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from ..model.ems import EMSLevitation, equivalent_gains
from ..model.guideway import make_guideway
from ..model.spectra import MODELS as _PSD_MODELS
from ..model.vehicle import MaglevCar, MovingForces, SprungMass, Suspension

__all__ = ["GUIDEWAY_TYPES", "VEHICLE_TYPES", "LEVITATION_TYPES", "ROUGHNESS_MODELS", "VehicleType",
           "register_guideway", "register_vehicle", "ems_levitation"]


@dataclasses.dataclass(frozen=True)
class VehicleType:
    """A vehicle a parameter file can name.

    Attributes:
        keys: the ``[vehicle]`` keys this type reads (besides ``type``).
        build: ``build(vehicle_section, suspension, gap_rate) -> vehicle``; ``suspension``
            is a callable returning the ``[suspension]`` section's
            :class:`~maglev_jax.model.vehicle.Suspension`.
        uses_suspension: whether the ``[suspension]`` section applies.
        levitation_types: the ``levitation.type`` values it takes (:data:`LEVITATION_TYPES`);
            a type taking ``"ems"`` has ``build(..., levitation=law)`` with ``law(vehicle)``
            the levitation law of the vehicle built without it (see :func:`ems_levitation`).
    """

    keys: frozenset
    build: Callable
    uses_suspension: bool = False
    levitation_types: frozenset = frozenset({"linear"})


def _suspension(section: dict) -> Suspension:
    return Suspension(**{k: np.asarray(section[k], float) for k in ("kp", "cp", "ks", "cs")})


def _maglev_car(v, suspension, gap_rate, levitation=None):
    """The car of ``[vehicle]``; ``levitation(car)`` (optional) gives its levitation law from
    the car built with the linear primary (whose static loads the law needs)."""
    kw = dict(length=v["length"], car_mass=v["car_mass"], pitch_inertia=v["pitch_inertia"],
              frame_mass_total=None if v["frame_masses"] is not None else v["frame_mass_total"],
              suspension=suspension(), n_cars=v["n_cars"], car_spacing=v["car_spacing"], gap_rate=gap_rate,
              frame_masses=v["frame_masses"], frame_offsets=v["frame_offsets"], cg_offset=v["cg_offset"],
              pitch=v["pitch"])
    car = MaglevCar(**kw)
    return car if levitation is None else MaglevCar(**kw, levitation=levitation(car))


def ems_levitation(section: dict, kp, cp) -> Callable:
    """``law(vehicle) -> EMSLevitation`` of a ``[levitation]`` section with ``type = "ems"``.

    ``gap_gain`` / ``velocity_gain`` left out (``None``) default to the gains whose
    small-signal magnet equals the linear primary ``(kp, cp)`` at the vehicle's static
    loads (:func:`~maglev_jax.model.ems.equivalent_gains`); ``current_gain = "ideal"`` is
    an ideal current loop.
    """
    magnet = {k: float(section[k]) for k in ("turns", "pole_area", "nominal_gap")}
    ideal = section["current_gain"] == "ideal"

    def law(vehicle):
        kP, kD = section["gap_gain"], section["velocity_gain"]
        if kP is None or kD is None:
            eq_kP, eq_kD = equivalent_gains(kp, cp, vehicle.assemble().weights, **magnet)
            kP = eq_kP if kP is None else kP
            kD = eq_kD if kD is None else kD
        return EMSLevitation(magnet["turns"], magnet["pole_area"], magnet["nominal_gap"], kP, kD,
                             65.0 if ideal else float(section["current_gain"]), derivative=section["derivative"],
                             ideal=ideal, gap_min=float(section["gap_min"]), current_max=section["current_max"])

    return law


def _sprung_mass(v, suspension, gap_rate):
    return SprungMass(mass=float(v["mass"]), stiffness=float(v["stiffness"]), damping=float(v["damping"]),
                      gap_rate=gap_rate)


def _moving_force(v, suspension, gap_rate):
    return MovingForces(loads=v["loads"], offsets=v["offsets"])


VEHICLE_TYPES: dict[str, VehicleType] = {
    "maglev-car": VehicleType(frozenset({"length", "car_mass", "pitch_inertia", "frame_mass_total", "n_cars",
                                         "car_spacing", "pitch", "frame_masses", "frame_offsets", "cg_offset"}),
                              _maglev_car, uses_suspension=True, levitation_types=frozenset({"linear", "ems"})),
    "sprung-mass": VehicleType(frozenset({"mass", "stiffness", "damping"}), _sprung_mass),
    "moving-force": VehicleType(frozenset({"loads", "offsets"}), _moving_force),
}
"""``vehicle.type`` → :class:`VehicleType`."""


def _beam(gw):
    return make_guideway(n_spans=gw["n_spans"], span_length=gw["span_length"], elastic_modulus=gw["elastic_modulus"],
                         second_moment=gw["second_moment"], mass_per_length=gw["mass_per_length"],
                         damping_ratio=gw["damping_ratio"], n_modes=gw["n_modes"], rigid=False)


def _rigid(gw):
    return make_guideway(n_spans=gw["n_spans"], span_length=gw["span_length"], elastic_modulus=gw["elastic_modulus"],
                         second_moment=gw["second_moment"], mass_per_length=gw["mass_per_length"],
                         damping_ratio=gw["damping_ratio"], n_modes=gw["n_modes"], rigid=True)


GUIDEWAY_TYPES: dict[str, Callable] = {"beam": _beam, "rigid": _rigid}
"""``guideway.type`` → ``build(guideway_section) -> guideway`` (``guideway.rigid = true``
is the same as ``type = "rigid"``)."""

LEVITATION_TYPES = ("linear", "ems")
"""``levitation.type``: the paper's linear primary ``(k_p, c_p)`` of ``[suspension]``, or the
controlled electromagnet of :class:`~maglev_jax.model.ems.EMSLevitation` (MODEL.md section 8)."""

ROUGHNESS_MODELS = ("smooth",) + tuple(_PSD_MODELS)
"""``roughness.model``: ``"smooth"`` or a PSD of :func:`~maglev_jax.model.spectra.make_psd`."""


def register_vehicle(name: str, keys, build: Callable, uses_suspension: bool = False,
                     levitation_types=("linear",)):
    """Make ``vehicle.type = name`` build ``build(vehicle_section, suspension, gap_rate)``.

    Arguments:
        name: the type's name in parameter files.
        keys: the ``[vehicle]`` keys it reads; they must exist in
            :data:`~maglev_jax.io.config.DEFAULTS` (add new ones there).
        build: the builder, see :class:`VehicleType`.
        uses_suspension: whether the ``[suspension]`` section applies.
        levitation_types: the ``levitation.type`` values it takes (see :class:`VehicleType`).
    """
    VEHICLE_TYPES[name] = VehicleType(frozenset(keys), build, uses_suspension, frozenset(levitation_types))


def register_guideway(name: str, build: Callable):
    """Make ``guideway.type = name`` build ``build(guideway_section)``."""
    GUIDEWAY_TYPES[name] = build


def suspension_of(section: dict) -> Suspension:
    """The :class:`~maglev_jax.model.vehicle.Suspension` of a ``[suspension]`` section."""
    return _suspension(section)
