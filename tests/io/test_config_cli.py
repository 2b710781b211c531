"""Tests of the parameter files (``maglev_jax.io.config``) and the command line
(``maglev_jax.cli``): defaults, validation, overrides, JSON output and files.

Runtime: each real simulation compiles for a few seconds, so the CLI runs use
few modes, a short tail and ``n_save = 401``, and the runs shared by several
tests are done once per module.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import maglev_jax as mj
from maglev_jax.cli import main
from maglev_jax.io.config import DEFAULTS, Config, load_config

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("io_test_config_cli")

REQUIRED_JSON_KEYS = (
    "speed_m_s", "n_spans", "n_modes", "max_deflection_m", "static_deflection_m", "daf",
    "car_body_accel_peak_g", "car_end_accel_peak_g", "frame_accel_peak_g", "ride_index",
)
FAST_SIM = "[simulation]\ntail_s = 0.1\nn_save = 401\n"



def write(tmp_path: Path, text: str, name: str = "params.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def run_cli(*argv):
    """``main(["simulate", *argv])`` in-process: (return code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["simulate", *map(str, argv)])
    return rc, out.getvalue(), err.getvalue()


def _as_params(cases):
    """Plain tuples become ``pytest.param(..., id=first item)``; ``pytest.param`` entries stay."""
    return [c if hasattr(c, "marks") else pytest.param(*c, id=c[0]) for c in cases]


def assert_one_line_error(err: str, *needles: str):
    lines = err.splitlines()
    assert len(lines) == 1, f"expected exactly one stderr line, got {lines!r}"
    assert lines[0].startswith("maglev-jax: error: "), lines[0]
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], f"{n!r} not named in {lines[0]!r}"


# ---------------------------------------------------------------------------
# 1. defaults and round trips
# ---------------------------------------------------------------------------
def test_defaults_equal_DEFAULTS():
    cfg = load_config()
    assert cfg.data == DEFAULTS
    assert cfg.data is not DEFAULTS
    assert cfg.given == frozenset()
    assert cfg == Config.from_dict({}) == Config.from_dict(None)
    # the defaults are the paper's tables
    for k, v in mj.TABLE1_GUIDEWAY.items():
        assert cfg.data["guideway"][k] == v
    for k, v in mj.TABLE2_VEHICLE.items():
        assert cfg.data["vehicle"][k] == v
    assert cfg.data["suspension"] == mj.TABLE5_INITIAL
    assert cfg.speed == 150.0 and cfg.tail_s == 0.5 and cfg.probes is None
    g, v = cfg.build()
    assert isinstance(g, mj.ModalBeam) and g.n_spans == 2 and g.n_modes == 10
    assert isinstance(v, mj.MaglevCar) and v.n_cars == 1


def test_file_changes_only_the_given_keys(tmp_path):
    before = copy.deepcopy(DEFAULTS)
    p = write(tmp_path, "[guideway]\nn_spans = 3\ndamping_ratio = 0.0\n"
                        "[suspension]\nkp = [3.0e7, 3.0e7, 2.9e7, 2.9e7]\n"
                        "[simulation]\nspeed = 100\ntail_s = 0.0\n")
    cfg = load_config(p)
    assert load_config(str(p)) == cfg  # str and Path alike
    changed = {("guideway", "n_spans"): 3, ("guideway", "damping_ratio"): 0.0,
               ("suspension", "kp"): [3.0e7, 3.0e7, 2.9e7, 2.9e7],
               ("simulation", "speed"): 100, ("simulation", "tail_s"): 0.0}
    for section, values in DEFAULTS.items():
        for key, default in values.items():
            expected = changed.get((section, key), default)
            assert cfg.data[section][key] == expected, f"{section}.{key}"
    assert cfg.given == frozenset(f"{s}.{k}" for s, k in changed)
    assert DEFAULTS == before  # loading never mutates the defaults
    g, _ = cfg.build()
    assert g.n_spans == 3
    assert cfg.speed == 100.0 and cfg.tail_s == 0.0


def test_with_overrides(tmp_path):
    cfg = load_config(write(tmp_path, "[guideway]\nn_modes = 4\n[simulation]\nspeed = 90.0\n"))
    new = cfg.with_overrides(guideway__n_spans=3, simulation__speed=100.0, guideway__rigid=None)
    assert new.data["guideway"]["n_spans"] == 3
    assert new.speed == 100.0
    assert new.data["guideway"]["n_modes"] == 4  # file value kept
    assert new.data["guideway"]["rigid"] is False  # None is skipped
    assert new.given == {"guideway.n_modes", "guideway.n_spans", "simulation.speed"}
    g, _ = new.build()
    assert g.n_spans == 3 and g.n_modes == 4
    # the original is unchanged
    assert cfg.speed == 90.0 and cfg.data["guideway"]["n_spans"] == 2
    assert cfg.with_overrides() == cfg
    # overrides are validated like the file
    with pytest.raises(ValueError, match=r"simulation\.speed"):
        cfg.with_overrides(simulation__speed=-1.0)
    with pytest.raises(ValueError, match=r"guideway\.n_spans"):
        cfg.with_overrides(guideway__n_spans=0)


