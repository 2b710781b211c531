"""Speed sweeps on the fast engine: one step plan in position shared by every speed
(:func:`maglev_jax.studies.sweep.fast_plan`), against closed forms and the adaptive
solver, the default-engine rule, chunks and resume."""

import json

import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.cli import main
from maglev_jax.model.levitation import NonlinearVehicleError
from maglev_jax.studies.sweep import fast_plan, speed_sweep, speed_sweeps

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("studies_test_sweep_fast")

SPEEDS = [30.0, 90.0, 150.0]
TIGHT = mj.SolverConfig(rtol=1e-10, atol=1e-14, n_save=20001)


@pytest.fixture(scope="module")
def paper_pair():
    """The paper's car on two spans (6 modes): the fast sweep and a tight adaptive one."""
    g, car = mj.paper_guideway(2, 6), mj.paper_car()
    fast = speed_sweep(g, car, SPEEDS, tail_s=0.5)
    tight = speed_sweep(g, car, SPEEDS, tail_s=0.5, solver=TIGHT)
    return fast, tight


def test_fast_sweep_matches_the_adaptive_solver(paper_pair):
    """The paper's car, 30–150 m/s: DAF within 1e-5 (the issue's criterion) of a tight
    adaptive solution with 20 001 saved instants; the peak car-body acceleration (read
    at step ends and at saved instants) within 1 %."""
    fast, tight = paper_pair
    assert fast["engine"] == "fast" and tight["engine"] == "diffrax"
    assert np.all(fast["success"]) and np.all(tight["success"])
    np.testing.assert_allclose(fast["daf"], tight["daf"], rtol=0, atol=1e-5)
    np.testing.assert_allclose(fast["max_deflection_m"], tight["max_deflection_m"], rtol=1e-5)
    # the same static envelope (grid, probes, weights) in both engines: equal to the last bits. Their
    # programs are compiled with different XLA options in the test session (the fast engine's own,
    # LLVM level 1; the session's level 0), which round differently (3e-15 relative measured); another
    # grid of the envelope (2003 positions instead of 2001) changes it by 1.5e-9
    np.testing.assert_allclose(fast["static_deflection_m"], tight["static_deflection_m"], rtol=1e-13, atol=0)
    np.testing.assert_allclose(fast["car_body_accel_peak_g"], tight["car_body_accel_peak_g"], rtol=1e-2)


def test_fast_plan_is_shared_and_the_tail_lasts_tail_s():
    """One plan for every speed: crossing steps ≤ default_dx/2, the tail's n_tail steps
    set at the fastest speed; more speeds do not change the plan."""
    g, car = mj.paper_guideway(2, 6), mj.paper_car()
    p = fast_plan(g, car, SPEEDS, 0.5)
    q = fast_plan(g, car, SPEEDS + [60.0, 120.0], 0.5)
    np.testing.assert_array_equal(p.x, q.x)
    assert p.n_tail == q.n_tail
    d0 = mj.solvers.fast.default_dx(g, 30.0)
    assert np.max(np.diff(p.x)) <= d0 / 2 * (1 + 1e-12)
    assert p.n_tail == int(np.ceil(150.0 * 0.5 / d0 - 1e-9))


def test_equal_plans_share_one_compiled_program(paper_pair):
    """A sweep run again (a new plan with the same numbers) reuses the compiled
    program: plans compare by value, and the repeat equals the first run bit for bit."""
    from maglev_jax.studies.sweep import _fast_batch
    g, car = mj.paper_guideway(2, 6), mj.paper_car()
    assert fast_plan(g, car, SPEEDS, 0.5) == fast_plan(g, car, SPEEDS, 0.5)
    assert fast_plan(g, car, SPEEDS, 0.5) != fast_plan(g, car, SPEEDS, 1.0)
    n = _fast_batch._cache_size()
    again = speed_sweep(g, car, SPEEDS, tail_s=0.5)
    assert _fast_batch._cache_size() == n
    np.testing.assert_array_equal(again["daf"], paper_pair[0]["daf"])


