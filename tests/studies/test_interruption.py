"""Interruption and provenance: sweeps write each finished chunk atomically and
resume to the numbers of an uninterrupted sweep without recomputing a finished
chunk (also after SIGKILL); every output file says what produced it.

(The Monte Carlo SIGKILL-and-resume test is ``test_cli_kill_and_resume`` in
test_montecarlo.py.)
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time

import jax
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.io import files as _io
from maglev_jax.cli import main

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("studies_test_interruption")

BEAM = mj.single_span(24.768, 35.6841e9, 0.5432, 3470.9, 0.0, 2)
FORCE = mj.MovingForces([1e5, 1e5], [0.0, 6.0])
SOLVER = mj.SolverConfig(rtol=1e-8, atol=1e-12, n_save=101)
SPEEDS = [40.0, 60.0, 80.0, 100.0, 120.0]
FIELDS = ("max_deflection_m", "static_deflection_m", "daf", "car_body_accel_peak_g", "success")


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def sweep(**kw):
    return mj.speed_sweep(BEAM, FORCE, SPEEDS, tail_s=0.1, solver=SOLVER, chunk_size=2, **kw)


@pytest.fixture(scope="module")
def uninterrupted():
    return sweep()


def test_sweep_resume_equals_uninterrupted(tmp_path, uninterrupted):
    out = tmp_path / "sw"
    part = sweep(out_dir=out, max_chunks=1, identity={"case": "two forces"})
    assert part["n_computed_chunks"] == 1 and not part["complete"]
    assert not part["success"][2:].any() and np.isnan(part["max_deflection_m"][2:]).all()
    first = sorted(out.glob("sweep_c*.npz"))
    assert [p.name for p in first] == ["sweep_c0000.npz"]
    before = (first[0].stat().st_mtime_ns, digest(first[0]))
    with pytest.raises(ValueError, match="--resume"):
        sweep(out_dir=out, identity={"case": "two forces"})
    with pytest.raises(ValueError, match="different sweep"):
        sweep(out_dir=out, resume=True, identity={"case": "another"})
    done = sweep(out_dir=out, resume=True, identity={"case": "two forces"})
    assert done["complete"] and done["n_computed_chunks"] == 2  # 3 chunks of 2, 2, 1 speeds; one on disk
    assert (first[0].stat().st_mtime_ns, digest(first[0])) == before
    for k in FIELDS:
        np.testing.assert_array_equal(done[k], uninterrupted[k])
    # resuming a finished sweep computes nothing and changes nothing
    again = sweep(out_dir=out, resume=True, identity={"case": "two forces"})
    assert again["n_computed_chunks"] == 0
    for k in FIELDS:
        np.testing.assert_array_equal(again[k], uninterrupted[k])


def test_a_leftover_temporary_file_does_not_break_resume(tmp_path, uninterrupted):
    out = tmp_path / "sw"
    sweep(out_dir=out, max_chunks=1)
    (out / ".sweep_c0001.npz.abc123.tmp").write_bytes(b"half a file")  # as a kill mid-write leaves it
    done = sweep(out_dir=out, resume=True)
    assert done["n_computed_chunks"] == 2
    np.testing.assert_array_equal(done["max_deflection_m"], uninterrupted["max_deflection_m"])


def test_chunks_do_not_change_the_sweep_beyond_vectorisation_round_off(uninterrupted):
    whole = mj.speed_sweep(BEAM, FORCE, SPEEDS, tail_s=0.1, solver=SOLVER)
    for k in ("max_deflection_m", "daf"):
        np.testing.assert_allclose(whole[k], uninterrupted[k], rtol=1e-6, atol=0)


def test_atomic_write_keeps_the_old_file_when_interrupted(tmp_path, monkeypatch):
    target = tmp_path / "f.json"
    _io.atomic_write_json(target, {"v": 1})

    def boom(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        _io.atomic_write_json(target, {"v": 2})
    monkeypatch.undo()
    assert json.loads(target.read_text()) == {"v": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.json"]  # no temporary file left


# ---------------------------------------------------------------------------
# SIGKILL a running CLI sweep, resume it
# ---------------------------------------------------------------------------
PARAMS = """
[guideway]
n_modes = 4
[simulation]
tail_s = 0.2
n_save = 401
rtol = 1e-10
atol = 1e-14
"""


def test_cli_sweep_kill_and_resume(tmp_path, capsys):
    """SIGKILL a sweep after its first chunk; ``--resume`` recomputes only the missing
    chunks and ends with the numbers of an uninterrupted sweep."""
    params = tmp_path / "p.toml"
    params.write_text(PARAMS)
    out = tmp_path / "sw"
    args = ["sweep", "--params", str(params), "--spans", "2", "--speeds", "60:160:20", "--chunk-size", "1",
            "--json"]
    proc = subprocess.Popen([sys.executable, "-m", "maglev_jax.cli", *args, "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and not list(out.glob("sweep_2span_c*.npz")) and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    saved = sorted(out.glob("sweep_2span_c*.npz"))
    assert 1 <= len(saved) < 6, "the sweep should be killed part-way"
    assert not (out / "sweep.json").exists()
    stamps = {p.name: (p.stat().st_mtime_ns, digest(p)) for p in saved}
    assert main(args + ["--out", str(out), "--resume"]) == 0
    resumed = json.loads(capsys.readouterr().out)
    assert resumed["n_computed_chunks"] == 6 - len(saved)
    for p in saved:
        assert (p.stat().st_mtime_ns, digest(p)) == stamps[p.name]
    assert main(args) == 0  # uninterrupted, no files
    whole = json.loads(capsys.readouterr().out)
    assert resumed["per_spans"] == whole["per_spans"]
    assert json.loads((out / "sweep.json").read_text())["per_spans"] == whole["per_spans"]


# ---------------------------------------------------------------------------
# provenance in every output file
# ---------------------------------------------------------------------------
def check_metadata(meta, parameters=None, seed=None):
    for key in ("maglev_jax_version", "jax_version", "diffrax_version", "created", "parameters", "seed"):
        assert key in meta, key
    assert meta["maglev_jax_version"] == mj.__version__
    assert meta["jax_version"] == jax.__version__
    import diffrax

    assert meta["diffrax_version"] == diffrax.__version__
    assert meta["created"][:2] == "20" and "T" in meta["created"]
    if parameters is not None:
        assert meta["parameters"] == json.loads(json.dumps(parameters))
    assert meta["seed"] == seed


def npz_metadata(path):
    with np.load(path) as z:
        return json.loads(str(z["metadata"]))


def test_simulate_files_carry_metadata(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text('[guideway]\nn_modes = 2\n[simulation]\ntail_s = 0.1\nn_save = 101\n'
                 '[roughness]\nmodel = "power-law"\nwavelength_min = 2.0\nseed = 7\n')
    out = tmp_path / "o"
    assert main(["simulate", "--params", str(p), "--json", "--out", str(out)]) == 0
    cfg = mj.load_config(p)
    summary = json.loads((out / "summary.json").read_text())
    check_metadata(summary["metadata"], cfg.data, seed=7)
    check_metadata(npz_metadata(out / "response.npz"), cfg.data, seed=7)
    assert summary == json.loads(capsys.readouterr().out)


def test_montecarlo_files_carry_metadata(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text("[guideway]\nn_modes = 2\n[simulation]\ntail_s = 0.1\nn_save = 101\nrtol = 1e-6\natol = 1e-10\n"
                 "[roughness]\nwavelength_min = 2.0\nwavelength_max = 50.0\nseed = 3\n")
    out = tmp_path / "mc"
    assert main(["montecarlo", "--params", str(p), "--speeds", "150", "--realizations", "2", "--out", str(out),
                 "--json"]) == 0
    capsys.readouterr()
    cfg = mj.load_config(p)
    res = json.loads((out / "results.json").read_text())
    check_metadata(res["metadata"], cfg.data, seed=3)
    check_metadata(npz_metadata(out / "runs.npz"), cfg.data, seed=3)
    study = json.loads((out / "study.json").read_text())
    assert study["identity"]["parameters"] == json.loads(json.dumps(cfg.data)) and study["identity"]["seed"] == 3
    check_metadata(study["metadata"], seed=3)


def test_sweep_files_carry_metadata(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text('[vehicle]\ntype = "moving-force"\nloads = [1e5]\noffsets = [0.0]\n[guideway]\nn_modes = 2\n'
                 "[simulation]\ntail_s = 0.1\nn_save = 101\n")
    out = tmp_path / "sw"
    assert main(["sweep", "--params", str(p), "--spans", "1", "--speeds", "50,100", "--out", str(out)]) == 0
    capsys.readouterr()
    js = json.loads((out / "sweep.json").read_text())
    check_metadata(js["metadata"], mj.load_config(p).data)
    progress = json.loads((out / "sweep_1span_progress.json").read_text())
    assert progress["identity"]["parameters"]["guideway"]["n_spans"] == 1
    check_metadata(progress["metadata"])
