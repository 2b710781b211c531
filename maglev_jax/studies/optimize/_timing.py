"""Wall-clock bookkeeping of an optimisation run, apart from the search itself:
the compilation time, the search window, the whole call and the measured cost of
a gradient in forward simulations."""

from __future__ import annotations

import contextlib
import time

import jax
import numpy as np

__all__ = ["Stopwatch", "best_time"]


class Stopwatch:
    """Times one call of :func:`~maglev_jax.studies.optimize.optimize_suspension`.

    Attributes:
        start: ``time.perf_counter()`` when the call began.
        compile_s: summed time (s) of the blocks run under :meth:`compiling`.
        search_start: ``time.perf_counter()`` when the search began (``None`` before).
        search_s: duration (s) of the block run under :meth:`searching`.
    """

    def __init__(self):
        self.start = time.perf_counter()
        self.compile_s = 0.0
        self.search_start = None
        self.search_s = 0.0

    @contextlib.contextmanager
    def compiling(self):
        """Add the block's wall time to :attr:`compile_s`."""
        t0 = time.perf_counter()
        yield
        self.compile_s += time.perf_counter() - t0

    @contextlib.contextmanager
    def searching(self):
        """Mark the start of the search, and its duration in :attr:`search_s`."""
        self.search_start = time.perf_counter()
        yield
        self.search_s = time.perf_counter() - self.search_start

    def since_search(self, t: float | None = None) -> float:
        """Seconds from the start of the search to ``t`` (default: now)."""
        return (time.perf_counter() if t is None else t) - self.search_start

    def total(self) -> float:
        """Seconds since the call began."""
        return time.perf_counter() - self.start


def best_time(f, *args, repeat=2) -> float:
    """The shortest wall time of ``repeat`` blocked calls ``f(*args)``.

    Arguments:
        f: a function returning JAX arrays (waited for with ``jax.block_until_ready``).
        *args: its arguments.
        repeat: number of calls.

    Returns:
        ``min_i t_i`` (s).
    """
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(f(*args))
        best = min(best, time.perf_counter() - t0)
    return best
