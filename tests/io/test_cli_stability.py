"""The command line with the EMS vehicle (``maglev_jax.cli``): ``maglev-jax stability``,
the levitation keys of ``simulate --json``, and bad EMS input in every command.

The reference case of MODEL.md section 8 (Li et al. 2015, ``k_I = 65 V/A``) through
``stability --json``: published ``Re λ = +0.2258 1/s`` at 9.98 Hz on the beam (unstable)
and ``−7.320 1/s`` on rigid track; asked to 1e-3 1/s and 0.2 % (the eigenvalues of this
model agree with them to the published digits).

Runtime: every call runs ``main`` in-process; the analyses compile for ~5 s each, the
two simulations for ~10 s each (one span, two to four modes, a 0.1 s tail).
"""

from __future__ import annotations

import contextlib
import io
import json
import math

import pytest
from test_config_ems import BAD, EMS, REFERENCE_TOML

from maglev_jax.cli import _print_summary, main
from maglev_jax.io.stability_report import STABILITY_KEYS, parse_positions

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("io_test_cli_stability")

FAST_EMS_SIM = EMS + "[guideway]\nn_spans = 1\nn_modes = 4\n[simulation]\ntail_s = 0.1\nn_save = 401\n"
LEVITATION_KEYS = ("air_gap_min_m", "air_gap_max_m", "current_peak_a", "contact", "contact_time_s")


def write(path, text):
    path.write_text(text)
    return path


