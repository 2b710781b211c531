"""The ride index of eq. (30) computed by hand from simulated histories, against the
library (``mj.ride_index``, ``mj.ride_metrics``) and the fast engine's accumulated value.

MODEL.md section 6, eq. (30), as the paper writes it (the N^2 normalisation kept):

    f_R = sum_{n=1}^{N} ( RMS[z''_v] + |l_n| RMS[theta''_v] ) / N^2,

with the N suspension (frame) locations l_n measured ahead of the car body's centre of
gravity, RMS over the simulation window (crossing plus free-vibration tail, section 4).
For the paper's car (section 3) N = 4 and l_n = +3/8, +1/8, -1/8, -3/8 L_v; for a train
the index is the mean of the cars' values (docs/model.md). Here the RMS is a plain numpy
trapezoid over the saved instants, the lever arms come from the geometry (Table 2's
L_v, or the frame offsets and centre of gravity of a custom car: l_n = c - d_n), and
the formula is written out below, not taken from ``maglev_jax.outputs.metrics``.

Tolerances: 1e-12 relative where the same samples enter both computations (only the
summation order differs); 1e-6 between the adaptive and fast engines at the same
instants (their integrations agree to ~1e-8 there).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.solvers import fast

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("outputs_test_ride_index_by_hand")

V = 150.0
TAIL = 0.3
L_V = mj.presets.TABLE2_VEHICLE["length"]  # 24.768 m
PAPER_ARMS = np.array([3 / 8, 1 / 8, -1 / 8, -3 / 8]) * L_V  # MODEL.md section 3
# a smooth profile with wavelengths 42, 14 and 4.8 m: heave and pitch both excited
PROFILE = mj.CosineSum(jnp.array([2e-3, 1e-3, 4e-4]), jnp.array([0.15, 0.45, 1.3]), jnp.array([0.3, 1.9, 4.0]))


def trapezoid_rms(a, t):
    """sqrt( int a^2 dt / T ) over [t_0, t_end] by the trapezoidal rule (numpy only)."""
    a, t = np.asarray(a, float), np.asarray(t, float)
    integral = np.sum(0.5 * (a[1:] ** 2 + a[:-1] ** 2) * np.diff(t))
    return np.sqrt(integral / (t[-1] - t[0]))


def eq30(body_rms, pitch_rms, arms):
    """Eq. (30) for one car body: sum over its N locations of (RMS z'' + |l_n| RMS theta''), over N^2."""
    arms = np.asarray(arms, float)
    N = arms.size
    return sum(body_rms + abs(l) * pitch_rms for l in arms) / N**2


def by_hand(t, body, pitch, arms):
    """The ride index of a (train of) car(s): eq. (30) per car body, the mean over the cars.

    ``body``, ``pitch``: ``(nt, n_cars)`` heave (m/s^2) and pitch (rad/s^2) accelerations;
    ``arms``: the lever arms of one car (m)."""
    body, pitch = np.asarray(body).reshape(len(t), -1), np.asarray(pitch).reshape(len(t), -1)
    per_car = [eq30(trapezoid_rms(body[:, j], t), trapezoid_rms(pitch[:, j], t), arms) for j in range(body.shape[1])]
    return float(np.mean(per_car)), per_car


# --- the paper car: adaptive and fast engines at the same instants ------------------------------------


@pytest.fixture(scope="module")
def paper():
    g, car = mj.paper_guideway(n_spans=2, n_modes=4), mj.paper_car()
    plan = fast.step_plan(g, car, 0.1, tail_s=TAIL, max_speed=V)
    assert plan.uniform_h is not None  # every node at k h / V: the adaptive saves are the same instants
    tail = plan.tail_duration(V, TAIL)
    solver = mj.SolverConfig(rtol=1e-10, atol=1e-14, n_save=plan.n_steps + 1)
    r = jax.device_get(jax.jit(lambda: mj.simulate(g, car, V, irregularity=PROFILE, tail_s=tail, solver=solver))())
    assert bool(r.success)
    with fast.lapack_threads(1):
        o = jax.device_get(jax.jit(lambda: fast.run_fast(g, car, V, PROFILE, tail_s=TAIL, plan=plan,
                                                           histories=True))())
    assert bool(o["success"])
    crossing_end = plan.x.size - 1  # the node (= saved instant) where the last contact leaves
    return {"r": r, "o": o, "crossing_end": crossing_end}


def test_paper_lever_arms_and_window(paper):
    """The histories the hand computation reads: the response carries the paper car's
    four lever arms (+3/8, +1/8, -1/8, -3/8 L_v, sum of |l_n| = L_v) and the window runs
    from 0 to the crossing plus the tail. Would catch frame positions measured from the
    front frame instead of the centre of gravity (l = 0, -L_v/4, ...)."""
    r = paper["r"]
    np.testing.assert_allclose(np.asarray(r.lever_arms), PAPER_ARMS[None, :], rtol=1e-14, atol=1e-14)
    assert np.sum(np.abs(PAPER_ARMS)) == pytest.approx(L_V, rel=1e-15)
    t = np.asarray(r.t)
    assert t[0] == 0.0 and t[-1] > np.asarray(paper["o"]["t"])[paper["crossing_end"]] + 0.99 * TAIL


def test_ride_index_by_hand_equals_the_library(paper):
    """Eq. (30) by hand from ``r.t``, ``r.car_body_accel``, ``r.pitch_accel`` and the
    geometric lever arms equals ``mj.ride_index(r)`` and ``ride_metrics(r)["ride_index"]``
    to 1e-12, and equals the paper car's closed form RMS z''/4 + L_v RMS theta''/16.

    Would catch a wrong lever arm in eq. (30) (e.g. L_v/2 for every frame: +25 % on the
    pitch term), an N instead of N^2 normalisation (x4), the RMS divided by the number of
    samples instead of the window's length, or the pitch term left out (the pitch term
    is more than 10 % of the index here, checked)."""
    r = paper["r"]
    t = np.asarray(r.t)
    hand, _ = by_hand(t, r.car_body_accel, r.pitch_accel, PAPER_ARMS)
    z_rms, th_rms = trapezoid_rms(r.car_body_accel[:, 0], t), trapezoid_rms(r.pitch_accel[:, 0], t)
    assert hand == pytest.approx(z_rms / 4 + L_V * th_rms / 16, rel=1e-14)
    assert L_V * th_rms / 16 > 0.1 * hand  # both terms matter: a pitch-term defect shows
    assert float(mj.ride_index(r)) == pytest.approx(hand, rel=1e-12)
    assert float(mj.ride_metrics(r)["ride_index"]) == pytest.approx(hand, rel=1e-12)


def test_ride_index_window_includes_the_tail(paper):
    """The RMS window is the whole simulated window (MODEL.md section 6: the crossing and
    the free-vibration tail): the library's index equals the hand value over [0, t_end]
    and differs by more than 5 % from the hand value over the crossing alone, [0, t_K],
    from the same samples. Would catch the RMS integrated over the crossing only, or
    integrated over the whole window but divided by the crossing time."""
    r, K = paper["r"], paper["crossing_end"]
    t = np.asarray(r.t)
    full, _ = by_hand(t, r.car_body_accel, r.pitch_accel, PAPER_ARMS)
    crossing, _ = by_hand(t[:K + 1], r.car_body_accel[:K + 1], r.pitch_accel[:K + 1], PAPER_ARMS)
    lib = float(mj.ride_index(r))
    assert lib == pytest.approx(full, rel=1e-12)
    assert abs(crossing / full - 1) > 0.05, (crossing, full)


def test_fast_engine_ride_index_by_hand(paper):
    """The fast engine's accumulated ride index equals eq. (30) by hand from its own
    histories at the step nodes (1e-12: the same trapezoid), and the adaptive by-hand
    value at the same instants (1e-6: two integrations). Would catch a wrong lever arm
    or normalisation in the fast engine's finishing formula, or an accumulated integral
    over another window (the tail's steps left out) than the one its nodes span."""
    o, r = paper["o"], paper["r"]
    t = np.asarray(o["t"])
    hand_fast, _ = by_hand(t, o["car_body_accel"], o["pitch_accel"], PAPER_ARMS)
    assert float(o["ride_index"]) == pytest.approx(hand_fast, rel=1e-12)
    np.testing.assert_allclose(t, np.asarray(r.t), rtol=1e-12, atol=1e-15)
    hand_adaptive, _ = by_hand(np.asarray(r.t), r.car_body_accel, r.pitch_accel, PAPER_ARMS)
    assert float(o["ride_index"]) == pytest.approx(hand_adaptive, rel=1e-6)


# --- a train of cars with a custom frame layout: the mean of the cars, lever arms from the geometry ------


def test_custom_layout_train_ride_index_is_the_mean_of_the_cars_by_hand():
    """Two cars in a row, each with 3 frames at d = 0, 9, 20 m behind its front frame and
    the centre of gravity c = 8 m behind it: l_n = c - d_n = 8, -1, -12 m (MODEL.md
    section 1: a point l ahead of the CG moves by z_v + l theta_v), N = 3, so per car
    f_R = (3 RMS z'' + 21 RMS theta'') / 9. The fast engine's ride index equals the mean
    of the two cars' hand values to 1e-12, and the cars differ by more than 1 % (so the
    mean is neither car's value).

    Would catch the paper's fixed +-3/8, +-1/8 L_v arms used for any frame layout, arms
    taken about the frames' centroid (29/3 m) instead of the given centre of gravity,
    N = 4 hard-coded, or the first / worst car reported instead of the mean."""
    g = mj.paper_guideway(n_spans=2, n_modes=4)
    car = mj.paper_car(n_cars=2, frame_offsets=[0.0, 9.0, 20.0], cg_offset=8.0, frame_mass_total=24000.0)
    arms = 8.0 - np.array([0.0, 9.0, 20.0])
    np.testing.assert_allclose(np.asarray(car.assemble().lever_arms), np.stack([arms, arms]), rtol=1e-14)
    with fast.lapack_threads(1):
        o = jax.device_get(jax.jit(lambda: fast.run_fast(g, car, V, PROFILE, tail_s=TAIL, dx=0.1, histories=True))())
    assert bool(o["success"])
    t = np.asarray(o["t"])
    hand, per_car = by_hand(t, o["car_body_accel"], o["pitch_accel"], arms)
    assert len(per_car) == 2 and abs(per_car[1] / per_car[0] - 1) > 0.01, per_car
    z = [trapezoid_rms(o["car_body_accel"][:, j], t) for j in range(2)]
    th = [trapezoid_rms(o["pitch_accel"][:, j], t) for j in range(2)]
    assert hand == pytest.approx(np.mean([(3 * z[j] + 21 * th[j]) / 9 for j in range(2)]), rel=1e-14)
    assert float(o["ride_index"]) == pytest.approx(hand, rel=1e-12)
