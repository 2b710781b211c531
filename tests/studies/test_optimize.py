"""Suspension optimisation: objectives, their gradients, the box-constrained
optimisers, re-simulation of the result and the ``optimize`` command.

The paper's problem (10 modes, tight tolerances) is for the measured runs; these
tests use a cheaper model of the same problem: 4 modes, a 0.1 s tail, 201 saved
instants and, where finite differences are taken on the adaptive engine, a fixed
step so that the objective is a smooth function of the parameters (no step-size
switching). The optimisations run on the default engine (the fast one for this
linear car); what is the adaptive engine's own (its gradients through diffrax, its
generator profiles, ``maglev-jax simulate`` reproducing its objective) names
``engine="diffrax"``. The fast engine's own tests: ``test_optimize_fast.py``.
"""

import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax import cli
from maglev_jax.studies.optimize import (
    SUSPENSION_PARAMETERS,
    SuspensionDesign,
    design_terms,
    evaluate_design,
    minimize_box,
    objective_from_config,
    optimization_table_md,
    optimize_suspension,
    pareto_front,
    resimulate,
    response_reductions,
    sensitivities,
    value_and_grad_design,
)
from maglev_jax.model.presets import TABLE4_BOUNDS, TABLE5_INITIAL

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("studies_test_optimize")


FAST = {"guideway": {"n_modes": 4}, "simulation": {"tail_s": 0.1, "n_save": 201, "rtol": 1e-7, "atol": 1e-10}}
FIXED = mj.SolverConfig(dt=1e-3, n_save=201)
CLI_KEYS = {"method", "objective_initial", "objective_final", "params_initial", "params_final", "percent_change",
            "n_iterations", "n_simulations", "wall_s"}


def fast_config(**extra):
    user = {k: dict(v) for k, v in FAST.items()}
    for k, v in extra.items():
        user.setdefault(k, {}).update(v)
    return mj.Config.from_dict(user)


def rough_config():
    return fast_config(roughness={"model": "power-law", "wavelength_min": 2.0, "wavelength_max": 50.0})


@eqx.filter_jit
def simulate_jit(guideway, car, speed, tail_s, irregularity, solver):
    """:func:`maglev_jax.simulate` compiled once for every reference run of the same
    structure in this module (speed and tail traced); cheaper than an eager run, whose
    segment scan and dozens of small operations compile one by one."""
    return mj.simulate(guideway, car, speed, irregularity=irregularity, tail_s=tail_s, solver=solver)


def central_difference(f, x, rel=1e-4):
    g = np.zeros_like(x)
    for i in range(x.size):
        h = rel * x[i]
        e = np.zeros_like(x)
        e[i] = h
        g[i] = (f(x + e) - f(x - e)) / (2 * h)
    return g


# -- design space ----------------------------------------------------------------


def test_design_vector_round_trip():
    base = mj.paper_suspension()
    paper = SuspensionDesign()
    x = paper.vector(base)
    np.testing.assert_allclose(x, [TABLE5_INITIAL[k] for k in SUSPENSION_PARAMETERS])
    np.testing.assert_allclose(paper.lower(), [TABLE4_BOUNDS[k][0] for k in SUSPENSION_PARAMETERS])
    per = SuspensionDesign(per_frame=True, n_frames=12)
    assert per.n_variables == 48 and per.labels()[13] == "cp[2]"
    y = np.arange(1.0, 49.0) * 1e5
    s = per.suspension(y, base)
    np.testing.assert_allclose(per.vector(s), y)
    np.testing.assert_allclose(np.asarray(s.cp), y[12:24])
    sub = SuspensionDesign(("cs",))
    s = sub.suspension([2e4], base)
    assert float(jnp.asarray(s.kp)[0]) == TABLE5_INITIAL["kp"] and float(jnp.asarray(s.cs)[3]) == 2e4
    with pytest.raises(ValueError, match="design names"):
        SuspensionDesign(("kp", "mass"))
    with pytest.raises(ValueError, match="bounds of kp"):
        SuspensionDesign(bounds={"kp": (2.0, 1.0)})


