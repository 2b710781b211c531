"""Monte Carlo study: determinism, chunking, resume after SIGKILL, sharding, failures."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.cli import main
from maglev_jax.studies.montecarlo import run_study, summarize

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("studies_test_montecarlo")

SMALL = {
    "guideway": {"n_modes": 2},
    "simulation": {"tail_s": 0.1, "n_save": 201, "rtol": 1e-8, "atol": 1e-12},
    "roughness": {"model": "power-law", "wavelength_min": 2.0, "wavelength_max": 50.0},
}
SPEEDS = [100.0, 150.0]


def small_study(n=6, chunk=3, seed=0, **kw):
    cfg = mj.Config.from_dict(SMALL)
    g, v = cfg.build()
    gen = cfg.profile_generator(max(SPEEDS))
    return run_study(g, v, SPEEDS, n, gen, seed=seed, tail_s=cfg.tail_s, solver=cfg.solver(), chunk_size=chunk,
                     progress=False, **kw)


@pytest.fixture(scope="module")
def reference_study():
    return small_study(n=6, chunk=3)


def test_statistics_shape_and_sanity(reference_study):
    res = reference_study
    assert res.runs["max_deflection_m"].shape == (2, 6, 2)
    assert res.runs["ride_index"].shape == (2, 6)
    assert np.all(res.runs["success"])
    for e in res.stats:
        assert e["n_failed"] == 0 and e["n_runs"] == 6
        assert 1e-3 < e["max_deflection_m"]["probe_1"]["mean"] < 2e-2
        assert e["car_body_accel_rms_m_s2"]["mean"] > 0
        assert e["car_body_accel_rms_m_s2"]["p5"] <= e["car_body_accel_rms_m_s2"]["p95"]


def test_determinism_by_seed(reference_study):
    again = small_study(n=6, chunk=3)
    for k, v in reference_study.runs.items():
        np.testing.assert_array_equal(v, again.runs[k])
    other = small_study(n=6, chunk=3, seed=1)
    assert not np.allclose(other.runs["car_body_accel_rms_m_s2"], reference_study.runs["car_body_accel_rms_m_s2"])


# Runs do not depend on which other runs share their batch, except through the last
# bits of XLA's vectorised transcendental functions, which the adaptive step control
# can turn into differences of the order of the solver tolerance (rtol = 1e-8 here).
BATCH_RTOL = 1e-6


def test_chunked_equals_unchunked(reference_study):
    whole = small_study(n=6, chunk=6)
    for k, v in reference_study.runs.items():
        np.testing.assert_allclose(whole.runs[k], v, rtol=BATCH_RTOL, atol=0)


def test_resume_equals_uninterrupted(tmp_path, reference_study):
    out = tmp_path / "mc"
    part = small_study(n=6, chunk=3, out_dir=out, max_chunks=1)
    assert part.stats is None and part.n_computed_chunks == 1
    first = sorted(out.glob("chunk_*.npz"))
    assert len(first) == 1
    stamp = first[0].stat().st_mtime_ns
    with pytest.raises(ValueError, match="--resume"):
        small_study(n=6, chunk=3, out_dir=out)
    done = small_study(n=6, chunk=3, out_dir=out, resume=True)
    assert done.n_computed_chunks == 3  # 4 chunks in all, one already on disk
    assert first[0].stat().st_mtime_ns == stamp
    for k, v in reference_study.runs.items():
        np.testing.assert_array_equal(done.runs[k], v)
    with pytest.raises(ValueError, match="different study"):
        small_study(n=7, chunk=3, out_dir=out, resume=True)


def test_failed_runs_are_counted_and_excluded():
    runs = {
        "max_deflection_m": np.array([[[1.0], [2.0], [np.inf], [3.0]]]),
        "car_body_accel_rms_m_s2": np.array([[0.1, 0.2, np.nan, 0.3]]),
        "car_body_accel_peak_g": np.array([[0.01, 0.02, 0.5, 0.03]]),
        "ride_index": np.array([[1.0, 2.0, 3.0, 100.0]]),
        "success": np.array([[True, True, True, False]]),
    }
    (e,) = summarize(runs, [150.0], ["span_1"])
    assert e["n_failed"] == 2 and e["n_runs"] == 4
    assert e["max_deflection_m"]["span_1"]["mean"] == pytest.approx(1.5)
    assert e["ride_index"]["mean"] == pytest.approx(1.5)
    assert all(np.isfinite(v) for v in e["car_body_accel_peak_g"].values())


def test_solver_failures_in_a_batch_are_flagged_not_averaged():
    cfg = mj.Config.from_dict({**SMALL, "simulation": {**SMALL["simulation"], "max_steps": 20}})
    g, v = cfg.build()
    res = run_study(g, v, [150.0], 3, cfg.profile_generator(150.0), tail_s=cfg.tail_s, solver=cfg.solver(),
                    chunk_size=3, progress=False, engine="diffrax")
    assert not np.any(res.runs["success"])
    assert res.stats[0]["n_failed"] == 3
    assert res.stats[0]["ride_index"] is None


def test_rigid_guideway_keeps_the_track_length():
    beam = mj.Config.from_dict({}).guideway()
    rigid = mj.Config.from_dict({"guideway": {"rigid": True}}).guideway()
    car = mj.paper_car()
    assert float(mj.window(rigid, car, 150.0)) == pytest.approx(float(mj.window(beam, car, 150.0)))


SCRIPT = textwrap.dedent("""
    import json, sys
    import jax, numpy as np
    import maglev_jax as mj
    from maglev_jax.studies.montecarlo import run_study
    cfg = mj.Config.from_dict(json.loads(sys.argv[1]))
    g, v = cfg.build()
    res = run_study(g, v, [100.0, 150.0], 6, cfg.profile_generator(150.0), tail_s=cfg.tail_s,
                    solver=cfg.solver(), chunk_size=4, progress=False)
    print(json.dumps({"devices": len(jax.devices()),
                      "runs": {k: np.asarray(x, float).tolist() for k, x in res.runs.items()}}))
