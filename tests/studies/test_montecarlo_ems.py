"""Monte Carlo studies of the EMS car: the engine chosen, the contacts counted, the
fixed-step engine against the adaptive one run by run, resume."""

import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.model.levitation import NonlinearVehicleError
from maglev_jax.studies.montecarlo import pick_engine, run_study

SMALL = {
    "guideway": {"n_modes": 3},
    "simulation": {"tail_s": 0.1, "n_save": 801, "rtol": 1e-9, "atol": 1e-12},
    "roughness": {"model": "power-law", "wavelength_min": 2.0, "wavelength_max": 50.0},
    "levitation": {"type": "ems", "current_gain": 65.0},
}


def _setup(overrides=None):
    cfg = mj.Config.from_dict({**SMALL, **(overrides or {})})
    g, v = cfg.build()
    return cfg, g, v, cfg.profile_generator(150.0)


def test_engine_choice():
    _, _, v, _ = _setup()
    assert pick_engine(v, None) == "fixed-step"
    assert pick_engine(mj.paper_car(), None) == "fast"
    with pytest.raises(NonlinearVehicleError, match="fixed-step"):
        pick_engine(v, "fast")
    with pytest.raises(ValueError, match="engine must be one of"):
        pick_engine(v, "euler")


def test_fixed_step_study_equals_the_adaptive_study_run_by_run(tmp_path):
    """Six rough runs at 120 m/s by the fixed-step engine (chosen by default) and by the
    adaptive solver: the same profiles (the generator's: spans of 25 m under the 24.768 m
    car have no common step, so no FFT grid), ride index and body RMS within 1e-3, gap
    minimum within 5e-3 (a minimum over saved instants, which differ: the step ends against
    801 equally spaced instants; measured 2.2e-3)."""
    cfg, g, v, gen = _setup({"guideway": {"n_modes": 3, "span_length": 25.0}})
    fixed = run_study(g, v, [120.0], 6, gen, tail_s=cfg.tail_s, chunk_size=3, progress=False,
                      out_dir=tmp_path / "fx")
    adapt = run_study(g, v, [120.0], 6, gen, tail_s=cfg.tail_s, solver=cfg.solver(), chunk_size=3,
                      progress=False, engine="diffrax")
    for k in ("ride_index", "car_body_accel_rms_m_s2"):
        np.testing.assert_allclose(fixed.runs[k], adapt.runs[k], rtol=1e-3, err_msg=k)
    np.testing.assert_allclose(fixed.runs["air_gap_min_m"], adapt.runs["air_gap_min_m"], rtol=5e-3)
    np.testing.assert_array_equal(fixed.runs["contact"], adapt.runs["contact"])
    st = fixed.stats[0]
    assert {"n_contact", "contact_fraction", "contact_realizations"} <= set(st)
    assert st["n_failed"] == 0
    assert st["n_contact"] == int(np.sum(fixed.runs["contact"]))
    # resume: nothing left to compute, the same numbers
    again = run_study(g, v, [120.0], 6, gen, tail_s=cfg.tail_s, chunk_size=3, progress=False,
                      out_dir=tmp_path / "fx", resume=True)
    assert again.n_computed_chunks == 0
    np.testing.assert_array_equal(again.runs["ride_index"], fixed.runs["ride_index"])


def test_contacts_are_counted_and_left_out_of_the_statistics():
    """A magnet with a contact threshold just below the nominal gap touches in every run:
    the runs are counted as contacts, not failures, and no statistic is made of them."""
    cfg, g, v, gen = _setup({"levitation": {"type": "ems", "current_gain": 65.0, "gap_min": 0.0095}})
    res = run_study(g, v, [150.0], 4, gen, tail_s=cfg.tail_s, chunk_size=4, progress=False)
    st = res.stats[0]
    assert st["n_contact"] == 4 and st["contact_fraction"] == 1.0 and st["n_failed"] == 0
    assert st["ride_index"] is None
    t = res.runs["contact_time_s"][0]  # a profile with h(0) > 0.5 mm touches at t = 0
    assert np.all((t >= 0) & (t < 1.0))