# -- gradients of every objective against finite differences ----------------------

OBJECTIVE_CASES = {
    "smooth": dict(objective="smooth"),
    "smooth+penalties": dict(objective="smooth", air_gap_weight=5.0, deflection_weight=2.0,
                             air_gap_limit=1.0e-3, deflection_limit=6.5e-3, penalty=0.1),
    "rough K=2": dict(objective="rough", realizations=2, seed=3),
}


@pytest.mark.parametrize("case", list(OBJECTIVE_CASES))
def test_objective_gradient_matches_central_differences(case):
    kw = dict(OBJECTIVE_CASES[case])
    cfg = rough_config() if kw["objective"] == "rough" else fast_config()
    obj = objective_from_config(cfg, solver=FIXED, engine="diffrax", **kw)
    space = SuspensionDesign()
    # an interior point away from the initial one (all four terms active for the penalties)
    x = np.array([3.1e7, 5.9e5, 1.9e5, 2.3e4])
    f, g = value_and_grad_design(obj, space, jnp.asarray(x))
    f, g = float(f), np.asarray(g)
    assert np.isfinite(f)  # the runs succeeded (J is NaN where one failed)
    if "penalties" in case:
        t = design_terms(obj, space, jnp.asarray(x))
        assert bool(t["success"]) and f == pytest.approx(float(t["objective"]), rel=1e-13)
        assert float(t["air_gap_peak"]) > 1.0e-3 and float(t["max_deflection"]) > 6.5e-3
        assert float(t["objective"]) > float(t["ride_index"]) + 5.0 * float(t["air_gap_peak"])
    # J at the difference points from the program compiled above (its value is evaluate_design's J:
    # the same runs and formula, RideObjective.value): one program per case instead of two
    fd = central_difference(lambda y: float(value_and_grad_design(obj, space, jnp.asarray(y))[0]), x)
    # elasticities (x/f) df/dx agree to 1e-4 absolute: the FD truncation error is O(rel^2)
    np.testing.assert_allclose(g * x / f, fd * x / f, rtol=0, atol=1e-4)
    assert np.max(np.abs(g * x / f)) > 0.05  # the objective does depend on the suspension


def test_forward_and_reverse_mode_gradients_agree():
    # forward mode (one tangent per variable, diffrax.ForwardMode) is what "auto"
    # picks for the paper's 4 variables; it must give reverse mode's gradient
    obj = objective_from_config(rough_config(), solver=FIXED, objective="rough", realizations=2, seed=3,
                                engine="diffrax")
    space = SuspensionDesign()
    x = jnp.asarray([3.1e7, 5.9e5, 1.9e5, 2.3e4])
    f_r, g_r = value_and_grad_design(obj, space, x, mode="reverse")
    f_f, g_f = value_and_grad_design(obj, space, x, mode="forward")
    f_a, g_a = value_and_grad_design(obj, space, x, mode="auto")
    assert float(f_f) == pytest.approx(float(f_r), rel=1e-13)
    np.testing.assert_allclose(np.asarray(g_f) * x, np.asarray(g_r) * x, rtol=1e-9, atol=1e-12 * float(f_r))
    np.testing.assert_array_equal(np.asarray(g_a), np.asarray(g_f))
    with pytest.raises(ValueError, match="gradient_mode"):
        value_and_grad_design(obj, space, x, mode="sideways")


# -- the box-constrained optimiser -------------------------------------------------


class Recorder:
    def __init__(self, fun):
        self.fun, self.points = fun, []

    def __call__(self, u):
        self.points.append(np.array(u, copy=True))
        return self.fun(u)


def quad(center, scale):
    c, s = np.asarray(center), np.asarray(scale)
    return lambda u: (float(np.sum(s * (u - c) ** 2)), 2 * s * (u - c))


