"""Building blocks of the levitation co-design: the design vector of controller gains
and secondary suspension, and the smooth constraints (stability growth rate along the
guideway, air gap, coil current) with gradients checked against finite differences,
through the eigenvalues and through the fixed-step nonlinear engine."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.model.profiles import ProfileGenerator
from maglev_jax.model.spectra import make_psd
from maglev_jax.solvers.fast.nonlinear import fixed_step_plan, run_fixed_step
from maglev_jax.studies.optimize.constraints import (current_constraints, gap_constraint, growth_constraint,
                                                      smooth_abs, smooth_max)
from maglev_jax.studies.optimize.ems_design import GAIN_SPAN, EMSDesign


def _central(f, x, rel=1e-5):
    """Central differences of ``f`` (a scalar or a vector of outputs) at ``x`` with steps
    ``rel·|x_k|``: ``(x.size,)`` or ``(n_outputs, x.size)``."""
    x = np.asarray(x, float)
    cols = []
    for k in range(x.size):
        h = rel * abs(x[k])
        e = np.zeros_like(x)
        e[k] = h
        cols.append((np.asarray(f(x + e), float) - np.asarray(f(x - e), float)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_design_vector_round_trip_and_default_box():
    """The reference unit's five parameters: the vector of the vehicle is its values,
    ``vehicle(x)`` puts ``x`` back (per frame too), the gains' box is x₀/4 … 4x₀."""
    g, car, _ = mj.li2015_case(65.0)
    d = EMSDesign.for_vehicle(car)
    assert d.names == ("gap_gain", "velocity_gain", "current_gain", "ks", "cs")
    x0 = d.vector(car)
    np.testing.assert_array_equal(x0, [5500.0, 50.0, 65.0, 2e7, 5000.0])
    np.testing.assert_allclose(d.lower()[:3], x0[:3] / GAIN_SPAN)
    np.testing.assert_allclose(d.upper()[:3], x0[:3] * GAIN_SPAN)
    x = x0 * np.array([1.1, 0.9, 1.3, 0.8, 1.2])
    np.testing.assert_allclose(d.vector(d.vehicle(x, car)), x, rtol=1e-15)
    pf = EMSDesign.for_vehicle(car, ("gap_gain", "ks"), per_frame=True)
    assert pf.labels() == ["gap_gain[1]", "gap_gain[2]", "ks[1]", "ks[2]"]
    y = np.array([5000.0, 6000.0, 1.5e7, 2.5e7])
    np.testing.assert_allclose(pf.vector(pf.vehicle(y, car)), y)
    assert pf.as_dict(y, car)["gap_gain"] == [5000.0, 6000.0]


def test_design_refuses_what_it_cannot_vary():
    """A car without a magnet, ``current_gain`` of an ideal loop and a vehicle value
    outside its box are refused, each naming what is wrong."""
    with pytest.raises(TypeError, match="EMSLevitation"):
        EMSDesign.for_vehicle(mj.paper_car())
    _, ideal, _ = mj.li2015_case(None)
    assert "current_gain" not in EMSDesign.for_vehicle(ideal).names
    with pytest.raises(ValueError, match="ideal current loop"):
        EMSDesign.for_vehicle(ideal, ("gap_gain", "current_gain"))
    _, car, _ = mj.li2015_case(65.0)
    with pytest.raises(ValueError, match="gap_gain = 5500 lies outside"):
        EMSDesign.for_vehicle(car, ("gap_gain",), bounds={"gap_gain": (6000.0, 9000.0)})


def test_smooth_max_bounds_the_maximum():
    """``max ≤ smax ≤ max + s log n`` and ``|e| ≤ sabs ≤ |e| + ε``, on random values."""
    v = np.random.default_rng(3).normal(size=200)
    for s in (1e-3, 0.1, 1.0):
        m = float(smooth_max(v, s))
        assert v.max() <= m <= v.max() + s * np.log(v.size) + 1e-12
    e = np.linspace(-1e-3, 1e-3, 11)
    a = np.asarray(smooth_abs(e, 1e-5))
    assert np.all(a >= np.abs(e)) and np.all(a <= np.abs(e) + 1e-5)


def test_growth_constraint_and_its_gradient_through_the_eigenvalues():
    """At k_I = 65 V/A the unit is unstable on the beam (σ = +0.2258 1/s published at
    the reference position, MODEL.md section 8): g_σ > 0; at k_I = 80 it is stable. The
    gradient of g_σ w.r.t. all five parameters (through the Newton equilibrium and
    ``eigvals``) equals central differences to 1e-5 relative."""
    g, car, X = mj.li2015_case(65.0)
    positions = jnp.array([9.6, X, 16.0])
    d = EMSDesign.for_vehicle(car)
    x0 = d.vector(car)
    # one compiled program for g_σ, the rates and the gradient, called at the unit's design
    # (vehicle(x₀) is the unit: test_design_vector_round_trip_and_default_box), at k_I = 80
    # and at the perturbed designs of the central differences (the values are the forward
    # computation alone, the gradient does not enter them); each eager call dispatched the
    # Newton iteration and the eigenvalues operation by operation
    vg = jax.jit(jax.value_and_grad(lambda x: growth_constraint(g, d.vehicle(x, car), positions, sigma_min=0.5),
                                    has_aux=True))
    (val, rates), grad = vg(x0)
    np.testing.assert_allclose(rates[1], 0.2258, atol=5e-4)
    assert float(val) >= float(jnp.max(rates)) + 0.5 > 0
    x80 = x0.copy()
    x80[2] = 80.0
    assert float(jnp.max(vg(x80)[0][1])) < 0
    grad = np.asarray(grad)
    fd = _central(lambda x: vg(x)[0][0], x0)
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-9 * np.max(np.abs(fd)))
    assert grad[2] < 0  # a stiffer current loop stabilises (the published trend 65 -> 80 V/A)