@pytest.mark.parametrize("vtype", ["maglev-car", "sprung-mass", "moving-force"])
def test_to_toml_is_valid_toml_with_the_data(vtype):
    cfg = Config.from_dict({"vehicle": {"type": vtype}, "guideway": {"n_spans": 3, "span_length": [20.0, 25, 30.0]}})
    parsed = tomllib.loads(cfg.to_toml())
    assert ("suspension" in parsed) == (vtype == "maglev-car")
    for section, values in parsed.items():
        for key, value in values.items():
            assert value == cfg.data[section][key], f"{section}.{key}"
    # only the keys that apply to this vehicle type are written, so the text re-loads
    assert Config.from_dict(parsed).data == cfg.data


@pytest.mark.parametrize("user", [
    {},
    {"guideway": {"n_spans": 3, "span_length": [20.0, 25.0, 30.0]}, "simulation": {"speed": 120.0}},
    {"vehicle": {"type": "sprung-mass", "mass": 6000.0}},
    {"vehicle": {"type": "moving-force", "loads": [1e5], "offsets": [0.0]}},
], ids=["defaults", "unequal-spans", "sprung-mass", "moving-force"])
def test_to_toml_reloads_to_the_same_data(tmp_path, user):
    cfg = Config.from_dict(user)
    again = load_config(write(tmp_path, cfg.to_toml()))
    assert again.data == cfg.data