def test_sweeps_compiled_together_equal_single_sweeps(paper_pair):
    """Several systems swept by :func:`speed_sweeps` (their programs compiled in
    parallel threads, run one after the other) give each system's
    :func:`speed_sweep` bit for bit, a case's own arguments over the shared ones."""
    car = mj.paper_car()
    g1 = mj.paper_guideway(1, 6)
    both = speed_sweeps({"one": {"guideway": g1, "vehicle": car, "tail_s": 0.2},
                         "two": {"guideway": mj.paper_guideway(2, 6), "vehicle": car}}, SPEEDS, tail_s=0.5)
    assert list(both) == ["one", "two"]
    single = speed_sweep(g1, car, SPEEDS, tail_s=0.2)
    for k in ("max_deflection_m", "daf", "car_body_accel_peak_g", "static_deflection_m"):
        np.testing.assert_array_equal(both["one"][k], single[k])
        np.testing.assert_array_equal(both["two"][k], paper_pair[0][k])
    assert both["one"]["engine"] == both["two"]["engine"] == "fast"


def test_default_engine_rule():
    """Fast for a linear vehicle, diffrax when a solver is given, diffrax for EMS; the
    fast engine refuses EMS naming the other engine; an unknown engine names the choices."""
    g = mj.paper_guideway(1, 2)
    f = mj.MovingForces([1e5])
    assert speed_sweep(g, f, [50.0], tail_s=0.0)["engine"] == "fast"
    assert speed_sweep(g, f, [50.0], tail_s=0.0, solver=mj.SolverConfig(n_save=201))["engine"] == "diffrax"
    ems = mj.li2015_case(current_gain=80.0, n_modes=2)
    with pytest.raises(NonlinearVehicleError, match="diffrax"):
        speed_sweep(ems[0], ems[1], [20.0], tail_s=0.0, engine="fast")
    with pytest.raises(ValueError, match=r"engine must be one of \['fast', 'diffrax'\]"):
        speed_sweep(g, f, [50.0], engine="euler")


def test_fast_sweep_chunks_and_resume(tmp_path):
    """Each speed is its own sequential run inside the compiled program: the chunk size
    changes nothing beyond rounding (1e-12; programs of other sizes compile apart), and
    an interrupted sweep resumes to the same numbers."""
    g, car = mj.paper_guideway(2, 4), mj.paper_car()
    speeds = [60.0, 100.0, 140.0]
    whole = speed_sweep(g, car, speeds, tail_s=0.2)
    ones = speed_sweep(g, car, speeds, tail_s=0.2, chunk_size=1)
    part = speed_sweep(g, car, speeds, tail_s=0.2, chunk_size=2, out_dir=tmp_path, max_chunks=1)
    assert not part["complete"]
    rest = speed_sweep(g, car, speeds, tail_s=0.2, chunk_size=2, out_dir=tmp_path, resume=True)
    assert rest["complete"] and rest["n_computed_chunks"] == 1
    for k in ("max_deflection_m", "daf", "car_body_accel_peak_g"):
        np.testing.assert_allclose(ones[k], whole[k], rtol=1e-12, atol=0)
        np.testing.assert_allclose(rest[k], whole[k], rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match="differ"):
        speed_sweep(g, car, speeds, tail_s=0.2, chunk_size=2, out_dir=tmp_path, resume=True, engine="diffrax")


def test_cli_sweep_engine(capsys, tmp_path):
    """``sweep --json`` names its engine; the fast default gives the adaptive one's DAF to 1e-5."""
    params = tmp_path / "p.toml"
    params.write_text("[guideway]\nn_modes = 4\n")
    args = ["sweep", "--spans", "1", "--speeds", "60,140", "--json", "--params", str(params)]
    assert main(args) == 0
    fast = json.loads(capsys.readouterr().out)
    assert main(args + ["--engine", "diffrax"]) == 0
    dfx = json.loads(capsys.readouterr().out)
    assert fast["engine"] == "fast" and dfx["engine"] == "diffrax"
    assert fast["chunk_size"] == 2  # all speeds in one chunk
    a = np.array(fast["per_spans"]["1"]["daf"]["span_1"])
    b = np.array(dfx["per_spans"]["1"]["daf"]["span_1"])
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-5)
