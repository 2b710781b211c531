"""The electromagnet, its coil and gap controller (MODEL.md section 8), and cars with
any frame layout."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.model.ems import MU0, EMSLevitation, equivalent_gains, force_sensitivities
from maglev_jax.model.presets import LI2015_CASE, li2015_case
from maglev_jax.model.vehicle import G


def _bound(law, W=16517.5875):
    return law.bind(jnp.full(2, W))


def test_reference_case_equilibrium():
    """MODEL.md §8: F* = 16 517.59 N and i0 = 25.043 A per magnet."""
    _, car, _ = li2015_case(65.0)
    veh = car.assemble()
    np.testing.assert_allclose(veh.weights, LI2015_CASE["static_force"], rtol=0, atol=0.005)
    np.testing.assert_allclose(veh.levitation.equilibrium_current(), LI2015_CASE["equilibrium_current"], atol=5e-4)
    law = veh.levitation
    np.testing.assert_allclose(law.coefficient, MU0 * 270**2 * 0.115 / 4, rtol=1e-15)
    # at equilibrium (e = 0, i = i0) the force balances the static load exactly
    np.testing.assert_allclose(law.force(jnp.zeros(2), jnp.zeros(2), jnp.zeros(2), jnp.zeros(2)), 0.0, atol=1e-9)


@pytest.mark.parametrize("derivative", ["gap", "absolute"])
def test_small_signal_law_is_the_equivalent_linear_primary(derivative):
    """Linearised at equilibrium, F ≈ (F_i k_P − F_δ) e + F_i k_D σ (MODEL.md §8); with the
    gains of ``equivalent_gains`` it is the paper's (k_p, c_p)."""
    W = 150093.0
    kp, cp = 2.95e7, 537500.0
    kP, kD = equivalent_gains(kp, cp, W)
    law = EMSLevitation(gap_gain=kP, velocity_gain=kD, derivative=derivative, ideal=True).bind(jnp.full(4, W))
    k, c, c_abs = law.small_signal(4)
    np.testing.assert_allclose(k, kp, rtol=1e-12)
    if derivative == "gap":
        np.testing.assert_allclose(c, cp, rtol=1e-12)
        np.testing.assert_allclose(c_abs, 0.0, atol=1e-6)
    else:
        np.testing.assert_allclose(c_abs, cp, rtol=1e-12)
        np.testing.assert_allclose(c, 0.0, atol=1e-6)
    lin = law.linearized(4)
    np.testing.assert_allclose(lin.stiffness, kp, rtol=1e-12)
    np.testing.assert_allclose(lin.damping, cp, rtol=1e-12)
    Fi, Fd = force_sensitivities(W, 270.0, 0.115, 0.010)
    np.testing.assert_allclose(Fd, 2 * W / 0.010, rtol=1e-15)
    np.testing.assert_allclose(Fi * kP - Fd, kp, rtol=1e-12)


def test_force_is_the_magnet_law_away_from_equilibrium():
    law = _bound(EMSLevitation(ideal=True, derivative="gap"))
    e = jnp.array([2e-3, -3e-3])
    ed = jnp.array([0.1, -0.2])
    i = law.reference_current(e, ed, jnp.zeros(2))
    np.testing.assert_allclose(i, law.equilibrium_current() + 5500.0 * e + 50.0 * ed, rtol=1e-14)
    F = law.force(e, ed, jnp.zeros(2))
    np.testing.assert_allclose(F, law.coefficient * i**2 / (0.010 + e) ** 2 - 16517.5875, rtol=1e-13)


def test_coil_equation_is_the_voltage_balance():
    """Eq. (8.1) is u = R i + d(L_e i)/dt with u = R i + k_I (i_ref − i): L_e di/dt + i dL_e/dt
    = k_I (i_ref − i), dL_e/dt = (dL_e/dδ) δ̇ (by automatic differentiation of L_e)."""
    law = _bound(EMSLevitation(current_gain=65.0))
    rng = np.random.default_rng(3)
    e, ed, v = (jnp.asarray(rng.normal(size=2) * s) for s in (2e-3, 0.05, 0.05))
    w = jnp.asarray(rng.normal(size=2) * 2.0)
    di = law.state_rate(w, e, ed, v)
    delta = law.gap(e)
    i = law.equilibrium_current() + w
    dL = jax.vmap(jax.grad(lambda d: law.inductance(d)))(delta) * ed
    lhs = law.inductance(delta) * di + i * dL
    np.testing.assert_allclose(lhs, 65.0 * (law.reference_current(e, ed, v) - i), rtol=1e-12)
    # an ideal loop has no coil state
    assert EMSLevitation(ideal=True).state_size(4) == 0 and EMSLevitation().state_size(4) == 4


def test_current_limit_clips_the_reference():
    law = _bound(EMSLevitation(ideal=True, current_max=30.0, derivative="gap"))
    i = law.reference_current(jnp.array([0.005, -0.01]), jnp.zeros(2), jnp.zeros(2))
    np.testing.assert_allclose(i, [30.0, 0.0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(turns=0.0), "levitation.turns"),
    (dict(nominal_gap=-0.01), "levitation.nominal_gap"),
    (dict(gap_min=0.01), "levitation.gap_min"),
    (dict(derivative="relative"), "levitation.derivative"),
    (dict(current_gain=0.0), "levitation.current_gain"),
    (dict(current_max=-1.0), "levitation.current_max"),
])
def test_bad_magnet_input_names_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EMSLevitation(**kwargs)