def rosen(u):
    x, y = 4 * u[0] - 2, 4 * u[1] - 2  # [-2, 2]^2 mapped to the unit box
    f = 100 * (y - x**2) ** 2 + (1 - x) ** 2
    gx = -400 * x * (y - x**2) - 2 * (1 - x)
    gy = 200 * (y - x**2)
    return f, 4 * np.array([gx, gy])


@pytest.mark.parametrize("center, expected", [
    ([0.3, 0.6, 0.8], [0.3, 0.6, 0.8]),            # interior minimum
    ([-0.5, 0.4, 2.0], [0.0, 0.4, 1.0]),           # two variables on opposite bounds
    ([-1.0, -1.0, -1.0], [0.0, 0.0, 0.0]),         # a corner
])
def test_minimize_box_finds_minimum_and_stays_in_box(center, expected):
    rec = Recorder(quad(center, [1.0, 30.0, 0.2]))
    r = minimize_box(rec, [0.5, 0.5, 0.5], max_iterations=200, gtol=1e-9, ftol=1e-16)
    np.testing.assert_allclose(r["u"], expected, atol=1e-6)
    pts = np.array(rec.points)
    assert np.all(pts >= 0.0) and np.all(pts <= 1.0)
    assert r["n_evaluations"] == len(rec.points)
    assert r["grad_norm"] <= 1e-9 or "relative change" in r["message"]


def test_minimize_box_rosenbrock():
    rec = Recorder(rosen)
    r = minimize_box(rec, [0.2, 0.75], max_iterations=500, gtol=1e-8, ftol=1e-18)
    np.testing.assert_allclose(4 * r["u"] - 2, [1.0, 1.0], atol=1e-4)
    pts = np.array(rec.points)
    assert np.all(pts >= 0.0) and np.all(pts <= 1.0)
    # quasi-Newton: far fewer evaluations than the pattern search's thousands
    assert r["n_evaluations"] < 300


def test_minimize_box_budget_and_bad_start():
    r = minimize_box(rosen, [0.2, 0.75], max_iterations=3)
    assert r["n_iterations"] == 3 and "iterations" in r["message"]
    with pytest.raises(mj.SolverError):
        minimize_box(lambda u: (np.nan, np.zeros(2)), [0.5, 0.5])


# -- the suspension problem --------------------------------------------------------


@pytest.fixture(scope="module")
def gradient_run():
    return optimize_suspension(fast_config(), method="gradient", max_iterations=20)


@pytest.fixture(scope="module")
def pattern_run():
    return optimize_suspension(fast_config(), method="pattern")


def _inside(params):
    for k in SUSPENSION_PARAMETERS:
        lo, hi = TABLE4_BOUNDS[k]
        v = np.asarray(params[k])
        assert np.all(v >= lo) and np.all(v <= hi), (k, v)


def test_gradient_run_improves_and_never_leaves_box(gradient_run):
    r = gradient_run
    assert r.method == "gradient" and r.objective_final < 0.9 * r.objective_initial
    for h in r.history:
        _inside(h["params"])
        assert h["grad_norm"] >= 0
    obj = [h["objective"] for h in r.history]
    assert all(b <= a for a, b in zip(obj, obj[1:]))  # a descent method
    assert r.history[0]["objective"] == r.objective_initial and obj[-1] == r.objective_final
    # its count uses the measured ratio of a gradient evaluation to a forward run with every metric (on the
    # fast engine the gradient of the ride index alone may cost less than that run)
    assert 0.2 < r.grad_cost_ratio < 20.0
    assert r.n_simulations == pytest.approx(r.n_evaluations * r.grad_cost_ratio)
    pct = r.percent_change
    for k in SUSPENSION_PARAMETERS:
        a, b = np.asarray(r.params_initial[k]), np.asarray(r.params_final[k])
        np.testing.assert_allclose(pct[k], 100 * (b - a) / a)
        assert len(b) == 4


