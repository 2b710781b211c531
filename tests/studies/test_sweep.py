"""Speed sweeps, DAF and the differentiable ride metrics."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.cli import main
from maglev_jax.studies.sweep import parse_speeds, speed_sweep, sweep_table
from paperdata import EI, E, I, L, M

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("studies_test_sweep")

P = 1.0e5
SOLVER = mj.SolverConfig(method="dopri8", rtol=1e-10, atol=1e-15, n_save=2001)


def fryba_midspan(t, V, beam, n_terms):
    """Frýba's series for the midspan of a simply supported undamped beam."""
    Om = np.pi * V / L
    w1 = float(beam.frequencies()[0])
    alpha = V / (2 * (w1 / (2 * np.pi)) * L)
    y = np.zeros_like(t)
    for n in range(1, n_terms + 1):
        wn = n**2 * w1
        if abs(n - alpha) < 1e-9:  # resonance, α = n: the limit of the term (l'Hôpital in α)
            term = (np.sin(wn * t) - wn * t * np.cos(wn * t)) / (2 * n**4)
        else:
            term = (np.sin(n * Om * t) - alpha / n * np.sin(wn * t)) / (n**2 * (n**2 - alpha**2))
        y += term * np.sin(n * np.pi / 2)
    return 2 * P * L**3 / (np.pi**4 * EI) * y


@pytest.fixture(scope="module")
def fryba_sweep():
    beam = mj.single_span(L, E, I, M, 0.0, 12)
    f1 = float(beam.frequencies()[0]) / (2 * np.pi)
    alphas = np.array([0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.617, 0.7, 0.8, 0.9, 1.0])
    r = speed_sweep(beam, mj.MovingForces([P]), alphas * 2 * f1 * L, tail_s=0.0, solver=SOLVER)
    return beam, alphas, r


def test_daf_curve_against_fryba(fryba_sweep):
    """The sweep's midspan DAF over α ∈ [0.05, 1] against Frýba's closed form (60 terms,
    fine time grid), within 0.2 %."""
    beam, alphas, r = fryba_sweep
    for a, V, daf in zip(alphas, r["speeds"], r["daf"][:, 0]):
        t = np.linspace(0, L / V, 40001)
        exact = np.max(fryba_midspan(t, V, beam, 60)) / (P * L**3 / (48 * EI))
        assert daf == pytest.approx(exact, rel=2e-3), a
    assert np.argmax(r["daf"][:, 0]) == list(alphas).index(0.617)  # the maximum of the curve


def test_fast_daf_curve_against_fryba_and_adaptive(fryba_sweep):
    """Moving force over a simply supported beam: the fast sweep's DAF within 0.2 % of
    Frýba's series and within 1e-5 of the adaptive sweep (dopri8, rtol 1e-10)."""
    beam, alphas, r = fryba_sweep
    f = speed_sweep(beam, mj.MovingForces([P]), r["speeds"], tail_s=0.0, engine="fast")
    assert f["engine"] == "fast" and r["engine"] == "diffrax"
    for V, daf in zip(f["speeds"], f["daf"][:, 0]):
        t = np.linspace(0, L / V, 40001)
        exact = np.max(fryba_midspan(t, V, beam, 60)) / (P * L**3 / (48 * EI))
        assert daf == pytest.approx(exact, rel=2e-3)
    np.testing.assert_allclose(f["daf"], r["daf"], rtol=0, atol=1e-5)


def test_daf_tends_to_one_as_speed_vanishes():
    beam = mj.single_span(L, E, I, M, 0.0, 8)
    f1 = float(beam.frequencies()[0]) / (2 * np.pi)
    alphas = np.array([0.08, 0.04, 0.02, 0.01])
    r = speed_sweep(beam, mj.MovingForces([P]), alphas * 2 * f1 * L, tail_s=0.0,
                    solver=mj.SolverConfig(rtol=1e-9, atol=1e-14, n_save=4001))
    assert np.all(r["success"])
    excess = np.abs(r["daf"][:, 0] - 1.0)
    assert np.all(np.diff(excess) < 0), excess
    assert excess[-1] < 0.01
    # and the paper's car on two spans
    g2 = mj.paper_guideway(2, 6)
    rc = speed_sweep(g2, mj.paper_car(), [2.0, 5.0], tail_s=0.0, solver=mj.SolverConfig(n_save=4001))
    assert np.all(np.abs(rc["daf"] - 1.0) < 0.02)


@pytest.fixture(scope="module")
def paper_single_run():
    """The paper's car on two spans (4 modes): one compiled single run for every speed."""
    g, car = mj.paper_guideway(2, 4), mj.paper_car()
    solver = mj.SolverConfig(rtol=1e-9, atol=1e-14, n_save=1001)
    return g, car, solver, jax.jit(lambda V: mj.simulate(g, car, V, solver=solver))


def test_sweep_equals_single_runs(paper_single_run):
    g, car, solver, single = paper_single_run
    r = speed_sweep(g, car, [60.0, 140.0], solver=solver)
    for i, V in enumerate([60.0, 140.0]):
        one = single(V)
        np.testing.assert_allclose(r["max_deflection_m"][i], one.max_deflection(), rtol=1e-9)
        np.testing.assert_allclose(r["daf"][i], one.daf(), rtol=1e-9)


SMOOTH_PS = (None, 8.0)


