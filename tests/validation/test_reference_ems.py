"""The EMS levitation law and the generalised car in the NumPy/SciPy reference
(``maglev_jax.validation.reference``), against the published stability of the
Li et al. (2015) case (MODEL.md section 8) and against the JAX model."""

import math

import jax
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.model.ems import EMSLevitation, equivalent_gains
from maglev_jax.model.presets import li2015_case, paper_car, paper_guideway
from maglev_jax.solvers.stability import stability
from maglev_jax.validation.reference import simulate_reference
from maglev_jax.validation.reference.ems import EMSLaw, stability_reference
from maglev_jax.validation.reference.vehicle import vehicle_model

jax.config.update("jax_enable_x64", True)

MAGNET = dict(turns=270.0, pole_area=0.115, nominal_gap=0.010)
PAPER_GUIDEWAY = dict(span_lengths=[24.768, 24.768], elastic_modulus=35.6841e9, second_moment=0.5432,
                      mass_per_length=3470.9, damping_ratio=0.006)
LI_BEAM = dict(span_lengths=[24.0], elastic_modulus=1.68e9, second_moment=1.0, mass_per_length=400.0,
               damping_ratio=0.02)
TIGHT = mj.SolverConfig(rtol=1e-10, atol=1e-12)


def ems(gap_gain, velocity_gain, current_gain, derivative="absolute", **extra):
    return {"type": "ems", **MAGNET, "gap_gain": gap_gain, "velocity_gain": velocity_gain,
            "derivative": derivative, "current_gain": current_gain, **extra}


def li_config(current_gain, n_modes=2, speed=1.0, tail_s=0.2):
    """MODEL.md section 8's reference case as a reference configuration."""
    return {"guideway": {**LI_BEAM, "n_modes": n_modes},
            "vehicle": {"type": "maglev-car", "length": 4.8, "car_mass": 330.0 + 2437.5,
                        "frame_masses": [300.0, 300.0], "frame_offsets": [0.0, 4.8], "pitch": False},
            "suspension": {"ks": 2e7, "cs": 5000.0},
            "levitation": ems(5500.0, 50.0, current_gain),
            "simulation": {"speed": speed, "tail_s": tail_s}}


def paper_ems_config(gap_gain, velocity_gain, current_gain, derivative="absolute", speed=100.0, tail_s=0.2):
    return {"guideway": {**PAPER_GUIDEWAY, "n_modes": 6},
            "vehicle": {"type": "maglev-car", "length": 24.768, "car_mass": 29200.0, "pitch_inertia": 1.75e6,
                        "frame_mass_total": 32000.0},
            "suspension": {"ks": 170300.0, "cs": 21150.0},
            "levitation": ems(gap_gain, velocity_gain, current_gain, derivative),
            "simulation": {"speed": speed, "tail_s": tail_s}}


def relative_error(jax_value, ref_value):
    """max |JAX - reference| over the reference signal's max |.|."""
    a, b = np.asarray(jax_value), np.asarray(ref_value)
    assert a.shape == b.shape
    return float(np.abs(a - b).max() / np.abs(b).max())


