"""Closed-form moving-force cases (MODEL.md section 2, reference facts)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from paperdata import EI, E, I, L, M

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("validation_test_moving_force")

P = 1.0e5
SOLVER = mj.SolverConfig(method="dopri8", rtol=1e-10, atol=1e-15, n_save=4001)


def speed_for_alpha(beam, alpha):
    f1 = float(beam.frequencies()[0]) / (2 * np.pi)
    return alpha * 2 * f1 * L


@pytest.fixture(scope="module")
def single_run():
    beam = mj.single_span(L, E, I, M, 0.0, 12)
    force = mj.MovingForces([P])
    run = jax.jit(lambda V: mj.simulate(beam, force, V, tail_s=0.0, solver=SOLVER))
    return beam, run


@pytest.mark.parametrize("alpha, daf", [(0.1, 1.0965), (0.3, 1.4105), (0.617, 1.7317), (1.0, 1.5481)])
def test_fryba_single_span_daf(single_run, alpha, daf):
    beam, run = single_run
    r = run(speed_for_alpha(beam, alpha))
    static = P * L**3 / (48 * EI)
    np.testing.assert_allclose(r.static_deflection[0], static, rtol=1e-9)
    assert float(r.max_deflection()[0] / static) == pytest.approx(daf, rel=2e-3)
    assert float(r.daf()[0]) == pytest.approx(daf, rel=2e-3)


def test_fryba_time_history(single_run):
    """The modal solution with n modes is Frýba's series truncated at n: the whole
    midspan history agrees to solver accuracy."""
    beam, run = single_run
    V = speed_for_alpha(beam, 0.5)
    r = run(V)
    t = np.asarray(r.t)
    Om = np.pi * V / L
    alpha = V / (2 * float(beam.frequencies()[0]) / (2 * np.pi) * L)
    y = np.zeros_like(t)
    for n in range(1, 13):
        wn = float(beam.frequencies()[n - 1])
        y += (np.sin(n * Om * t) - alpha / n * np.sin(wn * t)) / (n**2 * (n**2 - alpha**2)) * np.sin(n * np.pi / 2)
    y *= 2 * P * L**3 / (np.pi**4 * EI)
    np.testing.assert_allclose(np.asarray(r.deflection[:, 0]), y, atol=1e-8 * np.max(np.abs(y)))


@pytest.mark.parametrize("alpha, daf", [(0.1, 1.033), (0.3, 1.238), (0.6, 1.526), (1.0, 1.431)])
def test_two_span_moving_force_daf(alpha, daf):
    beam = mj.two_span(L, E, I, M, 0.0, 20)  # 12 modes: 1.0322 at α = 0.1, 20 modes: 1.0328
    force = mj.MovingForces([P])
    run = _two_span_run(beam, force)
    r = run(speed_for_alpha(beam, alpha))
    static = 23 * P * L**3 / (1536 * EI)  # MODEL.md normalises these DAFs by the central-load value
    # the deflection at L/2 is largest for a load slightly off midspan (Maxwell: the
    # deflected shape under a central load peaks towards the end support), so the
    # envelope of eq. (31) lies a little above 23PL³/1536EI
    assert 1.0 < float(r.static_deflection[0]) / static < 1.005
    assert float(r.max_deflection()[0] / static) == pytest.approx(daf, rel=5e-4)


_cache = {}


def _two_span_run(beam, force):
    if "run" not in _cache:
        _cache["run"] = jax.jit(lambda V: mj.simulate(beam, force, V, tail_s=0.0, solver=SOLVER))
    return _cache["run"]


def test_daf_tends_to_one_at_low_speed(single_run):
    beam, run = single_run
    r = run(speed_for_alpha(beam, 0.01))
    assert float(r.daf()[0]) == pytest.approx(1.0, abs=0.012)


def test_static_envelope_of_a_group_of_loads():
    """Four equal loads a quarter car apart: the static maximum at midspan of a simple
    beam is reached with the two middle loads straddling the midspan."""
    beam = mj.single_span(L, E, I, M, 0.0, 4)
    d = jnp.array([0.0, L / 4, L / 2, 3 * L / 4])
    sys = mj.MovingForces(jnp.full(4, P), d).assemble()
    env = float(mj.static_envelope(beam, sys, jnp.array([L / 2]))[0])
    X = np.linspace(0, 2 * L, 20001)
    brute = max(float(beam.static_deflection(L / 2, x - d, jnp.full(4, P))) for x in X[::20])
    assert env >= brute * (1 - 1e-9)
    assert env == pytest.approx(brute, rel=1e-4)
