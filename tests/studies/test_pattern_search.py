"""Tests of the generalized pattern search optimiser."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from maglev_jax.studies.optimize import PatternSearchResult, pattern_search


def sphere(x):
    return float(np.sum((np.asarray(x) - 0.37) ** 2))


def rosenbrock(x):
    return float(100.0 * (x[1] - x[0] ** 2) ** 2 + (1.0 - x[0]) ** 2)


def booth(x):
    return float((x[0] + 2 * x[1] - 7) ** 2 + (2 * x[0] + x[1] - 5) ** 2)


def beale(x):
    a, b = x[0], x[1]
    return float((1.5 - a + a * b) ** 2 + (2.25 - a + a * b**2) ** 2 + (2.625 - a + a * b**3) ** 2)


class Recorder:
    """Wraps an objective and records every point it is called at."""

    def __init__(self, fun):
        self.fun = fun
        self.points = []

    def __call__(self, x):
        self.points.append(np.array(x, copy=True))
        return self.fun(x)


@pytest.mark.parametrize("n", [2, 5])
def test_shifted_sphere(n):
    r = pattern_search(sphere, np.zeros(n), -np.ones(n), 2 * np.ones(n))
    assert isinstance(r, PatternSearchResult)
    np.testing.assert_allclose(r.x, 0.37, atol=1e-4)
    assert r.fun < 1e-8
    assert r.n_evaluations <= 2000 * n
    assert r.message


def test_rosenbrock():
    r = pattern_search(
        rosenbrock, [-1.2, 1.0], [-2.0, -2.0], [2.0, 2.0], max_iterations=20000, max_evaluations=50000
    )
    np.testing.assert_allclose(r.x, [1.0, 1.0], atol=1e-2)
    assert "mesh" in r.message


def test_booth():
    r = pattern_search(booth, [0.0, 0.0], [-10.0, -10.0], [10.0, 10.0])
    np.testing.assert_allclose(r.x, [1.0, 3.0], atol=1e-3)
    assert r.fun < 1e-6


def test_beale():
    r = pattern_search(beale, [1.0, 1.0], [-4.5, -4.5], [4.5, 4.5], max_iterations=2000)
    np.testing.assert_allclose(r.x, [3.0, 0.5], atol=1e-3)
    assert r.fun < 1e-6


def test_minimum_on_bound():
    r = pattern_search(lambda x: float(np.sum((x - 2.0) ** 2)), [0.2, 0.6], [0.0, 0.0], [1.0, 1.0])
    np.testing.assert_allclose(r.x, [1.0, 1.0], atol=2e-6)
    assert np.all(r.x <= 1.0)
    assert r.fun == pytest.approx(2.0, abs=1e-5)


@pytest.mark.parametrize("complete", [False, True])
def test_never_evaluates_outside_box(complete):
    lower, upper = np.array([-1.0, 0.5, 2.0]), np.array([3.0, 0.75, 10.0])
    rec = Recorder(lambda x: float(np.sum((x - np.array([5.0, 0.0, 4.0])) ** 2)))
    r = pattern_search(rec, [0.0, 0.6, 9.0], lower, upper, complete_poll=complete)
    pts = np.array(rec.points)
    assert np.all(pts >= lower) and np.all(pts <= upper)
    assert np.all(r.x >= lower) and np.all(r.x <= upper)
    np.testing.assert_allclose(r.x, [3.0, 0.5, 4.0], atol=1e-4)
    assert r.n_evaluations == len(rec.points)
    assert r.history[-1]["n_evaluations"] == r.n_evaluations


def test_infeasible_points_not_counted():
    # From a corner with mesh 1 only N of the 2N poll points are feasible.
    rec = Recorder(lambda x: float(np.sum(x**2)))
    r = pattern_search(rec, [0.0, 0.0], [0.0, 0.0], [1.0, 1.0], max_iterations=1, complete_poll=True)
    assert r.n_iterations == 1
    assert r.n_evaluations == 1 + 2 == len(rec.points)


def test_opportunistic_vs_complete_poll():
    x0, lo, hi = [0.0, 0.0], [-10.0, -10.0], [10.0, 10.0]
    opp = pattern_search(booth, x0, lo, hi)
    comp = pattern_search(booth, x0, lo, hi, complete_poll=True)
    for r in (opp, comp):
        np.testing.assert_allclose(r.x, [1.0, 3.0], atol=1e-3)
    # Opportunistic polling stops early, so each iteration evaluates no more points.
    assert opp.n_evaluations / opp.n_iterations <= comp.n_evaluations / comp.n_iterations


def test_complete_poll_batch_matches_sequential():
    def jbeale(x):
        a, b = x[0], x[1]
        return (1.5 - a + a * b) ** 2 + (2.25 - a + a * b**2) ** 2 + (2.625 - a + a * b**3) ** 2

    calls = []
    vbeale = jax.jit(jax.vmap(jbeale))

    def batch(xs):
        calls.append(xs.shape)
        return np.asarray(vbeale(jnp.asarray(xs)))

    kw = dict(complete_poll=True, max_iterations=2000)
    seq = pattern_search(beale, [1.0, 1.0], [-4.5, -4.5], [4.5, 4.5], **kw)
    bat = pattern_search(beale, [1.0, 1.0], [-4.5, -4.5], [4.5, 4.5], batch_fun=batch, **kw)
    np.testing.assert_allclose(bat.x, seq.x, rtol=0, atol=1e-12)
    assert bat.fun == pytest.approx(seq.fun, abs=1e-14)
    assert bat.n_iterations == seq.n_iterations
    assert bat.n_evaluations == seq.n_evaluations
    np.testing.assert_allclose(bat.x, [3.0, 0.5], atol=1e-3)
    # Iterations whose whole poll set is infeasible make no call.
    assert 0 < len(calls) <= bat.n_iterations
    assert all(len(s) == 2 and s[1] == 2 and 1 <= s[0] <= 4 for s in calls)
    assert bat.n_evaluations == 1 + sum(s[0] for s in calls)


def test_mesh_expansion_and_contraction():
    r = pattern_search(lambda x: float((x[0] - 0.8) ** 2), [0.0], [-10.0], [10.0], initial_mesh_size=0.01)
    h = r.history
    assert h[0]["iteration"] == 0 and h[0]["mesh_size"] == 0.01
    n_success = n_fail = 0
    for prev, cur in zip(h[:-1], h[1:], strict=True):
        assert cur["iteration"] == prev["iteration"] + 1
        if cur["fun"] < prev["fun"]:
            assert cur["success"]
            assert cur["mesh_size"] == pytest.approx(2.0 * prev["mesh_size"])
            n_success += 1
        else:
            assert not cur["success"] and cur["fun"] == prev["fun"]
            assert cur["mesh_size"] == pytest.approx(0.5 * prev["mesh_size"])
            n_fail += 1
    assert n_success > 0 and n_fail > 0
    assert len(h) == r.n_iterations + 1
    np.testing.assert_allclose(r.x, [0.8], atol=1e-4)


def test_budgets_and_messages():
    r = pattern_search(rosenbrock, [-1.2, 1.0], [-2.0, -2.0], [2.0, 2.0])
    assert r.n_iterations == 200 and "iterations" in r.message
    r = pattern_search(rosenbrock, [-1.2, 1.0], [-2.0, -2.0], [2.0, 2.0], max_evaluations=37)
    assert r.n_evaluations == 37 and "evaluations" in r.message
    r = pattern_search(sphere, [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0])
    assert "mesh_tolerance" in r.message
    r = pattern_search(sphere, [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0], step_tolerance=1.0, function_tolerance=1.0)
    assert "step_tolerance" in r.message and r.history[-1]["success"]


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(x0=[5.0, 0.0]), "x0 must lie inside"),
        (dict(lower=[1.0, -1.0]), "lower"),
        (dict(upper=[1.0, 1.0, 1.0]), "upper"),
        (dict(x0=[0.0]), "x0"),
        (dict(mesh_tolerance=0.0), "mesh_tolerance"),
        (dict(step_tolerance=-1e-6), "step_tolerance"),
        (dict(function_tolerance=float("nan")), "function_tolerance"),
        (dict(initial_mesh_size=0.0), "initial_mesh_size"),
        (dict(expansion=0.5), "expansion"),
        (dict(contraction=1.5), "contraction"),
        (dict(max_iterations=0), "max_iterations"),
        (dict(max_evaluations=2.5), "max_evaluations"),
    ],
)
def test_bad_inputs(kwargs, name):
    args = dict(x0=[0.0, 0.0], lower=[-1.0, -1.0], upper=[1.0, 1.0])
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        pattern_search(sphere, args.pop("x0"), args.pop("lower"), args.pop("upper"), **args)


def test_callback_sees_every_history_entry_as_recorded():
    seen = []
    r = pattern_search(booth, [0.0, 0.0], [-10.0, -10.0], [10.0, 10.0], callback=lambda h: seen.append(dict(h)))
    assert len(seen) == len(r.history) == r.n_iterations + 1
    for a, b in zip(seen, r.history, strict=True):
        assert a["iteration"] == b["iteration"] and a["fun"] == b["fun"] and a["n_evaluations"] == b["n_evaluations"]