def assert_same_spectrum(a, b, tol):
    """Every eigenvalue of ``a`` within ``tol`` max|b| of one of ``b``, and both the same size."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    scale = np.abs(b).max()
    assert np.abs(a[:, None] - b[None, :]).min(axis=1).max() < tol * scale
    assert np.abs(b[:, None] - a[None, :]).min(axis=1).max() < tol * scale


def compare_histories(r, ref, tol=1e-6, with_state=True):
    """Deflection, gap variation, current, current states, body / pitch / frame accelerations."""
    errors = {
        "deflection": relative_error(r.deflection, ref["deflection"]),
        "gap": relative_error(np.asarray(r.levitation["gap"]) - MAGNET["nominal_gap"],
                              ref["gap"] - MAGNET["nominal_gap"]),
        "current": relative_error(r.levitation["current"], ref["current"]),
        "body_accel": relative_error(r.car_body_accel, ref["car_body_accel"]),
        "frame_accel": relative_error(r.frame_accel, ref["frame_accel"]),
        "Y": relative_error(r.Y, ref["Y"]),
    }
    if np.abs(ref["pitch_accel"]).max() > 0:
        errors["pitch_accel"] = relative_error(r.pitch_accel, ref["pitch_accel"])
    else:
        np.testing.assert_array_equal(np.asarray(r.pitch_accel), 0.0)
    if with_state:
        errors["w"] = relative_error(r.w, ref["w"])
    else:
        assert np.asarray(r.w).shape[1] == 0 and ref["w"].shape[1] == 0
    bad = {k: v for k, v in errors.items() if not v < tol}
    assert not bad, f"JAX vs reference beyond {tol:g} (relative to the signal's max): {bad}; all: {errors}"
    return errors


# ---------------------------------------------------------------------------
# a. stability of the published case
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("current_gain, rigid, growth, freq_hz", [
    (65.0, True, -7.320, None),
    (80.0, True, -9.131, None),
    (65.0, False, 0.2258, 9.98),
    (80.0, False, -1.615, 10.11),
])
def test_reference_stability_of_the_published_case(current_gain, rigid, growth, freq_hz):
    s = stability_reference(li_config(current_gain), 14.4, rigid=rigid)
    assert abs(s["growth_rate"] - growth) < 2e-3
    if freq_hz is not None:
        assert abs(s["frequency_hz"] - freq_hz) < 3e-3 * freq_hz
    assert s["residual"] < 1e-9
    lam = s["eigenvalues"]
    assert np.all(np.diff(lam.real) <= 0.0)
    # states: 2 beam modes x 2 (none on the rigid track), 3 vehicle DOFs x 2, 2 coil currents
    assert lam.shape == ((8,) if rigid else (12,))


def test_reference_equilibrium_of_the_published_case():
    """Equilibrium load and current per magnet (MODEL.md: F* = 16 517.59 N, i0 = 25.043 A)."""
    cfg = li_config(65.0)
    vm = vehicle_model(cfg["vehicle"], cfg["suspension"], primary=False)
    np.testing.assert_allclose(vm["W"], 16517.59, atol=5e-3)
    np.testing.assert_allclose(EMSLaw(cfg["levitation"], vm["W"]).i0, 25.043, atol=5e-4)
    s = stability_reference(cfg, 14.4)
    # on the beam the unit stands in equilibrium: both magnets carry their static load
    z = s["equilibrium"]
    assert np.all(z[2:4] == 0.0) and np.all(z[7:10] == 0.0)  # velocities
    assert 1e-4 < z[0] < 1e-1


def test_reference_stability_matches_jax():
    g, unit, X = li2015_case(65.0)
    ours = stability(g, unit, X)
    ref = stability_reference(li_config(65.0), X)
    assert_same_spectrum(ours.eigenvalues, ref["eigenvalues"], 1e-7)
    assert abs(float(ours.growth_rate) - ref["growth_rate"]) < 1e-6
    assert abs(float(ours.frequency_hz) - ref["frequency_hz"]) < 1e-6


def test_ideal_gap_law_is_the_linear_primary_on_rigid_track():
    """MODEL.md section 8's equivalence: with gap-rate feedback and an ideal loop the
    linearised magnet is the linear primary (k_p = F_i k_P - F_delta, c_p = F_i k_D)."""
    kp, cp = 2.95e7, 537500.0
    W = (29200.0 + 32000.0) * 9.81 / 4.0
    kP, kD = (float(v) for v in equivalent_gains(kp, cp, W))
    cfg = paper_ems_config(kP, kD, "ideal", "gap")
    lin = {**cfg, "suspension": {**cfg["suspension"], "kp": kp, "cp": cp}}
    del lin["levitation"]
    a = stability_reference(cfg, 10.0, rigid=True)["eigenvalues"]
    b = stability_reference(lin, 10.0, rigid=True)["eigenvalues"]
    assert_same_spectrum(a, b, 1e-7)


# ---------------------------------------------------------------------------
# the law and the generalised car, term by term against the JAX model
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("derivative, current_gain, current_max", [
    ("absolute", 65.0, None), ("gap", 40.0, 60.0), ("gap", "ideal", None), ("absolute", "ideal", 45.0)])
def test_ems_law_pointwise_vs_jax(derivative, current_gain, current_max):
    rng = np.random.default_rng(3)
    W = np.array([1.5e4, 2.0e4, 1.7e4])
    k = 200
    e = rng.uniform(-0.0098, 0.006, (k, 3))  # down to 0.2 mm: the gap floor 0.5 mm acts
    ed, zd = rng.normal(0.0, 0.3, (k, 3)), rng.normal(0.0, 0.3, (k, 3))
    w = rng.normal(0.0, 8.0, (k, 3))
    lev = ems([5000.0, 6000.0, 5500.0], 50.0, current_gain, derivative, gap_min=0.0002,
              current_max=current_max)
    ref = EMSLaw(lev, W)
    ideal = current_gain == "ideal"
    law = EMSLevitation(**MAGNET, gap_gain=np.array([5000.0, 6000.0, 5500.0]), velocity_gain=50.0,
                        current_gain=None if ideal else current_gain, derivative=derivative, ideal=ideal,
                        gap_min=0.0002, current_max=current_max).bind(W)
    F, wd, i, delta = ref.evaluate(e, ed, zd, w[:, :ref.n_states])
    state = None if ideal else w
    out = law.outputs(state, e, ed, zd)
    np.testing.assert_allclose(np.asarray(law.force(e, ed, zd, state)), F, rtol=1e-13, atol=1e-12 * W.max())
    np.testing.assert_allclose(np.asarray(out["current"]), i, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(np.asarray(out["gap"]), delta, rtol=1e-13, atol=1e-16)
    if not ideal:
        np.testing.assert_allclose(np.asarray(law.state_rate(w, e, ed, zd)), wd, rtol=1e-12,
                                   atol=1e-9 * np.abs(wd).max())
    i_ref = ref.reference_current(e, ed, zd)
    np.testing.assert_allclose(np.asarray(law.reference_current(e, ed, zd)), i_ref, rtol=1e-13, atol=1e-12)
    if current_max is not None:
        assert np.any(i_ref == current_max) and np.any(i_ref == 0.0)  # the limit acts
    np.testing.assert_allclose(ref.i0, np.asarray(law.equilibrium_current()), rtol=1e-14)


def _car_pair(**geometry):
    """The same car as a JAX MaglevCar and a reference vehicle dict."""
    n_cars = geometry.pop("n_cars", 1)
    nf = len(geometry.get("frame_offsets", geometry.get("frame_masses", [0] * 4)))
    ks = np.linspace(1.5e5, 2.5e5, nf * n_cars)
    cs = np.linspace(1.0e4, 2.0e4, nf * n_cars)
    base = dict(length=20.0, car_mass=20000.0, pitch_inertia=8e5, frame_mass_total=6000.0)
    sus = mj.Suspension(kp=2e7, cp=4e5, ks=ks, cs=cs)
    car = mj.MaglevCar(**base, suspension=sus, n_cars=n_cars, car_spacing=25.0, **geometry)
    veh = {"type": "maglev-car", **base, "n_cars": n_cars, "car_spacing": 25.0, **geometry}
    return car, veh, {"ks": ks, "cs": cs}


@pytest.mark.parametrize("geometry", [
    {},
    {"frame_masses": [1000.0, 2000.0, 1500.0, 1500.0]},
    {"frame_masses": [1500.0, 2500.0, 2000.0], "frame_offsets": [0.0, 7.0, 16.0], "cg_offset": 6.0},
    {"frame_masses": [1500.0, 2500.0, 2000.0], "frame_offsets": [0.0, 7.0, 16.0], "pitch": False},
    {"frame_offsets": [0.0, 5.0, 10.0, 16.0], "n_cars": 2},
])
def test_generalised_car_matrices_and_loads_vs_jax(geometry):
    car, veh, sus = _car_pair(**dict(geometry))
    vm = vehicle_model(veh, sus, primary=False)
    sys = car.assemble()
    M, C, K = (np.asarray(a) for a in car.matrices(primary=False))
    np.testing.assert_allclose(np.diag(M), 1.0 / vm["Minv"], rtol=1e-14)
    np.testing.assert_allclose(vm["G0"], C, rtol=1e-13, atol=1e-9 * np.abs(C).max())
    np.testing.assert_allclose(vm["K0"], K, rtol=1e-13, atol=1e-9 * np.abs(K).max())
    np.testing.assert_allclose(vm["W"], np.asarray(sys.weights), rtol=1e-13)
    np.testing.assert_allclose(vm["d"], np.asarray(sys.offsets), rtol=1e-14, atol=1e-14)
    np.testing.assert_array_equal(np.nonzero(vm["E"])[0], np.asarray(sys.contact_dof))
    # the loads carry the whole train, and the body hangs in equilibrium on its springs
    m_total = veh.get("n_cars", 1) * (veh["car_mass"] + sum(veh.get("frame_masses", [veh["frame_mass_total"]])))
    np.testing.assert_allclose(vm["W"].sum(), m_total * 9.81, rtol=1e-13)


def test_paper_car_loads_are_eq28():
    car, veh, sus = _car_pair()
    vm = vehicle_model(veh, {**sus, "kp": 2e7, "cp": 4e5})
    np.testing.assert_array_equal(vm["W"], np.full(4, (20000.0 + 6000.0) * 9.81 / 4.0))


# ---------------------------------------------------------------------------
# b. crossings: JAX model vs reference
# ---------------------------------------------------------------------------
def test_paper_car_ems_finite_loop_crossing_vs_jax():
    g = paper_guideway(n_modes=6)  # two spans of 24.768 m
    W = paper_car().assemble().weights
    kP, kD = (float(v) for v in equivalent_gains(2.95e7, 537500.0, W[0]))
    law = EMSLevitation(270.0, 0.115, 0.010, kP, kD, 65.0, derivative="absolute")
    car = mj.MaglevCar(length=24.768, car_mass=29200.0, pitch_inertia=1.75e6, frame_mass_total=32000.0,
                       suspension=mj.paper_suspension(), levitation=law)
    r = mj.simulate(g, car, 100.0, solver=TIGHT, tail_s=0.2)
    ref = simulate_reference(paper_ems_config(kP, kD, 65.0), t_eval=np.asarray(r.t), rtol=1e-11, atol=1e-13)
    compare_histories(r, ref)
    # the magnets work: the gap stays near its nominal value, the current moves around i0
    assert 0.005 < ref["gap"].min() and ref["gap"].max() < 0.015
    assert np.abs(ref["w"]).max() > 1.0


def test_li_unit_crossing_vs_jax():
    """The generalised car: two 300 kg magnets under a heave-only body, finite loop."""
    g, unit, _ = li2015_case(65.0)
    r = mj.simulate(g, unit, 20.0, solver=TIGHT, tail_s=0.2)
    ref = simulate_reference(li_config(65.0, speed=20.0), t_eval=np.asarray(r.t), rtol=1e-11, atol=1e-13)
    compare_histories(r, ref)
    np.testing.assert_allclose(ref["contact_force"][0], 16517.5875, rtol=1e-12)


def test_pitching_three_frame_car_gap_feedback_ideal_loop_vs_jax():
    """Unequal frames, an offset centre of gravity, per-frame gains, gap-rate feedback, ideal loop."""
    fm, fo, cg = [500.0, 700.0, 600.0], [0.0, 6.0, 12.0], 5.0
    ks, cs = np.array([2e5, 3e5, 2.5e5]), np.array([8e3, 1e4, 9e3])
    sus = mj.Suspension(kp=5e6, cp=6e4, ks=ks, cs=cs)
    geo = dict(length=15.0, car_mass=8000.0, pitch_inertia=1.2e5, frame_masses=fm, frame_offsets=fo, cg_offset=cg)
    W = np.asarray(mj.MaglevCar(suspension=sus, **geo).assemble().weights)
    kP, kD = (np.asarray(v) for v in equivalent_gains(5e6, 6e4, W))
    law = EMSLevitation(270.0, 0.115, 0.010, kP, kD, derivative="gap", ideal=True)
    g = mj.make_guideway(n_spans=1, span_length=24.0, elastic_modulus=1.68e9, second_moment=1.0,
                         mass_per_length=400.0, damping_ratio=0.02, n_modes=4)
    r = mj.simulate(g, mj.MaglevCar(suspension=sus, levitation=law, **geo), 40.0, solver=TIGHT, tail_s=0.2)
    cfg = {"guideway": {**LI_BEAM, "n_modes": 4},
           "vehicle": {"type": "maglev-car", **geo},
           "suspension": {"ks": ks, "cs": cs},
           "levitation": ems(kP, kD, "ideal", "gap"),
           "simulation": {"speed": 40.0, "tail_s": 0.2}}
    ref = simulate_reference(cfg, t_eval=np.asarray(r.t), rtol=1e-11, atol=1e-13)
    compare_histories(r, ref, with_state=False)
    # statics of the body on its springs: the loads carry car and frames, with moment balance
    np.testing.assert_allclose(ref["contact_force"][0].sum(), (8000.0 + sum(fm)) * 9.81, rtol=1e-13)
    share = ref["contact_force"][0] - np.array(fm) * 9.81
    np.testing.assert_allclose(share @ (cg - np.array(fo)), 0.0, atol=1e-9 * share.sum())
    assert math.isclose(share.sum(), 8000.0 * 9.81, rel_tol=1e-13)
