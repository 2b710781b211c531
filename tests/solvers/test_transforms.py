"""jit / vmap behaviour of simulate."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj

SOLVER = mj.SolverConfig(rtol=1e-9, atol=1e-14, n_save=501)


def test_vmap_over_speeds_equals_individual_runs():
    g, car = mj.paper_guideway(2, 6), mj.paper_car()
    run = jax.jit(lambda V: mj.simulate(g, car, V, solver=SOLVER).max_deflection())
    speeds = jnp.array([50.0, 100.0, 150.0])
    batched = jax.jit(jax.vmap(lambda V: mj.simulate(g, car, V, solver=SOLVER).max_deflection()))(speeds)
    single = np.stack([np.asarray(run(V)) for V in speeds])
    np.testing.assert_allclose(batched, single, rtol=1e-9)


def test_vmap_over_suspension_parameters():
    g = mj.paper_guideway(2, 4)

    def ride(ks):
        return mj.ride_index(mj.simulate(g, mj.paper_car(suspension=mj.paper_suspension(ks=ks)), 150.0,
                                         solver=SOLVER))

    ks = jnp.array([1.3e5, 1.7e5, 2.5e5])
    batched = jax.jit(jax.vmap(ride))(ks)
    single = np.array([float(jax.jit(ride)(k)) for k in ks])
    np.testing.assert_allclose(batched, single, rtol=1e-9)


def test_no_recompilation_across_parameter_values():
    """Physical parameters and the speed are traced: new values reuse one compilation."""
    car = mj.paper_car()

    @jax.jit
    def run(g, V):
        return mj.simulate(g, car, V, solver=SOLVER).max_deflection()

    for E, V in [(3.5e10, 150.0), (3.0e10, 120.0), (4.0e10, 80.0)]:
        run(mj.paper_guideway(2, 4, elastic_modulus=E), V)
    assert run._cache_size() == 1


def test_solver_failure_is_reported_not_silent():
    g, car = mj.paper_guideway(2, 4), mj.paper_car()
    tiny = mj.SolverConfig(max_steps=10)
    with pytest.raises(mj.SolverError, match="max_steps"):
        mj.simulate(g, car, 150.0, solver=tiny)
    r = jax.jit(lambda: mj.simulate(g, car, 150.0, solver=tiny))()
    assert not bool(r.success)
    with pytest.raises(mj.SolverError):
        mj.ensure_success(r)
    ok = jax.jit(lambda: mj.simulate(g, car, 150.0, solver=SOLVER))()
    assert bool(ok.success) and mj.ensure_success(ok) is ok


def test_cli_solver_failure_exit_code(tmp_path, capsys):
    from maglev_jax.cli import main

    p = tmp_path / "p.toml"
    p.write_text("[guideway]\nn_modes = 2\n[simulation]\nmax_steps = 5\nn_save = 101\n")
    assert main(["simulate", "--params", str(p), "--json"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("maglev-jax: solver failure:") and "max_steps" in err[0]
