"""Solver failure is loud: an error for one run, a counted, excluded and reported
flag per run in a batch, no NaN or inf in any reported metric; and the
resolution check warns when the model or the solver is too coarse for the speed.

Failures are provoked with a small ``max_steps`` (per segment between contact
jumps): a slow crossing needs many more steps than a fast one, so at 1 m/s the
limit is hit by a wide margin (thousands of steps needed) while at 150–200 m/s
a few hundred suffice.
"""

from __future__ import annotations

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.io import files as _io
from maglev_jax.cli import main
from maglev_jax.studies.montecarlo import run_study, summarize
from maglev_jax.solvers.resolution import ResolutionWarning, resolution_issues

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("solvers_test_solver_failure")

L = 24.768
BEAM = mj.single_span(L, 35.6841e9, 0.5432, 3470.9, 0.0, 2)
FORCE = mj.MovingForces([1e5])
LIMITED = mj.SolverConfig(rtol=1e-6, atol=1e-10, n_save=1501, max_steps=150)


def strict_json(text):
    """``json.loads`` that refuses NaN and ±Infinity tokens."""
    def bad(token):
        raise AssertionError(f"non-finite number {token} in JSON output")
    return json.loads(text, parse_constant=bad)


def all_finite_numbers(obj):
    if isinstance(obj, dict):
        return all(all_finite_numbers(v) for v in obj.values())
    if isinstance(obj, list):
        return all(all_finite_numbers(v) for v in obj)
    if isinstance(obj, float):
        return math.isfinite(obj)
    return True


# ---------------------------------------------------------------------------
# single run: an explicit error
# ---------------------------------------------------------------------------
def test_max_steps_reached_raises_solver_error():
    with pytest.raises(mj.SolverError, match="max_steps = 150"):
        mj.simulate(BEAM, FORCE, 1.0, tail_s=0.1, solver=LIMITED)


def test_under_jit_the_flag_is_false_and_ensure_success_raises():
    r = jax.jit(lambda V: mj.simulate(BEAM, FORCE, V, tail_s=0.1, solver=LIMITED))(1.0)
    assert not bool(r.success)
    with pytest.raises(mj.SolverError):
        mj.ensure_success(r, LIMITED)


def test_unstable_fixed_step_is_a_non_finite_state_error_and_was_warned():
    """A fixed step far beyond the stability limit of the fastest mode blows the state
    up to inf/NaN: the run fails with SolverError (never NaN results), and the
    resolution check warned beforehand."""
    g = mj.single_span(L, 35.6841e9, 0.5432, 3470.9, 0.0, 8)
    solver = mj.SolverConfig(dt=0.02, n_save=51)
    with pytest.warns(ResolutionWarning, match="solver.dt"), pytest.raises(mj.SolverError):
        mj.simulate(g, FORCE, 50.0, tail_s=2.0, solver=solver)


