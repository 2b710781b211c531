"""``maglev-jax simulate|sweep|montecarlo --json``: every number in the JSON equals the
value the public API gives for the same configuration (maglev_jax/cli/__init__.py).

Each command runs in-process (``maglev_jax.cli.main``, stdout captured); the API side
builds the configuration from its own parameter file, in which the command's flags
(``--modes``, ``--speed``, ``--spans``, ``--seed``) are written out as keys, and calls
``mj.load_config(path).build()``, ``mj.simulate``, ``mj.speed_sweep`` and
``mj.run_study`` the way the command documents. The expected JSON is assembled from
those results (peaks, ride index and statistics recomputed with numpy where they are
reductions of the API's arrays), and *every* numeric leaf of the command's JSON must
have an expected value: a number the command adds without a counterpart here fails.
``wall_s`` (a timing) is the only number not compared; it must be a finite positive
number.

Tolerance: 1e-12 relative (integers exactly): the command and the API run the same
code path (the same compiled programs), and the JSON writes floats with ``repr``,
which round-trips exactly.

Settings are small: 2 modes, a 0.1 s tail, roughness wavelengths from 2 m, 2 speeds
and 3 realizations.
"""

from __future__ import annotations

import json
import math

import jax
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.cli import main
from maglev_jax.io.files import json_safe

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("io_test_cli_json_equals_api")

REL = 1e-12
ROUGH = '[roughness]\nmodel = "power-law"\nwavelength_min = 2.0\nseed = {seed}\n'
SIM = "[simulation]\ntail_s = 0.1\n"


def run_json(capsys, *argv):
    """``main(argv)`` in-process: its exit code 0 and the one JSON object on stdout."""
    capsys.readouterr()
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    return json.loads(cap.out)


def numbers(obj, path=()):
    """Every numeric leaf (int or float, not bool) of a JSON value: ``{path: value}``."""
    if isinstance(obj, dict):
        return {p: v for k, val in obj.items() for p, v in numbers(val, path + (str(k),)).items()}
    if isinstance(obj, (list, tuple)):
        return {p: v for i, val in enumerate(obj) for p, v in numbers(val, path + (i,)).items()}
    if isinstance(obj, (int, float)) and not isinstance(obj, bool):
        return {path: obj}
    return {}


def assert_numbers_equal(got: dict, expected: dict, skip=(("wall_s",),)):
    """Every numeric leaf of ``got`` equals ``expected``'s at the same path (ints exactly,
    floats to REL), and neither has a number the other lacks."""
    g, e = numbers(got), numbers(json_safe(expected))
    for p in skip:
        assert p in g and math.isfinite(g[p]) and g[p] > 0, p
        g.pop(p)
    assert set(g) == set(e), (sorted(set(g) - set(e), key=str), sorted(set(e) - set(g), key=str))
    for p, v in g.items():
        if isinstance(v, int) and isinstance(e[p], int):
            assert v == e[p], (p, v, e[p])
        else:
            assert v == pytest.approx(e[p], rel=REL, abs=0.0), (p, v, e[p])


def per_span(values, n):
    return {f"span_{k + 1}": float(values[k]) for k in range(n)}


# --- simulate ---------------------------------------------------------------------------------