def test_unbound_law_says_how_to_bind():
    with pytest.raises(ValueError, match="bind"):
        EMSLevitation().equilibrium_current()


# ---------------------------------------------------------------------------
# cars with any frame layout
# ---------------------------------------------------------------------------
def test_explicit_paper_layout_gives_the_paper_matrices_and_loads():
    car = mj.paper_car()
    L = 24.768
    gen = mj.MaglevCar(length=L, car_mass=29200.0, pitch_inertia=1.75e6, suspension=mj.paper_suspension(),
                       frame_masses=[8000.0] * 4, frame_offsets=[0.0, L / 4, L / 2, 3 * L / 4])
    for a, b in zip(car.matrices(), gen.matrices()):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(gen.static_loads(), car.static_loads(), rtol=1e-12)
    np.testing.assert_allclose(car.static_loads(), (29200.0 + 32000.0) * G / 4, rtol=1e-15)
    np.testing.assert_allclose(gen.assemble().offsets, car.assemble().offsets, rtol=1e-15)


@pytest.mark.parametrize("pitch", [True, False])
def test_static_loads_balance_the_weight_and_the_moment(pitch):
    """Three unequal frames, unequal springs, the centre of gravity off the centroid:
    Σ W_i = total weight; with pitch also Σ (W_i − m_f,i g) l_i = 0 (moment about the cg)."""
    sus = mj.Suspension(kp=2.95e7, cp=5e5, ks=jnp.array([1.5e5, 2.0e5, 1.0e5]), cs=2e4)
    car = mj.MaglevCar(length=20.0, car_mass=25000.0, pitch_inertia=1.2e6, suspension=sus,
                       frame_masses=[6000.0, 7000.0, 8000.0], frame_offsets=[0.0, 7.0, 15.0], cg_offset=6.0,
                       pitch=pitch)
    W = np.asarray(car.static_loads())
    mf = np.array([6000.0, 7000.0, 8000.0])
    np.testing.assert_allclose(W.sum(), (25000.0 + mf.sum()) * G, rtol=1e-13)
    share = W - mf * G
    if pitch:
        np.testing.assert_allclose(np.sum(share * np.asarray(car.lever_arms())), 0.0, atol=1e-7 * W.sum())
    else:
        np.testing.assert_allclose(share, 25000.0 * G * np.array([1.5, 2.0, 1.0]) / 4.5, rtol=1e-13)
    veh = car.assemble()
    assert veh.n_dof == 3 + (2 if pitch else 1)
    np.testing.assert_allclose(veh.weights, W, rtol=0)


def test_heave_only_unit_is_the_reference_unit():
    _, car, X = li2015_case(65.0)
    veh = car.assemble()
    assert veh.n_dof == 3 and veh.contact_dof == (0, 1) and veh.body_dof == (2,) and veh.pitch_dof == (-1,)
    np.testing.assert_allclose(veh.offsets, [0.0, 4.8])
    np.testing.assert_allclose(np.diag(veh.M), [300.0, 300.0, 2767.5])
    np.testing.assert_allclose(veh.K, 2e7 * np.array([[1, 0, -1], [0, 1, -1], [-1, -1, 2]]))
    assert X == 14.4


@pytest.mark.parametrize("kwargs, match", [
    (dict(frame_masses=[1.0, 2.0], frame_offsets=[0.0, 1.0, 2.0]), "one entry per frame"),
    (dict(frame_offsets=[1.0, 2.0]), "start at 0"),
    (dict(frame_offsets=[0.0, 3.0, 2.0]), "increase"),
    (dict(frame_offsets=[0.0, 4.0], cg_offset=5.0), "cg_offset"),
    (dict(frame_offsets=[0.0]), "2 to 64 levitation frames"),
])
def test_bad_frame_layout_names_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        mj.MaglevCar(length=10.0, car_mass=1e4, pitch_inertia=1e5, frame_mass_total=4000.0,
                     suspension=mj.paper_suspension(), **kwargs)


def test_gradient_reaches_the_magnet_through_a_crossing():
    """jax.grad of a crossing's body acceleration w.r.t. the controller gains equals
    central finite differences (the law is differentiable end to end)."""
    g = mj.single_span(24.0, 1.68e9, 1.0, 400.0, 0.02, 2)
    _, car, _ = li2015_case(80.0)
    solver = mj.SolverConfig(rtol=1e-10, atol=1e-12, n_save=401)

    def peak(kP):
        c = eqx.tree_at(lambda c: c.levitation.gap_gain, car, kP)
        r = mj.simulate(g, c, 40.0, tail_s=0.0, solver=solver)
        return jnp.sum(r.car_body_accel**2)

    f = jax.jit(peak)
    gval = float(jax.jit(jax.grad(peak))(5500.0))
    h = 0.5
    fd = (float(f(5500.0 + h)) - float(f(5500.0 - h))) / (2 * h)
    np.testing.assert_allclose(gval, fd, rtol=1e-5)
