"""The command line's persistent compilation cache.

Every ``maglev-jax`` command compiles its programs with XLA, which costs seconds per
program on a CPU (the fast sweep of two guideways: two programs of 1.2–1.4 s each, and
some fifteen small ones of the preparation). The command line keeps the compiled
programs on disk (JAX's persistent compilation cache), so that a command run again with
the same structure (the same guideway, vehicle, mode count, step plan, JAX version and
flags) loads them instead: ``maglev-jax sweep --spans 1,2 --speeds 25:150:5`` took
9.2 s with an empty cache and 7.0 s with a filled one on the 2-core benchmark machine
(docs/performance.md).

The directory is ``$MAGLEV_JAX_CACHE`` (default ``~/.cache/maglev-jax/xla``);
``MAGLEV_JAX_CACHE=off`` (or ``0``, or empty) turns the cache off, and a cache set
up through JAX's own ``JAX_COMPILATION_CACHE_DIR`` is left as it is. The library
itself (``import maglev_jax``) never turns it on: that is the caller's choice
(``jax.config.update("jax_compilation_cache_dir", ...)``).
"""

from __future__ import annotations

import os
from pathlib import Path

import jax

__all__ = ["CACHE_ENV", "cache_dir", "enable_compilation_cache"]

CACHE_ENV = "MAGLEV_JAX_CACHE"
"""The environment variable naming the cache directory (``off`` to turn it off)."""


def cache_dir() -> Path | None:
    """The cache directory the command line uses, or ``None`` when it is turned off."""
    where = os.environ.get(CACHE_ENV)
    if where is None:
        return Path.home() / ".cache" / "maglev-jax" / "xla"
    if where.strip().lower() in ("", "0", "off", "none", "false", "no"):
        return None
    return Path(where).expanduser()


def enable_compilation_cache() -> Path | None:
    """Turn on JAX's persistent compilation cache in :func:`cache_dir` for every
    program, however short its compilation (the preparation's small programs add up).

    Returns:
        The directory used, or ``None`` (turned off, already set through JAX, or the
        directory cannot be created: the command then runs without a cache).
    """
    if jax.config.jax_compilation_cache_dir:  # the user's own JAX setting wins
        return None
    where = cache_dir()
    if where is None:
        return None
    try:
        where.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_compilation_cache_dir", str(where))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return where