# ---------------------------------------------------------------------------
# 2. invalid input: exception type and the key in the message
# ---------------------------------------------------------------------------
INVALID = [
    # (id, TOML text, exception, text that must be in the message)
    ("span_length-zero", "[guideway]\nspan_length = 0.0\n", ValueError, "guideway.span_length"),
    ("span_length-neg", "[guideway]\nspan_length = -24.0\n", ValueError, "guideway.span_length"),
    ("span_length-nan", "[guideway]\nspan_length = nan\n", ValueError, "guideway.span_length"),
    ("span_length-inf", "[guideway]\nspan_length = inf\n", ValueError, "guideway.span_length"),
    ("span_length-list-neg", "[guideway]\nspan_length = [24.0, -1.0]\n", ValueError, "guideway.span_length"),
    ("span_length-list-nan", "[guideway]\nspan_length = [24.0, nan]\n", ValueError, "guideway.span_length"),
    ("span_list-vs-n_spans", "[guideway]\nn_spans = 3\nspan_length = [20.0, 25.0]\n", ValueError,
     "guideway.span_length"),
    ("span_list-vs-default-n_spans", "[guideway]\nspan_length = [20.0, 25.0, 30.0]\n", ValueError,
     "guideway.span_length"),
    ("elastic_modulus-zero", "[guideway]\nelastic_modulus = 0.0\n", ValueError, "guideway.elastic_modulus"),
    ("elastic_modulus-minus-inf", "[guideway]\nelastic_modulus = -inf\n", ValueError, "guideway.elastic_modulus"),
    ("second_moment-neg", "[guideway]\nsecond_moment = -0.5\n", ValueError, "guideway.second_moment"),
    ("mass_per_length-nan", "[guideway]\nmass_per_length = nan\n", ValueError, "guideway.mass_per_length"),
    ("mass_per_length-zero", "[guideway]\nmass_per_length = 0\n", ValueError, "guideway.mass_per_length"),
    ("damping_ratio-one", "[guideway]\ndamping_ratio = 1.0\n", ValueError, "guideway.damping_ratio"),
    ("damping_ratio-neg", "[guideway]\ndamping_ratio = -0.01\n", ValueError, "guideway.damping_ratio"),
    ("damping_ratio-nan", "[guideway]\ndamping_ratio = nan\n", ValueError, "guideway.damping_ratio"),
    ("n_modes-zero", "[guideway]\nn_modes = 0\n", ValueError, "guideway.n_modes"),
    ("n_modes-neg", "[guideway]\nn_modes = -3\n", ValueError, "guideway.n_modes"),
    ("n_modes-too-many", "[guideway]\nn_modes = 201\n", ValueError, "guideway.n_modes"),
    ("n_spans-zero", "[guideway]\nn_spans = 0\n", ValueError, "guideway.n_spans"),
    ("n_spans-too-many", "[guideway]\nn_spans = 65\n", ValueError, "guideway.n_spans"),
    ("rigid-unequal-spans", "[guideway]\nrigid = true\nn_spans = 2\nspan_length = [20.0, 25.0]\n", ValueError,
     "guideway.span_length"),
    ("length-zero", "[vehicle]\nlength = 0.0\n", ValueError, "vehicle.length"),
    ("car_mass-neg", "[vehicle]\ncar_mass = -29200.0\n", ValueError, "vehicle.car_mass"),
    ("pitch_inertia-inf", "[vehicle]\npitch_inertia = inf\n", ValueError, "vehicle.pitch_inertia"),
    ("frame_mass_total-zero", "[vehicle]\nframe_mass_total = 0.0\n", ValueError, "vehicle.frame_mass_total"),
    ("car_spacing-zero", "[vehicle]\ncar_spacing = 0.0\n", ValueError, "vehicle.car_spacing"),
    ("car_spacing-overlap", "[vehicle]\nn_cars = 2\ncar_spacing = 10.0\n", ValueError, "vehicle.car_spacing"),
    ("n_cars-zero", "[vehicle]\nn_cars = 0\n", ValueError, "vehicle.n_cars"),
    ("kp-zero", "[suspension]\nkp = 0.0\n", ValueError, "suspension.kp"),
    ("ks-neg", "[suspension]\nks = -1.0\n", ValueError, "suspension.ks"),
    ("cp-neg", "[suspension]\ncp = -1.0\n", ValueError, "suspension.cp"),
    ("cs-nan", "[suspension]\ncs = nan\n", ValueError, "suspension.cs"),
    ("kp-list-neg", "[suspension]\nkp = [2.95e7, 2.95e7, -1.0, 2.95e7]\n", ValueError, "suspension.kp"),
    ("kp-list-length", "[suspension]\nkp = [2.95e7, 2.95e7]\n", ValueError, "suspension.kp"),
    ("sprung-mass-zero", '[vehicle]\ntype = "sprung-mass"\nmass = 0.0\n', ValueError, "vehicle.mass"),
    ("sprung-stiffness-neg", '[vehicle]\ntype = "sprung-mass"\nstiffness = -1.0\n', ValueError,
     "vehicle.stiffness"),
    ("sprung-damping-neg", '[vehicle]\ntype = "sprung-mass"\ndamping = -1.0\n', ValueError, "vehicle.damping"),
    ("loads-neg", '[vehicle]\ntype = "moving-force"\nloads = [1e5, -1e5]\noffsets = [0.0, 5.0]\n', ValueError,
     "vehicle.loads"),
    ("offsets-neg", '[vehicle]\ntype = "moving-force"\nloads = [1e5]\noffsets = [-1.0]\n', ValueError,
     "vehicle.offsets"),
    ("offsets-vs-loads", '[vehicle]\ntype = "moving-force"\nloads = [1e5, 1e5]\noffsets = [0.0]\n', ValueError,
     "vehicle.offsets"),
    ("speed-zero", "[simulation]\nspeed = 0.0\n", ValueError, "simulation.speed"),
    ("speed-neg", "[simulation]\nspeed = -5.0\n", ValueError, "simulation.speed"),
    ("speed-nan", "[simulation]\nspeed = nan\n", ValueError, "simulation.speed"),
    ("speed-inf", "[simulation]\nspeed = inf\n", ValueError, "simulation.speed"),
    ("tail_s-neg", "[simulation]\ntail_s = -0.1\n", ValueError, "simulation.tail_s"),
    ("tail_s-nan", "[simulation]\ntail_s = nan\n", ValueError, "simulation.tail_s"),
    ("probes-beyond", "[simulation]\nprobes = [10.0, 60.0]\n", ValueError, "simulation.probes"),
    ("probes-negative", "[simulation]\nprobes = -1.0\n", ValueError, "simulation.probes"),
    ("probes-nan", "[simulation]\nprobes = [nan]\n", ValueError, "simulation.probes"),
    ("probes-beyond-3-spans", "[guideway]\nn_spans = 3\nspan_length = [10.0, 10.0, 12.0]\n"
                              "[simulation]\nprobes = [32.5]\n", ValueError, "simulation.probes"),
    pytest.param("rtol-zero", "[simulation]\nrtol = 0.0\n", ValueError, "simulation.rtol", id="rtol-zero"),
    pytest.param("atol-neg", "[simulation]\natol = -1e-12\n", ValueError, "simulation.atol", id="atol-neg"),
    pytest.param("n_save-two", "[simulation]\nn_save = 2\n", ValueError, "simulation.n_save", id="n_save-two"),
    pytest.param("method-unknown", '[simulation]\nmethod = "rk4"\n', ValueError, "simulation.method",
                 id="method-unknown"),
    ("gap_rate-unknown", '[simulation]\ngap_rate = "convective"\n', ValueError, "simulation.gap_rate"),
    ("gap_rate-number", "[simulation]\ngap_rate = 1\n", TypeError, "simulation.gap_rate"),
    ("amplitudes-unknown", '[roughness]\namplitudes = "rayleigh"\n', ValueError, "roughness.amplitudes"),
    # unknown sections / keys, keys of another vehicle type
    ("unknown-key", "[guideway]\nspan_lenght = 24.0\n", ValueError, "guideway.span_lenght"),
    ("unknown-key-simulation", "[simulation]\nvelocity = 100.0\n", ValueError, "simulation.velocity"),
    ("unknown-section", "[train]\nn_cars = 2\n", ValueError, "train"),
    ("top-level-key", "speed = 100.0\n", ValueError, "speed"),
    ("unknown-vehicle-type", '[vehicle]\ntype = "hovercraft"\n', ValueError, "vehicle.type"),
    ("car-key-on-sprung-mass", '[vehicle]\ntype = "sprung-mass"\ncar_mass = 1000.0\n', ValueError,
     "vehicle.car_mass"),
    ("sprung-key-on-car", "[vehicle]\nstiffness = 1e6\n", ValueError, "vehicle.stiffness"),
    ("force-key-on-sprung-mass", '[vehicle]\ntype = "sprung-mass"\nloads = [1e5]\n', ValueError,
     "vehicle.loads"),
    ("suspension-on-moving-force", '[vehicle]\ntype = "moving-force"\n[suspension]\nkp = 1e7\n', ValueError,
     "suspension.kp"),
    ("suspension-on-sprung-mass", '[vehicle]\ntype = "sprung-mass"\n[suspension]\ncs = 0.0\n', ValueError,
     "suspension.cs"),
    # wrong types
    ("n_spans-float", "[guideway]\nn_spans = 2.0\n", TypeError, "guideway.n_spans"),
    ("n_spans-string", '[guideway]\nn_spans = "two"\n', TypeError, "guideway.n_spans"),
    ("n_modes-bool", "[guideway]\nn_modes = true\n", TypeError, "guideway.n_modes"),
    ("n_save-float", "[simulation]\nn_save = 401.5\n", TypeError, "simulation.n_save"),
    ("rigid-int", "[guideway]\nrigid = 1\n", TypeError, "guideway.rigid"),
    ("speed-string", '[simulation]\nspeed = "fast"\n', TypeError, "simulation.speed"),
    ("speed-bool", "[simulation]\nspeed = true\n", TypeError, "simulation.speed"),
    ("speed-list", "[simulation]\nspeed = [100.0]\n", TypeError, "simulation.speed"),
    ("span_length-string-in-list", '[guideway]\nspan_length = [24.0, "x"]\n', TypeError,
     "guideway.span_length"),
    ("elastic_modulus-table", "[guideway.elastic_modulus]\nvalue = 1.0\n", TypeError, "guideway.elastic_modulus"),
    ("vehicle-type-number", "[vehicle]\ntype = 3\n", TypeError, "vehicle.type"),
    ("kp-nested-list", "[suspension]\nkp = [[1.0, 2.0]]\n", TypeError, "suspension.kp"),
    ("section-not-table", "guideway = 3\n", TypeError, "guideway"),
]