def run(*argv):
    """``main(argv)`` in-process: (return code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    return rc, out.getvalue(), err.getvalue()


def assert_one_line_error(err: str, *needles: str):
    lines = err.splitlines()
    assert len(lines) == 1, f"expected exactly one stderr line, got {lines!r}"
    assert lines[0].startswith("maglev-jax: error: "), lines[0]
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], f"{n!r} not named in {lines[0]!r}"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("ems_cli")
    return {
        "reference": write(d / "reference.toml", REFERENCE_TOML),
        "elsewhere": write(d / "elsewhere.toml", REFERENCE_TOML.replace("position = 14.4", "position = 3.0")),
        "unset": write(d / "unset.toml", REFERENCE_TOML.replace("[stability]\nposition = 14.4\n", "")),
        "sim": write(d / "sim.toml", FAST_EMS_SIM),
    }


# ---------------------------------------------------------------------------
# stability on the reference case
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def reference_run(files):
    return run("stability", "--params", files["reference"], "--json")


def test_reference_case_growth_rate_and_frequency(reference_run):
    rc, out, err = reference_run
    assert rc == 0, err
    s = json.loads(out)
    for k in STABILITY_KEYS:
        assert k in s, k
    assert s["growth_rate_s"] == pytest.approx(0.2258, abs=1e-3)
    assert s["frequency_hz"] == pytest.approx(9.98, rel=2e-3)
    assert s["stable"] is False
    assert s["rigid_growth_rate_s"] == pytest.approx(-7.320, abs=1e-3)
    assert s["rigid_frequency_hz"] > 0
    assert s["position_m"] == 14.4
    # 2 modes + 3 DOFs, positions and velocities, + 2 coil currents
    lam = s["eigenvalues"]
    assert len(lam) == 12 and all(len(z) == 2 for z in lam)
    assert lam[0][0] == s["growth_rate_s"]
    assert all(a[0] >= b[0] for a, b in zip(lam, lam[1:]))  # largest real part first
    assert abs(lam[0][1]) / (2 * math.pi) == pytest.approx(s["frequency_hz"], rel=1e-12)
    assert s["metadata"]["command"] == "maglev-jax stability"


def test_positions_give_one_list_per_key(files, reference_run):
    # the file's position (3.0) is replaced by the list
    rc, out, err = run("stability", "--params", files["elsewhere"], "--positions", "10,12:14.4:2.4", "--json")
    assert rc == 2 and "--positions" in err  # a list or a range, not both
    rc, out, err = run("stability", "--params", files["elsewhere"], "--positions", "9.6:14.4:2.4", "--json")
    assert rc == 0, err
    s = json.loads(out)
    for k in STABILITY_KEYS:
        assert isinstance(s[k], list) and len(s[k]) == 3, k
    assert s["position_m"] == pytest.approx([9.6, 12.0, 14.4], abs=1e-12)
    assert all(isinstance(v, bool) for v in s["stable"])
    assert s["stable"][-1] is False
    one = json.loads(reference_run[1])
    assert s["growth_rate_s"][-1] == pytest.approx(one["growth_rate_s"], rel=1e-9)
    assert s["frequency_hz"][-1] == pytest.approx(one["frequency_hz"], rel=1e-9)
    # the rigid guideway does not see where the vehicle stands
    assert s["rigid_growth_rate_s"] == pytest.approx([one["rigid_growth_rate_s"]] * 3, rel=1e-9)
    assert all(len(e) == 12 for e in s["eigenvalues"])


def test_position_flag_overrides_the_file_and_text_output(files):
    rc, out, err = run("stability", "--params", files["elsewhere"], "--position", 14.4)
    assert rc == 0, err
    lines = out.splitlines()
    assert "stability of maglev-car (levitation ems)" in lines[0]
    assert lines[1].split() == ["position_m", "growth_rate", "frequency_hz", "stable", "rigid_growth_rate",
                                "rigid_frequency_hz"]
    cells = lines[2].split()
    assert float(cells[0]) == 14.4
    assert float(cells[1]) == pytest.approx(0.2258, abs=1e-3)
    assert cells[3] == "no"
    assert float(cells[4]) == pytest.approx(-7.320, abs=1e-3)


def test_default_position_centres_the_vehicle_on_span_1(files):
    # without [stability]: the magnets' centroid at midspan, the front magnet at 12 + 2.4 m
    rc, out, err = run("stability", "--params", files["unset"])
    assert rc == 0, err
    cells = out.splitlines()[2].split()
    assert float(cells[0]) == pytest.approx(14.4)
    assert float(cells[1]) == pytest.approx(0.2258, abs=1e-3)


@pytest.mark.parametrize("text,out", [
    ("14.4", [14.4]), ("9.6, 12,14.4", [9.6, 12.0, 14.4]), ("0:24:8", [0.0, 8.0, 16.0, 24.0]),
    ("1:2:0.5", [1.0, 1.5, 2.0]), ("3:3:1", [3.0]), ("0,", [0.0]),
])
def test_parse_positions(text, out):
    assert parse_positions(text) == pytest.approx(out)


# ---------------------------------------------------------------------------
# bad input: exit code 2, one line on stderr naming the key or flag
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name,text,exc,needles", [pytest.param(*c, id=c[0]) for c in BAD])
def test_bad_file_exits_2(tmp_path, name, text, exc, needles):
    rc, out, err = run("stability", "--params", write(tmp_path / "bad.toml", text), "--json")
    assert rc == 2 and out == ""
    assert_one_line_error(err, *needles)


@pytest.mark.parametrize("command", ["simulate", "sweep", "montecarlo", "optimize"])
def test_bad_ems_file_exits_2_in_every_command(tmp_path, command):
    p = write(tmp_path / "bad.toml", EMS + "current_gain = -65.0\n")
    rc, out, err = run(command, "--params", p, "--json")
    assert rc == 2 and out == ""
    assert_one_line_error(err, "levitation.current_gain")


@pytest.mark.parametrize("flags,needles", [
    (["--position", "30"], ["--position", "[0, 24]"]),
    (["--position", "-0.5"], ["--position", "[0, 24]"]),
    (["--position", "nan"], ["--position"]),
    (["--position", "inf"], ["--position"]),
    (["--positions", "10,30"], ["--positions", "[0, 24]"]),
    (["--positions", "0:30:10"], ["--positions", "[0, 24]"]),
    (["--positions", "1:a"], ["--positions", "start:stop:step"]),
    (["--positions", "5:1:1"], ["--positions", "start:stop:step"]),
    (["--positions", "1:2:0"], ["--positions", "start:stop:step"]),
    (["--positions", "1:2"], ["--positions", "start:stop:step"]),
    (["--positions", ""], ["--positions", "start:stop:step"]),
    (["--positions", "1,x"], ["--positions", "start:stop:step"]),
    (["--positions", "1,nan"], ["--positions", "finite"]),
], ids=lambda v: " ".join(v) if isinstance(v, list) and v and v[0].startswith("--") else None)
def test_bad_position_flag_exits_2(files, flags, needles):
    rc, out, err = run("stability", "--params", files["reference"], *flags)
    assert rc == 2 and out == ""
    assert_one_line_error(err, *needles)


@pytest.mark.parametrize("flags,needle", [
    (["--position", "1", "--positions", "2"], "not allowed with"),
    (["--position", "mid"], "--position"),
    (["--out", "x"], "--out"),
], ids=["both", "not-a-number", "no-out"])
def test_argparse_errors_exit_2(capsys, flags, needle):
    with pytest.raises(SystemExit) as info:
        main(["stability", *flags])
    assert info.value.code == 2
    assert_one_line_error(capsys.readouterr().err, needle)


def test_nothing_to_analyse_exits_2(tmp_path):
    p = write(tmp_path / "mf.toml", '[vehicle]\ntype = "moving-force"\n[guideway]\nrigid = true\n')
    rc, out, err = run("stability", "--params", p)
    assert rc == 2 and out == ""
    assert_one_line_error(err, "moving-force", "rigid")


def test_optimize_refuses_ems_naming_the_alternative(files):
    rc, out, err = run("optimize", "--params", files["sim"], "--json")
    assert rc == 2 and out == ""
    assert_one_line_error(err, "levitation.type", "maglev-jax stability", "equivalent_gains")


def test_montecarlo_fast_engine_refuses_ems(files):
    rc, out, err = run("montecarlo", "--params", files["sim"], "--engine", "fast", "--realizations", 2)
    assert rc == 2 and out == ""
    assert_one_line_error(err, "--engine fast", "--engine fixed-step")


# ---------------------------------------------------------------------------
# simulate with an EMS vehicle
# ---------------------------------------------------------------------------
def test_simulate_json_has_the_levitation_keys(files):
    rc, out, err = run("simulate", "--params", files["sim"], "--json")
    assert rc == 0, err
    s = json.loads(out)
    for k in LEVITATION_KEYS:
        assert k in s, k
    assert s["contact"] is False and s["contact_time_s"] is None and s["contact_frame"] is None
    assert 0.0 < s["air_gap_min_m"] < 0.010 < s["air_gap_max_m"] < 0.02
    # the equilibrium current of the paper's frame load is ~96 A; the controller moves it
    assert 50.0 < s["current_peak_a"] < 200.0
    assert s["n_modes"] == 4 and s["vehicle_type"] == "maglev-car"
    # text output shows them too
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        _print_summary(s)
    assert "air gap" in text.getvalue() and "contact: none" in text.getvalue()


def test_simulate_reports_contact(tmp_path):
    p = write(tmp_path / "contact.toml", FAST_EMS_SIM.replace('type = "ems"\n', 'type = "ems"\ngap_min = 0.0095\n')
              .replace("n_modes = 4", "n_modes = 2"))
    rc, out, err = run("simulate", "--params", p)
    assert rc == 0, err
    line = next(x for x in out.splitlines() if "air gap" in x)
    assert "contact: at t = " in line and "(frame " in line


def test_linear_car_has_no_levitation_keys(tmp_path):
    """The keys come with a magnet only (the default car's JSON is unchanged)."""
    p = write(tmp_path / "lin.toml", FAST_EMS_SIM.replace(EMS, "").replace("n_modes = 4", "n_modes = 1"))
    rc, out, err = run("simulate", "--params", p, "--json")
    assert rc == 0, err
    assert not set(LEVITATION_KEYS) & set(json.loads(out))
