"""Suspension optimisation on the fast step-map engine: the engine's choice, the
optimum re-simulated by the same engine and profiles, the gradient against central
differences, the agreement with the adaptive engine, the pattern search and the
``optimize --engine`` flag.

A cheaper model of the paper's problem, as in ``test_optimize.py``: 4 modes and a
0.1 s tail; the rough profiles of a band of 2–50 m wavelengths. The adaptive runs
save 2001 instants (their RMS values and peaks are taken on the saved instants).
"""

import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax import cli
from maglev_jax.model.irregularity import PeriodicProfile, periodic_profile
from maglev_jax.model.levitation import NonlinearVehicleError
from maglev_jax.model.profiles import realization_key
from maglev_jax.solvers.fast import run_fast
from maglev_jax.studies.optimize import (
    SuspensionDesign,
    design_terms,
    evaluate_designs,
    objective_from_config,
    optimize_suspension,
    ride_objective,
    value_and_grad_design,
)

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("studies_test_optimize_fast")


SMALL = {"guideway": {"n_modes": 4}, "simulation": {"tail_s": 0.1, "n_save": 2001}}
ROUGH = {"model": "power-law", "wavelength_min": 2.0, "wavelength_max": 50.0}
TERMS = ("ride_index", "car_end_rms", "max_deflection")


def small_config(rough=False, **extra):
    user = {k: dict(v) for k, v in SMALL.items()}
    if rough:
        user["roughness"] = dict(ROUGH)
    for k, v in extra.items():
        user.setdefault(k, {}).update(v)
    return mj.Config.from_dict(user)


X_INNER = np.array([3.1e7, 5.9e5, 1.9e5, 2.3e4])  # an interior point away from the initial one


@pytest.fixture(scope="module")
def rough_fast():
    return objective_from_config(small_config(rough=True), "rough", realizations=2, seed=3)


@pytest.fixture(scope="module")
def smooth_fast():
    return objective_from_config(small_config())


def value(obj, x):
    return float(design_terms(obj, SuspensionDesign(), jnp.asarray(x, float))["objective"])


def test_the_engine_is_chosen_by_the_levitation_law(smooth_fast):
    cfg = small_config()
    assert smooth_fast.engine == "fast" and smooth_fast.fast == objective_from_config(cfg).fast
    assert objective_from_config(cfg, engine="diffrax").engine == "diffrax"
    ems = mj.Config.from_dict({**SMALL, "levitation": {"type": "ems"}})
    assert objective_from_config(ems).engine == "diffrax"  # the fast engine's maps are linear
    with pytest.raises(NonlinearVehicleError, match="diffrax"):
        objective_from_config(ems, engine="fast")
    with pytest.raises(ValueError, match="engine"):
        objective_from_config(cfg, engine="rk4")


def test_rough_profiles_are_periodic_realizations_of_the_seed(rough_fast):
    """Realizations 0 and 1 of the seed, sampled as a Monte Carlo study on the fast
    engine samples them: periodic spectral profiles of the PSD on a period of a
    power-of-two number of steps covering the window."""
    info = rough_fast.engine_info()
    assert isinstance(rough_fast.profiles, PeriodicProfile) and info["profiles"].startswith("periodic spectral")
    n_fft = info["period_m"] / info["dx_m"]
    assert n_fft == pytest.approx(round(n_fft), rel=1e-12) and round(n_fft) & (round(n_fft) - 1) == 0
    assert round(n_fft) >= info["n_steps"]
    psd = small_config(rough=True).psd()
    for k in range(2):
        want = periodic_profile(realization_key(3, k), psd, info["period_m"])
        got = jax.tree_util.tree_map(lambda a: a[k], rough_fast.profiles)
        for a, b in zip(jax.tree_util.tree_leaves(got), jax.tree_util.tree_leaves(want)):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-14, atol=0)  # compiled vs eager


def test_rough_optimum_resimulated_by_the_same_engine_equals_objective_final():
    cfg = small_config(rough=True)
    r = optimize_suspension(cfg, objective="rough", realizations=2, seed=3, max_iterations=3, measure_cost=False)
    assert r.engine == "fast" and r.gradient_mode == "reverse" and r.objective_final < r.objective_initial
    info = r.engine_info
    d = r.to_dict()
    assert d["engine"] == "fast" and d["engine_info"] == info
    # each profile on its own (run_fast: the maps of the final car, built afresh at the recorded step)
    g, car = r.config_final().build()
    psd = cfg.psd()
    one = jax.jit(lambda p: run_fast(g, car, cfg.speed, p, tail_s=cfg.tail_s, dx=info["dx_m"])["ride_index"])
    ri = [float(one(periodic_profile(realization_key(3, k), psd, info["period_m"]))) for k in range(2)]
    assert np.mean(ri) == pytest.approx(r.objective_final, rel=1e-10)
    assert r.terms_final["ride_index"] == pytest.approx(r.objective_final, rel=1e-12)


