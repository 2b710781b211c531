"""Determinism: the same inputs and seed give bitwise-identical results in one
process and across processes; Monte Carlo results do not depend on the chunk
size or the device count beyond the stated tolerance.

Tolerances:

* same chunk size, same device count, same or another process: **bitwise**
  (``assert_array_equal``): XLA compiles the same program to the same code and
  every reduction runs in the same order;
* another chunk size or device count: ``rtol = 1e-6``. A run's arithmetic then
  goes through differently shaped vectorised kernels, whose transcendental
  functions may differ in the last bit; the adaptive step-size control can turn
  that into differences of the order of the solver tolerance (``rtol = 1e-8``
  here), far below any physical digit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import jax
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.studies.montecarlo import run_study

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("studies_test_determinism")

CFG = {
    "guideway": {"n_modes": 2},
    "simulation": {"tail_s": 0.1, "n_save": 201, "rtol": 1e-8, "atol": 1e-12},
    "roughness": {"model": "power-law", "wavelength_min": 2.0, "wavelength_max": 50.0, "seed": 11},
}
CROSS_RTOL = 1e-6
N_RUNS = 5


def rough_run():
    """One rough crossing (realization 0 of the seed), as the CLI's simulate does it."""
    cfg = mj.Config.from_dict(CFG)
    g, v = cfg.build()
    profile = cfg.profile_generator()(jax.random.fold_in(jax.random.PRNGKey(11), 0))
    r = jax.jit(lambda p: mj.simulate(g, v, 150.0, irregularity=p, tail_s=cfg.tail_s, solver=cfg.solver()))(profile)
    return {"deflection": np.asarray(r.deflection), "car_body_accel": np.asarray(r.car_body_accel),
            "air_gap": np.asarray(r.air_gap), "profile_h": np.asarray(profile.h)}


def study(chunk):
    cfg = mj.Config.from_dict(CFG)
    g, v = cfg.build()
    res = run_study(g, v, [150.0], N_RUNS, cfg.profile_generator(150.0), seed=11, tail_s=cfg.tail_s,
                    solver=cfg.solver(), chunk_size=chunk, progress=False)
    return {k: np.asarray(x) for k, x in res.runs.items()}


SCRIPT = textwrap.dedent("""
    import sys
    import numpy as np
    sys.path.insert(0, sys.argv[1])
    import test_determinism as t
    out = {"devices": np.asarray(len(t.jax.devices()))}
    if sys.argv[3] == "1":
        out.update({"sim_" + k: v for k, v in t.rough_run().items()})
    out.update({"mc_" + k: v for k, v in t.study(int(sys.argv[4])).items()})
    np.savez(sys.argv[2], **out)
""")


def in_subprocess(tmp_path, devices=1, with_sim=True, chunk=N_RUNS):
    """The study in a new process that compiles every program afresh: without the test
    session's persistent compilation cache (tests/conftest.py), so that a bitwise-equal
    result means that XLA compiled the same program to the same code again."""
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    if devices > 1:
        env["XLA_FLAGS"] = f"{env.get('XLA_FLAGS', '')} --xla_force_host_platform_device_count={devices}".strip()
    path = tmp_path / f"out_{devices}.npz"
    here = os.path.dirname(os.path.abspath(__file__))
    p = subprocess.run([sys.executable, "-c", SCRIPT, here, str(path), "1" if with_sim else "0", str(chunk)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def reference():
    return rough_run(), study(N_RUNS)


def test_repeated_runs_are_bitwise_identical(reference):
    sim, mc = reference
    again = rough_run()
    for k in sim:
        np.testing.assert_array_equal(again[k], sim[k])
    mc_again = study(N_RUNS)
    for k in mc:
        np.testing.assert_array_equal(mc_again[k], mc[k])
    assert np.all(mc["success"])


def test_another_process_gives_bitwise_identical_results(tmp_path, reference):
    sim, mc = reference
    out = in_subprocess(tmp_path)
    assert int(out["devices"]) == 1
    for k in sim:
        np.testing.assert_array_equal(out["sim_" + k], sim[k])
    for k in mc:
        np.testing.assert_array_equal(out["mc_" + k], mc[k])


def test_seed_matters(reference):
    _, mc = reference
    cfg = mj.Config.from_dict(CFG)
    g, v = cfg.build()
    other = run_study(g, v, [150.0], N_RUNS, cfg.profile_generator(150.0), seed=12, tail_s=cfg.tail_s,
                      solver=cfg.solver(), chunk_size=N_RUNS, progress=False)
    assert not np.allclose(other.runs["ride_index"], mc["ride_index"], rtol=1e-3)


def test_chunk_size_changes_nothing_beyond_tolerance(reference):
    _, mc = reference
    pieces = study(2)  # chunks of 2, 2, 1 (the last padded)
    for k in mc:
        np.testing.assert_allclose(pieces[k].astype(float), mc[k].astype(float), rtol=CROSS_RTOL, atol=0)


def test_device_count_changes_nothing_beyond_tolerance(tmp_path, reference):
    """Two host devices, chunks of 3 rounded up to 4 (two per device) over 5 runs: the
    last chunk is padded and split."""
    _, mc = reference
    out = in_subprocess(tmp_path, devices=2, with_sim=False, chunk=3)
    assert int(out["devices"]) == 2
    for k in mc:
        np.testing.assert_allclose(out["mc_" + k].astype(float), mc[k].astype(float), rtol=CROSS_RTOL, atol=0)


def test_sweep_is_bitwise_repeatable_and_chunk_independent():
    g, car = mj.paper_guideway(2, 2), mj.paper_car()
    solver = mj.SolverConfig(rtol=1e-8, atol=1e-12, n_save=201)
    kw = dict(tail_s=0.1, solver=solver)
    a = mj.speed_sweep(g, car, [80.0, 120.0, 160.0], chunk_size=2, **kw)
    b = mj.speed_sweep(g, car, [80.0, 120.0, 160.0], chunk_size=2, **kw)
    c = mj.speed_sweep(g, car, [80.0, 120.0, 160.0], chunk_size=1, **kw)
    for k in ("max_deflection_m", "daf", "car_body_accel_peak_g"):
        np.testing.assert_array_equal(a[k], b[k])
        np.testing.assert_allclose(c[k], a[k], rtol=CROSS_RTOL, atol=0)
    assert json.dumps(a["success"].tolist()) == "[true, true, true]"
