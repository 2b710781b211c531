"""The fast engine (maglev_jax/solvers/fast): step maps, order, agreement with the
adaptive diffrax solver, FFT-sampled periodic profiles, gradients."""

import math
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.solvers import fast
from maglev_jax.model.irregularity import CosineSum, PeriodicProfile, periodic_profile
from maglev_jax.model.levitation import AbstractLevitation, NonlinearVehicleError
from maglev_jax.outputs.metrics import ALIASES, METRICS
from maglev_jax.outputs.response import grid_max

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("solvers_test_engine")

V = 150.0
TIGHT = mj.SolverConfig(method="dopri8", rtol=1e-12, atol=1e-16, n_save=20001)


def _adaptive(guideway, vehicle, speed, solver, irregularity=None, tail_s=0.5, metrics=True):
    """The adaptive solver's run and what the tests compare with it (peak deflections,
    histories and, with ``metrics`` for a vehicle with a body, the DAF and the ride
    metrics), compiled as one program with the parameters as its arguments (op by op the
    solve and the metrics took twice the CPU time: 14.2 s against 6.4 s for the paper
    case). Under ``jax.jit`` the solver does not raise: its success flag is checked here."""
    ride = metrics and not isinstance(vehicle, mj.MovingForces)

    def run(g, veh, irr):
        r = mj.simulate(g, veh, speed, irregularity=irr, tail_s=tail_s, solver=solver)
        out = {"success": r.success, "t": r.t, "deflection": r.deflection, "max_deflection": r.max_deflection()}
        if ride:
            out.update(daf=r.daf(), ride_index=mj.ride_index(r), metrics=mj.ride_metrics(r))
        return out

    out = eqx.filter_jit(run)(guideway, vehicle, irregularity)
    assert bool(out["success"])
    return out


@pytest.fixture(scope="module")
def paper():
    return mj.paper_guideway(n_spans=2, n_modes=10), mj.paper_car()


@pytest.fixture(scope="module")
def psd():
    return mj.Config.from_dict({}).psd()


# --- the step map ----------------------------------------------------------------------


@pytest.mark.parametrize("tab", [fast.RK4, fast.RK6, fast.GL6])
def test_step_map_order_on_linear_scalar(tab):
    """``ż = λz + 1`` over one step: P → e^{λh}, the forcing column → (e^{λh} − 1)/λ,
    each with local error O(h^{p+1})."""
    lam = -1.3
    errs = []
    for h in ((0.2, 0.1, 0.05) if tab.implicit else (0.4, 0.2, 0.1)):  # the Gauss method: smaller error constant
        P, Q = _scalar_map(tab, lam, h)
        errs.append((abs(P - np.exp(lam * h)), abs(Q - np.expm1(lam * h) / lam)))
    errs = np.asarray(errs)
    rates = np.log2(errs[:-1] / errs[1:])
    assert np.all(rates > tab.order + 0.7), rates


def _scalar_map(tab, lam, h):
    """Run the engine's map builder on the scalar system as a 2-state second-order
    system with no coupling: ż₁ = z₂ (kinematic row), ż₂ = λ z₂ + 1."""
    A_acc = jnp.broadcast_to(jnp.array([[0.0, lam]]), (tab.nodes.size, 1, 2))
    F = jnp.broadcast_to(jnp.array([[0.0], [1.0]]), (tab.nodes.size, 2, 1))
    M = np.asarray(fast._rk_map(tab, A_acc, F, jnp.asarray(h), 1, 0))
    nn = tab.nodes.size
    return M[1, 1], M[1, 2:2 + nn].sum()


@pytest.mark.parametrize("theta", [0.3, 5.0, 80.0])
def test_gl6_keeps_an_undamped_oscillator_on_the_unit_circle(theta):
    """q̈ = −ω² q over one step of ω h = θ: the Gauss method's step map has both
    eigenvalues on the unit circle for every θ (A-stable, no numerical damping or
    growth), where the explicit RK6 grows beyond θ ≈ 0.5 and explodes at 5."""
    w = 2.0
    h = theta / w
    A_acc = jnp.broadcast_to(jnp.array([[-w * w, 0.0]]), (fast.GL6.nodes.size, 1, 2))
    F = jnp.zeros((fast.GL6.nodes.size, 2, 1))
    P = np.asarray(fast._rk_map(fast.GL6, A_acc, F, jnp.asarray(h), 1, 0))[:, :2]
    np.testing.assert_allclose(np.abs(np.linalg.eigvals(P)), 1.0, rtol=0, atol=1e-12)
    if theta <= 0.3:  # and the phase is right while the step resolves the period
        assert abs(np.angle(np.linalg.eigvals(P)).max() - theta) < 1e-6 * theta
    A6 = jnp.broadcast_to(jnp.array([[-w * w, 0.0]]), (fast.RK6.nodes.size, 1, 2))
    P6 = np.asarray(fast._rk_map(fast.RK6, A6, jnp.zeros((fast.RK6.nodes.size, 2, 1)), jnp.asarray(h), 1, 0))
    if theta >= 5.0:
        assert np.abs(np.linalg.eigvals(P6[:, :2])).max() > 10.0