def test_simulate_json_equals_the_api(tmp_path, capsys):
    """``simulate --json`` on a rough guideway with flags over the file: speed, span
    count, modes, midspan probes, maximum and static deflection, DAF, the peak car-body,
    car-end and frame accelerations in g, the ride index (eq. 30), the step count and
    the metadata's parameters, against ``mj.simulate`` of the same configuration on
    realization 0 of ``roughness.seed`` (``realization_key(seed, 0)``, the CLI's
    documented profile).

    Would catch a flag that does not reach the run (--modes, --speed), another
    realization than 0 or another seed, probes or spans swapped in the JSON, a peak in
    m/s^2 labelled g, the car-end peak at the CG, a ride index of another window."""
    seed = 3
    params = tmp_path / "cli.toml"
    params.write_text(ROUGH.format(seed=seed) + SIM + "[guideway]\nn_modes = 6\n")
    api_params = tmp_path / "api.toml"  # the flags written out as keys
    api_params.write_text(ROUGH.format(seed=seed) + "[simulation]\ntail_s = 0.1\nspeed = 120.0\n"
                          "[guideway]\nn_modes = 2\nn_spans = 2\n")
    s = run_json(capsys, "simulate", "--params", params, "--modes", 2, "--speed", 120, "--spans", 2, "--json")

    cfg = mj.load_config(api_params)
    g, v = cfg.build()
    solver = cfg.solver()
    profile = cfg.profile_generator()(mj.realization_key(seed, 0))
    run = jax.jit(lambda g, v, V, tail, prof: mj.simulate(g, v, V, tail_s=tail, probes=None, solver=solver,
                                                          irregularity=prof))
    r = jax.device_get(mj.ensure_success(run(g, v, cfg.speed, cfg.tail_s, profile)))
    n = 2
    expected = {
        "speed_m_s": 120.0, "n_spans": 2, "n_modes": 2,
        "probes_m": per_span(np.asarray(g.midspans()), n),
        "max_deflection_m": per_span(np.asarray(r.max_deflection()), n),
        "static_deflection_m": per_span(np.asarray(r.static_deflection), n),
        "daf": per_span(np.asarray(r.max_deflection()) / np.asarray(r.static_deflection), n),
        "car_body_accel_peak_g": float(np.max(np.abs(r.car_body_accel)) / mj.G),
        "car_end_accel_peak_g": float(np.max(np.abs(r.car_end_accel)) / mj.G),
        "frame_accel_peak_g": float(np.max(np.abs(r.frame_accel)) / mj.G),
        "ride_index": float(mj.ride_index(r)),
        "n_steps": int(r.n_steps),
        "metadata": {"parameters": cfg.data, "seed": seed},
    }
    assert s["vehicle_type"] == "maglev-car" and s["rigid"] is False
    assert_numbers_equal(s, expected)
    # the physics the numbers carry: the DAF is the max over the static deflection at each probe
    for k in ("span_1", "span_2"):
        assert s["daf"][k] == pytest.approx(s["max_deflection_m"][k] / s["static_deflection_m"][k], rel=1e-12)


# --- sweep ------------------------------------------------------------------------------------


def test_sweep_json_equals_the_api(tmp_path, capsys):
    """``sweep --json --spans 1,2 --speeds 100,150`` on the fast engine (the default for
    the linear car): per span count, per probe and per speed, the maximum and static
    deflection and the DAF, the peak car-body acceleration in g, the chunk size and
    counts, against ``mj.speed_sweep`` of each span count's configuration (built from a
    file with ``guideway.n_spans`` set) with the command's tail, solver and engine.

    Would catch the results of one span count filed under the other, speeds or probes
    out of order, a DAF not equal to max/static of the same probe, or the file's keys
    (modes, tail) not reaching the sweep."""
    text = SIM + "[guideway]\nn_modes = 2\n"
    params = tmp_path / "sweep.toml"
    params.write_text(text)
    speeds = [100.0, 150.0]
    s = run_json(capsys, "sweep", "--params", params, "--spans", "1,2", "--speeds", "100,150", "--json")

    per_spans, n_chunks, size = {}, 0, None
    for n in (1, 2):
        p = tmp_path / f"sweep_{n}.toml"
        p.write_text(text.replace("[guideway]\n", f"[guideway]\nn_spans = {n}\n"))
        cfg = mj.load_config(p)
        g, v = cfg.build()
        res = mj.speed_sweep(g, v, speeds, tail_s=cfg.tail_s, solver=cfg.solver(max(speeds)), engine="fast")
        assert res["engine"] == "fast" and bool(np.all(res["success"]))
        n_chunks += res["n_computed_chunks"]
        size = res["chunk_size"]
        per_spans[str(n)] = {
            "speeds_m_s": speeds,
            **{key: {f"span_{k + 1}": [float(x) for x in res[key][:, k]] for k in range(n)}
               for key in ("max_deflection_m", "static_deflection_m", "daf")},
            "car_body_accel_peak_g": [float(x) for x in res["car_body_accel_peak_g"]],
            "failed_speeds_m_s": [],
        }
        np.testing.assert_allclose(res["daf"], res["max_deflection_m"] / res["static_deflection_m"], rtol=1e-15)
    cfg = mj.load_config(params)
    expected = {"speeds_m_s": speeds, "chunk_size": size, "per_spans": per_spans, "n_computed_chunks": n_chunks,
                "failed_speeds_m_s": {},
                "metadata": {"parameters": cfg.data, "speeds_m_s": speeds, "spans": [1, 2], "chunk_size": size}}
    assert s["engine"] == "fast"
    assert all(s["per_spans"][n]["success"] == [True, True] for n in ("1", "2"))
    assert_numbers_equal(s, expected)


