"""Session set-up shared by every test process.

One persistent compilation cache for the whole test session: a fresh directory made by
the first process (the xdist controller, or the only process), inherited through the
environment by the workers and by every subprocess the tests start (command-line runs,
notebook kernels, the distributed study's processes), so a program compiled once in the
session is loaded, not compiled again, wherever else it is needed. It starts empty in
every session (nothing carries over between runs of the suite) and is removed at the
end. ``MAGLEV_JAX_TEST_CACHE=off`` runs the suite without it.

XLA's CPU options for every program of the session, through ``XLA_FLAGS`` (inherited by
the subprocesses too): no fusion emitters, LLVM optimisation level 0. The suite's
programs are many and short-lived, so their compilation, not their run, is what the
suite waits for; level 0 compiles them faster and runs them slower (the paper car's
adaptive gradient: run 0.22 -> 0.33 s), with results equal to the tests' tolerances.
The fast engine's programs keep the library's own options
(:data:`maglev_jax.solvers.fast.CPU_OPTIONS`, level 1, set per program), and so do the
few run-heavy programs that a test compiles itself (``compiler_options=`` of their
``jax.jit``). Measured on the 2-core machine, the whole suite on two workers, the same
day: 946.7 s with level 1 for every program, 843.5 s with level 0 (level 1 against XLA's
defaults had taken ``tests/solvers/test_convergence.py`` with ``tests/model/test_vehicle.py``
from 83.6 to 64.8 s CPU).
``MAGLEV_JAX_TEST_XLA=default`` runs the suite with XLA's defaults.

One OpenBLAS thread per process (``OPENBLAS_NUM_THREADS=1``, inherited by the
subprocesses; the libraries already loaded are set too): the suite's processes fill
both cores, and the LAPACK calls of the step-map build and the eigenvalue analyses are
small, so OpenBLAS's extra threads only wait for work and take CPU from the other
process. ``MAGLEV_JAX_TEST_BLAS=default`` keeps OpenBLAS's own thread count.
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

if os.environ.get("MAGLEV_JAX_TEST_XLA", "") != "default":
    _opts = "--xla_cpu_use_fusion_emitters=false --xla_backend_optimization_level=0"
    if _opts not in os.environ.get("XLA_FLAGS", ""):
        os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {_opts}".strip()

if os.environ.get("MAGLEV_JAX_TEST_BLAS", "") != "default":
    os.environ["OPENBLAS_NUM_THREADS"] = "1"

import maglev_jax  # noqa: E402,F401  (turns on float64)

if os.environ.get("MAGLEV_JAX_TEST_BLAS", "") != "default":
    from maglev_jax.solvers.fast.threads import _openblas_libraries  # noqa: E402

    for _get, _put in _openblas_libraries():  # loaded before this file (by a plugin's numpy)
        _put(1)

# the command line does not set a cache of its own in the tests (the session's is in
# JAX_COMPILATION_CACHE_DIR); tests/io/test_compile_cache.py turns it on where it is the subject
os.environ.setdefault("MAGLEV_JAX_CACHE", "off")
