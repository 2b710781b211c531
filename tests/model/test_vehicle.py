"""Vehicle block: the 6-DOF matrices of eqs. 32–34, trains, state space (MODEL.md section 3)."""

import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj

MV, IV, MF_TOTAL, LV = 29200.0, 1.75e6, 32000.0, 24.768
KP, CP, KS, CS = 2.95e7, 537500.0, 170300.0, 21150.0


def paper_matrices(mf, mv, Iv, Lv, kp, cp, ks, cs):
    """Eqs. (32)–(34) typed in as printed in the paper's appendix."""
    Mm = np.diag([mf, mf, mf, mf, mv, Iv])

    def banded(a, b):
        return np.array([
            [a + b, 0, 0, 0, -a, -3 / 8 * Lv * a],
            [0, a + b, 0, 0, -a, -1 / 8 * Lv * a],
            [0, 0, a + b, 0, -a, 1 / 8 * Lv * a],
            [0, 0, 0, a + b, -a, 3 / 8 * Lv * a],
            [-a, -a, -a, -a, 4 * a, 0],
            [-3 / 8 * Lv * a, -1 / 8 * Lv * a, 1 / 8 * Lv * a, 3 / 8 * Lv * a, 0, 5 / 16 * Lv**2 * a],
        ])

    return Mm, banded(cs, cp), banded(ks, kp)


def test_six_dof_matrices_equal_eqs_32_to_34():
    car = mj.paper_car()
    Mm, C, K = (np.asarray(a) for a in car.matrices())
    Mp, Gp, Kp = paper_matrices(MF_TOTAL / 4, MV, IV, LV, KP, CP, KS, CS)
    np.testing.assert_allclose(Mm, Mp, rtol=1e-14)
    np.testing.assert_allclose(C, Gp, rtol=1e-13, atol=1e-9 * CS)
    np.testing.assert_allclose(K, Kp, rtol=1e-13, atol=1e-9 * KS)


def test_force_vector_eq_35_and_contacts():
    """The input u = kp (y + s) + cp (ẏ + ṡ) drives the frame DOFs only; contacts a
    quarter car apart, frame 1 first; static weight (m_v + m_f) g / 4 per frame."""
    sys = mj.paper_car().assemble()
    np.testing.assert_allclose(sys.offsets, [0, LV / 4, LV / 2, 3 * LV / 4], rtol=1e-14)
    np.testing.assert_allclose(sys.weights, (MV + MF_TOTAL) * 9.81 / 4, rtol=1e-14)
    assert sys.contact_dof == (0, 1, 2, 3)
    B = np.asarray(sys.input_matrix())
    np.testing.assert_array_equal(B, np.vstack([np.eye(4), np.zeros((2, 4))]))


def test_per_frame_parameters():
    same = mj.paper_car(suspension=mj.Suspension(*(np.full(4, v) for v in (KP, CP, KS, CS))))
    for a, b in zip(same.matrices(), mj.paper_car().matrices()):
        np.testing.assert_allclose(a, b, rtol=1e-14)
    ks = np.array([KS, 2 * KS, KS, KS])
    car = mj.paper_car(suspension=mj.Suspension(KP, CP, ks, CS))
    K = np.asarray(car.matrices()[2])
    l2 = LV / 8
    assert K[1, 1] == pytest.approx(2 * KS + KP)
    assert K[4, 4] == pytest.approx(5 * KS)
    assert K[4, 5] == pytest.approx(3 / 8 * LV * KS + l2 * 2 * KS - l2 * KS - 3 / 8 * LV * KS)  # Σ k_s,i l_i
    np.testing.assert_allclose(K, K.T)