def test_hermite_max_is_exact_for_a_cubic():
    rng = np.random.default_rng(0)
    for _ in range(20):
        c = rng.normal(size=4)
        p = np.polynomial.Polynomial(c)
        dt = 0.7
        s = np.linspace(0, dt, 200001)
        exact = p(s).max()
        got = fast._hermite_max(p(0.0), p.deriv()(0.0), p(dt), p.deriv()(dt), dt)
        assert abs(float(got) - exact) < 1e-9 * max(1.0, abs(exact))


# --- plans ------------------------------------------------------------------------------


def test_uniform_plan_on_the_paper_geometry(paper):
    g, car = paper
    plan = fast.step_plan(g, car, 0.05, tail_s=0.5, max_speed=V)
    h = plan.uniform_h
    assert h is not None and h <= 0.05
    assert np.allclose(np.diff(plan.x), h, rtol=1e-12)
    # every entry/exit point is a node, and the contacts' offsets are whole steps
    for x in np.concatenate([plan.offsets, 2 * 24.768 + plan.offsets]):
        assert np.min(np.abs(plan.x - x)) < 1e-9
    assert abs(plan.tail_duration(V, 0.5) - 0.5) <= 0.5 * h / V + 1e-15


def test_plan_without_common_step():
    g = mj.multi_span([20.0, 31.7, 25.3], 35.6841e9, 0.5432, 3470.9, 0.006, n_modes=4)
    car = mj.paper_car()
    plan = fast.step_plan(g, car, 0.1, tail_s=0.2, max_speed=100.0)
    assert plan.uniform_h is None
    for x in np.concatenate([plan.offsets, 77.0 + plan.offsets]):
        assert np.min(np.abs(plan.x - x)) < 1e-9
    assert np.max(np.diff(plan.x)) <= 0.1 + 1e-12
    with pytest.raises(ValueError, match="no common step"):
        fast.step_plan(g, car, 0.1, tail_s=0.2, max_speed=100.0, uniform=True)
    with pytest.raises(ValueError, match="engine.dx"):
        fast.step_plan(g, car, -0.1, tail_s=0.2, max_speed=100.0)
    with pytest.raises(ValueError, match="engine.method"):
        fast.run_fast(g, car, 100.0, dx=0.1, method="euler")


# --- agreement with the adaptive solver ---------------------------------------------------


def test_smooth_paper_case_matches_diffrax(paper):
    g, car = paper
    plan = fast.step_plan(g, car, 0.05, tail_s=0.5, max_speed=V)
    ref = _adaptive(g, car, V, TIGHT, tail_s=plan.tail_duration(V, 0.5))
    o = jax.jit(lambda: fast.run_fast(g, car, V, plan=plan))()
    rel = np.abs(np.asarray(o["max_deflection_m"]) / np.asarray(ref["max_deflection"]) - 1)
    assert np.all(rel < 1e-6), rel
    m = ref["metrics"]
    # RMS values by the trapezoidal rule on the step nodes: O(Δt²)
    assert abs(float(o["ride_index"]) / float(m["ride_index"]) - 1) < 5e-6
    assert abs(float(o["car_body_accel_rms_m_s2"]) / float(m["car_body_accel_rms"]) - 1) < 5e-6
    assert abs(float(o["air_gap_variation_peak_m"]) / float(m["air_gap_variation_peak"]) - 1) < 1e-4
    assert np.allclose(o["daf"], np.asarray(ref["daf"]), rtol=1e-6)
    assert bool(o["success"])
    # one output path: every ride metric under the same name, from the same formulas (the
    # peaks at the step nodes, which include every entry and exit instant where the car-body
    # jerk and the frame accelerations jump, against the adaptive run's saved instants)
    for k, tol in (("car_end_accel_rms_m_s2", 5e-6), ("pitch_accel_rms_rad_s2", 5e-6), ("frame_accel_rms_m_s2", 5e-6),
                   ("car_body_accel_peak_m_s2", 1e-4), ("car_body_accel_peak_g", 1e-4),
                   ("car_end_accel_peak_m_s2", 5e-4), ("car_end_accel_peak_g", 5e-4),
                   ("frame_accel_peak_m_s2", 5e-4), ("frame_accel_peak_g", 5e-4)):
        assert abs(float(o[k]) / float(m[k]) - 1) < tol, (k, float(o[k]), float(m[k]))
    assert float(o["pitch_accel_rms"][0]) == float(o["pitch_accel_rms_rad_s2"])  # the former per-body name


