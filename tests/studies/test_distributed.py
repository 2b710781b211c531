"""Monte Carlo studies over several processes (``jax.distributed``, gloo on CPU).

Two ``maglev-jax montecarlo`` processes on localhost share a study: each chunk is
split over the devices of both, every process gets every run and prints the same
JSON, process 0 alone writes ``--out``. Process 1 is SIGKILLed once the first speed's
chunks are saved and the study is resumed on both: only the missing chunks are
computed, and the runs equal a single-process study's bit for bit where the per-device batch
is the same (chunks of 4 on 2 processes of one device, chunks of 2 on one device),
and to 1e-6 relative at the same chunk size (chunks of 4 on one device; the fast
engine gives bit-identical numbers there too, but only the tolerance is promised).
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import subprocess
import sys
import time

import jax
import numpy as np
import pytest

from maglev_jax.cli import main
from maglev_jax.studies import distributed as dist

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("studies_test_distributed")

PARAMS = """
[guideway]
n_spans = 1
n_modes = 2
[simulation]
tail_s = 0.0
[roughness]
model = "power-law"
wavelength_min = 5.0
wavelength_max = 50.0
"""
STUDY = ["montecarlo", "--speeds", "100,150", "--realizations", "8", "--json"]
N_CHUNKS = 4  # 2 speeds x 8 realizations in chunks of 4
TIMEOUT_S = 300
VOLATILE = ("wall_s", "metadata")  # timing and provenance: may differ between the processes
FIELDS = ("max_deflection_m", "car_body_accel_rms_m_s2", "car_body_accel_peak_g", "ride_index", "success")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def digest(path):
    return path.stat().st_mtime_ns, hashlib.sha256(path.read_bytes()).hexdigest()


def launch(tmp_path, *extra, tag):
    """Both processes of a 2-process study: process 0 writes ``A``, process 1 is given
    ``B`` (which it must leave alone); the same flags otherwise."""
    env = dict(os.environ)  # one CPU device per process; the session's other XLA options kept
    env["XLA_FLAGS"] = " ".join(f for f in env.get("XLA_FLAGS", "").split() if "device_count" not in f)
    env["JAX_PLATFORMS"] = "cpu"
    port = free_port()
    procs = []
    for i, out in enumerate(("A", "B")):
        argv = [sys.executable, "-m", "maglev_jax.cli", *STUDY, "--params", str(tmp_path / "p.toml"),
                "--chunk-size", "4", "--out", str(tmp_path / out), *extra,
                "--coordinator", f"127.0.0.1:{port}", "--num-processes", "2", "--process-id", str(i)]
        with open(tmp_path / f"{tag}{i}.out", "w") as o, open(tmp_path / f"{tag}{i}.err", "w") as e:
            procs.append(subprocess.Popen(argv, stdout=o, stderr=e, env=env))
    return procs


def finish(procs, tmp_path, tag):
    """Wait for both processes (killed on a timeout); their JSON outputs."""
    try:
        rcs = [p.wait(timeout=TIMEOUT_S) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    for i, rc in enumerate(rcs):
        assert rc == 0, f"process {i} exited {rc}: {(tmp_path / f'{tag}{i}.err').read_text()[-3000:]}"
    return [json.loads((tmp_path / f"{tag}{i}.out").read_text()) for i in range(len(procs))]


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    """Single-process studies (one CPU device, in this process): both speeds in chunks
    of 2 (the 2-process per-device batch), and 150 m/s in chunks of 4 (the 2-process
    chunk size)."""
    tmp = tmp_path_factory.mktemp("single")
    (tmp / "p.toml").write_text(PARAMS)
    out = {}
    for name, speeds, chunk in (("batch", "100,150", "2"), ("chunk", "150", "4")):
        assert main(["montecarlo", "--speeds", speeds, *STUDY[3:], "--params", str(tmp / "p.toml"),
                     "--chunk-size", chunk, "--out", str(tmp / name)]) == 0
        with np.load(tmp / name / "runs.npz") as z:
            out[name] = {k: z[k] for k in FIELDS}
    return out


def test_two_processes_kill_resume_and_match_one_process(tmp_path, single):
    (tmp_path / "p.toml").write_text(PARAMS)
    a, b = tmp_path / "A", tmp_path / "B"
    # 1. SIGKILL process 1 once process 0 has saved the first speed's chunks (the second
    #    speed's still need their step maps compiled, seconds); the survivor would stop at
    #    the heartbeat timeout, the test stops it at once
    procs = launch(tmp_path, tag="kill")
    deadline = time.time() + TIMEOUT_S
    while time.time() < deadline and len(list(a.glob("chunk_*.npz"))) < N_CHUNKS // 2 \
            and all(p.poll() is None for p in procs):
        time.sleep(0.01)
    procs[1].send_signal(signal.SIGKILL)
    procs[1].wait()
    try:
        procs[0].wait(timeout=2)
    except subprocess.TimeoutExpired:
        procs[0].send_signal(signal.SIGKILL)
        procs[0].wait()
    saved = sorted(a.glob("chunk_*.npz"))
    assert 1 <= len(saved) < N_CHUNKS, (len(saved), (tmp_path / "kill0.err").read_text()[-3000:])
    assert not (a / "results.json").exists() and not b.exists()
    stamps = {p.name: digest(p) for p in saved}

    # 2. resume on both processes: only the missing chunks are computed
    j0, j1 = finish(launch(tmp_path, "--resume", tag="resume"), tmp_path, "resume")
    assert {k: v for k, v in j0.items() if k not in VOLATILE} == {k: v for k, v in j1.items() if k not in VOLATILE}
    assert j0["n_computed_chunks"] == N_CHUNKS - len(saved)
    assert j0["metadata"]["processes"] == j1["metadata"]["processes"] == 2
    assert {p.name: digest(p) for p in saved} == stamps  # finished chunks untouched
    assert len(list(a.glob("chunk_*.npz"))) == N_CHUNKS
    assert not b.exists(), "process 1 must not write --out"
    assert json.loads((a / "results.json").read_text())["per_speed"] == j0["per_speed"]

    # 3. against one process: bit-identical at the same per-device batch (2 runs),
    #    to 1e-6 relative at the same chunk size (4 runs on one device)
    with np.load(a / "runs.npz") as z:
        runs = {k: z[k] for k in FIELDS}
    for k in FIELDS:
        np.testing.assert_array_equal(runs[k], single["batch"][k], err_msg=k)
        np.testing.assert_allclose(runs[k][1:].astype(float), single["chunk"][k].astype(float), rtol=1e-6, atol=0,
                                   err_msg=k)
    assert np.all(runs["success"]) and runs["max_deflection_m"].shape == (2, 8, 1)
    assert np.std(runs["ride_index"][1]) > 0  # 8 different profiles, not one repeated


@pytest.mark.parametrize("argv, needle", [
    (["--coordinator", "127.0.0.1:1234"], "--coordinator, --num-processes and --process-id go together"),
    (["--num-processes", "2", "--process-id", "0"], "missing --coordinator"),
    (["--coordinator", "127.0.0.1:1234", "--num-processes", "2", "--process-id", "2"],
     "--process-id must be from 0 to 1"),
    (["--coordinator", "127.0.0.1:1234", "--num-processes", "2", "--process-id", "-1"],
     "--process-id must be from 0 to 1"),
    (["--coordinator", "127.0.0.1:1234", "--num-processes", "0", "--process-id", "0"],
     "--num-processes must be an integer >= 1"),
    (["--coordinator", "localhost", "--num-processes", "2", "--process-id", "0"],
     "--coordinator must be HOST:PORT with a port from 1 to 65535"),
    (["--coordinator", "localhost:70000", "--num-processes", "2", "--process-id", "0"],
     "--coordinator must be HOST:PORT with a port from 1 to 65535"),
    (["--coordinator", ":1234", "--num-processes", "2", "--process-id", "0"], "--coordinator must be HOST:PORT"),
])
def test_bad_process_flags_exit_2_in_one_line(capsys, argv, needle):
    assert main(["montecarlo", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_joining_after_jax_has_computed_is_an_input_error(capsys):
    jax.devices()  # this process's backend is up: it can no longer join a run
    assert main(["montecarlo", "--coordinator", "127.0.0.1:1234", "--num-processes", "2", "--process-id", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--coordinator 127.0.0.1:1234: could not join the run as process 1 of 2" in err[0]
    assert "must be called before any JAX" in err[0]


def test_process_settings_in_the_api():
    assert dist.check_processes(None, None, None) is None
    assert dist.check_processes("10.0.0.1:8476", 4, 3) == ("10.0.0.1:8476", 4, 3)
    assert dist.parse_coordinator("[::1]:8476") == ("[::1]", 8476)
    with pytest.raises(ValueError, match=r"process_id must be from 0 to 3 \(num_processes - 1\), got 4"):
        dist.check_processes("h:1", 4, 4)
    with pytest.raises(ValueError, match="num_processes must be an integer, got 2.0"):
        dist.check_processes("h:1", 2.0, 0)
    with pytest.raises(ValueError, match="missing num_processes and process_id"):
        dist.initialize("h:1", None, None)


def test_one_process_helpers_are_local():
    """Without ``initialize`` every helper is a plain local call."""
    assert dist.process_count() == 1 and dist.is_leader()
    assert dist.broadcast_json({"a": [1, 2]}) == {"a": [1, 2]}
    x = {"m": np.arange(3.0), "ok": np.array([True, False])}
    got = dist.broadcast_arrays(x)
    assert set(got) == {"m", "ok"} and np.array_equal(got["ok"], x["ok"])
    assert dist.run_on_leader(lambda: 7) == 7
    with pytest.raises(ValueError, match="boom"):
        dist.run_on_leader(lambda: (_ for _ in ()).throw(ValueError("boom")))
    dist.check_same({"a": 1}, "anything")
    host = dist.to_host({"y": jax.numpy.arange(4.0)})
    assert isinstance(host["y"], np.ndarray) and host["y"].tolist() == [0.0, 1.0, 2.0, 3.0]