@pytest.mark.parametrize("objective", ["smooth", "rough"])
def test_fast_gradient_matches_central_differences(objective, rough_fast, smooth_fast):
    obj = rough_fast if objective == "rough" else smooth_fast
    space, x = SuspensionDesign(), X_INNER
    f, g = value_and_grad_design(obj, space, jnp.asarray(x))  # auto: reverse mode on the fast engine
    f, g = float(f), np.asarray(g)
    assert f == pytest.approx(value(obj, x), rel=1e-14)
    fd = np.zeros(4)
    for i in range(4):
        e = np.zeros(4)
        e[i] = 1e-4 * x[i]
        fd[i] = (value(obj, x + e) - value(obj, x - e)) / (2 * e[i])
    # elasticities (x/f) df/dx to 1e-6 absolute: fixed steps make the objective a
    # smooth function of x (central differences: truncation O(1e-8), rounding O(1e-11))
    np.testing.assert_allclose(g * x / f, fd * x / f, rtol=0, atol=1e-6)
    assert np.max(np.abs(g * x / f)) > 0.05
    if objective == "smooth":  # forward mode (one tangent per variable) gives the same gradient
        f_f, g_f = value_and_grad_design(obj, space, jnp.asarray(x), mode="forward")
        assert float(f_f) == pytest.approx(f, rel=1e-13)
        np.testing.assert_allclose(np.asarray(g_f) * x, g * x, rtol=1e-9, atol=1e-12 * f)


def test_fast_and_adaptive_objectives_agree_at_the_initial_design(rough_fast, smooth_fast):
    """Smooth: the fast objective (its default step) and the adaptive one over the
    same window (the fast plan's tail, a whole number of steps); rough: on the same
    periodic profiles (the adaptive solver runs any profile, the fast engine samples
    periodic ones by FFT; the adaptive engine's own rough objective draws the
    generator's profiles instead)."""
    space = SuspensionDesign()
    cfg = small_config()
    tail = smooth_fast.engine_info()["tail_s"]
    slow = objective_from_config(cfg.with_overrides(simulation__tail_s=tail), engine="diffrax")
    x0 = jnp.asarray(space.vector(smooth_fast.car.suspension))
    a, b = design_terms(smooth_fast, space, x0), design_terms(slow, space, x0)
    # measured 1.4e-4, 3.0e-5, 2.4e-7 (the ride index's error is the fast engine's O(dx^2) at
    # its default step of 0.52 m here: 2.1e-5 at 0.2 m, 5e-6 at 0.1 m)
    for k, tol in zip(TERMS, (2e-4, 1e-4, 1e-6)):
        assert float(a[k]) == pytest.approx(float(b[k]), rel=tol), k
    rc = small_config(rough=True)
    g, car = rc.build()
    info = rough_fast.engine_info()
    slow = ride_objective(g, car, rc.speed, profiles=rough_fast.profiles, tail_s=info["tail_s"], solver=rc.solver(),
                          engine="diffrax")
    a, b = design_terms(rough_fast, space, x0), design_terms(slow, space, x0)
    for k, tol in zip(TERMS, (5e-5, 5e-5, 1e-6)):  # measured 1.3e-5, 6e-6, 1e-7 (dx = 0.2 m)
        assert float(a[k]) == pytest.approx(float(b[k]), rel=tol), k


def test_pattern_search_on_the_fast_engine(smooth_fast):
    cfg = small_config()
    r = optimize_suspension(cfg, method="pattern", max_iterations=4)
    v = optimize_suspension(cfg, method="pattern-vmap", max_iterations=4)
    assert r.engine == v.engine == "fast" and r.n_iterations == v.n_iterations == 4
    assert r.objective_final < r.objective_initial and v.objective_final < v.objective_initial
    assert r.objective_final == pytest.approx(value(smooth_fast, SuspensionDesign().vector(r.suspension_final())),
                                              rel=1e-13)
    # the batch of a complete poll (one design after the other, 2N = 8) gives each design's own value
    space = SuspensionDesign()
    xs = space.vector(smooth_fast.car.suspension) * np.linspace(0.8, 1.2, 8)[:, None]
    batch = np.asarray(evaluate_designs(smooth_fast, space, jnp.asarray(xs)))
    np.testing.assert_allclose(batch, [value(smooth_fast, x) for x in xs], rtol=1e-13)


def test_window_of_a_fast_objective(rough_fast):
    obj = rough_fast
    short = obj.with_tail(0.0)
    assert short.engine_info()["tail_s"] == 0.0 and short.engine_info()["n_steps"] < obj.engine_info()["n_steps"]
    assert short.profiles is obj.profiles
    x0 = SuspensionDesign().vector(obj.car.suspension)
    assert value(short, x0) != pytest.approx(value(obj, x0), rel=1e-3)
    with pytest.raises(ValueError, match="tail_s"):
        obj.with_tail(0.2)  # the profiles cover the objective's own window only
    # the plan fixes the window (the same dtype as the field's: the compiled program runs and refuses)
    moved = eqx.tree_at(lambda o: o.tail_s, obj, jnp.asarray(0.0, obj.tail_s.dtype))
    with pytest.raises(Exception, match="with_tail"):
        value(moved, x0)


def test_cli_optimize_records_the_engine(tmp_path, capsys):
    path = tmp_path / "rough.toml"
    path.write_text('[guideway]\nn_modes = 4\n[simulation]\ntail_s = 0.1\nn_save = 2001\n'
                    '[roughness]\nmodel = "power-law"\nwavelength_min = 2.0\nwavelength_max = 50.0\n')
    assert cli.main(["optimize", "--params", str(path), "--objective", "rough", "--realizations", "2",
                     "--max-iterations", "1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["engine"] == "fast" and d["engine_info"]["n_steps"] > 0 and d["realizations"] == 2
    assert d["objective_final"] <= d["objective_initial"]
