"""The paper's data (Tables 1, 2, 4 and 5, per-frame values as MODEL.md section 3)
and the classic validation cases.
"""

from __future__ import annotations

from .ems import EMSLevitation
from .guideway import make_guideway
from .vehicle import MaglevCar, SprungMass, Suspension

__all__ = [
    "TABLE1_GUIDEWAY",
    "TABLE2_VEHICLE",
    "TABLE5_INITIAL",
    "TABLE5_OPTIMIZED",
    "TABLE4_BOUNDS",
    "YANG_YAU_SPRUNG_MASS",
    "TABLE3_DAF",
    "paper_guideway",
    "paper_suspension",
    "paper_car",
    "yang_yau_case",
    "LI2015_CASE",
    "li2015_case",
    "EMS_MAGNET",
]

TABLE1_GUIDEWAY = dict(
    span_length=24.768,  # m
    mass_per_length=3470.9,  # kg/m
    elastic_modulus=35.6841e9,  # Pa
    second_moment=0.5432,  # m^4
    damping_ratio=0.006,
)
"""Table 1: guideway parameters."""

TABLE2_VEHICLE = dict(
    length=24.768,  # m
    car_mass=29200.0,  # kg
    pitch_inertia=1.75e6,  # kg m^2
    frame_mass_total=32000.0,  # kg, four frames together
)
"""Table 2: vehicle parameters (the suspension totals are divided per frame in
:data:`TABLE5_INITIAL`)."""

TABLE5_INITIAL = dict(kp=2.95e7, cp=537500.0, ks=170300.0, cs=21150.0)
"""Per-frame suspension: Table 2 totals / 4 = Table 5 initial values."""

TABLE5_OPTIMIZED = dict(kp=22577056.6, cp=409329.27, ks=129329.529, cs=15867.2529)
"""Table 5: the paper's optimised values (pattern search)."""

TABLE4_BOUNDS = dict(
    cp=(403125.0, 806250.0),
    cs=(15862.0, 31725.0),
    kp=(2.2125e7, 4.425e7),
    ks=(127725.0, 255450.0),
)
"""Table 4: bounds of the per-frame suspension parameters."""

TABLE3_DAF = {
    # speed (m/s): (single span, two spans, German guideline [26] as quoted by the paper)
    25.0: (1.07, 1.09, 1.05),
    50.0: (1.08, 1.08, 1.10),
    100.0: (1.10, 1.10, 1.20),
    125.0: (1.18, 1.15, 1.25),
    140.0: (1.50, 1.33, 1.54),
}
"""Table 3: the paper's DAF of guideway deflection, and the German guideline's values."""

YANG_YAU_SPRUNG_MASS = dict(
    span_length=25.0, elastic_modulus=2.87e9, second_moment=2.9, mass_per_length=2303.0,
    damping_ratio=0.0, mass=5750.0, stiffness=1595e3, damping=0.0, speed=100.0 / 3.6,
)
"""The Biggs / Yang–Yau sprung-mass case (MODEL.md section 3)."""


def paper_guideway(n_spans: int = 2, n_modes: int = 10, **overrides):
    """The paper's guideway (Table 1), ``n_spans`` equal spans."""
    p = {**TABLE1_GUIDEWAY, **overrides}
    return make_guideway(n_spans=n_spans, n_modes=n_modes, **p)


def paper_suspension(**overrides) -> Suspension:
    """Table 5 initial values per frame."""
    return Suspension(**{**TABLE5_INITIAL, **overrides})


def paper_car(n_cars: int = 1, suspension: Suspension | None = None, **overrides) -> MaglevCar:
    """The paper's 6-DOF car (Table 2), or a train of ``n_cars``."""
    p = {**TABLE2_VEHICLE, **overrides}
    return MaglevCar(suspension=suspension or paper_suspension(), n_cars=n_cars, **p)


def yang_yau_case(n_modes: int = 10):
    """``(guideway, vehicle, speed)`` of the sprung-mass validation case."""
    c = YANG_YAU_SPRUNG_MASS
    g = make_guideway(1, c["span_length"], c["elastic_modulus"], c["second_moment"], c["mass_per_length"],
                      c["damping_ratio"], n_modes)
    return g, SprungMass(mass=c["mass"], stiffness=c["stiffness"], damping=c["damping"]), c["speed"]


EMS_MAGNET = dict(turns=270.0, pole_area=0.115, nominal_gap=0.010)
"""The magnet of MODEL.md section 8's reference case, also the default EMS magnet of a parameter file."""

LI2015_CASE = dict(
    span_length=24.0, mass_per_length=400.0, bending_stiffness=1.68e9, damping_ratio=0.02, n_modes=2,
    magnet_mass=300.0, magnet_offsets=(0.0, 4.8), body_mass=330.0 + 2437.5, ks=2e7, cs=5000.0,
    gap_gain=5500.0, velocity_gain=50.0, derivative="absolute", position=14.4,
    published={65.0: dict(rigid=-7.320, beam=0.2258, beam_hz=9.98),
               80.0: dict(rigid=-9.131, beam=-1.615, beam_hz=10.11)},
    static_force=16517.59, equilibrium_current=25.043,
)
"""The EMS reference case of MODEL.md section 8 (Li, Li, Zhou & Wang 2015): a two-magnet
levitation unit standing on a simply supported beam; published growth rates (1/s) and
frequencies (Hz) per current-loop gain ``k_I`` (V/A)."""


def li2015_case(current_gain=65.0, n_modes: int | None = None):
    """``(guideway, vehicle, position)`` of the EMS reference case (:data:`LI2015_CASE`).

    The unit is a :class:`~maglev_jax.model.vehicle.MaglevCar` with a heave-only body
    (``330 + 2437.5`` kg) on two 300 kg magnets 4.8 m apart, each linked to it by
    ``k = 2e7 N/m``, ``c = 5000 N s/m``, with an
    :class:`~maglev_jax.model.ems.EMSLevitation` per magnet; ``position`` puts the front
    magnet at 14.4 m (the rear at 9.6 m).

    Arguments:
        current_gain: ``k_I`` (V/A), or ``None`` for an ideal current loop.
        n_modes: beam modes (default the case's 2).
    """
    c = LI2015_CASE
    g = make_guideway(1, c["span_length"], c["bending_stiffness"], 1.0, c["mass_per_length"], c["damping_ratio"],
                      c["n_modes"] if n_modes is None else n_modes)
    law = EMSLevitation(**EMS_MAGNET, gap_gain=c["gap_gain"], velocity_gain=c["velocity_gain"],
                        current_gain=current_gain, ideal=current_gain is None, derivative=c["derivative"])
    sus = Suspension(kp=TABLE5_INITIAL["kp"], cp=TABLE5_INITIAL["cp"], ks=c["ks"], cs=c["cs"])
    car = MaglevCar(length=c["magnet_offsets"][1], car_mass=c["body_mass"], pitch_inertia=1.0,
                    suspension=sus, frame_masses=[c["magnet_mass"]] * 2, frame_offsets=list(c["magnet_offsets"]),
                    pitch=False, levitation=law)
    return g, car, c["position"]
