"""Parameter-file keys of the EMS vehicle (``maglev_jax.io.config``): ``[levitation]``,
``[stability]`` and the frame layout of ``[vehicle]`` (MODEL.md section 8).

Every test builds models only (no simulation): a few seconds for the module. The
default EMS car is the small-signal equal of the paper's car: its linearised law is the
paper's ``k_p, c_p`` to rounding (1e-9 relative asked; the gains are inverted exactly).
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from maglev_jax.io.config import DEFAULTS, Config, load_config
from maglev_jax.io.registry import LEVITATION_TYPES, VEHICLE_TYPES
from maglev_jax.model import presets
from maglev_jax.model.ems import EMSLevitation, equivalent_gains
from maglev_jax.model.vehicle import G, MaglevCar
from maglev_jax.solvers.stability import default_position

REFERENCE_TOML = """\
[guideway]
n_spans = 1
span_length = 24.0
mass_per_length = 400.0
elastic_modulus = 1.68e9
second_moment = 1.0
damping_ratio = 0.02
n_modes = 2
[vehicle]
car_mass = 2767.5
frame_masses = [300.0, 300.0]
frame_offsets = [0.0, 4.8]
pitch = false
length = 4.8
[suspension]
ks = 2e7
cs = 5000.0
[levitation]
type = "ems"
gap_gain = 5500.0
velocity_gain = 50.0
derivative = "absolute"
current_gain = 65.0
[stability]
position = 14.4
"""
"""The reference case of MODEL.md section 8 (Li et al. 2015) as a parameter file."""

EMS = '[levitation]\ntype = "ems"\n'


def write(tmp_path, text, name="params.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


# ---------------------------------------------------------------------------
# defaults
# ---------------------------------------------------------------------------
def test_new_sections_default_to_the_linear_paper_car():
    cfg = load_config()
    assert cfg.levitation_type == "linear" and not cfg.is_ems
    assert cfg.stability_position() is None
    assert DEFAULTS["levitation"]["type"] == "linear" and DEFAULTS["stability"] == {"position": None}
    _, car = cfg.build()
    assert car.levitation is None and car.pitch and car.paper_geometry
    assert LEVITATION_TYPES == ("linear", "ems")
    assert VEHICLE_TYPES["maglev-car"].levitation_types == {"linear", "ems"}
    assert VEHICLE_TYPES["sprung-mass"].levitation_types == {"linear"}


def test_default_ems_car_is_the_small_signal_paper_car():
    cfg = Config.from_dict({"levitation": {"type": "ems"}})
    assert cfg.is_ems
    _, car = cfg.build()
    law = car.levitation
    assert isinstance(law, EMSLevitation)
    assert law.derivative == "gap" and law.ideal
    assert law.current_max is None and float(law.gap_min) == 0.0
    np.testing.assert_allclose([float(law.turns), float(law.pole_area), float(law.nominal_gap)], [270.0, 0.115, 0.010])
    sys = car.assemble()
    W = (presets.TABLE2_VEHICLE["car_mass"] + presets.TABLE2_VEHICLE["frame_mass_total"]) * G / 4
    np.testing.assert_allclose(sys.weights, W, rtol=1e-14)
    kP, kD = equivalent_gains(2.95e7, 537500.0, sys.weights)
    np.testing.assert_allclose(law.gap_gain, kP, rtol=1e-14)
    np.testing.assert_allclose(law.velocity_gain, kD, rtol=1e-14)
    k, c = sys.linearized().levitation.linear_coefficients()
    np.testing.assert_allclose(k, presets.TABLE5_INITIAL["kp"], rtol=1e-9)
    np.testing.assert_allclose(c, presets.TABLE5_INITIAL["cp"], rtol=1e-9)
    # the rest of the car is the paper's
    _, paper = Config.from_dict({}).build()
    for name in ("M", "C", "K", "offsets", "weights"):
        np.testing.assert_allclose(getattr(sys, name), getattr(paper.assemble(), name), rtol=1e-14, err_msg=name)


def test_given_gains_and_magnet_are_used():
    cfg = Config.from_dict({"levitation": {"type": "ems", "turns": 300, "pole_area": 0.1, "nominal_gap": 0.012,
                                           "gap_min": 0.002, "current_max": 150.0, "gap_gain": 6000.0,
                                           "velocity_gain": 40.0, "derivative": "absolute",
                                           "current_gain": 80.0}})
    law = cfg.build()[1].levitation
    assert law.derivative == "absolute" and not law.ideal
    for name, value in (("turns", 300.0), ("pole_area", 0.1), ("nominal_gap", 0.012), ("gap_min", 0.002),
                        ("current_max", 150.0), ("gap_gain", 6000.0), ("velocity_gain", 40.0),
                        ("current_gain", 80.0)):
        np.testing.assert_allclose(getattr(law, name), value, err_msg=name)
    # one gain given, the other one defaults to the small-signal equal at this magnet
    car = Config.from_dict({"levitation": {"type": "ems", "gap_gain": 6000.0, "turns": 300}}).build()[1]
    law, W = car.levitation, car.assemble().weights
    np.testing.assert_allclose(law.gap_gain, 6000.0)
    _, kD = equivalent_gains(2.95e7, 537500.0, W, turns=300.0)
    np.testing.assert_allclose(law.velocity_gain, kD, rtol=1e-14)


def test_reference_case_file_builds_the_li2015_unit(tmp_path):
    cfg = load_config(write(tmp_path, REFERENCE_TOML))
    assert cfg.stability_position() == 14.4
    g, car = cfg.build()
    g_ref, car_ref, x_ref = presets.li2015_case(65.0)
    assert isinstance(car, MaglevCar) and not car.pitch and car.frames_per_car == 2
    assert cfg.data["vehicle"]["frame_mass_total"] == 600.0  # the sum of frame_masses
    sys, ref = car.assemble(), car_ref.assemble()
    for name in ("M", "C", "K", "offsets", "weights"):
        np.testing.assert_allclose(getattr(sys, name), getattr(ref, name), rtol=1e-14, err_msg=name)
    np.testing.assert_allclose(sys.weights, presets.LI2015_CASE["static_force"], rtol=1e-6)
    for name in ("turns", "pole_area", "nominal_gap", "gap_gain", "velocity_gain", "current_gain"):
        np.testing.assert_allclose(getattr(sys.levitation, name), getattr(ref.levitation, name), err_msg=name)
    assert sys.levitation.derivative == "absolute" and not sys.levitation.ideal
    np.testing.assert_allclose(g.frequencies(), g_ref.frequencies(), rtol=1e-14)
    assert float(default_position(g, car)) == pytest.approx(x_ref)


@pytest.mark.parametrize("text", [EMS, REFERENCE_TOML, EMS + "[stability]\nposition = 30.0\n",
                                  "[vehicle]\npitch = false\ncg_offset = 10.0\n"],
                         ids=["ems-defaults", "reference", "ems-position", "heave-only"])
def test_to_toml_round_trips(tmp_path, text):
    cfg = load_config(write(tmp_path, text))
    parsed = tomllib.loads(cfg.to_toml())
    if cfg.is_ems:
        assert "kp" not in parsed["suspension"] and "cp" not in parsed["suspension"]
    else:
        assert set(parsed["levitation"]) == {"type"}
    again = load_config(write(tmp_path, cfg.to_toml(), "again.toml"))
    assert again.data == cfg.data


def test_frame_layout_keys(tmp_path):
    cfg = Config.from_dict({"vehicle": {"frame_masses": [7000.0, 9000.0, 9000.0, 7000.0], "cg_offset": 9.0,
                                        "pitch": True}})
    _, car = cfg.build()
    np.testing.assert_allclose(car.masses_in_car(), [7000.0, 9000.0, 9000.0, 7000.0])
    np.testing.assert_allclose(car.lever_arms(), 9.0 - np.arange(4) * 24.768 / 4)
    # the static loads carry the whole car
    np.testing.assert_allclose(np.sum(car.assemble().weights), (29200.0 + 32000.0) * G, rtol=1e-12)
    # consistent frame_mass_total is accepted, frame_offsets of another count with offsets
    Config.from_dict({"vehicle": {"frame_masses": [1.0e4, 2.2e4], "frame_mass_total": 3.2e4,
                                  "frame_offsets": [0.0, 20.0]}})
    _, car = Config.from_dict({"vehicle": {"frame_offsets": [0.0, 8.0, 16.0]}}).build()
    assert car.frames_per_car == 3
    np.testing.assert_allclose(car.masses_in_car(), 32000.0 / 3)


def test_ems_applies_to_trains():
    _, car = Config.from_dict({"vehicle": {"n_cars": 2}, "levitation": {"type": "ems"}}).build()
    k, c = car.assemble().linearized().levitation.linear_coefficients()
    assert k.shape == (8,)
    np.testing.assert_allclose(k, 2.95e7, rtol=1e-9)
    np.testing.assert_allclose(c, 537500.0, rtol=1e-9)


# ---------------------------------------------------------------------------
# bad input: the exception type and the key in its one-line message
# ---------------------------------------------------------------------------
BAD = [
    # (id, TOML text, exception, texts that must be in the message)
    ("turns-zero", EMS + "turns = 0\n", ValueError, ["levitation.turns", "> 0"]),
    ("turns-neg", EMS + "turns = -270\n", ValueError, ["levitation.turns", "> 0"]),
    ("pole_area-zero", EMS + "pole_area = 0.0\n", ValueError, ["levitation.pole_area", "> 0"]),
    ("nominal_gap-zero", EMS + "nominal_gap = 0.0\n", ValueError, ["levitation.nominal_gap", "> 0"]),
    ("nominal_gap-neg", EMS + "nominal_gap = -0.01\n", ValueError, ["levitation.nominal_gap", "> 0"]),
    ("gap_min-at-nominal", EMS + "gap_min = 0.010\n", ValueError, ["levitation.gap_min", "[0, 0.01)"]),
    ("gap_min-above", EMS + "nominal_gap = 0.008\ngap_min = 0.009\n", ValueError,
     ["levitation.gap_min", "[0, 0.008)"]),
    ("gap_min-neg", EMS + "gap_min = -0.001\n", ValueError, ["levitation.gap_min", "[0, 0.01)"]),
    ("derivative-unknown", EMS + 'derivative = "relative"\n', ValueError,
     ["levitation.derivative", "absolute", "gap"]),
    ("derivative-number", EMS + "derivative = 1\n", TypeError, ["levitation.derivative"]),
    ("current_gain-zero", EMS + "current_gain = 0.0\n", ValueError, ["levitation.current_gain", "> 0"]),
    ("current_gain-neg", EMS + "current_gain = -65.0\n", ValueError, ["levitation.current_gain", "> 0"]),
    ("current_gain-word", EMS + 'current_gain = "infinite"\n', TypeError,
     ["levitation.current_gain", "> 0", "ideal"]),
    ("current_gain-bool", EMS + "current_gain = true\n", TypeError, ["levitation.current_gain", "ideal"]),
    ("current_gain-nan", EMS + "current_gain = nan\n", ValueError, ["levitation.current_gain", "finite"]),
    ("current_max-zero", EMS + "current_max = 0.0\n", ValueError, ["levitation.current_max", "> 0"]),
    ("current_max-neg", EMS + "current_max = -10.0\n", ValueError, ["levitation.current_max", "> 0"]),
    ("gap_gain-string", EMS + 'gap_gain = "high"\n', TypeError, ["levitation.gap_gain"]),
    ("gap_gain-inf", EMS + "gap_gain = inf\n", ValueError, ["levitation.gap_gain", "finite"]),
    ("type-unknown", '[levitation]\ntype = "eds"\n', ValueError, ["levitation.type", "linear", "ems"]),
    ("type-number", "[levitation]\ntype = 1\n", TypeError, ["levitation.type"]),
    ("key-with-default-linear", "[levitation]\nturns = 270\n", ValueError, ["levitation.turns", "'ems'"]),
    ("key-with-linear", '[levitation]\ntype = "linear"\ngap_gain = 5500.0\n', ValueError,
     ["levitation.gap_gain", "'ems'"]),
    ("derivative-with-linear", '[levitation]\ntype = "linear"\nderivative = "gap"\n', ValueError,
     ["levitation.derivative", "'ems'"]),
    ("kp-with-ems", EMS + "[suspension]\nkp = 2.95e7\n", ValueError, ["suspension.kp", "ems"]),
    ("cp-with-ems", EMS + "[suspension]\ncp = 537500.0\n", ValueError, ["suspension.cp", "ems"]),
    ("ems-on-sprung-mass", '[vehicle]\ntype = "sprung-mass"\n' + EMS, ValueError,
     ["levitation.type", "maglev-car", "sprung-mass"]),
    ("ems-on-moving-force", '[vehicle]\ntype = "moving-force"\n' + EMS, ValueError,
     ["levitation.type", "maglev-car", "moving-force"]),
    ("unknown-levitation-key", EMS + "coil_resistance = 1.0\n", ValueError, ["levitation.coil_resistance"]),
    ("unknown-stability-key", "[stability]\nspeed = 10.0\n", ValueError, ["stability.speed", "position"]),
    ("position-beyond", "[stability]\nposition = 60.0\n", ValueError, ["stability.position", "[0, 49.536]"]),
    ("position-neg", "[stability]\nposition = -1.0\n", ValueError, ["stability.position", "[0, 49.536]"]),
    ("position-nan", "[stability]\nposition = nan\n", ValueError, ["stability.position"]),
    ("position-string", '[stability]\nposition = "midspan"\n', TypeError, ["stability.position"]),
    ("position-reference-beyond", REFERENCE_TOML.replace("position = 14.4", "position = 24.5"), ValueError,
     ["stability.position", "[0, 24]"]),
    ("frames-lengths-differ", "[vehicle]\nframe_masses = [300.0, 300.0]\nframe_offsets = [0.0, 2.0, 4.0]\n",
     ValueError, ["vehicle.frame_masses", "vehicle.frame_offsets"]),
    ("frame_offsets-not-from-0", "[vehicle]\nframe_offsets = [1.0, 5.0, 9.0, 13.0]\n", ValueError,
     ["vehicle.frame_offsets", "start at 0"]),
    ("frame_offsets-not-increasing", "[vehicle]\nframe_offsets = [0.0, 5.0, 5.0, 13.0]\n", ValueError,
     ["vehicle.frame_offsets", "increase"]),
    ("frame_offsets-neg", "[vehicle]\nframe_offsets = [0.0, -5.0]\n", ValueError, ["vehicle.frame_offsets"]),
    ("frame_offsets-scalar", "[vehicle]\nframe_offsets = 0.0\n", TypeError, ["vehicle.frame_offsets", "list"]),
    ("frame_masses-empty", "[vehicle]\nframe_masses = []\n", ValueError, ["vehicle.frame_masses"]),
    ("frame_masses-zero", "[vehicle]\nframe_masses = [8000.0, 0.0, 8000.0, 8000.0]\n", ValueError,
     ["vehicle.frame_masses", "> 0"]),
    ("frame_masses-without-offsets", "[vehicle]\nframe_masses = [300.0, 300.0]\n", ValueError,
     ["vehicle.frame_offsets", "four frames"]),
    ("frame_mass_total-disagrees", "[vehicle]\nframe_masses = [8000.0, 8000.0, 8000.0, 8000.0]\n"
                                   "frame_mass_total = 30000.0\n", ValueError,
     ["vehicle.frame_mass_total", "vehicle.frame_masses", "32000"]),
    ("one-frame-with-pitch", "[vehicle]\nframe_masses = [300.0]\nframe_offsets = [0.0]\n", ValueError,
     ["vehicle.frame_masses", "pitch"]),
    ("cg_offset-beyond", "[vehicle]\ncg_offset = 20.0\n", ValueError, ["vehicle.cg_offset", "[0, 18.576]"]),
    ("cg_offset-neg", "[vehicle]\ncg_offset = -1.0\n", ValueError, ["vehicle.cg_offset", "[0, 18.576]"]),
    ("cg_offset-beyond-given-frames", "[vehicle]\nframe_offsets = [0.0, 10.0]\ncg_offset = 10.5\n", ValueError,
     ["vehicle.cg_offset", "[0, 10]"]),
    ("pitch-int", "[vehicle]\npitch = 1\n", TypeError, ["vehicle.pitch", "true or false"]),
    ("pitch-string", '[vehicle]\npitch = "no"\n', TypeError, ["vehicle.pitch"]),
    ("pitch-on-sprung-mass", '[vehicle]\ntype = "sprung-mass"\npitch = false\n', ValueError, ["vehicle.pitch"]),
    ("ks-per-frame-count", REFERENCE_TOML.replace("ks = 2e7", "ks = [2e7, 2e7, 2e7]"), ValueError,
     ["suspension.ks", "2 entries"]),
]
"""Shared with tests/io/test_cli_stability.py (the same files through the command line)."""


@pytest.mark.parametrize("name,text,exc,needles", [pytest.param(*c, id=c[0]) for c in BAD])
def test_bad_input_names_the_key(tmp_path, name, text, exc, needles):
    with pytest.raises((ValueError, TypeError)) as info:
        load_config(write(tmp_path, text))
    assert type(info.value) is exc, f"{type(info.value).__name__}: {info.value}"
    msg = str(info.value)
    assert len(msg.splitlines()) == 1, msg
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"
    # the same dict at the from_dict level
    with pytest.raises(exc):
        Config.from_dict(tomllib.loads(text))


def test_valid_edge_values():
    """gap_min just below the nominal gap, the position at both ends of the guideway,
    cg_offset at the frames' ends, one frame on a heave-only body."""
    Config.from_dict({"levitation": {"type": "ems", "gap_min": 0.0099}})
    for x in (0.0, 49.536):
        assert Config.from_dict({"stability": {"position": x}}).stability_position() == x
    for c in (0.0, 18.576):
        Config.from_dict({"vehicle": {"cg_offset": c}})
    _, car = Config.from_dict({"vehicle": {"pitch": False, "frame_masses": [500.0], "frame_offsets": [0.0]},
                               "levitation": {"type": "ems", "current_gain": 65}}).build()
    assert car.frames_per_car == 1 and car.dofs_per_car == 2
    # levitation.type = "linear" may be written out for any vehicle type
    Config.from_dict({"vehicle": {"type": "sprung-mass"}, "levitation": {"type": "linear"}})


def test_with_overrides_keeps_the_ems_keys(tmp_path):
    cfg = load_config(write(tmp_path, REFERENCE_TOML))
    new = cfg.with_overrides(guideway__n_modes=3, stability__position=12.0)
    assert new.is_ems and new.stability_position() == 12.0
    assert new.data["levitation"] == cfg.data["levitation"]
    assert new.data["vehicle"]["frame_mass_total"] == 600.0
    with pytest.raises(ValueError, match=r"stability\.position"):
        cfg.with_overrides(stability__position=25.0)