def test_pattern_and_gradient_agree(gradient_run, pattern_run):
    p, g = pattern_run, gradient_run
    for h in p.history:
        _inside(h["params"])
    assert g.objective_final <= p.objective_final * 1.005
    assert p.n_simulations == p.n_evaluations > g.n_evaluations
    assert p.objective_final < p.objective_initial


def test_params_final_resimulated_gives_objective_final(gradient_run, tmp_path):
    r = gradient_run
    assert r.engine == "fast"
    resp = resimulate(r, "final")  # the adaptive solver, whatever the engine (its histories make the figures)
    # the engines agree to 3e-4 here: the fast plan's tail is whole steps (0.2 % shorter), its step 0.52 m,
    # and the adaptive RMS runs over 201 saved instants (exact re-simulation: test_optimize_fast.py)
    assert float(mj.ride_index(resp)) == pytest.approx(r.objective_final, rel=1e-3)
    # through a parameter file, as `maglev-jax simulate --params` reads it
    path = tmp_path / "final.toml"
    path.write_text(r.config_final().to_toml())
    cfg = mj.load_config(path)
    g, car = cfg.build()
    resp2 = simulate_jit(g, car, jnp.asarray(cfg.speed), jnp.asarray(cfg.tail_s), None, cfg.solver())
    assert float(mj.ride_index(resp2)) == pytest.approx(float(mj.ride_index(resp)), rel=1e-12)
    r0 = resimulate(r, "initial")
    red = response_reductions(r0, resp)
    assert red["ride_index_pct"] == pytest.approx(100 * (1 - float(mj.ride_index(resp)) / float(mj.ride_index(r0))),
                                                  rel=1e-10)
    assert red["ride_index_pct"] == pytest.approx(100 * (1 - r.objective_final / r.objective_initial), abs=0.05)
    md = optimization_table_md(r)
    assert md.count("\n| ") == 5 and "paper change" in md


def test_pattern_vmap_and_per_frame_design():
    r = optimize_suspension(fast_config(), method="pattern-vmap", design="per-frame", max_iterations=3,
                            solver=FIXED)
    assert r.n_variables == 16 and r.n_iterations == 3
    for h in r.history:
        _inside(h["params"])
    assert r.objective_final <= r.objective_initial
    assert r.n_evaluations == r.history[-1]["n_simulations"]


def test_rough_objective_is_deterministic_and_uses_realization_0():
    cfg = rough_config()
    a = objective_from_config(cfg, "rough", realizations=2, seed=5, solver=FIXED, engine="diffrax")
    b = objective_from_config(cfg, "rough", realizations=2, seed=5, solver=FIXED, engine="diffrax")
    one = objective_from_config(cfg, "rough", realizations=1, seed=5, solver=FIXED, engine="diffrax")
    space = SuspensionDesign()
    x = jnp.asarray(space.vector(mj.paper_suspension()))
    # J and its gradient of both (the program of test_objective_gradient_matches_central_differences[rough K=2])
    (fa, ga), (fb, gb) = value_and_grad_design(a, space, x), value_and_grad_design(b, space, x)
    assert float(fa) == float(fb) and np.isfinite(float(fa))
    np.testing.assert_array_equal(np.asarray(ga), np.asarray(gb))
    g, car = cfg.build()
    prof = cfg.profile_generator()(jax.random.fold_in(jax.random.PRNGKey(5), 0))
    resp = simulate_jit(g, car, jnp.asarray(cfg.speed), jnp.asarray(cfg.tail_s), prof, FIXED)
    assert float(evaluate_design(one, space, x)) == pytest.approx(float(mj.ride_index(resp)), rel=1e-12)
    with pytest.raises(ValueError, match="roughness.model"):
        objective_from_config(fast_config(roughness={"model": "smooth"}), "rough")