@pytest.fixture(scope="module")
def ride_metric_derivatives():
    """``jax.jacrev`` of the ride metrics of both peak kinds (exact, smooth with p = 8)
    from one run at ``p0 = (k_s, V)``, and the metrics at the central-difference points
    ``p0 ± h e_i`` (``h = 1e-5 p0_i``), both kinds from each run. The four runs one
    after the other, not as a vmapped batch: batched, the adaptive steps differ in the
    last bits (943 and 944 accepted steps swap between the two k_s points), which moves
    the frame metrics by 5e-12 relative and their central differences by 4e-4 relative,
    beyond the 1e-4 compared; unbatched, each run is bitwise the one of a program for one
    peak kind alone."""
    g = mj.paper_guideway(2, 6)

    def metrics(p):
        car = mj.paper_car(suspension=mj.paper_suspension(ks=p[0]))
        r = mj.simulate(g, car, p[1], solver=SOLVER)
        return {str(sp): mj.ride_metrics(r, smooth_p=sp) for sp in SMOOTH_PS}

    # 137.3 m/s rather than 140: near 139.999 m/s a saved instant crosses a frame-entry
    # instant, where the car-body jerk steps, so the sampled RMS has a (tiny) kink there
    p0 = jnp.array([170300.0, 137.3])
    jac = jax.jit(jax.jacrev(metrics))(p0)
    hs = [1e-5 * float(p0[i]) for i in range(2)]
    f = jax.jit(metrics)
    at = [f(p0 + jnp.zeros(2).at[i].set(sign * hs[i])) for i in range(2) for sign in (1.0, -1.0)]
    return jac, hs, at  # at: p0 + h0 e0, p0 - h0 e0, p0 + h1 e1, p0 - h1 e1


@pytest.mark.parametrize("smooth_p", SMOOTH_PS)
def test_ride_metric_gradients(smooth_p, ride_metric_derivatives):
    """Every ride metric is differentiable: jax.jacrev against central differences in k_s
    and in the speed."""
    jac_all, hs, at = ride_metric_derivatives
    jac = jac_all[str(smooth_p)]
    for i in range(2):
        h = hs[i]
        up, dn = at[2 * i][str(smooth_p)], at[2 * i + 1][str(smooth_p)]
        for k in jac:
            fd = (float(up[k]) - float(dn[k])) / (2 * h)
            assert float(jac[k][i]) == pytest.approx(fd, rel=1e-4, abs=1e-12 * abs(float(up[k])) / h), (k, i)


def test_smooth_peaks_approach_exact_peaks(paper_single_run):
    # the single-run program of test_sweep_equals_single_runs (rtol 1e-9, 1001 saved instants): the
    # gaps 0.4797, 0.2063, 0.0732 (default solver, 2001 instants: 0.4796, 0.2063, 0.0731)
    r = paper_single_run[3](150.0)
    exact = mj.ride_metrics(r)
    gaps = [abs(1 - float(mj.ride_metrics(r, smooth_p=p)["car_body_accel_peak"]) / float(exact["car_body_accel_peak"]))
            for p in (4.0, 16.0, 64.0)]
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 0.1


def test_parse_speeds():
    assert parse_speeds("25:150:25") == [25.0, 50.0, 75.0, 100.0, 125.0, 150.0]
    assert parse_speeds("25,50,80") == [25.0, 50.0, 80.0]
    for bad in ("a:b:c", "10:5:1", "0,10", "25:150:0", ""):
        with pytest.raises(ValueError, match="--speeds"):
            parse_speeds(bad)


def test_cli_sweep_json_and_files(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text("[guideway]\nn_modes = 3\n[simulation]\ntail_s = 0.1\nn_save = 401\n")
    out = tmp_path / "sw"
    assert main(["sweep", "--params", str(p), "--spans", "1,2", "--speeds", "50,100", "--json", "--out", str(out)]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["speeds_m_s"] == [50.0, 100.0]
    two = js["per_spans"]["2"]
    assert set(two) >= {"max_deflection_m", "static_deflection_m", "daf", "car_body_accel_peak_g"}
    assert set(two["daf"]) == {"span_1", "span_2"} and len(two["daf"]["span_1"]) == 2
    assert set(js["per_spans"]["1"]["daf"]) == {"span_1"}
    for f in ("sweep.md", "sweep.csv", "sweep.json", "max_deflection_vs_speed.png", "daf_vs_speed.png"):
        assert (out / f).stat().st_size > 0
    assert "paper_two_span_daf" in (out / "sweep.csv").read_text().splitlines()[0]


@pytest.mark.parametrize("argv, needle", [(["--speeds", "a:b"], "--speeds"), (["--spans", "x"], "--spans"),
                                          (["--spans", "0"], "guideway.n_spans")])
def test_cli_sweep_bad_input(capsys, argv, needle):
    assert main(["sweep", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_sweep_table_shows_paper_columns():
    r = {"speeds": np.array([25.0]), "max_deflection_m": np.array([[4e-3]]), "daf": np.array([[1.03]]),
         "car_body_accel_peak_g": np.array([0.01])}
    md, csv = sweep_table({2: r}, {2: ["span_1"]}, mj.presets.TABLE3_DAF)
    assert "1.09" in md and csv.splitlines()[1].endswith("1.07,1.09,1.05")