def test_gl6_step_is_not_limited_by_the_top_mode():
    """20 modes: the default Gauss step (40 per wavelength of the highest mode shape)
    is 9 times the explicit RK6's default step (6 times its stability bound), and
    the peak deflection still agrees with a tight adaptive solution to 1e-6."""
    g, car = mj.paper_guideway(n_spans=2, n_modes=20), mj.paper_car()
    dx = fast.default_dx(g, V)
    w_max = float(np.max(np.asarray(g.frequencies())))
    assert dx > 9 * fast.default_dx(g, V, method="rk6")
    assert w_max * dx / V > 6 * fast.STABLE_THETA["rk6"]
    plan = fast.step_plan(g, car, dx, tail_s=0.1, max_speed=V)
    o = jax.jit(lambda: fast.run_fast(g, car, V, tail_s=0.1, plan=plan))()
    # dopri8 at 1e-10: its peaks within 8.5e-14 of dopri8 at rtol 1e-13, atol 1e-17 (measured;
    # tsit5 at 1e-11 within 4e-15, at four times the cost of the run)
    ref = _adaptive(g, car, V, mj.SolverConfig(method="dopri8", rtol=1e-10, atol=1e-14, n_save=2001),
                    tail_s=plan.tail_duration(V, 0.1), metrics=False)
    rel = np.abs(np.asarray(o["max_deflection_m"]) / np.asarray(ref["max_deflection"]) - 1)
    assert np.all(rel < 1e-6), rel
    with pytest.raises(ValueError, match="engine.dx gives"):
        fast.build_maps(g, car, V, tail_s=0.1, plan=plan, method="rk6")


def test_rough_periodic_profile_matches_diffrax(paper, psd):
    g, car = paper
    plan = fast.step_plan(g, car, 0.05, tail_s=0.5, max_speed=V)
    n_fft = 4096
    prof = jax.jit(lambda k: periodic_profile(k, psd, n_fft * plan.uniform_h))(jax.random.PRNGKey(7))
    maps = jax.jit(lambda: fast.build_maps(g, car, V, plan=plan))()
    o = jax.jit(fast.run_maps)(maps, prof)
    # dopri8 at 1e-10 over the profile's 2048 harmonics: its peaks within 3.3e-12 and its ride
    # index within 1.4e-12 of dopri8 at rtol 1e-13, atol 1e-17 (measured; tsit5 at rtol 1e-12
    # within 1.4e-14, with 18 times the steps: 48785 against 2726)
    ref = _adaptive(g, car, V, mj.SolverConfig(method="dopri8", rtol=1e-10, atol=1e-14, n_save=20001),
                    irregularity=prof, tail_s=plan.tail_duration(V, 0.5))
    rel = np.abs(np.asarray(o["max_deflection_m"]) / np.asarray(ref["max_deflection"]) - 1)
    assert np.all(rel < 1e-6), rel
    assert abs(float(o["ride_index"]) / float(ref["ride_index"]) - 1) < 1e-5
    # the FFT path equals evaluating the same function at every node
    cos = CosineSum(jnp.hypot(prof.coef_re, prof.coef_im), jnp.asarray(prof.wavenumbers()),
                    jnp.arctan2(prof.coef_im, prof.coef_re))
    og = jax.jit(fast.run_maps)(maps, cos)
    assert np.allclose(o["max_deflection_m"], og["max_deflection_m"], rtol=1e-12)
    assert abs(float(o["ride_index"]) / float(og["ride_index"]) - 1) < 1e-12
    # the smooth batch equals the smooth run
    o0, os_ = jax.jit(fast.run_maps)(maps), jax.jit(lambda m: fast.run_smooth(m, 2))(maps)
    for k in FAST_KEYS:
        np.testing.assert_allclose(np.asarray(os_[k][1]), np.asarray(o0[k]), rtol=1e-12, err_msg=k)
    # a batch laid out batch-last equals the runs one by one
    keys = jax.random.split(jax.random.PRNGKey(1), 3)
    profs = jax.jit(jax.vmap(lambda k: periodic_profile(k, psd, n_fft * plan.uniform_h)))(keys)
    ob = jax.jit(fast.run_batch)(maps, profs)
    for i in range(3):
        oi = jax.jit(fast.run_maps)(maps, jax.tree_util.tree_map(lambda a: a[i], profs))
        assert np.allclose(ob["max_deflection_m"][i], oi["max_deflection_m"], rtol=1e-13)
        assert abs(float(ob["ride_index"][i]) / float(oi["ride_index"]) - 1) < 1e-13


