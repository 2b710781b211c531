r"""The XLA options of the fast engine's compiled sweep program.

A step-map program (the map build of :mod:`.maps` and the scan of :mod:`.scan`)
is a few thousand small array operations, and on the CPU its compilation costs as
much as its run. For the 26-speed sweep program of the paper's two spans
(measured on the 2-core machine, docs/dev/log.md, entry 26): XLA's defaults
compiled it in 3.1–4.1 s; without the newer CPU fusion emitters in 1.9–2.1 s,
and with LLVM's optimisation level 1 besides in 1.6–1.8 s, its run unchanged
(1.2–1.5 s either way) and its results equal to the last bit.
:func:`fast_jit` compiles with :data:`CPU_OPTIONS` on a CPU backend and with
XLA's defaults elsewhere (the options concern CPU code generation only). The
batched Monte Carlo programs, whose run dominates, keep XLA's defaults.
"""

from __future__ import annotations

import functools

import jax

__all__ = ["CPU_OPTIONS", "compiler_options", "fast_jit"]

CPU_OPTIONS = {"xla_cpu_use_fusion_emitters": False, "xla_backend_optimization_level": 1}
"""XLA options of the fast sweep's program on a CPU backend."""


def compiler_options() -> dict | None:
    """The options of the fast sweep's program on the default backend
    (:data:`CPU_OPTIONS` on a CPU, ``None``: XLA's defaults, elsewhere)."""
    return dict(CPU_OPTIONS) if jax.default_backend() == "cpu" else None


class _LazyJit:
    """``jax.jit`` of a function, created at its first use so that the backend (and
    so the options) is known then and not at import."""

    def __init__(self, fun, kwargs):
        self._fun, self._kwargs, self._jit = fun, kwargs, None
        functools.update_wrapper(self, fun)

    def _get(self):
        if self._jit is None:
            self._jit = jax.jit(self._fun, compiler_options=compiler_options(), **self._kwargs)
        return self._jit

    def __call__(self, *args, **kwargs):
        return self._get()(*args, **kwargs)

    def lower(self, *args, **kwargs):
        return self._get().lower(*args, **kwargs)

    def __getattr__(self, name):  # the rest of the jitted function's interface (e.g. _cache_size)
        if name.startswith("__") or name in ("_fun", "_kwargs", "_jit"):
            raise AttributeError(name)
        return getattr(self._get(), name)


def fast_jit(fun=None, /, **kwargs):
    """``jax.jit`` with :func:`compiler_options` (usable as a decorator, with or
    without ``jax.jit``'s keyword arguments such as ``static_argnames``).

    Arguments:
        fun: the function.
        **kwargs: passed to ``jax.jit``.

    Returns:
        The jitted function (compiled at its first call, like ``jax.jit``'s).
    """
    if fun is None:
        return lambda f: _LazyJit(f, kwargs)
    return _LazyJit(fun, kwargs)
