r"""The LAPACK threads of the step-map build.

Building the maps of the Gauss–Legendre method solves one small linear system per
step (the stage equations, ``3 (n + n_v)`` unknowns: 48 for the paper's car),
which XLA's CPU backend hands to the LAPACK of the loaded OpenBLAS one matrix at
a time. For matrices this small, OpenBLAS's worker threads cost more than they
give: on the 2-core benchmark machine they spent half of the build's time waiting
for work, and the build of the paper's maps took 0.48 s with them against 0.28 s
without (measured on the loaded machine, same process). :func:`lapack_threads`
sets the thread count of every OpenBLAS library loaded in the process for the
duration of a block and restores it afterwards; where none is found (another
LAPACK, another platform) it does nothing.
"""

from __future__ import annotations

import contextlib
import ctypes
import os

__all__ = ["lapack_threads"]

_GET = ("scipy_openblas_get_num_threads", "scipy_openblas_get_num_threads64_", "openblas_get_num_threads",
        "openblas_get_num_threads64_")
_SET = ("scipy_openblas_set_num_threads", "scipy_openblas_set_num_threads64_", "openblas_set_num_threads",
        "openblas_set_num_threads64_")


def _openblas_libraries():
    """``(get, set)`` function pairs of every OpenBLAS loaded in this process
    (from ``/proc/self/maps``; empty elsewhere)."""
    if not os.path.exists("/proc/self/maps"):
        return []
    with open("/proc/self/maps") as f:
        paths = sorted({line.split()[-1] for line in f if "openblas" in line.lower() and "/" in line})
    out = []
    for p in paths:
        try:
            lib = ctypes.CDLL(p)
        except OSError:
            continue
        get = next((getattr(lib, n) for n in _GET if hasattr(lib, n)), None)
        put = next((getattr(lib, n) for n in _SET if hasattr(lib, n)), None)
        if get is not None and put is not None:
            out.append((get, put))
    return out


@contextlib.contextmanager
def lapack_threads(n: int = 1):
    """Run a block with ``n`` OpenBLAS threads, then restore the former counts.

    JAX dispatches asynchronously: block on the results inside the ``with``
    (``jax.block_until_ready``) so that the computation runs under it.

    Arguments:
        n: threads (>= 1).

    Yields:
        The number of OpenBLAS libraries whose count was set (0: none found).
    """
    libs = _openblas_libraries()
    before = [int(get()) for get, _ in libs]
    for _, put in libs:
        put(int(n))
    try:
        yield len(libs)
    finally:
        for (_, put), k in zip(libs, before):
            put(k)
