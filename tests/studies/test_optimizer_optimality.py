r"""Optimality of the suspension optimisers' results on a small problem.

The problem: the paper's car and two-span guideway with 1 beam mode, crossing at
20 m/s (the span-passing frequency V/L = 0.8 Hz then lies on the car body's heave
frequency, ~0.77 Hz, so the secondary damping has an interior optimum: too little
lets the body resonate, too much transmits the guideway's motion) with a 0.5 s tail,
the smooth objective (ride index, eq. 30) on the default engine (the fast one for
this linear car), two free parameters, ``ks`` in Table 4's box and ``cs`` in
``[15862, 126900]`` N s/m (Table 4's lower bound to four times its upper one).
Measured: the optimum has ``ks`` on its lower bound (``∂J/∂ks > 0``: a softer
secondary spring is better throughout) and ``cs`` inside, at 51 884 N s/m (u = 0.324
in its box), ``J`` 0.010176 → 0.0069353 m/s². ``kp`` and ``cp`` are left out: they are
almost flat here (``J`` changes by 1.7 % and 0.5 % over a 16-fold range of either,
against 60 % for ``ks`` and ``cs``) and would only make the pattern search longer.
One mode (not two) keeps the file inside a minute on a loaded 2-core machine: there
one fast-engine evaluation with 2 modes was measured at 10 ms to 1.5 s depending on
the concurrent load (1 mode: 3–4 ms), and the pattern search makes about 210.

Normalised units: ``u = (x − lower)/(upper − lower)`` and the gradient
``∂(J/J₀)/∂u`` of the optimisers themselves (:func:`minimize_box`), so one threshold
serves both parameters.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.studies.optimize import (
    SuspensionDesign,
    evaluate_design,
    objective_from_config,
    optimize_suspension,
    value_and_grad_design,
)

pytestmark = pytest.mark.xdist_group("studies_test_optimizer_optimality")

CONFIG = {"guideway": {"n_modes": 1}, "simulation": {"tail_s": 0.5, "speed": 20.0}}
NAMES = ("ks", "cs")
BOUNDS = {"cs": (15862.0, 126900.0)}


@pytest.fixture(scope="module")
def problem():
    cfg = mj.Config.from_dict(CONFIG)
    space = SuspensionDesign(NAMES, bounds=BOUNDS)
    obj = objective_from_config(cfg)
    assert obj.engine == "fast"
    return cfg, obj, space


@pytest.fixture(scope="module")
def gradient_result(problem):
    cfg, _, _ = problem
    return optimize_suspension(cfg, method="gradient", names=NAMES, bounds=BOUNDS, measure_cost=False)


@pytest.fixture(scope="module")
def pattern_result(problem):
    cfg, _, _ = problem
    return optimize_suspension(cfg, method="pattern", names=NAMES, bounds=BOUNDS)


def _x(result, space):
    return space.vector(result.suspension_final())


def _value(obj, space, x):
    return float(evaluate_design(obj, space, jnp.asarray(x, float)))


def _normalised_gradient(obj, space, x, j0):
    """``(J, ∂(J/J₀)/∂u)`` at ``x`` by the library's value and gradient."""
    f, g = value_and_grad_design(obj, space, jnp.asarray(x, float))
    return float(f), np.asarray(g) * (space.upper() - space.lower()) / j0


def _central_differences(obj, space, x, j0, rel=1e-4):
    width = space.upper() - space.lower()
    out = np.zeros(x.size)
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = rel * x[i]
        out[i] = (_value(obj, space, x + e) - _value(obj, space, x - e)) / (2 * e[i]) * width[i] / j0
    return out


def _projected(u, g):
    """The projected gradient on the unit box: components pushing outward at an active
    bound are zeroed (``u − P(u − g)`` for ``u`` on the bound)."""
    active = ((u <= 0.0) & (g > 0.0)) | ((u >= 1.0) & (g < 0.0))
    return np.where(active, 0.0, g)