# --- montecarlo -------------------------------------------------------------------------------


def stats(v):
    """The CLI's statistics of one metric over the runs, recomputed with numpy."""
    v = np.asarray(v, float)
    return {"mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)), "p5": float(np.percentile(v, 5)),
            "p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95))}


def test_montecarlo_json_equals_the_api(tmp_path, capsys):
    """``montecarlo --json --speeds 120,150 --realizations 3 --seed 5`` (fast engine):
    per speed the run counts and, per metric (max deflection per midspan, RMS and peak
    car-body acceleration, ride index), mean, std (ddof 1), 5/50/95th percentiles, the
    seed and roughness keys, against ``mj.run_study`` with the command's generator,
    tail, solver and chunk size, its per-run metrics reduced here with numpy.

    Would catch the statistics of one speed filed under the other, realizations drawn
    from another seed than --seed, a population std (ddof 0) or a wrong percentile,
    probe names mapped to the wrong probe, or failed runs averaged in."""
    text = SIM + "[guideway]\nn_modes = 2\n"
    params = tmp_path / "mc.toml"
    params.write_text(ROUGH.format(seed=0) + text)
    api_params = tmp_path / "mc_api.toml"
    api_params.write_text(ROUGH.format(seed=5) + text)
    speeds, n_real, seed = [120.0, 150.0], 3, 5
    s = run_json(capsys, "montecarlo", "--params", params, "--speeds", "120,150", "--realizations", n_real,
                 "--seed", seed, "--json")

    cfg = mj.load_config(api_params)
    g, v = cfg.build()
    res = mj.run_study(g, v, speeds, n_real, cfg.profile_generator(max(speeds)), seed=seed, tail_s=cfg.tail_s,
                       probes=cfg.probes, solver=cfg.solver(max(speeds)), chunk_size=256, engine="fast",
                       progress=False)
    runs = res.runs
    assert np.all(runs["success"])
    per_speed = []
    for i, V in enumerate(speeds):
        per_speed.append({
            "speed_m_s": V, "n_runs": n_real, "n_failed": 0, "failed_realizations": [],
            "max_deflection_m": {f"span_{k + 1}": stats(runs["max_deflection_m"][i, :, k]) for k in range(2)},
            **{m: stats(runs[m][i]) for m in ("car_body_accel_rms_m_s2", "car_body_accel_peak_g", "ride_index")},
        })
    rough = {k: val for k, val in cfg.data["roughness"].items() if val is not None}
    expected = {"speeds_m_s": speeds, "n_realizations": n_real, "seed": seed, "roughness": rough,
                "n_computed_chunks": res.n_computed_chunks, "per_speed": per_speed, "n_failed": 0,
                "metadata": {"parameters": cfg.data, "seed": seed, "speeds_m_s": speeds, "n_realizations": n_real,
                             "chunk_size": 256, "processes": 1}}
    assert s["engine"] == "fast" and s["roughness"]["model"] == "power-law"
    assert_numbers_equal(s, expected)
    # and the per-run metrics behind the statistics are those of the API's own summary
    for i in range(len(speeds)):
        assert res.stats[i]["ride_index"]["mean"] == pytest.approx(s["per_speed"][i]["ride_index"]["mean"], rel=REL)
