"""The fixed-step engine for any levitation law (solvers/fast/nonlinear.py): against the
adaptive solver, against the linear engine, and its order of convergence."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.model.ems import EMSLevitation, equivalent_gains
from maglev_jax.model.irregularity import CosineSum
from maglev_jax.solvers.fast import build_maps, run_maps
from maglev_jax.solvers.fast.nonlinear import fixed_step_plan, run_fixed_step


def _ems_car(current_gain=65.0):
    car = mj.paper_car()
    kP, kD = equivalent_gains(2.95e7, 537500.0, car.assemble().weights[0])
    law = EMSLevitation(gap_gain=kP, velocity_gain=kD, derivative="gap", current_gain=current_gain,
                        ideal=current_gain is None)
    return mj.MaglevCar(length=24.768, car_mass=29200.0, pitch_inertia=1.75e6, frame_mass_total=32000.0,
                        suspension=mj.paper_suspension(), levitation=law)


PROFILE = CosineSum(amplitudes=np.array([1.5e-3, 4e-4]), wavenumbers=np.array([2 * np.pi / 30.0, 2 * np.pi / 4.0]),
                    phases=np.array([0.3, 1.1]))


def eqx_replace(car, **fields):
    """``car`` with fields of its levitation law replaced."""
    law = car.levitation
    for name, value in fields.items():
        law = eqx.tree_at(lambda m, name=name: getattr(m, name), law, jnp.asarray(value, float))
    return eqx.tree_at(lambda c: c.levitation, car, law)


def _with_metrics(r):
    return r, mj.ride_metrics(r)


def _aligned_runs(g, car, V):
    """A fixed-step run and an adaptive run saved at the same instants (a uniform plan:
    every step ``h/V``, the tail a whole number of steps), each with its ride metrics."""
    plan0 = fixed_step_plan(g, car, V, tail_s=0.0, wavelength_min=4.0)
    tail = 40 * plan0.uniform_h / V
    plan = fixed_step_plan(g, car, V, tail_s=tail, wavelength_min=4.0)
    r = jax.jit(lambda: _with_metrics(run_fixed_step(g, car, V, PROFILE, plan=plan, tail_s=tail)))()
    # each run and its metrics compiled as one program (op by op an adaptive run takes twice
    # the CPU time); under jax.jit the solver does not raise, so its success flag is checked here
    solver = mj.SolverConfig(rtol=1e-10, atol=1e-12, n_save=plan.n_steps + 1)
    ra = jax.jit(lambda: _with_metrics(mj.simulate(g, car, V, irregularity=PROFILE, tail_s=tail, solver=solver)))()
    assert bool(ra[0].success)
    np.testing.assert_allclose(r[0].t, ra[0].t, rtol=1e-12, atol=1e-12)
    return r, ra


def test_fixed_step_equals_the_adaptive_solver_for_the_magnet():
    """EMS car (finite current loop) over a wavy two-span guideway at 120 m/s, both runs
    saved at the same instants: histories within 1e-4 of their peak (deflection, body and
    frame accelerations, gap, current; the largest measured, 3.6e-5, is the frames' RK4
    error at the default step ω_max Δt = 0.35), metrics within 1e-4. At the instants where a
    frame enters or leaves the beam its acceleration jumps; the fixed-step run reports the
    value before, the adaptive one after: those instants are left out."""
    g = mj.paper_guideway(n_modes=6)
    car = _ems_car()
    (r, m), (ra, ma) = _aligned_runs(g, car, 120.0)
    assert bool(r.success)
    jumps = np.asarray(mj.CoupledSystem(g, car, 120.0).jump_times())
    keep = np.min(np.abs(np.asarray(r.t)[:, None] - jumps[None]), 1) > 1e-9
    for name, a, b in (("deflection", r.deflection, ra.deflection), ("body", r.car_body_accel, ra.car_body_accel),
                       ("frames", r.frame_accel, ra.frame_accel),
                       ("gap", r.levitation["gap"] - 0.010, ra.levitation["gap"] - 0.010),
                       ("current", r.levitation["current"], ra.levitation["current"])):
        err = float(np.max(np.abs(np.asarray(a) - np.asarray(b))[keep]) / np.max(np.abs(np.asarray(b))))
        assert err < 1e-4, (name, err)
    for k in ("car_body_accel_rms_m_s2", "car_body_accel_peak_m_s2", "frame_accel_rms_m_s2", "ride_index"):
        np.testing.assert_allclose(m[k], ma[k], rtol=1e-4, err_msg=k)


def test_fixed_step_linear_car_equals_the_linear_engine():
    """For the paper's linear car the RK4 steps of the full vector field and the
    linear engine's step maps (gl6, same plan) give the same run."""
    g = mj.paper_guideway(n_modes=6)
    car = mj.paper_car()
    V = 120.0
    plan = fixed_step_plan(g, car, V, tail_s=0.2, wavelength_min=4.0)
    # each engine's run compiled as one program (op by op: three times the CPU time)
    r, m = jax.jit(lambda: _with_metrics(run_fixed_step(g, car, V, PROFILE, plan=plan, tail_s=0.2)))()
    fast = jax.jit(lambda: run_maps(build_maps(g, car, V, tail_s=0.2, plan=plan), PROFILE, histories=True))()
    # the same instants; the deflection histories agree to 1e-5 of their peak (2.2e-6
    # measured: RK4's error at the default step against the sixth-order gl6)
    np.testing.assert_allclose(r.t, fast["t"], rtol=1e-12)
    err = np.max(np.abs(np.asarray(r.deflection) - np.asarray(fast["deflection"])))
    assert err < 1e-5 * float(np.max(np.abs(fast["deflection"])))
    np.testing.assert_allclose(m["car_body_accel_rms_m_s2"], fast["car_body_accel_rms_m_s2"], rtol=1e-5)


