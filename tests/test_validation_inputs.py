"""Bad input at every public entry point: API constructors and functions raise
``ValueError``/``TypeError`` naming the parameter, the value and the allowed range;
the CLI prints one line on stderr and exits with code 2, for every subcommand.

No test here integrates anything: every error is raised before a solver runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.cli import main
from maglev_jax.model.profiles import ProfileGenerator
from maglev_jax.studies.montecarlo import run_study
from maglev_jax.studies.optimize import pattern_search

E, I, M, L = 35.6841e9, 0.5432, 3470.9, 24.768
PSD = mj.PowerLaw(wavelength_min=1.0, wavelength_max=50.0, A=1e-6, w=2.0)
GEN = ProfileGenerator(PSD, -20.0, 120.0, 0.1, 64)
TINY = mj.SolverConfig(n_save=11)


def sus(**kw):
    return mj.Suspension(**{"kp": 2.95e7, "cp": 5.375e5, "ks": 1.703e5, "cs": 2.115e4, **kw})


def car(**kw):
    args = {"length": 24.768, "car_mass": 29200.0, "pitch_inertia": 1.75e6, "frame_mass_total": 32000.0,
            "suspension": sus(), **kw}
    return mj.MaglevCar(**args)


def beam():
    return mj.single_span(L, E, I, M, 0.0, 2)


# (id, call, exception, substrings the message must contain: parameter, value, range)
API = [
    # guideway
    ("single_span-L-neg", lambda: mj.single_span(-1.0, E, I, M), ValueError, ["guideway.span_length", "-1", "> 0"]),
    ("two_span-E-nan", lambda: mj.two_span(L, math.nan, I, M), ValueError, ["guideway.elastic_modulus", "nan"]),
    ("single_span-I-str", lambda: mj.single_span(L, E, "big", M), TypeError, ["guideway.second_moment", "big"]),
    ("single_span-m-inf", lambda: mj.single_span(L, E, I, math.inf), ValueError, ["guideway.mass_per_length", "inf"]),
    ("single_span-xi-1", lambda: mj.single_span(L, E, I, M, 1.0), ValueError, ["guideway.damping_ratio", "1.0", "[0"]),
    ("single_span-modes-0", lambda: mj.single_span(L, E, I, M, 0.0, 0), ValueError,
     ["guideway.n_modes", "0", "[1, 200]"]),
    ("two_span-modes-float", lambda: mj.two_span(L, E, I, M, 0.0, 2.5), TypeError, ["guideway.n_modes", "2.5"]),
    ("multi_span-empty", lambda: mj.multi_span([], E, I, M), ValueError, ["guideway.span_length", "at least one"]),
    ("multi_span-2d", lambda: mj.multi_span([[L, L]], E, I, M), ValueError, ["guideway.span_length", "(1, 2)"]),
    ("multi_span-neg", lambda: mj.multi_span([L, -2.0], E, I, M), ValueError, ["guideway.span_length", "-2", "> 0"]),
    ("make_guideway-list-vs-n", lambda: mj.make_guideway(n_spans=3, span_length=[20.0, 25.0]), ValueError,
     ["guideway.span_length", "2 spans", "n_spans = 3"]),
    ("make_guideway-n_spans-65", lambda: mj.make_guideway(n_spans=65), ValueError, ["guideway.n_spans", "65", "64"]),
    ("rigid-n_spans-0", lambda: mj.RigidGuideway(span_length=L, n_spans=0), ValueError, ["guideway.n_spans", "0"]),
    ("rigid-L-0", lambda: mj.RigidGuideway(span_length=0.0, n_spans=2), ValueError, ["guideway.span_length", "0.0"]),
    # vehicles
    ("forces-empty", lambda: mj.MovingForces([]), ValueError, ["vehicle.loads", "at least one"]),
    ("forces-neg", lambda: mj.MovingForces([1e5, -1.0], [0.0, 5.0]), ValueError, ["vehicle.loads", "-1", "> 0"]),
    ("forces-str", lambda: mj.MovingForces("heavy"), TypeError, ["vehicle.loads", "heavy"]),
    ("forces-2d", lambda: mj.MovingForces([[1e5, 1e5]]), ValueError, ["vehicle.loads", "(1, 2)"]),
    ("forces-offsets-len", lambda: mj.MovingForces([1e5, 1e5], [0.0]), ValueError, ["vehicle.offsets", "2", "1"]),
    ("forces-offsets-neg", lambda: mj.MovingForces([1e5], [-3.0]), ValueError, ["vehicle.offsets", "-3", ">= 0"]),
    ("sprung-mass-0", lambda: mj.SprungMass(0.0, 1e6, 0.0), ValueError, ["vehicle.mass", "0.0", "> 0"]),
    ("sprung-k-None", lambda: mj.SprungMass(1e3, None, 0.0), TypeError, ["vehicle.stiffness", "None"]),
    ("sprung-c-neg", lambda: mj.SprungMass(1e3, 1e6, -1.0), ValueError, ["vehicle.damping", "-1", ">= 0"]),
    ("suspension-kp-0", lambda: sus(kp=0.0), ValueError, ["suspension.kp", "0.0", "> 0"]),
    ("suspension-cs-nan", lambda: sus(cs=math.nan), ValueError, ["suspension.cs", "nan"]),
    ("suspension-ks-list", lambda: car(suspension=sus(ks=[1.0, 2.0])), ValueError, ["suspension.ks", "4 entries"]),
    ("car-length-0", lambda: car(length=0.0), ValueError, ["vehicle.length", "0.0", "> 0"]),
    ("car-mass-inf", lambda: car(car_mass=math.inf), ValueError, ["vehicle.car_mass", "inf"]),
    ("car-n_cars-0", lambda: car(n_cars=0), ValueError, ["vehicle.n_cars", "0", "[1, 64]"]),
    ("car-spacing-overlap", lambda: car(n_cars=2, car_spacing=5.0), ValueError, ["vehicle.car_spacing", "5"]),
    ("car-suspension-type", lambda: car(suspension={"kp": 1.0}), TypeError, ["suspension", "Suspension"]),
    # irregularity and spectra
    ("cosine-shapes", lambda: mj.CosineSum(np.ones(3), np.ones(2), np.zeros(3)), ValueError,
     ["irregularity.wavenumbers", "(2,)", "same shape"]),
    ("cosine-nan", lambda: mj.CosineSum(np.array([1.0, math.nan]), np.ones(2), np.zeros(2)), ValueError,
     ["irregularity.amplitudes", "nan", "finite"]),
    ("hermite-dx-0", lambda: mj.HermiteProfile(0.0, 0.0, np.ones(3), np.ones(3)), ValueError,
     ["irregularity.dx", "0.0", "> 0"]),
    ("hermite-one-sample", lambda: mj.HermiteProfile(0.0, 1.0, np.ones(1), np.ones(1)), ValueError,
     ["irregularity.h", "at least 2"]),
    ("hermite-dh-len", lambda: mj.HermiteProfile(0.0, 1.0, np.ones(3), np.ones(4)), ValueError,
     ["irregularity.dh", "(4,)"]),
    ("linear-x0-inf", lambda: mj.LinearProfile(math.inf, 1.0, np.ones(3)), ValueError, ["irregularity.x0", "inf"]),
    ("powerlaw-band", lambda: mj.PowerLaw(wavelength_min=10.0, wavelength_max=1.0, A=1e-6, w=2.0), ValueError,
     ["roughness.wavelength_max", "roughness.wavelength_min", "10"]),
    ("powerlaw-A-neg", lambda: mj.PowerLaw(wavelength_min=1.0, wavelength_max=10.0, A=-1e-6, w=2.0), ValueError,
     ["roughness.A", "-1e-06", "> 0"]),
    ("filter-r_f-0", lambda: mj.FilterPSD(wavelength_min=1.0, wavelength_max=10.0, strength=1e-6, r_f=0.0),
     ValueError, ["roughness.r_f", "0.0"]),
    ("german-band-nan", lambda: mj.GermanPSD.low(wavelength_min=math.nan), ValueError,
     ["roughness.wavelength_min", "nan"]),
    ("make_psd-model", lambda: mj.make_psd("white"), ValueError, ["roughness.model", "white", "power-law"]),
    ("make_psd-filter-missing", lambda: mj.make_psd("filter", strength=1e-6), ValueError, ["roughness.r_f"]),
    ("spectral-n-0", lambda: mj.spectral_profile(None, PSD, n_components=0), ValueError,
     ["roughness.n_components", "0"]),
    ("sample-dx-neg", lambda: mj.sample_profile(mj.Smooth(), 0.0, 10.0, -0.1), ValueError, ["roughness.dx", "-0.1"]),
    # Monte Carlo generator and study
    ("generator-dx-0", lambda: ProfileGenerator(PSD, 0.0, 100.0, 0.0, 10), ValueError, ["generator.dx", "0.0"]),
    ("generator-length-neg", lambda: ProfileGenerator(PSD, 0.0, -5.0, 0.1, 10), ValueError,
     ["generator.length", "-5"]),
    ("generator-n-0", lambda: ProfileGenerator(PSD, 0.0, 100.0, 0.1, 0), ValueError, ["generator.n_components", "0"]),
    ("generator-psd-type", lambda: ProfileGenerator("rough", 0.0, 100.0, 0.1, 10), TypeError, ["generator.psd", "str"]),
    ("covering-speed-0", lambda: ProfileGenerator.covering(PSD, beam(), mj.MovingForces([1e5]), 0.0, 0.5),
     ValueError, ["max_speed", "0.0", "> 0"]),
    ("study-realizations-0", lambda: run_study(beam(), mj.MovingForces([1e5]), [100.0], 0, GEN, progress=False),
     ValueError, ["realizations", "0", ">= 1"]),
    ("study-realizations-float", lambda: run_study(beam(), mj.MovingForces([1e5]), [100.0], 2.5, GEN,
                                                   progress=False), TypeError, ["realizations", "2.5"]),
    ("study-speed-neg", lambda: run_study(beam(), mj.MovingForces([1e5]), [100.0, -1.0], 2, GEN, progress=False),
     ValueError, ["speeds", "-1", "> 0"]),
    ("study-speeds-empty", lambda: run_study(beam(), mj.MovingForces([1e5]), [], 2, GEN, progress=False),
     ValueError, ["speeds", "at least one"]),
    ("study-seed-neg", lambda: run_study(beam(), mj.MovingForces([1e5]), [100.0], 2, GEN, seed=-1, progress=False),
     ValueError, ["seed", "-1", ">= 0"]),
    ("study-chunk-0", lambda: run_study(beam(), mj.MovingForces([1e5]), [100.0], 2, GEN, chunk_size=0,
                                        progress=False), ValueError, ["chunk_size", "0"]),
    ("study-devices", lambda: run_study(beam(), mj.MovingForces([1e5]), [100.0], 2, GEN, n_devices=99,
                                        progress=False), ValueError, ["n_devices", "99"]),
    ("study-generator-type", lambda: run_study(beam(), mj.MovingForces([1e5]), [100.0], 2, PSD, progress=False),
     TypeError, ["generator", "PowerLaw"]),
    ("study-resume-no-dir", lambda: run_study(beam(), mj.MovingForces([1e5]), [100.0], 2, GEN, resume=True,
                                              progress=False), ValueError, ["resume", "--out"]),
    # solver settings and simulate
    ("solver-method", lambda: mj.SolverConfig(method="euler"), ValueError, ["solver.method", "euler", "tsit5"]),
    ("solver-method-type", lambda: mj.SolverConfig(method=["tsit5"]), TypeError, ["solver.method"]),
    ("solver-rtol-0", lambda: mj.SolverConfig(rtol=0.0), ValueError, ["solver.rtol", "0.0", "(0.0, 1.0]"]),
    ("solver-atol-nan", lambda: mj.SolverConfig(atol=math.nan), ValueError, ["solver.atol", "nan"]),
    ("solver-max_steps-float", lambda: mj.SolverConfig(max_steps=10.5), TypeError, ["solver.max_steps", "10.5"]),
    ("solver-n_save-2", lambda: mj.SolverConfig(n_save=2), ValueError, ["solver.n_save", "2", ">= 3"]),
    ("solver-dt-neg", lambda: mj.SolverConfig(dt=-1e-3), ValueError, ["solver.dt", "-0.001"]),
    ("solver-dtmax-0", lambda: mj.SolverConfig(dtmax=0.0), ValueError, ["solver.dtmax", "0.0"]),
    ("solver-adjoint", lambda: mj.SolverConfig(adjoint="backward"), ValueError, ["solver.adjoint", "backward"]),
    ("simulate-speed-0", lambda: mj.simulate(beam(), mj.MovingForces([1e5]), 0.0, solver=TINY), ValueError,
     ["simulation.speed", "0.0", "> 0"]),
    ("simulate-speed-inf", lambda: mj.simulate(beam(), mj.MovingForces([1e5]), math.inf, solver=TINY), ValueError,
     ["simulation.speed", "inf"]),
    ("simulate-tail-neg", lambda: mj.simulate(beam(), mj.MovingForces([1e5]), 50.0, tail_s=-0.1, solver=TINY),
     ValueError, ["simulation.tail_s", "-0.1", ">= 0"]),
    ("simulate-probe-off", lambda: mj.simulate(beam(), mj.MovingForces([1e5]), 50.0, probes=[30.0], solver=TINY),
     ValueError, ["probes", "30", "[0, 24.768]"]),
    ("simulate-probe-neg", lambda: mj.simulate(beam(), mj.MovingForces([1e5]), 50.0, probes=-1.0, solver=TINY),
     ValueError, ["probes", "-1"]),
    ("simulate-guideway-type", lambda: mj.simulate("beam", mj.MovingForces([1e5]), 50.0), TypeError,
     ["guideway", "str"]),
    ("simulate-vehicle-type", lambda: mj.simulate(beam(), 1e5, 50.0), TypeError, ["vehicle", "float"]),
    ("simulate-irregularity-type", lambda: mj.simulate(beam(), mj.MovingForces([1e5]), 50.0, irregularity=PSD),
     TypeError, ["irregularity", "PowerLaw"]),
    ("simulate-solver-type", lambda: mj.simulate(beam(), mj.MovingForces([1e5]), 50.0, solver={"rtol": 1e-6}),
     TypeError, ["solver", "dict"]),
    ("sweep-speed-neg", lambda: mj.speed_sweep(beam(), mj.MovingForces([1e5]), [50.0, -5.0]), ValueError,
     ["speeds", "-5", "> 0"]),
    ("sweep-speed-nan", lambda: mj.speed_sweep(beam(), mj.MovingForces([1e5]), [math.nan]), ValueError,
     ["speeds", "nan"]),
    ("sweep-chunk-0", lambda: mj.speed_sweep(beam(), mj.MovingForces([1e5]), [50.0], chunk_size=0), ValueError,
     ["chunk_size", "0"]),
    ("sweep-resume-no-dir", lambda: mj.speed_sweep(beam(), mj.MovingForces([1e5]), [50.0], resume=True),
     ValueError, ["resume", "--out"]),
    # parameter sets
    ("config-unknown-key", lambda: mj.Config.from_dict({"guideway": {"spans": 2}}), ValueError,
     ["guideway.spans", "allowed"]),
    ("config-wrong-type", lambda: mj.Config.from_dict({"simulation": {"speed": "fast"}}), TypeError,
     ["simulation.speed", "fast"]),
    ("config-band", lambda: mj.Config.from_dict({"roughness": {"wavelength_min": 20.0, "wavelength_max": 10.0}}),
     ValueError, ["roughness.wavelength_max", "roughness.wavelength_min"]),
    ("config-seed-neg", lambda: mj.Config.from_dict({"roughness": {"seed": -1}}), ValueError,
     ["roughness.seed", "-1"]),
    ("config-dx-0", lambda: mj.Config.from_dict({"roughness": {"dx": 0.0}}), ValueError, ["roughness.dx", "0.0"]),
    ("config-filter-missing", lambda: mj.Config.from_dict({"roughness": {"model": "filter"}}), ValueError,
     ["roughness.r_f", "filter"]),
    ("config-n_components-0", lambda: mj.Config.from_dict({"roughness": {"n_components": 0}}), ValueError,
     ["roughness.n_components", "0"]),
    ("config-probes-empty", lambda: mj.Config.from_dict({"simulation": {"probes": []}}), ValueError,
     ["simulation.probes"]),
    ("config-max_steps-0", lambda: mj.Config.from_dict({"simulation": {"max_steps": 0}}), ValueError,
     ["simulation.max_steps", "0"]),
    # pattern search
    ("ps-lower-gt-upper", lambda: pattern_search(sum, [0.5, 0.5], [0.0, 2.0], [1.0, 1.0]), ValueError,
     ["lower", "upper", "lower[1] = 2.0", "upper[1] = 1.0"]),
    ("ps-x0-outside", lambda: pattern_search(sum, [0.5, 3.0], [0.0, 0.0], [1.0, 1.0]), ValueError,
     ["x0", "x0[1] = 3.0", "[0.0, 1.0]"]),
    ("ps-x0-length", lambda: pattern_search(sum, [0.5], [0.0, 0.0], [1.0, 1.0]), ValueError, ["x0", "(1,)", "(2,)"]),
    ("ps-bounds-length", lambda: pattern_search(sum, [0.5, 0.5], [0.0, 0.0], [1.0]), ValueError,
     ["lower and upper", "(2,)", "(1,)"]),
    ("ps-bound-nan", lambda: pattern_search(sum, [0.5], [0.0], [math.nan]), ValueError, ["upper", "nan"]),
    ("ps-bound-str", lambda: pattern_search(sum, [0.5], "zero", [1.0]), TypeError, ["lower", "zero"]),
    ("ps-bound-2d", lambda: pattern_search(sum, [0.5], [[0.0]], [1.0]), ValueError, ["lower", "1-D"]),
    ("ps-fun", lambda: pattern_search(None, [0.5], [0.0], [1.0]), TypeError, ["fun", "callable"]),
    ("ps-contraction", lambda: pattern_search(sum, [0.5], [0.0], [1.0], contraction=1.0), ValueError,
     ["contraction", "1.0", "< 1"]),
    ("ps-max_iterations-str", lambda: pattern_search(sum, [0.5], [0.0], [1.0], max_iterations="ten"), TypeError,
     ["max_iterations", "ten"]),
]


@pytest.mark.parametrize("call, exc, needles", [pytest.param(*c[1:], id=c[0]) for c in API])
def test_api_bad_input_names_parameter_value_and_range(call, exc, needles):
    with pytest.raises(exc) as info:
        call()
    msg = str(info.value)
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"
    assert "\n" not in msg


def test_checks_are_skipped_on_traced_values():
    """Constructors stay usable under jit/grad: a traced value is not inspected (its
    concrete origin was checked), so no tracer-conversion error is raised."""
    import jax

    def f(m):
        g = mj.single_span(L, E, I, m, 0.0, 2)
        h = mj.HermiteProfile(0.0, m * 1e-4, jax.numpy.ones(4) * m, jax.numpy.ones(4))
        p = mj.PowerLaw(wavelength_min=1.0, wavelength_max=10.0, A=m * 1e-9, w=2.0)
        return g.frequencies()[0] + h.dx + p.A

    assert np.isfinite(float(jax.jit(f)(M)))
    assert np.isfinite(float(jax.grad(f)(M)))


# ---------------------------------------------------------------------------
# CLI: every subcommand, every flag with a value: exit 2 and one stderr line
# ---------------------------------------------------------------------------
def _file(tmp_path):
    p = tmp_path / "plain.txt"
    p.write_text("not a directory\n")
    return str(p)


CLI = [
    ("simulate", ["--speed", "-5"], ["simulation.speed", "-5"]),
    ("simulate", ["--speed", "nan"], ["simulation.speed", "nan"]),
    ("simulate", ["--modes", "0"], ["guideway.n_modes", "0"]),
    ("simulate", ["--modes", "500"], ["guideway.n_modes", "500"]),
    ("simulate", ["--spans", "0"], ["guideway.n_spans", "0"]),
    ("simulate", ["--out", "{file}"], ["--out", "is a file"]),
    ("simulate", ["--params", "{missing}"], ["cannot read", "missing.toml"]),
    ("montecarlo", ["--realizations", "0"], ["--realizations", "0"]),
    ("montecarlo", ["--chunk-size", "0"], ["--chunk-size", "0"]),
    ("montecarlo", ["--seed", "-1"], ["roughness.seed", "-1"]),
    ("montecarlo", ["--speeds", "100,inf"], ["--speeds", "inf"]),
    ("montecarlo", ["--speeds", "100,x"], ["--speeds", "100,x"]),
    ("montecarlo", ["--resume"], ["--resume", "--out"]),
    ("montecarlo", ["--out", "{file}"], ["--out", "is a file"]),
    ("sweep", ["--speeds", "10:5:1"], ["--speeds", "10:5:1"]),
    ("sweep", ["--speeds", "0,50"], ["--speeds", "0,50"]),
    ("sweep", ["--spans", "1,x"], ["--spans", "1,x"]),
    ("sweep", ["--spans", "65"], ["guideway.n_spans", "65"]),
    ("sweep", ["--chunk-size", "0"], ["--chunk-size", "0"]),
    ("sweep", ["--resume"], ["--resume", "--out"]),
    ("sweep", ["--out", "{file}"], ["--out", "is a file"]),
]


@pytest.mark.parametrize("command, flags, needles", [pytest.param(*c, id=" ".join([c[0], *c[1]])) for c in CLI])
def test_cli_bad_flag_exits_2_with_one_line(tmp_path, capsys, command, flags, needles):
    fill = {"file": _file(tmp_path), "missing": str(tmp_path / "missing.toml")}
    flags = [f.format(**fill) for f in flags]
    rc = main([command, *flags])
    cap = capsys.readouterr()
    assert rc == 2
    assert cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("maglev-jax: error: "), lines
    for n in needles:
        assert n in lines[0], (n, lines[0])


@pytest.mark.parametrize("command, flags", [
    ("simulate", ["--speed", "fast"]), ("montecarlo", ["--realizations", "many"]), ("sweep", ["--chunk-size", "1.5"]),
    ("bench", ["--bogus"]), ("montecarlo", ["--seed"]),
])
def test_cli_flag_type_errors_exit_2(capsys, command, flags):
    with pytest.raises(SystemExit) as info:
        main([command, *flags])
    assert info.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and flags[0] in lines[0]


@pytest.mark.parametrize("command", ["simulate", "montecarlo", "sweep"])
def test_cli_bad_parameter_file_for_every_command(tmp_path, capsys, command):
    p = tmp_path / "bad.toml"
    p.write_text("[roughness]\nwavelength_min = 20.0\nwavelength_max = 10.0\n")
    assert main([command, "--params", str(p)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "roughness.wavelength_max" in lines[0]
