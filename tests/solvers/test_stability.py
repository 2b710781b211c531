"""Stability of the vehicle–guideway loop (MODEL.md section 8): the published reference
case, the time-domain check, symmetry, the linear limit and the gradient."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.model.presets import LI2015_CASE, li2015_case
from maglev_jax.solvers.stability import equilibrium

# the compiled programs below are shared by the module's tests: the whole module runs on
# one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("solvers_test_stability")

# The analyses as compiled programs of the guideway, the vehicle and the position (all
# traced): one program per model structure serves every gain, position and speed of the
# module, where each call in eager mode dispatched (and compiled) every operation of the
# Newton iteration, the Jacobian and the eigenvalues one by one. The input checks of the
# eager path are tested in test_position_off_the_guideway_is_refused.
_analysis = jax.jit(lambda g, car, position, speed, rigid: mj.stability(g, car, position, speed=speed, rigid=rigid),
                    static_argnums=4)
_stability_along = jax.jit(mj.stability_along, static_argnames=("rigid",))
_standing = jax.jit(mj.simulate_standing, static_argnames=("n_save",))
_equilibrium = jax.jit(equilibrium)


def _stability(g, car, position=None, *, speed=0.0, rigid=False):
    """:func:`maglev_jax.stability` by the compiled :data:`_analysis` (the speed always
    traced: standing and moving share the program)."""
    return _analysis(g, car, position, speed, rigid)


def _with_gains(car, kP, kD, kI):
    return eqx.tree_at(lambda c: (c.levitation.gap_gain, c.levitation.velocity_gain, c.levitation.current_gain),
                       car, (kP, kD, kI))


def _growth(g, car, X, kI):
    """The growth rate with ``k_I`` replaced (float64, as the preset's gains: the program of
    :data:`_analysis` is reused)."""
    lev = car.levitation
    return _stability(g, _with_gains(car, lev.gap_gain, lev.velocity_gain, jnp.asarray(kI, jnp.float64)),
                      X).growth_rate


@pytest.mark.parametrize("kI", [65.0, 80.0])
def test_reference_case_matches_the_published_eigenvalues(kI):
    """Li et al. 2015 (MODEL.md §8): rigid and elastic growth rates within 1e-3 1/s,
    frequencies within 0.2 %; k_I = 65 V/A unstable on the beam, 80 V/A stable."""
    pub = LI2015_CASE["published"][kI]
    g, car, X = li2015_case(kI)
    s = _stability(g, car, X)
    r = _stability(g, car, X, rigid=True)
    assert abs(float(s.growth_rate) - pub["beam"]) < 1e-3
    assert abs(float(s.frequency_hz) / pub["beam_hz"] - 1.0) < 2e-3
    assert abs(float(r.growth_rate) - pub["rigid"]) < 1e-3
    assert bool(r.stable)
    assert bool(s.stable) == (kI == 80.0)
    # eigenvalues come in conjugate pairs, largest real part first
    lam = np.asarray(s.eigenvalues)
    assert np.all(np.diff(lam.real) <= 1e-12)
    np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(lam.conj()), atol=1e-8)


def test_stability_boundary_in_the_current_loop_gain():
    """The boundary k_I* between the unstable 65 and the stable 80 V/A, by bisection:
    66.649 V/A for the reference case (the growth rate there is zero to 1e-6 1/s)."""
    g, car, X = li2015_case(65.0)
    kb, (lo, hi) = mj.stability_boundary(lambda k: _growth(g, car, X, k), 65.0, 80.0, tol=1e-5)
    assert 65.0 < kb < 80.0
    assert abs(kb - 66.649) < 2e-3
    assert float(_growth(g, car, X, lo)) > 0 > float(_growth(g, car, X, hi))
    assert abs(float(_growth(g, car, X, kb))) < 1e-4


@pytest.mark.parametrize("kI, duration, skip", [(65.0, 16.0, 2.0), (80.0, 4.0, 1.0)])
def test_eigenvalues_agree_with_the_nonlinear_time_domain(kI, duration, skip):
    """A small perturbation of the standing vehicle, integrated with the nonlinear
    model: fitted growth rate within 5 %, frequency within 1 % of the eigenvalue."""
    g, car, X = li2015_case(kI)
    s = _stability(g, car, X)
    t, S = _standing(g, car, X, duration, n_save=8001)
    rate, f = mj.fit_growth(t, S[:, 0], skip=skip)
    assert abs(rate / float(s.growth_rate) - 1.0) < 0.05
    assert abs(f / float(s.frequency_hz) - 1.0) < 0.01


def test_growth_rate_gradient_matches_finite_differences():
    g, car, X = li2015_case(65.0)

    def gr(p):
        return mj.stability(g, _with_gains(car, *p), X).growth_rate

    p0 = jnp.array([5500.0, 50.0, 65.0])
    grad = np.asarray(jax.jit(jax.grad(gr))(p0))

    def f(p):  # the growth rate by the module's compiled analysis
        return _stability(g, _with_gains(car, *p), X).growth_rate

    for i in range(3):
        h = 1e-4 * float(p0[i])
        e = jnp.zeros(3).at[i].set(h)
        fd = (float(f(p0 + e)) - float(f(p0 - e))) / (2 * h)
        np.testing.assert_allclose(grad[i], fd, rtol=1e-5)
    assert grad[2] < 0  # a stiffer current loop stabilises


def test_mirrored_positions_have_equal_eigenvalues():
    """The unit is symmetric and so is the simply supported beam: the vehicle at X and
    at its mirror image (front and rear swapped) has the same spectrum."""
    g, car, _ = li2015_case(65.0)
    X = np.array([8.0, 24.0 - 8.0 + 4.8])
    s = _stability_along(g, car, X)
    np.testing.assert_allclose(s.growth_rate[0], s.growth_rate[1], rtol=1e-9)
    np.testing.assert_allclose(s.frequency_hz[0], s.frequency_hz[1], rtol=1e-9)


def test_equilibrium_off_centre_solves_the_static_equations():
    g, car, _ = li2015_case(65.0)
    s, res = _equilibrium(g, car, 10.0)
    assert float(res) < 1e-9 * 16517.0
    assert float(jnp.max(jnp.abs(s[:2]))) > 1e-4  # the beam is deflected


def test_linear_vehicle_on_rigid_track_is_the_state_space():
    """For the paper's linear car the rigid-track eigenvalues are those of eqs. (22)–(27)."""
    g = mj.paper_guideway(n_modes=4)
    car = mj.paper_car()
    s = _stability(g, car, rigid=True)
    A = np.asarray(mj.state_space(car)[0])
    np.testing.assert_allclose(np.sort_complex(np.asarray(s.eigenvalues)), np.sort_complex(np.linalg.eigvals(A)),
                               rtol=1e-9)
    assert bool(_stability(g, car).stable)


def test_speed_adds_the_convective_terms():
    g, car, X = li2015_case(80.0)
    s0 = _stability(g, car, X)
    s1 = _stability(g, car, X, speed=50.0)
    assert abs(float(s1.growth_rate) - float(s0.growth_rate)) > 1e-6


@pytest.mark.parametrize("position", [-1.0, 24.5])
def test_position_off_the_guideway_is_refused(position):
    g, car, _ = li2015_case(65.0)
    with pytest.raises(ValueError, match=r"stability.position must lie on the guideway, in \[0, 24\] m"):
        mj.stability(g, car, position)