@pytest.mark.parametrize("kwargs, needle", [
    (dict(method="newton"), "method"), (dict(objective="wavy"), "objective"), (dict(design="all"), "design"),
    (dict(realizations=0, objective="rough"), "realizations"), (dict(air_gap_weight=-1.0), "air_gap_weight"),
    (dict(bounds={"kp": (3.0e7, 4.0e7)}), "outside the bounds"), (dict(engine="rk4"), "engine"),
])
def test_bad_arguments(kwargs, needle):
    cfg = fast_config()
    with pytest.raises(ValueError, match=needle):
        optimize_suspension(cfg, **kwargs)


# -- sensitivities and the Pareto sweep ---------------------------------------------


def test_sensitivities_match_finite_differences():
    cfg = fast_config()
    names = ["suspension.cs", "guideway.elastic_modulus", "simulation.speed"]
    rows = sensitivities(cfg, names, solver=FIXED)
    assert [r["parameter"] for r in rows] == names

    def outputs(**kw):
        c = cfg.with_overrides(**kw)
        g, car = c.build()
        r = simulate_jit(g, car, jnp.asarray(c.speed), jnp.asarray(c.tail_s), None, FIXED)
        return float(mj.ride_index(r)), float(jnp.max(r.daf()))

    keys = {"suspension.cs": "suspension__cs", "guideway.elastic_modulus": "guideway__elastic_modulus",
            "simulation.speed": "simulation__speed"}
    for row in rows:
        p, h = row["value"], 1e-4 * row["value"]
        (fp, dp), (fm, dm) = outputs(**{keys[row["parameter"]]: p + h}), outputs(**{keys[row["parameter"]]: p - h})
        el_f, el_d = p * (fp - fm) / (2 * h) / row["ride_index"], p * (dp - dm) / (2 * h) / row["daf"]
        assert row["elasticity_ride_index"] == pytest.approx(el_f, abs=2e-4), row
        assert row["elasticity_daf"] == pytest.approx(el_d, abs=2e-4), row
    assert rows[0]["daf"] > 1.0


def test_pareto_front_weights_trade_ride_for_air_gap():
    front = pareto_front(fast_config(), secondary="air_gap", weights=[0.0, 1.0], n_steps=4, learning_rate=0.2,
                         solver=FIXED)
    f, s = front["ride_index"], front["secondary"]
    f0, s0 = front["initial"]
    assert f[0] < f0 and s[1] < s0  # each end improves its own measure
    assert f[0] <= f[1] and s[1] <= s[0]
    assert front["nondominated"].any()
    lo = np.array([TABLE4_BOUNDS[k][0] for k in SUSPENSION_PARAMETERS])
    hi = np.array([TABLE4_BOUNDS[k][1] for k in SUSPENSION_PARAMETERS])
    assert np.all(front["x"] >= lo) and np.all(front["x"] <= hi)


# -- command line -----------------------------------------------------------------


