"""Session set-up shared by every test process.

One persistent compilation cache for the whole test session: a fresh directory made by
the first process (the xdist controller, or the only process), inherited through the
environment by the workers and by every subprocess the tests start (command-line runs,
notebook kernels, the distributed study's processes), so a program compiled once in the
session is loaded, not compiled again, wherever else it is needed. It starts empty in
every session (nothing carries over between runs of the suite) and is removed at the
end. ``MAGLEV_JAX_TEST_CACHE=off`` runs the suite without it.
"""

import atexit
import os
import shutil
import tempfile

if os.environ.get("MAGLEV_JAX_TEST_CACHE", "") != "off" and "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    _dir = tempfile.mkdtemp(prefix="maglev-jax-test-xla-")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _dir
    os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.2")
    atexit.register(shutil.rmtree, _dir, ignore_errors=True)  # by the process that made it

import maglev_jax  # noqa: E402,F401  (turns on float64)

# the command line does not set a cache of its own in the tests (the session's is in
# JAX_COMPILATION_CACHE_DIR); tests/io/test_compile_cache.py turns it on where it is the subject
os.environ.setdefault("MAGLEV_JAX_CACHE", "off")
