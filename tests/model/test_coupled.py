"""The coupled JAX solution against the independent numpy/scipy implementation
(``maglev_jax.validation.reference``, solve_ivp DOP853) of the same equations."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.validation import reference as ref

TIGHT = mj.SolverConfig(method="dopri8", rtol=1e-10, atol=1e-15, n_save=2001)


def rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def run_both(cfg, irregularity=None, ref_irregularity=None, solver=TIGHT):
    g, v = cfg.build()
    r = jax.jit(lambda g, v: mj.simulate(g, v, cfg.speed, tail_s=cfg.tail_s, solver=solver,
                                         irregularity=irregularity))(g, v)
    out = ref.simulate_reference(cfg.data, t_eval=np.asarray(r.t), irregularity=ref_irregularity,
                                 rtol=1e-10, atol=1e-14)
    return r, out


@pytest.mark.parametrize("speed", [50.0, 150.0])
def test_paper_case_against_reference(speed):
    cfg = mj.Config.from_dict({"simulation": {"speed": speed}})
    r, o = run_both(cfg)
    # peak deflection per midspan: the same estimator on both histories
    peak_ref = np.asarray(mj.grid_max(jnp.asarray(o["deflection"])))
    np.testing.assert_allclose(r.max_deflection(), peak_ref, rtol=1e-6)
    assert rel(r.deflection, o["deflection"]) < 1e-6
    assert rel(r.car_body_accel, o["car_body_accel"]) < 1e-5
    assert rel(r.pitch_accel, o["pitch_accel"]) < 1e-5
    assert rel(r.Y, o["Y"]) < 1e-6
    assert rel(r.air_gap, o["air_gap"]) < 1e-6
    assert rel(r.contact_force, o["contact_force"]) < 1e-6
    # frame accelerations step where a contact enters/leaves; compare away from those instants
    far = np.min(np.abs(np.asarray(r.t)[:, None] - o["jump_times"][None, :]), 1) > 2e-3
    assert rel(np.asarray(r.frame_accel)[far], o["frame_accel"][far]) < 1e-5


def test_sprung_mass_yang_yau_against_reference():
    g, v, V = mj.yang_yau_case(n_modes=10)
    cfg = mj.Config.from_dict({
        "guideway": {"n_spans": 1, "span_length": 25.0, "elastic_modulus": 2.87e9, "second_moment": 2.9,
                     "mass_per_length": 2303.0, "damping_ratio": 0.0, "n_modes": 10},
        "vehicle": {"type": "sprung-mass", "mass": 5750.0, "stiffness": 1595e3, "damping": 0.0},
        "simulation": {"speed": V, "tail_s": 0.2},
    })
    r, o = run_both(cfg)
    assert rel(r.deflection, o["deflection"]) < 1e-6
    assert rel(r.car_body_accel, o["car_body_accel"]) < 1e-5
    # Yang & Yau (1997): the sprung mass barely changes the midspan deflection from the
    # moving-force value at this speed; the mass is excited at its own frequency
    f = jax.jit(lambda: mj.simulate(g, mj.MovingForces([5750.0 * 9.81]), V, tail_s=0.2, solver=TIGHT))()
    assert float(r.max_deflection()[0]) == pytest.approx(float(f.max_deflection()[0]), rel=0.03)


def test_moving_forces_two_span_against_reference():
    cfg = mj.Config.from_dict({"vehicle": {"type": "moving-force", "loads": [1e5, 2e5, 1.5e5],
                                           "offsets": [0.0, 7.0, 11.0]},
                               "simulation": {"speed": 120.0, "tail_s": 0.3}})
    r, o = run_both(cfg)
    peak_ref = np.asarray(mj.grid_max(jnp.asarray(o["deflection"])))
    np.testing.assert_allclose(r.max_deflection(), peak_ref, rtol=1e-6)


def test_irregular_rigid_track_against_reference():
    """Irregularity input h(x), h'(x): a two-car train on rigid track over a sum of cosines."""
    amp = jnp.array([2e-3, 1e-3, 5e-4])
    k = jnp.array([2 * np.pi / 40.0, 2 * np.pi / 11.0, 2 * np.pi / 3.3])
    ph = jnp.array([0.3, 1.1, 2.0])
    prof = mj.CosineSum(amp, k, ph)
    a, kk, p = (np.asarray(v) for v in (amp, k, ph))

    def np_prof(x):
        arg = np.asarray(x)[..., None] * kk + p
        return np.sum(a * np.cos(arg), -1), -np.sum(a * kk * np.sin(arg), -1)

    cfg = mj.Config.from_dict({"guideway": {"rigid": True}, "vehicle": {"n_cars": 2},
                               "simulation": {"speed": 100.0, "tail_s": 0.2}})
    r, o = run_both(cfg, irregularity=prof, ref_irregularity=np_prof)
    assert rel(r.car_body_accel, o["car_body_accel"]) < 1e-6
    assert rel(r.frame_accel, o["frame_accel"]) < 1e-6
    assert rel(r.air_gap, o["air_gap"]) < 1e-6
    assert np.all(np.asarray(r.deflection) == 0)


