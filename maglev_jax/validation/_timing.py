"""Wall-clock timing of a jitted call, shared by the benchmarks."""

from __future__ import annotations

import time

import jax
import numpy as np

__all__ = ["timed"]


def timed(f, *args, repeats=3):
    """``(first call incl. compile, best of repeats later calls)``, seconds."""
    t = time.perf_counter()
    jax.block_until_ready(f(*args))
    first = time.perf_counter() - t
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(f(*args))
        best = min(best, time.perf_counter() - t)
    return first, best