""")


def test_sharded_equals_single_device(reference_study):
    env = dict(os.environ, JAX_PLATFORMS="cpu",
               XLA_FLAGS=f"{os.environ.get('XLA_FLAGS', '')} --xla_force_host_platform_device_count=2".strip())
    p = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(SMALL)], capture_output=True, text=True, env=env,
                       timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["devices"] == 2
    for k, v in reference_study.runs.items():
        np.testing.assert_allclose(np.asarray(out["runs"][k], float), v.astype(float), rtol=BATCH_RTOL, atol=0)


def test_cli_kill_and_resume(tmp_path, reference_study):
    """SIGKILL a running study after its first chunk, resume it, and get the results of
    an uninterrupted run without recomputing the finished chunk."""
    params = tmp_path / "p.toml"
    params.write_text(textwrap.dedent("""
        [guideway]
        n_modes = 2
        [simulation]
        tail_s = 0.1
        n_save = 201
        rtol = 1e-8
        atol = 1e-12
        [roughness]
        model = "power-law"
        wavelength_min = 2.0
        wavelength_max = 50.0
    """))
    out = tmp_path / "mc"
    args = ["montecarlo", "--params", str(params), "--speeds", "100,150", "--realizations", "6",
            "--chunk-size", "3", "--out", str(out), "--json"]
    proc = subprocess.Popen([sys.executable, "-m", "maglev_jax.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    deadline = time.time() + 300
    while time.time() < deadline and not list(out.glob("chunk_*.npz")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    saved = sorted(out.glob("chunk_*.npz"))
    assert 1 <= len(saved) < 4, "the study should be killed part-way"
    assert not (out / "results.json").exists()
    stamps = {p.name: (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest()) for p in saved}
    assert main(args + ["--resume"]) == 0
    # no finished chunk was recomputed: the resumed study computed only the missing ones,
    # and the files on disk are untouched
    assert json.loads((out / "results.json").read_text())["n_computed_chunks"] == 4 - len(saved)
    for p in saved:
        assert (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest()) == stamps[p.name]
    with np.load(out / "runs.npz") as z:
        for k, v in reference_study.runs.items():
            np.testing.assert_array_equal(z[k], v)


def test_cli_montecarlo_json(tmp_path, capsys):
    params = tmp_path / "p.toml"
    params.write_text("[guideway]\nn_modes = 2\n[simulation]\ntail_s = 0.1\nn_save = 201\nrtol = 1e-6\n"
                      "atol = 1e-10\n[roughness]\nwavelength_min = 2.0\nwavelength_max = 50.0\n")
    assert main(["montecarlo", "--params", str(params), "--speeds", "150", "--realizations", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    (e,) = out["per_speed"]
    assert e["n_failed"] == 0
    for key in ("car_body_accel_rms_m_s2", "car_body_accel_peak_g", "ride_index"):
        assert set(e[key]) >= {"mean", "std", "p95"}
    assert set(e["max_deflection_m"]) == {"span_1", "span_2"}


@pytest.mark.parametrize("argv, needle", [
    (["--realizations", "0"], "--realizations"),
    (["--speeds", "100,-5"], "--speeds"),
    (["--speeds", "abc"], "--speeds"),
    (["--resume"], "--out"),
])
def test_cli_montecarlo_bad_input(capsys, argv, needle):
    assert main(["montecarlo", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_histories_only_when_asked():
    res = small_study(n=2, chunk=2, histories=True, engine="diffrax")
    assert res.runs["car_body_accel"].shape == (2, 2, 201, 1)
    assert res.runs["deflection"].shape == (2, 2, 201, 2)
    np.testing.assert_allclose(res.runs["ride_index"], small_study(n=2, chunk=2, engine="diffrax").runs["ride_index"],
                               rtol=1e-12)


def test_fast_engine_refuses_an_unstable_step():
    """With the explicit RK6, a step beyond the stability bound of the top beam mode
    is an input error naming engine.dx and its allowed range, before anything runs
    (the default A-stable gl6 has no such bound)."""
    cfg = mj.Config.from_dict(SMALL)
    g, v = cfg.build()
    with pytest.raises(ValueError, match=r"engine.dx gives .* needs <= 0.5 \(dx <= "):
        run_study(g, v, [150.0], 3, cfg.profile_generator(150.0), tail_s=cfg.tail_s, chunk_size=3, progress=False,
                  engine="fast", dx=6.192, method="rk6")


def test_fast_and_diffrax_engines_agree_statistically():
    """Different profile families (periodic FFT vs Hermite-sampled spectral), same
    spectrum: the means of 24 runs agree within their standard errors (4 sigma)."""
    res = {e: small_study(n=24, chunk=24, engine=e) for e in ("fast", "diffrax")}
    for k in ("car_body_accel_rms_m_s2", "ride_index"):
        a, b = (res[e].runs[k][1] for e in ("fast", "diffrax"))
        se = np.hypot(a.std(ddof=1), b.std(ddof=1)) / np.sqrt(a.size)
        assert abs(a.mean() - b.mean()) < 4 * se, (k, a.mean(), b.mean(), se)