def test_fourth_order_convergence():
    """The final-state error against a step of 0.0125 m falls as h⁴: measured order
    log2(e(0.05)/e(0.025)) within [3.6, 4.4] (3.92 measured; coarser steps, 0.4–0.1 m,
    are pre-asymptotic with ratios near 32)."""
    g = mj.paper_guideway(n_modes=4)
    car = _ems_car(None)
    V = 100.0

    def final(dx):
        plan = fixed_step_plan(g, car, V, tail_s=0.0, dx=dx)
        y = jax.jit(lambda: run_fixed_step(g, car, V, PROFILE, plan=plan, tail_s=0.0).Y[-1])()
        return np.asarray(y), plan.uniform_h

    ref, _ = final(0.0125)
    (a, ha), (b, hb) = final(0.05), final(0.025)
    order = np.log(np.linalg.norm(a - ref) / np.linalg.norm(b - ref)) / np.log(ha / hb)
    assert 3.6 < order < 4.4


def test_fixed_step_refuses_a_step_beyond_its_stability():
    g = mj.paper_guideway(n_modes=10)
    car = _ems_car()
    plan = fixed_step_plan(g, car, 100.0, tail_s=0.0, dx=1.5)
    with pytest.raises(ValueError, match="ω_max Δt"):
        run_fixed_step(g, car, 100.0, plan=plan, tail_s=0.0)


def test_a_contact_stops_the_run_and_holds_its_state():
    """A threshold of 8.1 mm is crossed 0.02 s into the run over the 1.5 mm profile: before the
    step that ends at or under it the run equals the run without a threshold (to the last
    bit; inside that step the force is held at the threshold, so its end gap differs by 4e-9 m),
    from there every history holds its value at that instant (the vehicle stays at its
    contact), the run is a success and its derivatives stay finite. A defect that
    kept integrating past the contact, or let a held state leak NaN into values or
    gradients, fails here."""
    g = mj.paper_guideway(n_modes=6)
    V = 120.0
    free = _ems_car()
    touch = eqx_replace(free, gap_min=0.0081)
    plan = fixed_step_plan(g, free, V, tail_s=0.2, wavelength_min=4.0)
    run = jax.jit(lambda car: run_fixed_step(g, car, V, PROFILE, plan=plan, tail_s=0.2))
    rf, rt = run(free), run(touch)
    gap_f = np.asarray(rf.levitation["gap"])
    k = int(np.argmax(np.any(gap_f <= 0.0081, axis=1)))  # the first saved instant in contact
    assert 0 < k < gap_f.shape[0] - 10, "the case must touch mid-run"
    assert bool(rt.success) and np.all(np.isfinite(np.asarray(rt.Ydd)))
    for name in ("air_gap", "car_body_accel", "frame_accel", "deflection", "contact_x"):
        a, b = np.asarray(getattr(rf, name)), np.asarray(getattr(rt, name))
        np.testing.assert_array_equal(b[:k], a[:k], err_msg=name)
        np.testing.assert_array_equal(b[k:], np.broadcast_to(b[k], b[k:].shape), err_msg=name)
    np.testing.assert_array_equal(np.asarray(rt.t), np.asarray(rf.t))
    np.testing.assert_allclose(np.asarray(rt.air_gap)[k], gap_f[k] - 0.010, atol=1e-8)
    gap_t = np.asarray(rt.levitation["gap"])
    assert np.min(gap_t) == np.min(gap_t[k]) and np.min(gap_t[k]) <= 0.0081

    def low(kp):
        car = eqx_replace(touch, gap_gain=kp)
        return jnp.min(run_fixed_step(g, car, V, PROFILE, plan=plan, tail_s=0.2).levitation["gap"])

    kp = float(touch.levitation.gap_gain)
    d = jax.jit(jax.grad(low))(kp)
    assert np.isfinite(float(d)) and float(d) != 0.0