def _params_file(tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text("[guideway]\nn_modes = 4\n[simulation]\ntail_s = 0.1\nn_save = 201\nrtol = 1e-7\natol = 1e-10\n")
    return path


def test_cli_optimize_json_and_out(tmp_path, capsys):
    out = tmp_path / "opt"
    rc = cli.main(["optimize", "--params", str(_params_file(tmp_path)), "--max-iterations", "2", "--json",
                   "--engine", "diffrax", "--out", str(out)])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert CLI_KEYS <= set(d) and d["engine"] == "diffrax" and d["engine_info"] is None
    assert set(d["params_final"]) == {"kp", "cp", "ks", "cs"} and len(d["params_final"]["kp"]) == 4
    assert d["method"] == "gradient" and d["n_iterations"] <= 2
    for name in ("result.json", "table.md", "params_final.toml", "history.png", "car_body_accel_before_after.png",
                 "deflection_before_after.png"):
        assert (out / name).stat().st_size > 0, name
    full = json.loads((out / "result.json").read_text())
    assert len(full["history"]) == d["n_iterations"] + 1 and "reductions_pct" in full
    # written atomically (no temporary file left) with the provenance of every output file
    assert full["metadata"]["command"] == "maglev-jax optimize" and "maglev_jax_version" in full["metadata"]
    assert not [f for f in out.iterdir() if f.name.startswith(".") or f.suffix == ".tmp"]
    # the written parameter file re-simulates to objective_final
    rc = cli.main(["simulate", "--params", str(out / "params_final.toml"), "--json"])
    assert rc == 0
    assert json.loads(capsys.readouterr().out)["ride_index"] == pytest.approx(d["objective_final"], rel=1e-10)


def run_main(argv):
    try:
        return cli.main(argv)
    except SystemExit as e:  # argparse rejects bad choices before the command runs
        return e.code


@pytest.mark.parametrize("flags, needle", [
    (["--method", "newton"], "--method"), (["--objective", "bumpy"], "--objective"),
    (["--realizations", "0"], "--realizations"), (["--realizations", "x"], "--realizations"),
    (["--objective", "rough"], "roughness.model"), (["--max-iterations", "0"], "--max-iterations"),
    (["--engine", "rk4"], "--engine"),
])
def test_cli_optimize_bad_flags_exit_2(flags, needle, capsys, tmp_path):
    smooth = tmp_path / "smooth.toml"
    smooth.write_text('[roughness]\nmodel = "smooth"\n')
    rc = run_main(["optimize", "--params", str(smooth), *flags])
    err = capsys.readouterr().err
    assert rc == 2
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


# -- the measure minimised and its window -------------------------------------------


def test_objective_metrics_and_window_are_those_of_the_response():
    """``metric="car_end_peak"``/``"car_end_rms"`` minimise the car-end acceleration the
    paper's section 5.4 names (peak, or RMS of the worse end) of the same run, and
    ``tail_s=0`` runs every value over the crossing alone."""
    cfg = fast_config()
    g, car = cfg.build()
    space = SuspensionDesign()
    x = jnp.asarray(space.vector(car.suspension))
    # the fixed step of the module's other smooth runs (the response and the objective share it, so the
    # comparison is as exact as with any solver; the references' program is the sensitivities test's)
    want = {}
    for tail in (0.1, 0.0):
        r = simulate_jit(g, car, jnp.asarray(cfg.speed), jnp.asarray(tail), None, FIXED)
        ends = np.abs(np.asarray(r.car_end_accel)).reshape(r.t.shape[0], -1)
        want[tail] = {"ride_index": float(mj.ride_index(r)), "car_end_peak": float(ends.max()),
                      "car_end_rms": float(np.max(np.asarray(mj.rms(jnp.asarray(ends), r.t))))}
        c = cfg.with_overrides(simulation__tail_s=tail)
        for metric, value in want[tail].items():
            obj = objective_from_config(c, "smooth", metric=metric, solver=FIXED, engine="diffrax")
            assert float(evaluate_design(obj, space, x)) == pytest.approx(value, rel=1e-10), (metric, tail)
    # the crossing alone is a shorter window: a different ride index
    assert want[0.0]["ride_index"] != pytest.approx(want[0.1]["ride_index"], rel=1e-3)
    with pytest.raises(ValueError, match="metric"):
        objective_from_config(cfg, "smooth", metric="frame_peak")


def test_optimize_with_the_car_end_metric_and_no_tail_reports_them(capsys):
    r = optimize_suspension(fast_config(), metric="car_end_peak", tail_s=0.0, max_iterations=2, solver=FIXED,
                            measure_cost=False)
    assert r.metric == "car_end_peak" and r.tail_s == 0.0 and "crossing alone" in r.window
    assert r.objective_final <= r.objective_initial
    assert r.terms_initial["car_end_peak"] == pytest.approx(r.objective_initial, rel=1e-12)
    d = r.to_dict()
    assert d["metric"] == "car_end_peak" and d["window"] == r.window
    assert "peak car-end acceleration" in optimization_table_md(r)
    with pytest.raises(ValueError, match="metric"):
        optimize_suspension(fast_config(), metric="ride")
    assert cli.main(["optimize", "--tail-s", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tail-s" in err[0]
