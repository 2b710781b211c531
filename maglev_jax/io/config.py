"""Parameter files (TOML) and the models they describe.

A file has the sections ``[guideway]``, ``[vehicle]``, ``[suspension]``,
``[levitation]``, ``[simulation]``, ``[roughness]`` and ``[stability]``; every key is
optional and takes the paper's value when missing (Tables 1, 2 and 5). Unknown
sections or keys, wrong types and out-of-range values raise
``ValueError``/``TypeError`` naming the key.

=================  ==========================================================
section.key        meaning (default)
=================  ==========================================================
guideway.type      "beam" | "rigid" | a registered type (maglev_jax.io.registry) ("beam")
guideway.rigid     rigid track, no beam, same as type = "rigid" (false)
guideway.n_spans   number of spans (2)
guideway.span_length  m, one number or a list of n_spans (24.768)
guideway.elastic_modulus  Pa (35.6841e9)
guideway.second_moment    m^4 (0.5432)
guideway.mass_per_length  kg/m (3470.9)
guideway.damping_ratio    modal damping ratio, [0, 1) (0.006)
guideway.n_modes   beam modes kept, 1–200 (10)
vehicle.type       "maglev-car" | "sprung-mass" | "moving-force" | a registered type
vehicle.length, car_mass, pitch_inertia, frame_mass_total, n_cars, car_spacing
                   maglev car (Table 2; car_spacing defaults to length)
vehicle.pitch      maglev car: false for a body with heave only (true)
vehicle.frame_masses  kg, one per levitation frame of a car (frame_mass_total split over
                   the paper's 4; when given, frame_mass_total is their sum)
vehicle.frame_offsets  m behind the front frame, from 0, increasing (0, L/4, L/2, 3L/4;
                   required for a car of other than 4 frames)
vehicle.cg_offset  m behind the front frame, within the frames (the centroid of
                   frame_offsets: 3L/8 for the paper's car)
vehicle.mass, stiffness, damping   sprung mass (Yang–Yau case)
vehicle.loads, offsets   moving forces, N and m behind the first (the paper
                   car's four static frame loads at 0, L/4, L/2, 3L/4)
suspension.kp, cp, ks, cs   per frame, scalar or one per frame (Table 5 initial); kp, cp
                   not with levitation.type = "ems" (the magnet replaces them)
levitation.type    "linear": the primary kp, cp of [suspension] | "ems": a controlled
                   electromagnet per frame, maglev car only (MODEL.md section 8) ("linear");
                   the other levitation keys apply to "ems" only:
levitation.turns   coil turns N, > 0 (270)
levitation.pole_area  m², > 0 (0.115)
levitation.nominal_gap  δ₀, m, > 0 (0.010)
levitation.gap_min  contact at or below it, m, in [0, nominal_gap) (0)
levitation.current_max  A, > 0 (none: no limit)
levitation.gap_gain, velocity_gain  k_P (A/m), k_D (A s/m) of the PD gap controller
                   (equivalent_gains(kp, cp, W) of maglev_jax.model.ems with Table 5's kp, cp
                   and the car's static loads W: the small-signal equal of the paper's car)
levitation.derivative  "absolute" (magnet velocity) | "gap" (gap rate) ("gap")
levitation.current_gain  k_I, V/A, > 0, or "ideal" (i = i_ref) ("ideal")
simulation.speed   m/s (150)
simulation.tail_s  free vibration after the crossing, s (0.5)
simulation.probes  deflection probes, m (each midspan)
simulation.n_save  saved instants (2001, raised when the roughness band needs more:
                   two per shortest wavelength at simulation.speed)
simulation.gap_rate  "total" | "partial": the primary damper's gap rate with the
                   convective term V φ'(x) q of the total derivative (MODEL.md
                   section 4) or the paper's literal partial derivative ("total")
simulation.method, rtol, atol   solver ("tsit5", 1e-8, 1e-12)
simulation.max_steps  step limit per segment between jumps (200000)
roughness.model    "smooth" | "power-law" | "filter" | "german-low" | "german-high"
                   ("power-law"; ``simulate`` is smooth unless the file sets it)
roughness.A, w     power law S = A/Ω^w, A in m^(3-w) rad^(w-1) (4.032e-7 m·rad, 2)
roughness.wavelength_min, wavelength_max   band, m (0.5, 100)
roughness.r_f, strength   filter model (1/r_f) h' + h = W: rad/m, m²/(rad/m)
roughness.n_components, dx   cosines and grid spacing of the generated profile
                   (enough for the window; wavelength_min/10)
roughness.amplitudes  "gaussian" | "fixed": random (Rayleigh) amplitudes per
                   frequency bin, every profile a sample of the Gaussian process,
                   or each bin's exact power with random phases only ("gaussian")
roughness.seed     realization r uses fold_in(PRNGKey(seed), r) (0)
stability.position  m, where the front frame stands for ``maglev-jax stability``, on the
                   guideway (the vehicle centred on span 1: default_position of
                   maglev_jax.solvers.stability)
=================  ==========================================================
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np

from .._checks import check_int, check_positive, check_range
from ..model import presets
from ..model.coupling import crossing_length
from ..model.irregularity import AMPLITUDES
from ..model.profiles import ProfileGenerator
from ..model.spectra import make_psd
from ..model.vehicle import GAP_RATES, G, Suspension
from ..model.ems import DERIVATIVES
from ..solvers.options import SolverConfig
from ..solvers.resolution import SAVES_PER_WAVELENGTH
from ..solvers.stability import check_position
from .registry import (GUIDEWAY_TYPES, LEVITATION_TYPES, ROUGHNESS_MODELS, VEHICLE_TYPES, ems_levitation,
                       suspension_of)

__all__ = ["Config", "load_config", "DEFAULTS"]

_CAR_STATIC_LOAD = (presets.TABLE2_VEHICLE["car_mass"] + presets.TABLE2_VEHICLE["frame_mass_total"]) * G / 4

DEFAULTS = {
    "guideway": {
        "type": "beam",
        "rigid": False,
        "n_spans": 2,
        "span_length": presets.TABLE1_GUIDEWAY["span_length"],
        "elastic_modulus": presets.TABLE1_GUIDEWAY["elastic_modulus"],
        "second_moment": presets.TABLE1_GUIDEWAY["second_moment"],
        "mass_per_length": presets.TABLE1_GUIDEWAY["mass_per_length"],
        "damping_ratio": presets.TABLE1_GUIDEWAY["damping_ratio"],
        "n_modes": 10,
    },
    "vehicle": {
        "type": "maglev-car",
        **presets.TABLE2_VEHICLE,
        "n_cars": 1,
        "car_spacing": None,
        "mass": presets.YANG_YAU_SPRUNG_MASS["mass"],
        "stiffness": presets.YANG_YAU_SPRUNG_MASS["stiffness"],
        "damping": presets.YANG_YAU_SPRUNG_MASS["damping"],
        "loads": [_CAR_STATIC_LOAD] * 4,
        "offsets": [i * presets.TABLE2_VEHICLE["length"] / 4 for i in range(4)],
        "pitch": True,
        "frame_masses": None,
        "frame_offsets": None,
        "cg_offset": None,
    },
    "suspension": dict(presets.TABLE5_INITIAL),
    "levitation": {
        "type": "linear",
        **presets.EMS_MAGNET,
        "gap_min": 0.0,
        "current_max": None,
        "gap_gain": None,
        "velocity_gain": None,
        "derivative": "gap",
        "current_gain": "ideal",
    },
    "simulation": {
        "speed": 150.0,
        "tail_s": 0.5,
        "probes": None,
        "n_save": 2001,
        "method": "tsit5",
        "rtol": 1e-8,
        "atol": 1e-12,
        "max_steps": 200_000,
        "gap_rate": "total",
    },
    "roughness": {
        "model": "power-law",
        "A": 4.032e-7,
        "w": 2.0,
        "wavelength_min": 0.5,
        "wavelength_max": 100.0,
        "r_f": None,
        "strength": None,
        "n_components": None,
        "dx": None,
        "amplitudes": "gaussian",
        "seed": 0,
    },
    "stability": {"position": None},
}

_METHODS = ("tsit5", "dopri5", "dopri8")
_GAP_RATES = GAP_RATES
_AMPLITUDES = AMPLITUDES
_INT_KEYS = {"guideway.n_spans", "guideway.n_modes", "vehicle.n_cars", "simulation.n_save", "simulation.max_steps",
             "roughness.n_components", "roughness.seed"}
_BOOL_KEYS = {"guideway.rigid", "vehicle.pitch"}
_STR_KEYS = {"guideway.type", "vehicle.type", "simulation.method", "simulation.gap_rate", "roughness.model",
             "roughness.amplitudes", "levitation.type", "levitation.derivative"}
_LIST_KEYS = {"guideway.span_length", "vehicle.loads", "vehicle.offsets", "simulation.probes",
              "suspension.kp", "suspension.cp", "suspension.ks", "suspension.cs",
              "vehicle.frame_masses", "vehicle.frame_offsets"}
_ONLY_LIST_KEYS = {"vehicle.frame_masses", "vehicle.frame_offsets"}
_IDEAL = "ideal"


def _check_type(key: str, value):
    if key == "levitation.current_gain" and value == _IDEAL:
        return
    if key in _ONLY_LIST_KEYS:
        if not isinstance(value, list):
            raise TypeError(f"{key} must be a list of numbers, one per levitation frame, got {value!r}")
        if not value:
            raise ValueError(f"{key} must list one value per levitation frame (1 to 64), got []")
    if key in _BOOL_KEYS:
        if not isinstance(value, bool):
            raise TypeError(f"{key} must be true or false, got {value!r}")
        return
    if key in _STR_KEYS:
        if not isinstance(value, str):
            raise TypeError(f"{key} must be a string, got {value!r}")
        return
    if key in _INT_KEYS:
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"{key} must be an integer, got {value!r}")
        return
    items = value if (key in _LIST_KEYS and isinstance(value, list)) else [value]
    for v in items:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            alt = ' or a list of numbers' if key in _LIST_KEYS else \
                ' > 0 (V/A) or "ideal"' if key == "levitation.current_gain" else ''
            raise TypeError(f"{key} must be a number{alt}, got {value!r}")
        if not math.isfinite(v):
            raise ValueError(f"{key} must be finite, got {v!r}")


@dataclasses.dataclass(frozen=True)
class Config:
    """A complete, validated parameter set (the defaults merged with a file).

    Attributes:
        data: nested dict ``section → key → value``.
        given: the ``section.key`` names the user set explicitly.
    """

    data: dict
    given: frozenset = frozenset()

    # -- construction ------------------------------------------------------
    @classmethod
    def from_dict(cls, user: dict | None = None) -> "Config":
        """Merge ``user`` (same layout as the TOML file) over :data:`DEFAULTS`."""
        data = copy.deepcopy(DEFAULTS)
        given = set()
        for section, values in (user or {}).items():
            if section not in data:
                raise ValueError(f"unknown section [{section}]; allowed: {', '.join(sorted(data))}")
            if not isinstance(values, dict):
                raise TypeError(f"[{section}] must be a table of keys")
            for key, value in values.items():
                if key not in data[section]:
                    raise ValueError(
                        f"unknown key {section}.{key}; allowed: {', '.join(sorted(data[section]))}"
                    )
                _check_type(f"{section}.{key}", value)
                data[section][key] = value
                given.add(f"{section}.{key}")
        _frame_mass_total(data["vehicle"], given)
        cfg = cls(data, frozenset(given))
        cfg._validate()
        return cfg

    def with_overrides(self, **flat) -> "Config":
        """A copy with ``section__key=value`` overrides (``None`` values skipped)."""
        user = {}
        for k in self.given:
            s, key = k.split(".")
            user.setdefault(s, {})[key] = self.data[s][key]
        for name, value in flat.items():
            if value is None:
                continue
            s, key = name.split("__")
            user.setdefault(s, {})[key] = value
        return Config.from_dict(user)

    def _validate(self):
        vtype = self.data["vehicle"]["type"]
        if vtype not in VEHICLE_TYPES:
            raise ValueError(f"vehicle.type must be one of {', '.join(VEHICLE_TYPES)}, got {vtype!r}")
        gtype = self.data["guideway"]["type"]
        if gtype not in GUIDEWAY_TYPES:
            raise ValueError(f"guideway.type must be one of {', '.join(GUIDEWAY_TYPES)}, got {gtype!r}")
        if self.data["guideway"]["rigid"] and gtype not in ("beam", "rigid"):
            raise ValueError(f"guideway.rigid = true contradicts guideway.type = {gtype!r}; give one of them")
        keys = VEHICLE_TYPES[vtype].keys
        for key in self.given:
            s, k = key.split(".")
            if s == "vehicle" and k != "type" and k not in keys:
                raise ValueError(f"vehicle.{k} does not apply to vehicle.type = {vtype!r}; "
                                 f"allowed: {', '.join(sorted(keys))}")
            if s == "suspension" and not VEHICLE_TYPES[vtype].uses_suspension:
                raise ValueError(f"{key} applies only to vehicle.type = 'maglev-car', not {vtype!r}")
        self._validate_levitation()
        sim = self.data["simulation"]
        if sim["method"] not in _METHODS:
            raise ValueError(f"simulation.method must be one of {', '.join(_METHODS)}, got {sim['method']!r}")
        check_range("simulation.rtol", sim["rtol"], 0.0, 1.0, low_open=True)
        check_positive("simulation.atol", sim["atol"])
        check_int("simulation.n_save", sim["n_save"], 3)
        check_int("simulation.max_steps", sim["max_steps"], 1)
        if sim["gap_rate"] not in _GAP_RATES:
            raise ValueError(f"simulation.gap_rate must be one of {', '.join(_GAP_RATES)}, got {sim['gap_rate']!r}")
        rough = self.data["roughness"]
        if rough["model"] not in ROUGHNESS_MODELS:
            raise ValueError(f"roughness.model must be one of {', '.join(ROUGHNESS_MODELS)}, got {rough['model']!r}")
        if rough["n_components"] is not None:
            check_int("roughness.n_components", rough["n_components"], 1, 1_000_000)
        if rough["dx"] is not None:
            check_positive("roughness.dx", rough["dx"])
        check_int("roughness.seed", rough["seed"], 0)
        if rough["amplitudes"] not in _AMPLITUDES:
            raise ValueError(f"roughness.amplitudes must be one of {', '.join(_AMPLITUDES)}, "
                             f"got {rough['amplitudes']!r}")
        self.psd()
        # building the models runs every range check of the constructors
        g, _ = self.build()
        check_positive("simulation.speed", sim["speed"])
        check_positive("simulation.tail_s", sim["tail_s"], allow_zero=True)
        if sim["probes"] is not None:
            p = np.atleast_1d(np.asarray(sim["probes"], float))
            if p.size == 0:
                raise ValueError("simulation.probes must list at least one position (m), or be left out")
            total = float(g.total_length())
            if np.any(p < 0) or np.any(p > total):
                raise ValueError(f"simulation.probes must lie in [0, {total:.6g}] m (the guideway), got {p}")
        if self.stability_position() is not None:
            check_position(g, self.stability_position(), "stability.position")

    def _validate_levitation(self):
        """``[vehicle]`` frame layout and ``[levitation]``: the checks that need several keys."""
        v, lev = self.data["vehicle"], self.data["levitation"]
        vtype, ltype = v["type"], lev["type"]
        if v["frame_masses"] is not None and v["frame_offsets"] is None and len(v["frame_masses"]) != 4:
            raise ValueError(f"vehicle.frame_offsets must be given for a car of {len(v['frame_masses'])} frames "
                             "(vehicle.frame_masses); its default 0, L/4, L/2, 3L/4 is for four frames")
        d = v["frame_offsets"] or [i * v["length"] / 4 for i in range(4)]
        if v["cg_offset"] is not None and d[0] == 0.0 and all(b > a for a, b in zip(d, d[1:])):
            if not 0.0 <= v["cg_offset"] <= max(d):
                raise ValueError(f"vehicle.cg_offset must lie within the frames, in [0, {max(d):.6g}] m behind the "
                                 f"front frame, got {v['cg_offset']!r}")
        if ltype not in LEVITATION_TYPES:
            raise ValueError(f"levitation.type must be one of {', '.join(LEVITATION_TYPES)}, got {ltype!r}")
        if ltype not in VEHICLE_TYPES[vtype].levitation_types:
            raise ValueError(f"levitation.type = {ltype!r} applies only to vehicle.type = 'maglev-car', "
                             f"not {vtype!r}")
        for key in sorted(self.given):
            s, k = key.split(".")
            if s == "levitation" and k != "type" and ltype == "linear":
                raise ValueError(f"{key} applies only to levitation.type = 'ems' (the linear law takes "
                                 "suspension.kp, cp); set levitation.type = \"ems\" or leave it out")
            if ltype == "ems" and key in ("suspension.kp", "suspension.cp"):
                raise ValueError(f"{key} is not used with levitation.type = 'ems' (the magnet's gap_gain and "
                                 "velocity_gain replace it); leave it out")
        if ltype != "ems":
            return
        for k in ("turns", "pole_area", "nominal_gap"):
            check_positive(f"levitation.{k}", lev[k])
        if not 0.0 <= lev["gap_min"] < lev["nominal_gap"]:
            raise ValueError(f"levitation.gap_min must be in [0, levitation.nominal_gap) = [0, "
                             f"{lev['nominal_gap']:.6g}) m, got {lev['gap_min']!r}")
        if lev["current_max"] is not None:
            check_positive("levitation.current_max", lev["current_max"])
        if lev["derivative"] not in DERIVATIVES:
            raise ValueError(f"levitation.derivative must be one of {', '.join(DERIVATIVES)}, "
                             f"got {lev['derivative']!r}")
        cg = lev["current_gain"]  # a finite number or "ideal" (the type check refuses the rest)
        if cg != _IDEAL and not cg > 0:
            raise ValueError(f"levitation.current_gain must be a number > 0 (V/A) or \"ideal\", got {cg!r}")

    # -- models --------------------------------------------------------------
    @property
    def speed(self) -> float:
        return float(self.data["simulation"]["speed"])

    @property
    def gap_rate(self) -> str:
        return str(self.data["simulation"]["gap_rate"])

    @property
    def tail_s(self) -> float:
        return float(self.data["simulation"]["tail_s"])

    @property
    def probes(self):
        p = self.data["simulation"]["probes"]
        return None if p is None else np.atleast_1d(np.asarray(p, float))

    @property
    def levitation_type(self) -> str:
        """``levitation.type``: ``"linear"`` or ``"ems"``."""
        return str(self.data["levitation"]["type"])

    @property
    def is_ems(self) -> bool:
        """Whether the vehicle levitates on controlled electromagnets (``levitation.type = "ems"``)."""
        return self.levitation_type == "ems"

    def stability_position(self) -> float | None:
        """``stability.position`` (m, the front frame), ``None`` when the file leaves it out."""
        p = self.data["stability"]["position"]
        return None if p is None else float(p)

    @property
    def guideway_type(self) -> str:
        """The registry name of the guideway (``guideway.rigid = true`` is ``"rigid"``)."""
        gw = self.data["guideway"]
        return "rigid" if gw["rigid"] else gw["type"]

    def guideway(self):
        """The guideway of ``[guideway]``, built by its registry entry."""
        return GUIDEWAY_TYPES[self.guideway_type](self.data["guideway"])

    def suspension(self) -> Suspension:
        return suspension_of(self.data["suspension"])

    def vehicle(self):
        """The vehicle of ``[vehicle]`` (with the levitation law of ``[levitation]``), built by
        its registry entry."""
        v = self.data["vehicle"]
        build = VEHICLE_TYPES[v["type"]].build
        if not self.is_ems:
            return build(v, self.suspension, self.gap_rate)
        sus = self.data["suspension"]
        return build(v, self.suspension, self.gap_rate,
                     levitation=ems_levitation(self.data["levitation"], sus["kp"], sus["cp"]))

    @property
    def rough(self) -> bool:
        """Whether ``simulate`` runs on a rough guideway: the file sets ``roughness.model``
        to something other than "smooth" (``montecarlo`` always uses the section)."""
        return "roughness.model" in self.given and self.data["roughness"]["model"] != "smooth"

    def psd(self):
        """The roughness PSD of ``[roughness]`` (``None`` for model "smooth")."""
        r = self.data["roughness"]
        if r["model"] == "smooth":
            return None
        params = {k: r[k] for k in ("A", "w", "r_f", "strength", "wavelength_min", "wavelength_max")}
        if r["model"] == "filter":
            for k in ("r_f", "strength"):
                if r[k] is None:
                    raise ValueError(f"roughness.{k} is required for roughness.model = 'filter'")
        return make_psd(r["model"], **params)

    def profile_generator(self, max_speed: float | None = None):
        """A :class:`~maglev_jax.studies.montecarlo.ProfileGenerator` covering the window at
        speeds up to ``max_speed`` (default: ``simulation.speed``)."""
        g, v = self.build()
        r = self.data["roughness"]
        return ProfileGenerator.covering(self.psd(), g, v, max_speed or self.speed, self.tail_s,
                                         dx=r["dx"], n_components=r["n_components"], amplitudes=r["amplitudes"])

    def build(self):
        """``(guideway, vehicle)`` described by this configuration."""
        return self.guideway(), self.vehicle()

    def n_save(self, max_speed: float | None = None) -> int:
        """Saved instants of a run: ``simulation.n_save`` when the file sets it, else
        the default 2001 raised to what the roughness band needs at ``max_speed``
        (default ``simulation.speed``): at least
        :data:`~maglev_jax.solvers.resolution.SAVES_PER_WAVELENGTH` saved instants per
        shortest wavelength over the window, so the default rough runs pass
        :func:`~maglev_jax.solvers.resolution.check_resolution`."""
        s = self.data["simulation"]
        if "simulation.n_save" in self.given:
            return int(s["n_save"])
        psd = self.psd()
        if psd is None:
            return int(s["n_save"])
        V = float(max_speed or self.speed)
        g, v = self.build()
        t_end = float(crossing_length(g, v)) / V + self.tail_s
        need = math.ceil(SAVES_PER_WAVELENGTH * V * t_end / float(psd.wavelength_min) * (1 - 1e-12)) + 1
        return max(int(s["n_save"]), need)

    def solver(self, max_speed: float | None = None) -> SolverConfig:
        """The :class:`~maglev_jax.solvers.adaptive.SolverConfig` of ``[simulation]``, with
        :meth:`n_save` for runs up to ``max_speed`` (default ``simulation.speed``)."""
        s = self.data["simulation"]
        return SolverConfig(method=s["method"], rtol=float(s["rtol"]), atol=float(s["atol"]),
                            n_save=self.n_save(max_speed), max_steps=s["max_steps"])

    def to_toml(self) -> str:
        """The full parameter set as TOML text (``None`` entries omitted)."""
        vtype = self.data["vehicle"]["type"]
        lines = []
        for section, values in self.data.items():
            if section == "suspension" and not VEHICLE_TYPES[vtype].uses_suspension:
                continue
            lines.append(f"[{section}]")
            for k, v in values.items():
                if v is None or (section == "vehicle" and k != "type" and k not in VEHICLE_TYPES[vtype].keys):
                    continue
                if (section == "levitation" and k != "type" and not self.is_ems) or \
                        (section == "suspension" and k in ("kp", "cp") and self.is_ems):
                    continue
                if isinstance(v, bool):
                    lines.append(f"{k} = {'true' if v else 'false'}")
                elif isinstance(v, str):
                    lines.append(f'{k} = "{v}"')
                elif isinstance(v, (list, tuple)):
                    lines.append(f"{k} = [{', '.join(repr(float(x)) for x in v)}]")
                else:
                    lines.append(f"{k} = {v!r}")
            lines.append("")
        return "\n".join(lines)


def _frame_mass_total(vehicle: dict, given: set):
    """``vehicle.frame_mass_total`` is the sum of ``vehicle.frame_masses`` when these are given
    (both given: they must agree)."""
    masses = vehicle["frame_masses"]
    if masses is None:
        return
    total = float(sum(masses))
    if "vehicle.frame_mass_total" in given and not math.isclose(vehicle["frame_mass_total"], total, rel_tol=1e-9):
        raise ValueError(f"vehicle.frame_mass_total must be the sum of vehicle.frame_masses ({total:.6g} kg), got "
                         f"{vehicle['frame_mass_total']!r}; give one of them")
    vehicle["frame_mass_total"] = total


def load_config(path: str | Path | None = None) -> Config:
    """Read a TOML parameter file (``None``: the defaults).

    Raises:
        ValueError: unreadable file, TOML syntax error, unknown key or bad value.
        TypeError: a value of the wrong type.
    """
    if path is None:
        return Config.from_dict({})
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except OSError as e:
        raise ValueError(f"cannot read parameter file {str(p)!r}: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise ValueError(f"cannot read parameter file {str(p)!r}: not UTF-8 text (byte {e.start})") from None
    try:
        user = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"parameter file {str(p)!r} is not valid TOML: {e}") from None
    return Config.from_dict(user)