def test_gradient_optimum_satisfies_the_box_kkt_conditions(problem, gradient_result):
    """At the gradient method's result: (1) the library's gradient equals central
    differences (step 1e-4 of each value; the objective on the fast engine's fixed
    steps is smooth) to 1e-6 in normalised units at the optimum and to 1e-5 relative
    at the start (measured 3e-9 and 7e-9), against an initial projected gradient of
    2.54 (``∂(J/J₀)/∂u`` = (0.562, −2.537) for (ks, cs)); (2) the projected gradient is
    at most 1e-4 of the initial one: the optimiser stops on gtol = 1e-6 or on a
    relative change of J below ftol = 1e-10, which with the measured curvature
    ``∂²(J/J₀)/∂u_cs² ≈ 1.0`` leaves at most ``√(2 · 1.0 · 1e-10) ≈ 1.4e-5``, 6e-6 of
    the initial one (measured 1.1e-9 of it); (3) every parameter on a bound has its
    gradient pointing out of the box and clearly non-zero (at least 1e-2 of the
    initial projected gradient, 100 times the stationarity threshold: measured
    ``∂(J/J₀)/∂u_ks`` = 0.187, 0.074 of it), so the bound really is active; (4) the
    result and every iterate lie in the box.
    Catches a gradient with a wrong sign or scale in one coordinate (the check against
    central differences, and the optimiser would stop elsewhere), an optimiser that
    stops early (a large projected gradient) and a projection leaving the box."""
    _, obj, space = problem
    r = gradient_result
    lo, hi = space.lower(), space.upper()
    x0, x = space.vector(r.suspension_initial()), _x(r, space)
    assert r.message.startswith(("projected gradient norm", "relative change in f")), r.message
    assert np.all(x >= lo) and np.all(x <= hi)
    for entry in r.history:  # every iterate, not only the last
        xi = np.array([entry["params"][n][0] for n in NAMES])
        assert np.all(xi >= lo) and np.all(xi <= hi), entry

    j0, g0 = _normalised_gradient(obj, space, x0, 1.0)
    g0 = g0 / j0
    pg0 = np.max(np.abs(_projected((x0 - lo) / (hi - lo), g0)))
    assert j0 == pytest.approx(r.objective_initial, rel=1e-12)
    assert pg0 > 1.0

    f, g = _normalised_gradient(obj, space, x, j0)
    assert f == pytest.approx(r.objective_final, rel=1e-12)
    fd = _central_differences(obj, space, x, j0)
    np.testing.assert_allclose(g, fd, rtol=0, atol=1e-6)
    fd0 = _central_differences(obj, space, x0, j0)  # and at the start, where no component vanishes
    np.testing.assert_allclose(g0, fd0, rtol=1e-5, atol=1e-7)

    u = (x - lo) / (hi - lo)
    assert np.max(np.abs(_projected(u, g))) <= 1e-4 * pg0
    on_lower, on_upper = u <= 0.0, u >= 1.0
    assert np.any(on_lower | on_upper)  # this problem has an active bound (ks)
    assert np.all(g[on_lower] >= 1e-2 * pg0) and np.all(g[on_upper] <= -1e-2 * pg0)
    interior = ~(on_lower | on_upper)
    assert np.any(interior) and np.all((u[interior] > 0.05) & (u[interior] < 0.95))


def test_gradient_optimum_is_a_minimum_along_each_coordinate(problem, gradient_result):
    """Derivative-free: moving any parameter by 1e-3 of its box width into the box
    raises ``J`` (for the interior ``cs`` both ways: second-order growth, measured
    relative rise 7.4e-7 both ways; for ``ks`` on its bound, first-order growth
    2.7e-4).
    Catches an optimum found with a wrong-sign gradient (a maximum or a point on the
    wrong bound) that a gradient check at the wrong point alone could miss."""
    _, obj, space = problem
    x = _x(gradient_result, space)
    lo, hi = space.lower(), space.upper()
    f = _value(obj, space, x)
    for i in range(x.size):
        for sign in (1.0, -1.0):
            y = x.copy()
            y[i] += sign * 1e-3 * (hi[i] - lo[i])
            if lo[i] <= y[i] <= hi[i]:
                assert _value(obj, space, y) > f * (1 + 1e-9), (NAMES[i], sign)


def test_gradient_and_pattern_optima_agree_parameter_by_parameter(problem, gradient_result, pattern_result):
    """Both optimisers run to convergence (gradient: gtol/ftol; pattern search: mesh
    below 1e-6 in normalised units, not an iteration budget) on the same problem reach
    the same optimum, parameter by parameter: ``ks`` (on its lower bound) to 1e-5
    relative (the pattern search approaches a bound in mesh steps from a start at
    u = 1/3 and never lands on it: measured 1.3e-6), ``cs`` (interior) to 1e-5
    relative (a few final mesh sizes of 1e-6 times width/value = 2.1; measured
    4.8e-7), and the objectives to 1e-5 relative, the gradient method's never worse
    (it sits exactly on the bound; measured 3.5e-7). Catches an optimiser that stops
    early, a wrong gradient in one coordinate (the gradient method then converges
    elsewhere while the derivative-free search does not), and a pattern search that
    mis-scales a coordinate."""
    _, obj, space = problem
    g, p = gradient_result, pattern_result
    assert p.message.startswith("mesh size") or p.message.startswith("step below"), p.message
    assert "maximum" not in g.message and "maximum" not in p.message
    assert g.objective_initial == pytest.approx(p.objective_initial, rel=1e-12)
    xg, xp = _x(g, space), _x(p, space)
    lo, hi = space.lower(), space.upper()
    assert np.all(xp >= lo) and np.all(xp <= hi)
    np.testing.assert_allclose(xp, xg, rtol=1e-5, atol=0)
    assert p.objective_final == pytest.approx(g.objective_final, rel=1e-5)
    assert g.objective_final <= p.objective_final * (1 + 1e-10)
    assert g.objective_final < 0.8 * g.objective_initial  # a real improvement, not the start point
    # the reported values are the objective at the reported designs
    assert _value(obj, space, xg) == pytest.approx(g.objective_final, rel=1e-12)
    assert _value(obj, space, xp) == pytest.approx(p.objective_final, rel=1e-12)