def test_cli_simulate_solver_failure_exits_1(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text('[vehicle]\ntype = "moving-force"\nloads = [1e5]\noffsets = [0.0]\n[guideway]\nn_spans = 1\n'
                 "n_modes = 2\n[simulation]\nspeed = 1.0\ntail_s = 0.1\nn_save = 1501\nmax_steps = 150\n")
    out = tmp_path / "o"
    assert main(["simulate", "--params", str(p), "--json", "--out", str(out)]) == 1
    cap = capsys.readouterr()
    assert cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("maglev-jax: solver failure:") and "max_steps" in lines[0]
    assert not (out / "summary.json").exists()  # no result file for a failed run


# ---------------------------------------------------------------------------
# batched runs: a flag per run, counted, excluded, reported
# ---------------------------------------------------------------------------
def test_sweep_flags_failed_speeds_and_masks_their_metrics():
    r = mj.speed_sweep(BEAM, FORCE, [1.0, 200.0], tail_s=0.1, solver=LIMITED)
    np.testing.assert_array_equal(r["success"], [False, True])
    for key in ("max_deflection_m", "static_deflection_m", "daf"):
        assert np.all(np.isnan(r[key][0])), key
        assert np.all(np.isfinite(r[key][1])) and np.all(r[key][1] > 0), key


def test_cli_sweep_writes_null_for_failed_speeds_and_exits_1(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text('[vehicle]\ntype = "moving-force"\nloads = [1e5]\noffsets = [0.0]\n[guideway]\nn_modes = 2\n'
                 "[simulation]\ntail_s = 0.1\nn_save = 1501\nrtol = 1e-6\natol = 1e-10\nmax_steps = 150\n")
    out = tmp_path / "sw"
    rc = main(["sweep", "--params", str(p), "--spans", "1", "--speeds", "1,200", "--json", "--out", str(out),
               "--engine", "diffrax"])  # the adaptive solver's step limit
    cap = capsys.readouterr()
    assert rc == 1
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and "solver failure" in lines[0] and "1 m/s" in lines[0]
    for text in (cap.out, (out / "sweep.json").read_text()):
        js = strict_json(text)
        one = js["per_spans"]["1"]
        assert one["success"] == [False, True]
        assert one["failed_speeds_m_s"] == [1.0] and js["failed_speeds_m_s"] == {"1": [1.0]}
        assert one["max_deflection_m"]["span_1"][0] is None and one["daf"]["span_1"][0] is None
        assert one["max_deflection_m"]["span_1"][1] > 0
    assert "nan" not in (out / "sweep.csv").read_text().lower()


MC = {"guideway": {"n_modes": 2},
      "simulation": {"tail_s": 0.1, "n_save": 201, "rtol": 1e-6, "atol": 1e-10, "max_steps": 600},
      "roughness": {"model": "power-law", "wavelength_min": 2.0, "wavelength_max": 50.0}}


@pytest.fixture(scope="module")
def mixed_study():
    """At 1 m/s every run hits max_steps; at 150 m/s none does."""
    cfg = mj.Config.from_dict(MC)
    g, v = cfg.build()
    return run_study(g, v, [1.0, 150.0], 3, cfg.profile_generator(150.0), tail_s=cfg.tail_s, solver=cfg.solver(),
                     chunk_size=3, progress=False, engine="diffrax")


def test_montecarlo_failures_counted_excluded_and_listed(mixed_study):
    slow, fast = mixed_study.stats
    assert not np.any(mixed_study.runs["success"][0]) and np.all(mixed_study.runs["success"][1])
    assert slow["n_failed"] == 3 and slow["failed_realizations"] == [0, 1, 2]
    assert slow["ride_index"] is None and slow["max_deflection_m"]["probe_1"] is None
    assert fast["n_failed"] == 0 and fast["failed_realizations"] == []
    assert fast["ride_index"]["mean"] > 0
    assert all_finite_numbers(mixed_study.stats)


def test_summarize_never_reports_non_finite_values():
    """Any mix of failed flags, NaN and inf metrics: the statistics hold only finite
    numbers (or None), and the failed count is exactly the runs left out."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        n = 6
        vals = rng.normal(size=(1, n))
        runs = {"max_deflection_m": np.abs(rng.normal(size=(1, n, 2))), "car_body_accel_rms_m_s2": vals.copy(),
                "car_body_accel_peak_g": vals.copy(), "ride_index": vals.copy(),
                "success": rng.random((1, n)) > 0.3}
        for key in ("car_body_accel_rms_m_s2", "ride_index"):
            runs[key][0, rng.random(n) < 0.2] = rng.choice([np.nan, np.inf, -np.inf])
        runs["max_deflection_m"][0, rng.random(n) < 0.2, 1] = np.inf
        (e,) = summarize(runs, [100.0], ["a", "b"])
        assert all_finite_numbers(e)
        ok = runs["success"][0] & np.all(np.isfinite(runs["max_deflection_m"][0]), -1)
        for key in ("car_body_accel_rms_m_s2", "car_body_accel_peak_g", "ride_index"):
            ok &= np.isfinite(runs[key][0])
        assert e["n_failed"] == int(np.sum(~ok))
        assert e["failed_realizations"] == [int(i) for i in np.flatnonzero(~ok)]


def test_cli_montecarlo_reports_failures_and_writes_valid_json(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text("[guideway]\nn_modes = 2\n[simulation]\ntail_s = 0.1\nn_save = 201\nrtol = 1e-6\natol = 1e-10\n"
                 "max_steps = 600\n[roughness]\nwavelength_min = 2.0\nwavelength_max = 50.0\n")
    out = tmp_path / "mc"
    rc = main(["montecarlo", "--params", str(p), "--speeds", "1,150", "--realizations", "3", "--chunk-size", "3",
               "--engine", "diffrax", "--json", "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 0
    warn = [ln for ln in cap.err.splitlines() if ln.startswith("maglev-jax: warning:")]
    assert len(warn) == 1 and "3 of 3 runs failed at V = 1 m/s" in warn[0]
    for text in (cap.out, (out / "results.json").read_text()):
        js = strict_json(text)
        assert js["n_failed"] == 3
        assert [e["n_failed"] for e in js["per_speed"]] == [3, 0]


def test_json_writer_turns_non_finite_into_null():
    obj = {"a": float("nan"), "b": [1.0, float("inf"), np.float32(-np.inf)], "c": np.array([[1.0, np.nan]]),
           "d": jnp.asarray([2.0, jnp.nan]), "e": np.bool_(True), "f": np.int64(3)}
    assert strict_json(_io.dumps_json(obj)) == {"a": None, "b": [1.0, None, None], "c": [[1.0, None]],
                                                "d": [2.0, None], "e": True, "f": 3}


# ---------------------------------------------------------------------------
# the resolution check
# ---------------------------------------------------------------------------
def test_paper_case_passes_the_resolution_check():
    g, car = mj.paper_guideway(2, 10), mj.paper_car()
    assert resolution_issues(g, car, 150.0) == []
    # the default Monte Carlo roughness (0.5 m shortest wavelength) with the default 2001 instants
    assert resolution_issues(g, car, 150.0, wavelength_min=0.5) == []


def test_default_rough_runs_pass_the_check_and_n_save_follows_the_band():
    """A generated (Hermite-sampled) spectral profile carries its band's shortest
    wavelength, so the default rough run at 150 m/s (2001 instants, 0.5 m waves)
    passes; the grid's 2 dx alone would have flagged it. Without n_save in the file
    the saved instants grow with the band: a 0.05 m band at 150 m/s needs 5726."""
    cfg = mj.Config.from_dict({"roughness": {"model": "power-law"}})
    g, car = cfg.build()
    prof = cfg.profile_generator()(jax.random.PRNGKey(0))
    assert isinstance(prof, mj.HermiteProfile) and prof.wavelength_min == 0.5
    assert resolution_issues(g, car, 150.0, solver=cfg.solver(), irregularity=prof) == []
    bare = mj.HermiteProfile(prof.x0, prof.dx, prof.h, prof.dh)  # no band recorded: 2 dx = 0.1 m
    assert any("shortest roughness wavelength" in m
               for m in resolution_issues(g, car, 150.0, solver=cfg.solver(), irregularity=bare))
    assert cfg.solver().n_save == 2001
    fine = mj.Config.from_dict({"roughness": {"wavelength_min": 0.05}})
    assert fine.solver().n_save == 5726 and fine.solver(50.0).n_save > 2001
    assert resolution_issues(g, car, 150.0, solver=fine.solver(), wavelength_min=0.05) == []
    set_by_user = mj.Config.from_dict({"roughness": {"wavelength_min": 0.05}, "simulation": {"n_save": 401}})
    assert set_by_user.solver().n_save == 401


@pytest.mark.parametrize("case, needle", [
    ("modes", "guideway.n_modes"),
    ("dt-mode", "steps per period"),
    ("dt-wavelength", "steps per shortest roughness wavelength"),
    ("save-mode", "alias the fastest mode"),
    ("save-wavelength", "half the shortest roughness wavelength"),
])
def test_each_criterion_fires(case, needle):
    g, car = mj.paper_guideway(2, 10), mj.paper_car()
    kw = {"solver": mj.SolverConfig()}
    if case == "modes":
        g = mj.paper_guideway(1, 1)  # 6 Hz fundamental; pi V / L at 150 m/s is 3 Hz
    elif case == "dt-mode":
        kw["solver"] = mj.SolverConfig(dt=2e-3)  # 167 Hz top mode: 3 steps per period
    elif case == "dt-wavelength":
        g = mj.paper_guideway(2, 4)
        kw.update(solver=mj.SolverConfig(dt=5e-4), wavelength_min=0.5)  # 0.075 m per step vs 0.05 m needed
    elif case == "save-mode":
        kw["solver"] = mj.SolverConfig(n_save=201)  # 4.8 ms apart, top mode period 6 ms
    else:
        g = mj.paper_guideway(2, 4)
        kw.update(solver=mj.SolverConfig(n_save=401), wavelength_min=0.5)  # 0.36 m of travel per instant
    issues = resolution_issues(g, car, 150.0, **kw)
    assert len(issues) == 1 and needle in issues[0], issues
    # the speed-dependent criteria pass for the same set-up at a tenth of the speed
    if case not in ("dt-mode", "save-mode"):
        assert not [m for m in resolution_issues(g, car, 15.0, **kw) if needle in m]


def test_simulate_warns_with_resolution_warning():
    irr = mj.CosineSum(jnp.array([1e-3]), jnp.array([2 * jnp.pi / 0.2]), jnp.array([0.0]))  # 0.2 m waves
    with pytest.warns(ResolutionWarning, match="shortest roughness wavelength"):
        mj.simulate(BEAM, mj.SprungMass(5750.0, 1.595e6, 0.0), 50.0, irregularity=irr, tail_s=0.0,
                    solver=mj.SolverConfig(rtol=1e-6, atol=1e-10, n_save=51))
    # the same run on a smooth guideway passes every criterion
    assert resolution_issues(BEAM, mj.SprungMass(5750.0, 1.595e6, 0.0), 50.0, tail_s=0.0,
                             solver=mj.SolverConfig(n_save=51)) == []


def test_cli_prints_resolution_warning_on_one_line(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text('[vehicle]\ntype = "moving-force"\nloads = [1e5]\noffsets = [0.0]\n[guideway]\nn_spans = 1\n'
                 "n_modes = 1\n[simulation]\nspeed = 150.0\ntail_s = 0.0\nn_save = 51\n")
    assert main(["simulate", "--params", str(p), "--json"]) == 0
    cap = capsys.readouterr()
    strict_json(cap.out)
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("maglev-jax: warning: guideway.n_modes = 1"), lines
