"""Evaluation of set-up quantities on concrete values: one compiled program
instead of many array operations, each compiled on its first use.

The checks and plans of a study (resolution criteria, step plans) read numbers
of the model (frequencies, crossing length, assembled matrices) from concrete
parameters. Evaluated operation by operation, each of some fifty operations is
compiled by XLA on its first use; :func:`concrete_program` evaluates such a
function as one compiled program where no trace is active, and operation by
operation at trace time (``jax.ensure_compile_time_eval``) inside a trace that
closes over concrete values, so that the result is a concrete number either way.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax

__all__ = ["concrete_program", "top_level"]


def top_level() -> bool:
    """Whether no JAX trace is active (``False`` when it cannot be told: the
    caller then evaluates at trace time, which is always correct)."""
    try:
        from jax._src import core
    except ImportError:  # pragma: no cover - a JAX without the module
        return False
    clean = getattr(core, "trace_state_clean", None)
    return bool(clean()) if clean is not None else False


def concrete_program(fun):
    """Decorate ``fun`` (of pytrees of concrete arrays and static values) to run as
    one compiled program (``equinox.filter_jit``) at the top level, and at trace
    time inside a trace.

    Arguments:
        fun: the function.

    Returns:
        The wrapped function; its results are concrete arrays.
    """
    program = eqx.filter_jit(fun)

    @functools.wraps(fun)
    def wrapper(*args, **kwargs):
        if top_level():
            return program(*args, **kwargs)
        with jax.ensure_compile_time_eval():
            return fun(*args, **kwargs)

    wrapper.program = program
    return wrapper