def test_gap_and_current_constraints_and_their_gradients_through_the_fixed_step_engine():
    """A rough crossing of the reference unit (k_I = 80, stable) by the fixed-step
    engine: the gap and current constraints bound the true extremes of the histories,
    and their gradients w.r.t. the gains equal central differences to 1e-4 relative."""
    g, car, _ = mj.li2015_case(80.0)
    V, tail = 40.0, 0.1
    gen = ProfileGenerator.covering(make_psd("german-low"), g, car, V, tail)
    prof = gen(jax.random.PRNGKey(7))
    plan = fixed_step_plan(g, car, V, tail_s=tail)
    d = EMSDesign.for_vehicle(car, ("gap_gain", "velocity_gain", "current_gain"))
    lev = car.levitation
    i_max = 2.0 * 25.043

    def terms(x):
        r = run_fixed_step(g, d.vehicle(x, car), V, prof, plan=plan, tail_s=tail)
        gap, cur = r.levitation["gap"], r.levitation["current"]
        hi, lo = current_constraints(cur, i_max, 25.043)
        return jnp.stack([gap_constraint(gap, lev.nominal_gap, 0.5), hi, lo]), gap, cur

    x0 = d.vector(car)
    f = jax.jit(terms)  # also the central differences' program: the three constraints of each perturbed run at once
    vals, gap, cur = f(x0)
    true_gap = float(jnp.max(jnp.abs(gap - lev.nominal_gap)) / (0.5 * lev.nominal_gap) - 1.0)
    assert true_gap <= float(vals[0]) <= true_gap + 0.01 * np.log(gap.size) + 1e-6 / (0.5 * 0.010)
    assert float(jnp.max(cur) / i_max - 1.0) <= float(vals[1])
    assert np.all(np.isfinite(np.asarray(vals)))
    jac = np.asarray(jax.jit(jax.jacrev(lambda x: terms(x)[0]))(x0))
    fd_all = _central(lambda x: f(x)[0], x0, rel=1e-4)
    for k in range(3):
        fd = fd_all[k]
        np.testing.assert_allclose(jac[k], fd, rtol=1e-4, atol=1e-7 * np.max(np.abs(fd)) + 1e-12)


def test_codesign_problem_terms_and_gradient():
    """The co-design problem on the reference unit (k_I = 80, two profiles at 40 m/s):
    its objective is the mean ride index of the same fixed-step runs made directly, its
    constraints those of the constraint functions, and the gradient of the objective
    w.r.t. gains and suspension equals central differences to 1e-4 relative."""
    from maglev_jax.outputs.metrics import ride_index
    from maglev_jax.studies.optimize.codesign import CoDesignProblem

    g, car, _ = mj.li2015_case(80.0)
    psd = make_psd("german-low")
    d = EMSDesign.for_vehicle(car)
    P = CoDesignProblem(g, car, d, psd, speeds=(40.0,), n_profiles=2, seed=3, tail_s=0.1, positions=[9.6, 14.4])
    x0 = d.vector(car)
    out = jax.device_get(P.terms(x0))
    assert out["success"] and P.constraint_names == ("growth", "gap", "current_min")
    V, plan, profiles = P.runs[0]

    @jax.jit
    def direct(profiles):
        """The same runs made directly, the gap constraint of their histories and the
        growth constraint at the problem's positions (one compiled program)."""
        def run(p):
            r = run_fixed_step(g, car, V, p, plan=plan, tail_s=0.1)
            return ride_index(r), r.levitation["gap"]

        ride, gap = jax.vmap(run)(profiles)
        return (ride, gap_constraint(jnp.ravel(gap), car.levitation.nominal_gap, 0.5),
                growth_constraint(g, car, jnp.array([9.6, 14.4]))[0])

    ride, g_gap, g_sigma = direct(profiles)
    np.testing.assert_allclose(out["objective"], np.mean(np.asarray(ride)), rtol=1e-12)
    np.testing.assert_allclose(out["constraints"][1], g_gap, rtol=1e-12)
    np.testing.assert_allclose(out["constraints"][0], g_sigma, rtol=1e-12)
    grad = np.asarray(jax.jit(jax.grad(lambda x: P._terms(x)["objective"]))(x0))
    fd = _central(lambda x: P.terms(x)["objective"], x0, rel=1e-4)
    np.testing.assert_allclose(grad, fd, rtol=1e-4, atol=1e-6 * np.max(np.abs(fd)))