HISTORY_DXS = {"rk6": (0.2, 0.1, 0.05), "gl6": (1.6, 0.8, 0.4)}


@pytest.fixture(scope="module")
def history_ref(paper):
    """The tight adaptive solution (4 modes, tail 0) at every node of all six plans of
    the histories' convergence test: the plans are uniform (h = 68.112 m / K with
    K = 341, 682, 1364 and 44, 88, 176), so the instants ``linspace(0, 1, lcm(K) + 1) t₁``
    hold every node of each, at a stride of lcm(K)/K. The solver's steps do not depend on
    the saved instants: at one plan's nodes this run equals a run saved at those nodes
    alone within 6.1e-18 m (measured; the smallest error the test measures is 3.8e-15 m)."""
    g, car = mj.paper_guideway(n_spans=2, n_modes=4), paper[1]
    K = [fast.step_plan(g, car, dx, tail_s=0.0).x.size - 1 for dxs in HISTORY_DXS.values() for dx in dxs]
    n = math.lcm(*K) + 1
    ref = _adaptive(g, car, V, mj.SolverConfig(method="dopri8", rtol=1e-13, atol=1e-17, n_save=n), tail_s=0.0,
                    metrics=False)
    return g, np.asarray(ref["t"]), np.asarray(ref["deflection"])


@pytest.mark.parametrize("method, dxs", list(HISTORY_DXS.items()))
def test_convergence_order_of_the_histories(paper, history_ref, method, dxs):
    """Deflection histories at the step nodes against the adaptive solver at the same
    instants (tail 0): sixth-order errors fall by more than 2⁵ per halving (the
    Gauss method on steps 8 times longer: it is that much more accurate)."""
    g, t_ref, w_ref = history_ref
    car = paper[1]
    errs = []
    for dx in dxs:
        plan = fast.step_plan(g, car, dx, tail_s=0.0)
        o = jax.jit(lambda plan=plan: fast.run_fast(g, car, V, tail_s=0.0, plan=plan, histories=True,
                                                      method=method))()
        stride, rest = divmod(t_ref.size - 1, plan.x.size - 1)
        assert rest == 0
        assert np.allclose(np.asarray(o["t"]), t_ref[::stride], rtol=1e-12, atol=1e-14)
        errs.append(float(np.max(np.abs(np.asarray(o["deflection"]) - w_ref[::stride]))))
    rates = np.log2(np.asarray(errs[:-1]) / np.asarray(errs[1:]))
    assert np.all(rates > 5.0), (errs, rates)