@pytest.mark.parametrize("name,text,exc,key", _as_params(INVALID))
def test_invalid_file_raises_naming_the_key(tmp_path, name, text, exc, key):
    p = write(tmp_path, text)
    with pytest.raises(exc) as info:
        load_config(p)
    assert type(info.value) is exc  # TypeError vs ValueError exactly
    assert key in str(info.value)
    # the same dict at the from_dict level
    with pytest.raises(exc, match=None):
        Config.from_dict(tomllib.loads(text))


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(ValueError, match="missing.toml"):
        load_config(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="cannot read parameter file"):
        load_config(tmp_path)  # a directory
    bad = write(tmp_path, "[guideway\nspan_length = 1\n", "bad.toml")
    with pytest.raises(ValueError, match="bad.toml.*not valid TOML"):
        load_config(bad)
    dup = write(tmp_path, "[guideway]\nn_spans = 2\nn_spans = 3\n", "dup.toml")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_config(dup)


def test_non_utf8_file_names_the_file(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes(b'[vehicle]\ntype = "sprung-mass"  # \xe9\xff\n')
    with pytest.raises(ValueError, match="latin1.toml"):
        load_config(p)


def test_valid_edge_values_are_accepted():
    """The boundaries that are allowed: zero tail and damping, probes at the ends, zero dampers."""
    cfg = Config.from_dict({
        "guideway": {"damping_ratio": 0.0, "n_modes": 1},
        "suspension": {"cp": 0.0, "cs": [0.0, 0.0, 0.0, 0.0]},
        "simulation": {"tail_s": 0.0, "probes": [0.0, 2 * 24.768], "speed": 1e-3},
    })
    np.testing.assert_allclose(cfg.probes, [0.0, 49.536])
    Config.from_dict({"vehicle": {"type": "sprung-mass", "damping": 0.0}})
    Config.from_dict({"vehicle": {"type": "moving-force", "loads": [1.0, 2.0], "offsets": [0.0, 0.0]}})
    # the upper limits (n_modes = 200 on one span; 64 spans on rigid track: a 64-span beam's
    # mode table alone takes ~45 s to compute, too slow for this file)
    Config.from_dict({"guideway": {"n_modes": 200, "n_spans": 1}})
    Config.from_dict({"guideway": {"rigid": True, "n_spans": 64}})


# ---------------------------------------------------------------------------
# 3. unequal spans and rigid guideway
# ---------------------------------------------------------------------------
def test_unequal_spans_build_a_three_span_beam(tmp_path):
    p = write(tmp_path, "[guideway]\nn_spans = 3\nspan_length = [20.0, 25.0, 30.0]\nn_modes = 4\n")
    cfg = load_config(p)
    g, v = cfg.build()
    assert isinstance(g, mj.ModalBeam)
    assert g.n_spans == 3 and g.n_modes == 4
    np.testing.assert_allclose(g.span_lengths(), [20.0, 25.0, 30.0])
    np.testing.assert_allclose(g.total_length(), 75.0)
    np.testing.assert_allclose(g.midspans(), [10.0, 32.5, 60.0])
    assert isinstance(v, mj.MaglevCar)
    # frequencies increase (modes ordered by frequency)
    w = np.asarray(g.frequencies())
    assert np.all(np.diff(w) > 0) and np.all(w > 0)


@pytest.mark.parametrize("span_length", ["25.0", "[25.0, 25.0, 25.0]"])
def test_rigid_guideway_has_the_beam_length(tmp_path, span_length):
    beam_cfg = load_config(write(tmp_path, f"[guideway]\nn_spans = 3\nspan_length = {span_length}\n", "b.toml"))
    rigid_cfg = load_config(write(tmp_path, f"[guideway]\nrigid = true\nn_spans = 3\nspan_length = {span_length}\n",
                                  "r.toml"))
    beam, _ = beam_cfg.build()
    rigid, _ = rigid_cfg.build()
    assert isinstance(beam, mj.ModalBeam)
    assert isinstance(rigid, mj.RigidGuideway)
    assert rigid.n_spans == 3 and rigid.n_modes == 0
    np.testing.assert_allclose(rigid.total_length(), beam.total_length())
    np.testing.assert_allclose(rigid.total_length(), 75.0)
    np.testing.assert_allclose(rigid.midspans(), beam.midspans())


# ---------------------------------------------------------------------------
# 4.–7. the CLI on real simulations
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def default_run():
    rc, out, err = run_cli("--spans", 2, "--speed", 150, "--modes", 4, "--json")
    return rc, out, err


def test_cli_json_two_spans(default_run):
    rc, out, err = default_run
    assert rc == 0, err
    s = json.loads(out)  # exactly one JSON object on stdout
    for k in REQUIRED_JSON_KEYS:
        assert k in s, k
    assert s["speed_m_s"] == 150.0 and s["n_spans"] == 2 and s["n_modes"] == 4
    assert s["vehicle_type"] == "maglev-car" and s["rigid"] is False
    for key in ("max_deflection_m", "static_deflection_m", "daf"):
        assert set(s[key]) == {"span_1", "span_2"}, key
        for v in s[key].values():
            assert math.isfinite(v) and v > 0, (key, v)
    for key in ("car_body_accel_peak_g", "car_end_accel_peak_g", "frame_accel_peak_g", "ride_index"):
        assert math.isfinite(s[key]) and s[key] > 0, key
    assert 1e-3 < s["max_deflection_m"]["span_1"] < 2e-2
    # DAF is max / static at each probe; the car ends accelerate more than the centre of gravity
    for k in ("span_1", "span_2"):
        assert s["daf"][k] == pytest.approx(s["max_deflection_m"][k] / s["static_deflection_m"][k], rel=1e-12)
        assert 1.0 < s["daf"][k] < 3.0
    assert s["car_end_accel_peak_g"] >= s["car_body_accel_peak_g"]
    # both spans are equal: the static deflections agree
    assert s["static_deflection_m"]["span_1"] == pytest.approx(s["static_deflection_m"]["span_2"], rel=1e-9)


@pytest.fixture(scope="module")
def out_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli_out")
    params = d / "speed100.toml"
    params.write_text("[simulation]\nspeed = 100.0\ntail_s = 0.1\nn_save = 401\n")
    out_dir = d / "results"
    rc, out, err = run_cli("--params", params, "--speed", 120, "--modes", 2, "--json", "--out", out_dir)
    return rc, out, err, out_dir


def test_cli_flags_override_the_file(out_run):
    rc, out, err, _ = out_run
    assert rc == 0, err
    s = json.loads(out)
    assert s["speed_m_s"] == 120.0
    assert s["n_modes"] == 2 and s["n_spans"] == 2


def test_cli_out_writes_four_files(out_run):
    rc, out, err, out_dir = out_run
    assert rc == 0, err
    for name in ("response.npz", "summary.json", "params.toml", "response.png"):
        assert (out_dir / name).is_file(), name
        assert (out_dir / name).stat().st_size > 0, name
    with np.load(out_dir / "response.npz") as z:
        for name in ("t", "deflection", "car_body_accel"):
            assert name in z.files, name
        t, y, a = z["t"], z["deflection"], z["car_body_accel"]
        assert t.shape == (401,)
        assert y.shape == (401, 2) and a.shape == (401, 1)
        assert np.all(np.diff(t) > 0) and t[0] == 0.0
        assert np.all(np.isfinite(y)) and np.all(np.isfinite(a))
        assert float(z["speed"]) == 120.0
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary == json.loads(out)
    assert (out_dir / "response.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    params = tomllib.loads((out_dir / "params.toml").read_text())
    assert params["simulation"]["speed"] == 120.0
    assert params["simulation"]["n_save"] == 401
    assert params["guideway"]["n_modes"] == 2


def test_cli_params_toml_reloads(out_run):
    _, _, _, out_dir = out_run
    cfg = load_config(out_dir / "params.toml")
    assert cfg.speed == 120.0 and cfg.data["guideway"]["n_modes"] == 2


def test_cli_sprung_mass(tmp_path):
    p = write(tmp_path, '[vehicle]\ntype = "sprung-mass"\nmass = 5750.0\n' + FAST_SIM)
    rc, out, err = run_cli("--params", p, "--modes", 2, "--json")
    assert rc == 0, err
    s = json.loads(out)
    for k in REQUIRED_JSON_KEYS:
        assert k in s, k
    assert s["vehicle_type"] == "sprung-mass"
    assert math.isfinite(s["car_body_accel_peak_g"]) and s["car_body_accel_peak_g"] > 0
    assert math.isfinite(s["ride_index"]) and s["ride_index"] > 0
    assert s["car_end_accel_peak_g"] is None
    assert set(s["daf"]) == {"span_1", "span_2"}
    assert all(math.isfinite(v) and v > 0 for v in s["daf"].values())


def test_cli_moving_force(tmp_path):
    p = write(tmp_path, '[vehicle]\ntype = "moving-force"\nloads = [1.0e5, 1.0e5]\noffsets = [0.0, 10.0]\n'
              + FAST_SIM)
    rc, out, err = run_cli("--params", p, "--modes", 2, "--json")
    assert rc == 0, err
    s = json.loads(out)
    for k in REQUIRED_JSON_KEYS:
        assert k in s, k
    assert s["vehicle_type"] == "moving-force"
    assert s["car_body_accel_peak_g"] is None
    assert s["car_end_accel_peak_g"] is None and s["frame_accel_peak_g"] is None and s["ride_index"] is None
    assert all(math.isfinite(v) and v > 0 for v in s["max_deflection_m"].values())
    assert all(math.isfinite(v) and v > 0 for v in s["daf"].values())


def test_cli_rigid_guideway(tmp_path):
    p = write(tmp_path, "[guideway]\nrigid = true\n" + FAST_SIM)
    rc, out, err = run_cli("--params", p, "--json")
    assert rc == 0, err
    s = json.loads(out)
    for k in REQUIRED_JSON_KEYS:
        assert k in s, k
    assert s["rigid"] is True and s["n_modes"] == 0 and s["n_spans"] == 2
    assert s["daf"] is None
    assert set(s["max_deflection_m"]) == {"span_1", "span_2"}
    assert all(v == 0.0 for v in s["max_deflection_m"].values())
    assert all(v == 0.0 for v in s["static_deflection_m"].values())
    # smooth rigid track: the car is never excited
    assert s["car_body_accel_peak_g"] == pytest.approx(0.0, abs=1e-12)


# ---------------------------------------------------------------------------
# CLI: bad input → exit 2, one line on stderr naming the key or flag
# ---------------------------------------------------------------------------
BAD_FILES = [
    ("span_length = 0", "[guideway]\nspan_length = 0.0\n", "guideway.span_length"),
    ("span_length = nan", "[guideway]\nspan_length = nan\n", "guideway.span_length"),
    ("mass_per_length = inf", "[guideway]\nmass_per_length = inf\n", "guideway.mass_per_length"),
    ("elastic_modulus = -1", "[guideway]\nelastic_modulus = -1.0\n", "guideway.elastic_modulus"),
    ("car_mass = 0", "[vehicle]\ncar_mass = 0.0\n", "vehicle.car_mass"),
    ("kp = -1", "[suspension]\nkp = -1.0\n", "suspension.kp"),
    ("speed = 0", "[simulation]\nspeed = 0.0\n", "simulation.speed"),
    ("speed = -inf", "[simulation]\nspeed = -inf\n", "simulation.speed"),
    ("tail_s = -1", "[simulation]\ntail_s = -1.0\n", "simulation.tail_s"),
    ("damping_ratio = 1", "[guideway]\ndamping_ratio = 1.0\n", "guideway.damping_ratio"),
    ("n_modes = 0", "[guideway]\nn_modes = 0\n", "guideway.n_modes"),
    ("span list vs n_spans", "[guideway]\nn_spans = 3\nspan_length = [20.0, 25.0]\n", "guideway.span_length"),
    ("probe off guideway", "[simulation]\nprobes = [60.0]\n", "simulation.probes"),
    ("unknown key", "[guideway]\nspan_lenght = 20.0\n", "guideway.span_lenght"),
    ("unknown section", "[train]\nx = 1\n", "[train]"),
    ("wrong type", '[guideway]\nn_spans = "two"\n', "guideway.n_spans"),
    ("key of another type", '[vehicle]\ntype = "sprung-mass"\ncar_mass = 1.0\n', "vehicle.car_mass"),
    ("invalid TOML", "[guideway\nspan_length = 1\n", "not valid TOML"),
    pytest.param("rtol = 0", "[simulation]\nrtol = 0.0\n", "simulation.rtol", id="rtol = 0"),
    ("gap_rate unknown", '[simulation]\ngap_rate = "half"\n', "simulation.gap_rate"),
    ("amplitudes unknown", '[roughness]\namplitudes = "uniform"\n', "roughness.amplitudes"),
]


@pytest.mark.parametrize("name,text,needle", _as_params(BAD_FILES))
def test_cli_bad_file_exits_2(tmp_path, capsys, name, text, needle):
    p = write(tmp_path, text)
    rc = main(["simulate", "--params", str(p), "--json"])
    cap = capsys.readouterr()
    assert rc == 2
    assert cap.out == ""
    assert_one_line_error(cap.err, needle)


@pytest.mark.parametrize("flags,needle", [
    (["--speed", "-5"], "simulation.speed"),
    (["--speed", "nan"], "simulation.speed"),
    (["--speed", "inf"], "simulation.speed"),
    (["--speed", "0"], "simulation.speed"),
    (["--modes", "0"], "guideway.n_modes"),
    (["--modes", "201"], "guideway.n_modes"),
    (["--spans", "0"], "guideway.n_spans"),
    (["--spans", "-2"], "guideway.n_spans"),
    (["--spans", "65"], "guideway.n_spans"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else None)
def test_cli_bad_flag_value_exits_2(capsys, flags, needle):
    rc = main(["simulate", *flags, "--json"])
    cap = capsys.readouterr()
    assert rc == 2
    assert cap.out == ""
    assert_one_line_error(cap.err, needle)


def test_cli_bad_flag_over_a_good_file(tmp_path, capsys):
    p = write(tmp_path, "[simulation]\nspeed = 100.0\n")
    assert main(["simulate", "--params", str(p), "--speed", "-1"]) == 2
    assert_one_line_error(capsys.readouterr().err, "simulation.speed")


def test_cli_unreadable_file_exits_2(tmp_path, capsys):
    missing = tmp_path / "nope" / "missing.toml"
    assert main(["simulate", "--params", str(missing), "--json"]) == 2
    assert_one_line_error(capsys.readouterr().err, "missing.toml", "cannot read")
    assert main(["simulate", "--params", str(tmp_path)]) == 2  # a directory
    assert_one_line_error(capsys.readouterr().err, "cannot read")


def test_cli_non_utf8_file_names_the_file(tmp_path, capsys):
    p = tmp_path / "latin1.toml"
    p.write_bytes(b"[simulation]\nspeed = 100.0  # \xe9\xff\n")
    assert main(["simulate", "--params", str(p)]) == 2
    assert_one_line_error(capsys.readouterr().err, "latin1.toml")


@pytest.mark.parametrize("flags,needle", [
    (["--speed", "abc"], "--speed"),
    (["--modes", "2.5"], "--modes"),
    (["--spans", "two"], "--spans"),
    (["--speed"], "--speed"),
    (["--bogus"], "--bogus"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else None)
def test_cli_argparse_errors_exit_2(capsys, flags, needle):
    with pytest.raises(SystemExit) as info:
        main(["simulate", *flags])
    assert info.value.code == 2
    assert_one_line_error(capsys.readouterr().err, needle)


def test_cli_without_command_exits_2(capsys):
    with pytest.raises(SystemExit) as info:
        main([])
    assert info.value.code == 2
    assert_one_line_error(capsys.readouterr().err)


def test_cli_empty_load_list_exits_2(tmp_path):
    p = write(tmp_path, '[vehicle]\ntype = "moving-force"\nloads = []\noffsets = []\n' + FAST_SIM)
    try:
        rc, _, err = run_cli("--params", p, "--modes", 2, "--json")
    except Exception as e:  # noqa: BLE001 - the bug: an exception escapes main()
        pytest.fail(f"main() raised {type(e).__name__}: {e}")
    assert rc == 2
    assert_one_line_error(err, "vehicle.loads")


# ---------------------------------------------------------------------------
# 8. the installed console script
# ---------------------------------------------------------------------------
def _console_script():
    exe = Path(sys.executable).with_name("maglev-jax")
    if exe.exists():
        return str(exe)
    found = shutil.which("maglev-jax")
    if found is None:
        pytest.skip("console script maglev-jax is not installed")
    return found


def test_console_script_bad_key(tmp_path):
    p = write(tmp_path, "[simulation]\nspeed = 100.0\n[guideway]\nspan_lenght = 24.0\n", "bad.toml")
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    proc = subprocess.run([_console_script(), "simulate", "--params", str(p), "--json"], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path, env=env)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    assert "Traceback" not in proc.stderr
    assert_one_line_error(proc.stderr, "guideway.span_lenght")


# ---------------------------------------------------------------------------
# 9. property: any invalid value of a positive-only key is refused by name
# ---------------------------------------------------------------------------
# (section, key, vehicle type the key belongs to, how the bad value is placed)
POSITIVE_KEYS = [
    ("guideway", "span_length", None, "scalar"),
    ("guideway", "span_length", None, "list"),
    ("guideway", "elastic_modulus", None, "scalar"),
    ("guideway", "second_moment", None, "scalar"),
    ("guideway", "mass_per_length", None, "scalar"),
    ("vehicle", "length", None, "scalar"),
    ("vehicle", "car_mass", None, "scalar"),
    ("vehicle", "pitch_inertia", None, "scalar"),
    ("vehicle", "frame_mass_total", None, "scalar"),
    ("vehicle", "car_spacing", None, "scalar"),
    ("vehicle", "mass", "sprung-mass", "scalar"),
    ("vehicle", "stiffness", "sprung-mass", "scalar"),
    ("vehicle", "loads", "moving-force", "list"),
    ("suspension", "kp", None, "scalar"),
    ("suspension", "kp", None, "list"),
    ("suspension", "ks", None, "scalar"),
    ("simulation", "speed", None, "scalar"),
    ("simulation", "atol", None, "scalar"),
]

_bad_numbers = st.one_of(st.floats(max_value=0.0, allow_infinity=True), st.just(math.nan), st.just(math.inf),
                         st.integers(max_value=0))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=st.sampled_from(POSITIVE_KEYS), bad=_bad_numbers, where=st.integers(0, 3))
def test_property_invalid_positive_value_names_the_key(spec, bad, where):
    section, key, vtype, form = spec
    user = {}
    if vtype is not None:
        user["vehicle"] = {"type": vtype}
    if form == "list":
        n = 2 if (section, key) == ("guideway", "span_length") else 4
        default = DEFAULTS[section][key]
        good = list(default) if isinstance(default, list) else [default] * n
        good[where % n] = bad
        if section == "guideway":
            user.setdefault("guideway", {})["n_spans"] = n
        value = good
    else:
        value = bad
    user.setdefault(section, {})[key] = value
    with pytest.raises(ValueError) as info:
        Config.from_dict(user)
    assert f"{section}.{key}" in str(info.value)
