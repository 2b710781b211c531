"""The command line's persistent compilation cache (maglev_jax/io/compile_cache.py):
where it lives, how it is turned off, and that a command run again from a filled cache
gives the same result bit for bit."""

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np

from maglev_jax.io.compile_cache import CACHE_ENV, cache_dir, enable_compilation_cache

COMMAND = [sys.executable, "-m", "maglev_jax.cli", "sweep", "--spans", "1", "--speeds", "100,150", "--json"]


def test_cache_directory_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv(CACHE_ENV, raising=False)
    assert cache_dir() == Path.home() / ".cache" / "maglev-jax" / "xla"
    for off in ("off", "0", "", "OFF", "none"):
        monkeypatch.setenv(CACHE_ENV, off)
        assert cache_dir() is None
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c"


def test_turned_off_leaves_jax_alone(monkeypatch):
    monkeypatch.setenv(CACHE_ENV, "off")
    before = jax.config.jax_compilation_cache_dir
    assert enable_compilation_cache() is None
    assert jax.config.jax_compilation_cache_dir == before


def _run(cache):
    env = dict(os.environ, **{CACHE_ENV: str(cache)})
    env.pop("JAX_COMPILATION_CACHE_DIR", None)  # the test session's own cache (tests/conftest.py)
    out = subprocess.run(COMMAND, capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_a_filled_cache_gives_the_same_sweep(tmp_path):
    cache = tmp_path / "xla"
    first = _run(cache)
    entries = list(cache.iterdir())
    assert entries, "the first run wrote no compiled program"
    second = _run(cache)
    assert len(list(cache.iterdir())) == len(entries)  # nothing compiled again
    a, b = first["per_spans"]["1"]["daf"], second["per_spans"]["1"]["daf"]
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]))