@pytest.mark.parametrize("case", ["sprung-mass", "moving-forces", "train-unequal-spans"])
def test_other_models_match_diffrax(case):
    if case == "sprung-mass":
        g, veh, speed = mj.yang_yau_case(n_modes=6)
        tail, dx = 0.2, 0.05
    elif case == "moving-forces":
        g = mj.single_span(24.768, 35.6841e9, 0.5432, 3470.9, damping_ratio=0.0, n_modes=6)
        veh = mj.MovingForces([1e5, 1e5], [0.0, 6.0])
        speed, tail, dx = 80.0, 0.3, 0.02
    else:
        g = mj.multi_span([20.0, 31.7, 25.3], 35.6841e9, 0.5432, 3470.9, 0.006, n_modes=6)
        veh = mj.paper_car(n_cars=2)
        speed, tail, dx = 110.0, 0.3, 0.05
    prof = CosineSum(jnp.array([1e-3, 4e-4]), jnp.array([0.31, 1.7]), jnp.array([0.2, 1.1]))
    irr = None if case == "moving-forces" else prof
    plan = fast.step_plan(g, veh, dx, tail_s=tail, max_speed=speed)
    ref = _adaptive(g, veh, speed, TIGHT, irregularity=irr, tail_s=plan.tail_duration(speed, tail))
    o = jax.jit(lambda: fast.run_fast(g, veh, speed, irr, tail_s=tail, plan=plan))()
    rel = np.abs(np.asarray(o["max_deflection_m"]) / np.asarray(ref["max_deflection"]) - 1)
    assert np.all(rel < 1e-6), rel
    if case != "moving-forces":
        assert abs(float(o["ride_index"]) / float(ref["ride_index"]) - 1) < 1e-5
    else:
        assert "ride_index" not in o


def test_gradients_match_finite_differences(paper):
    g0, _ = paper
    plan = fast.step_plan(g0, mj.paper_car(), 0.1, tail_s=0.2, max_speed=V)

    def f(p):
        g = eqx.tree_at(lambda m: m.elastic_modulus, mj.paper_guideway(n_spans=2, n_modes=4), p[0])
        car = mj.paper_car(suspension=mj.paper_suspension(ks=p[1], cs=p[2]))
        o = fast.run_fast(g, car, p[3], tail_s=0.2, plan=plan)
        return jnp.stack([o["ride_index"], o["max_deflection_m"][1]])

    p0 = jnp.array([35.6841e9, 170300.0, 21150.0, 140.0])
    J = np.asarray(jax.jit(jax.jacrev(f))(p0))
    ff = jax.jit(f)
    for i in range(4):
        e = np.zeros(4)
        e[i] = 1e-4 * float(p0[i])
        fd = (np.asarray(ff(p0 + e)) - np.asarray(ff(p0 - e))) / (2 * e[i])
        assert np.allclose(J[:, i], fd, rtol=1e-5, atol=1e-14 * np.max(np.abs(fd))), (i, J[:, i], fd)


def test_partial_gap_rate_matches_diffrax():
    """The fast engine steps the same linear rows (coupling.accel_rows) with the
    paper's partial gap rate: it agrees with the adaptive solver there too."""
    g, car = mj.paper_guideway(n_spans=2, n_modes=10), mj.paper_car(gap_rate="partial")
    plan = fast.step_plan(g, car, 0.05, tail_s=0.5, max_speed=V)
    ref = _adaptive(g, car, V, TIGHT, tail_s=plan.tail_duration(V, 0.5))
    o = jax.jit(lambda: fast.run_fast(g, car, V, plan=plan))()
    assert np.all(np.abs(np.asarray(o["max_deflection_m"]) / np.asarray(ref["max_deflection"]) - 1) < 1e-6)
    assert abs(float(o["ride_index"]) / float(ref["ride_index"]) - 1) < 5e-6


# --- one output path, linear vehicles only ---------------------------------------------

FAST_KEYS = ("max_deflection_m", "daf", "ride_index", "car_body_accel_peak_g", "frame_accel_rms_m_s2", "success")
UNITS = {"_m": "m", "_m_s2": "m/s^2", "_rad_s2": "rad/s^2", "_g": "g"}


def test_metric_registry_names_carry_their_units():
    assert fast.FAST_METRICS == tuple(METRICS)
    for name, (unit, text) in METRICS.items():
        assert text and unit
        if name in ("daf", "ride_index"):
            continue
        suffix = max((s for s in UNITS if name.endswith(s)), key=len)
        assert UNITS[suffix] == unit, name
    assert set(ALIASES.values()) <= set(METRICS)


