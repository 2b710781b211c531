"""The magnet's outputs: gap, current, contact events and the beam's energy balance."""

import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.model.presets import li2015_case
from maglev_jax.outputs.levitation import beam_energy_balance, contact_events, levitation_metrics


def test_contact_event_time_and_frame_are_interpolated():
    t = np.linspace(0.0, 1.0, 11)
    gap = np.full((11, 3), 0.01)
    gap[6:, 2] = -0.001  # frame 3 crosses 0 between t = 0.5 and 0.6
    gap[5, 2] = 0.004
    gap[8:, 0] = -0.002  # frame 1 later
    contact, time, frame = contact_events(t, gap, 0.0)
    assert contact and frame == 2
    np.testing.assert_allclose(time, 0.5 + 0.1 * 0.004 / 0.005, rtol=1e-12)
    assert contact_events(t, np.full((11, 3), 0.01), 0.0) == (False, pytest.approx(np.nan, nan_ok=True), -1)


def test_energy_balance_along_an_ems_crossing():
    """The beam's energy rate equals the power of the contact loads (magnets and static
    loads) minus the modal damping loss: the integrated balance closes to 1e-4 of the
    energy change (trapezoidal rule on 8001 instants; measured 3.2e-7), and leaving out
    the damping loss breaks it by far more."""
    g, car, _ = li2015_case(80.0, n_modes=4)
    r = mj.simulate(g, car, 30.0, tail_s=0.3, solver=mj.SolverConfig(rtol=1e-10, atol=1e-12, n_save=8001))
    bal = beam_energy_balance(r, g)
    assert float(bal["relative_residual"]) < 1e-4
    wrong = bal["energy"] - bal["energy"][0] - (bal["work"] + jnp.concatenate([jnp.zeros(1), jnp.cumsum(
        0.5 * jnp.diff(r.t) * (bal["damping_power"][1:] + bal["damping_power"][:-1]))]))
    assert float(jnp.max(jnp.abs(wrong))) > 100 * float(jnp.max(jnp.abs(bal["residual"])))


def test_magnet_histories_and_summary():
    g, car, _ = li2015_case(80.0, n_modes=2)
    r = mj.simulate(g, car, 20.0, tail_s=0.1)
    veh = car.assemble()
    gap, cur = np.asarray(r.levitation["gap"]), np.asarray(r.levitation["current"])
    np.testing.assert_allclose(gap, 0.010 + np.asarray(r.air_gap), rtol=1e-14)
    np.testing.assert_allclose(cur, np.asarray(veh.levitation.equilibrium_current()) + np.asarray(r.w), rtol=1e-14)
    s = mj.levitation_summary(r, veh)
    assert s["contact"] is False and s["contact_time_s"] is None
    np.testing.assert_allclose(s["air_gap_min_m"], gap.min())
    m = levitation_metrics(r, 0.0)
    np.testing.assert_allclose(m["current_peak_a"], s["current_peak_a"])
    assert not bool(m["contact"]) and np.isnan(float(m["contact_time_s"]))
    # a contact threshold above the smallest gap is reported with its time
    thr = float(gap.min()) + 0.2 * (0.010 - float(gap.min()))
    m2 = levitation_metrics(r, thr)
    assert bool(m2["contact"]) and 0.0 < float(m2["contact_time_s"]) < float(r.t[-1])