def test_parameter_file_with_other_values(tmp_path):
    """Other span, EI, mass, damping, modes, speed and stiffness; three unequal spans
    (the reference builds those modes by finite elements): peak deflection within 0.5 %."""
    p = tmp_path / "other.toml"
    p.write_text("""
[guideway]
n_spans = 3
span_length = [30.0, 36.0, 30.0]
elastic_modulus = 3.1e10
second_moment = 0.8
mass_per_length = 4200.0
damping_ratio = 0.02
n_modes = 8
[vehicle]
car_mass = 25000.0
length = 26.0
n_cars = 2
[suspension]
kp = 2.5e7
ks = 2.0e5
cs = 30000.0
[simulation]
speed = 110.0
tail_s = 0.3
""")
    cfg = mj.load_config(p)
    r, o = run_both(cfg)
    peak_ref = np.asarray(mj.grid_max(jnp.asarray(o["deflection"])))
    np.testing.assert_allclose(r.max_deflection(), peak_ref, rtol=5e-3)
    assert rel(r.car_body_accel, o["car_body_accel"]) < 5e-3


@pytest.mark.parametrize("vehicle", ["car", "train", "sprung", "forces", "car-partial", "sprung-partial"])
def test_linear_rows_equal_the_direct_accelerations(vehicle):
    """coupling.accel_rows (the linear form the fast engine steps) and
    CoupledSystem.accelerations give the same q̈, Ÿ for a random state, profile and
    contact positions (some contacts off the beam), to round-off."""
    from maglev_jax.model.coupling import CoupledSystem, accel_rows
    from maglev_jax.model.irregularity import CosineSum

    g = mj.paper_guideway(n_spans=2, n_modes=6)
    sprung = mj.yang_yau_case(n_modes=6)[1]
    veh = {"car": mj.paper_car(), "train": mj.paper_car(n_cars=2), "sprung": sprung,
           "forces": mj.MovingForces([1e5, 2e5], [0.0, 5.0]), "car-partial": mj.paper_car(gap_rate="partial"),
           "sprung-partial": mj.SprungMass(sprung.mass, sprung.stiffness, sprung.damping + 1e4,
                                           gap_rate="partial")}[vehicle]
    prof = CosineSum(jnp.array([1e-3, 3e-4]), jnp.array([0.4, 2.1]), jnp.array([0.3, 1.2]))
    V, t = 123.0, 0.21
    sys_ = CoupledSystem(g, veh, V, prof)
    rng = np.random.default_rng(1)
    n, nv = g.n_modes, sys_.vehicle.n_dof
    z = rng.normal(size=2 * n + 2 * nv) * 1e-3
    state = (jnp.asarray(z[:n]), jnp.asarray(z[n:2 * n]), jnp.asarray(z[2 * n:2 * n + nv]),
             jnp.asarray(z[2 * n + nv:]), jnp.zeros(0))
    on = sys_.on_guideway(t)
    qdd, Ydd, _ = sys_.accelerations(t, state, on)
    x = sys_.contact_positions(t)
    phi, dphi = g.mode_shapes(x, on)
    h, dh = prof(x)
    A, b, G = accel_rows(g, sys_.vehicle, V, phi, dphi)
    acc = A @ jnp.asarray(z) + b + G @ jnp.concatenate([h, dh])
    direct = jnp.concatenate([qdd, Ydd])
    assert np.allclose(np.asarray(acc), np.asarray(direct), rtol=1e-10, atol=1e-10 * float(jnp.max(jnp.abs(direct))))