def test_train_is_block_diagonal_with_spaced_contacts():
    train = mj.paper_car(n_cars=3, car_spacing=26.0)
    single = [np.asarray(a) for a in mj.paper_car().matrices()]
    mats = [np.asarray(a) for a in train.matrices()]
    for big, small in zip(mats, single):
        assert big.shape == (18, 18)
        for j in range(3):
            np.testing.assert_allclose(big[6 * j:6 * j + 6, 6 * j:6 * j + 6], small, rtol=1e-14,
                                       atol=1e-12 * np.abs(small).max())
        mask = np.kron(np.eye(3), np.ones((6, 6))) == 0
        assert np.all(big[mask] == 0)
    sys = train.assemble()
    expected = np.concatenate([26.0 * j + np.arange(4) * LV / 4 for j in range(3)])
    np.testing.assert_allclose(sys.offsets, expected, rtol=1e-14)
    assert sys.body_dof == (4, 10, 16) and sys.pitch_dof == (5, 11, 17)


def test_state_space_eqs_22_to_27():
    car = mj.paper_car()
    A, B, C, D = (np.asarray(a) for a in mj.state_space(car))
    Mm, G, K = (np.asarray(a) for a in car.matrices())
    rng = np.random.default_rng(0)
    Y, Yd, F = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)
    xdot = A @ np.concatenate([Y, Yd]) + B @ F
    np.testing.assert_allclose(xdot[:6], Yd)
    np.testing.assert_allclose(Mm @ xdot[6:] + G @ Yd + K @ Y, F, rtol=1e-7, atol=1e-7 * np.abs(F).max())
    np.testing.assert_array_equal(C, np.eye(12))
    np.testing.assert_array_equal(D, np.zeros((12, 6)))


def test_body_bounce_frequency_on_rigid_ground():
    """With the frames held by kp ≫ ks, body bounce is ≈ √(4 k_s k_p/(k_s+k_p) / m_v)."""
    A, _, _, _ = mj.state_space(mj.paper_car())
    ev = np.linalg.eigvals(np.asarray(A))
    wn = np.sort(np.abs(ev))
    k_series = KS * KP / (KS + KP)
    target = np.sqrt(4 * k_series / MV)
    assert np.min(np.abs(wn - target)) / target < 0.01


def test_sprung_mass_and_moving_forces_assemble():
    s = mj.SprungMass(5750.0, 1595e3, 0.0).assemble()
    assert s.n_dof == 1 and s.contact_dof == (0,)
    np.testing.assert_allclose(s.weights, [5750.0 * 9.81])
    f = mj.MovingForces([1e5, 2e5], [0.0, 5.0]).assemble()
    assert f.n_dof == 0 and f.n_contacts == 2


@pytest.mark.parametrize(
    "build, key",
    [
        (lambda: mj.paper_car(length=-1.0), "vehicle.length"),
        (lambda: mj.paper_car(car_mass=0.0), "vehicle.car_mass"),
        (lambda: mj.paper_car(pitch_inertia=float("nan")), "vehicle.pitch_inertia"),
        (lambda: mj.paper_car(n_cars=0), "vehicle.n_cars"),
        (lambda: mj.Suspension(-1.0, CP, KS, CS), "suspension.kp"),
        (lambda: mj.Suspension(KP, CP, 0.0, CS), "suspension.ks"),
        (lambda: mj.paper_car(suspension=mj.Suspension(KP, CP, np.ones(3) * KS, CS)), "suspension.ks"),
        (lambda: mj.SprungMass(-5.0, 1.0, 0.0), "vehicle.mass"),
        (lambda: mj.MovingForces([1e5, 1e5], [0.0]), "vehicle.offsets"),
        (lambda: mj.MovingForces([1e5], [-1.0]), "vehicle.offsets"),
        (lambda: mj.paper_car(n_cars=2, car_spacing=5.0), "vehicle.car_spacing"),
    ],
)
def test_bad_vehicle_input(build, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        build()


def test_jnp_inputs_are_accepted():
    car = mj.MaglevCar(jnp.asarray(LV), MV, IV, MF_TOTAL, mj.paper_suspension())
    assert car.assemble().n_dof == 6