def test_both_engines_return_the_registry_keys():
    """The adaptive metrics and the fast engine's accumulated ones carry the same names
    (and the sprung mass, without frames, NaN for the frame metrics in both)."""
    g, veh, V = mj.yang_yau_case(n_modes=4)
    plan = fast.step_plan(g, veh, 0.1, tail_s=0.1, max_speed=V)
    o = jax.jit(lambda: fast.run_fast(g, veh, V, tail_s=0.1, plan=plan))()
    m = _adaptive(g, veh, V, mj.SolverConfig(n_save=2001), tail_s=plan.tail_duration(V, 0.1))["metrics"]
    ride = set(METRICS) - {"max_deflection_m", "static_deflection_m", "daf"}
    assert set(m) == ride | set(ALIASES)
    assert set(o) == set(METRICS) | {"pitch_accel_rms", "n_steps", "success"}
    for old, new in ALIASES.items():
        assert np.array_equal(np.asarray(m[old]), np.asarray(m[new]), equal_nan=True), old
    for k in ("frame_accel_rms_m_s2", "frame_accel_peak_m_s2", "frame_accel_peak_g"):
        assert np.isnan(float(o[k])) and np.isnan(float(m[k]))
    assert float(o["pitch_accel_rms_rad_s2"]) == 0.0 == float(m["pitch_accel_rms_rad_s2"])
    assert abs(float(o["car_end_accel_rms_m_s2"]) / float(o["car_body_accel_rms_m_s2"]) - 1) < 1e-15
    assert abs(float(o["car_body_accel_rms_m_s2"]) / float(m["car_body_accel_rms_m_s2"]) - 1) < 1e-3


class _Cubic(AbstractLevitation):
    """A nonlinear law (a hardening spring) for the refusal test."""

    stiffness: jax.Array
    is_linear: ClassVar[bool] = False

    def force(self, gap, gap_rate, velocity):
        return self.stiffness * gap * (1.0 + (gap / 1e-3) ** 2)


def test_fast_engine_refuses_a_nonlinear_vehicle():
    g, lin, V = mj.yang_yau_case(n_modes=4)
    veh = mj.SprungMass(lin.mass, lin.stiffness, lin.damping, levitation=_Cubic(jnp.array([lin.stiffness])))
    with pytest.raises(NonlinearVehicleError, match="the fast engine.*adaptive solver"):
        fast.step_plan(g, veh, 0.1, tail_s=0.1, max_speed=V)
    with pytest.raises(NonlinearVehicleError, match="the fast engine"):
        fast.run_fast(g, veh, V, tail_s=0.1, dx=0.1)


# --- periodic profiles -----------------------------------------------------------------


def test_periodic_profile_fft_equals_direct_sum_and_variance(psd):
    P = 409.6
    prof = periodic_profile(jax.random.PRNGKey(3), psd, P, amplitudes="fixed")
    assert isinstance(prof, PeriodicProfile)
    x0 = -17.3
    h, dh = prof.on_grid(x0, 8192, 5000)
    x = x0 + np.arange(5000) * P / 8192
    h2, dh2 = prof(x)
    scale = float(np.max(np.abs(h2)))
    assert np.max(np.abs(np.asarray(h) - np.asarray(h2))) < 1e-12 * scale
    assert np.max(np.abs(np.asarray(dh) - np.asarray(dh2))) < 1e-11 * float(np.max(np.abs(dh2)))
    amp2 = np.asarray(prof.coef_re) ** 2 + np.asarray(prof.coef_im) ** 2
    assert abs(0.5 * amp2.sum() / float(psd.variance()) - 1) < 1e-10
    # the mean square over one period equals the variance (orthogonal harmonics)
    hh, _ = prof.on_grid(0.0, 8192)
    assert abs(float(np.mean(np.asarray(hh) ** 2)) / float(psd.variance()) - 1) < 1e-10
    with pytest.raises(ValueError, match="does not resolve"):
        prof.on_grid(0.0, 512)
    with pytest.raises(ValueError, match="roughness.period"):
        periodic_profile(jax.random.PRNGKey(0), psd, -1.0)


def test_non_finite_input_is_a_failure_flag_not_a_number(paper):
    g, car = paper
    # traced amplitudes skip the constructor's finiteness check, as inside a study
    run = jax.jit(lambda a: fast.run_fast(g, car, V, CosineSum(a, jnp.array([0.5]), jnp.array([0.0])), dx=0.05,
                                            tail_s=0.1))
    assert bool(run(jnp.array([1e-3]))["success"])
    o = run(jnp.array([jnp.inf]))
    assert not bool(o["success"])


def test_grid_max_helper_consistency():
    # the fast engine's peak and the saved-grid peak agree on a smooth bump
    t = np.linspace(0, 1, 2001)
    y = np.exp(-((t - 0.4137) / 0.1) ** 2)
    assert abs(float(grid_max(jnp.asarray(y))) - 1.0) < 1e-8