# ---------------------------------------------------------------------------
# the primary damper's gap rate: total derivative (default) or the paper's partial one
# ---------------------------------------------------------------------------


def test_partial_gap_rate_against_reference_and_its_numbers():
    """``simulation.gap_rate = "partial"`` (the paper's literal ∂y/∂t, no convective
    term V φ' q) in JAX and in the independent reference agree, and pin the paper
    case's numbers at 150 m/s (two spans, 10 modes, smooth): all frames 0.638 g, the
    front frame 0.595 g (the one Fig. 13 shows), car body 0.027 g, ride index 16 %
    below the total-derivative default."""
    cfg = mj.Config.from_dict({"simulation": {"speed": 150.0, "gap_rate": "partial"}})
    r, o = run_both(cfg)
    assert rel(r.deflection, o["deflection"]) < 1e-6
    assert rel(r.car_body_accel, o["car_body_accel"]) < 1e-5
    assert rel(r.pitch_accel, o["pitch_accel"]) < 1e-5
    # no force step at entry/exit with the partial derivative: frames agree everywhere
    assert rel(r.frame_accel, o["frame_accel"]) < 1e-5
    frames_ref = np.max(np.abs(o["frame_accel"]), 0) / mj.G
    frames = np.max(np.abs(np.asarray(r.frame_accel)), 0) / mj.G
    np.testing.assert_allclose(frames, frames_ref, rtol=1e-4)
    assert abs(frames.max() - 0.638) < 0.0015 and abs(frames[0] - 0.595) < 0.0015
    assert abs(np.max(np.abs(o["car_body_accel"])) / mj.G - 0.02695) < 2e-4
    total = jax.jit(lambda g, v: mj.simulate(g, v, 150.0, solver=TIGHT))(*mj.Config.from_dict({}).build())
    ratio = float(mj.ride_index(r)) / float(mj.ride_index(total))
    assert 0.83 < ratio < 0.845, ratio
    # the JAX default against the reference's default is test_paper_case_against_reference


def test_frame_peak_is_set_by_the_convective_term_not_by_sampling():
    """The frame peak of the default model (≈1.045 g at 150 m/s against the paper's
    0.7 g) is the force step ``c_p V y'`` of the primary damper when a frame leaves the
    beam. Varying the saved instants 100-fold moves it by < 1.5 %; dropping the
    convective term (gap_rate "partial") lowers it by > 35 %."""
    g = mj.paper_guideway(n_spans=2, n_modes=10)
    peaks = {}
    for gap in ("total", "partial"):
        car = mj.paper_car(gap_rate=gap)
        for n_save in (201, 20001):
            r = jax.jit(lambda g, v, n=n_save: mj.simulate(g, v, 150.0, solver=mj.SolverConfig(n_save=n)))(g, car)
            peaks[gap, n_save] = float(jnp.max(jnp.abs(r.frame_accel))) / mj.G
    assert abs(peaks["total", 201] / peaks["total", 20001] - 1) < 0.015
    assert abs(peaks["partial", 201] / peaks["partial", 20001] - 1) < 0.015
    assert 1.03 < peaks["total", 20001] < 1.06
    assert peaks["partial", 20001] / peaks["total", 20001] < 0.65


def test_gap_rate_bad_value_names_the_key():
    with pytest.raises(ValueError, match="simulation.gap_rate"):
        mj.Config.from_dict({"simulation": {"gap_rate": "convective"}})
    with pytest.raises(ValueError, match="gap_rate"):
        mj.paper_car(gap_rate="half")
    with pytest.raises(ValueError, match="gap_rate must be 'total' or 'partial'"):
        ref.simulate_reference({**mj.Config.from_dict({}).data, "simulation": {"speed": 150.0, "gap_rate": "x"}})
