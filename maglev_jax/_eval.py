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
import jax.numpy as jnp

__all__ = ["concrete_program", "floats_as_arrays", "top_level"]


def floats_as_arrays(tree):
    """Python floats among the leaves of ``tree`` as 0-d arrays of the default float
    type (integers, bools and every other leaf unchanged).

    Under ``equinox.filter_jit`` a Python float is a static value, compiled into the
    program, so every new value (a suspension given in floats, say) compiles again;
    as an array it is an argument, and its type is that of the arrays the presets
    hold, so both share one program. Integers stay: they may count or index.
    """
    dtype = jnp.result_type(float)
    return jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype) if isinstance(x, float) else x, tree)


def compile_by_structure(program, fallback):
    """Call ``program`` (an ``equinox.filter_jit`` function) with the Python floats of
    its arguments as arrays (:func:`floats_as_arrays`); where that trace stops on a
    concrete-value error (a model that reads one of those numbers in Python), call
    ``fallback`` with the arguments unchanged, and remember the structure so that the
    failing trace is not tried again.

    Arguments:
        program: the compiled function.
        fallback: what to call instead, with the same arguments.

    Returns:
        The wrapper ``(*args, **kwargs) -> result``; ``wrapper.needs_values`` is the
        set of the structures that fell back.
    """
    needs_values: set = set()

    def wrapper(*args, **kwargs):
        converted = floats_as_arrays((args, kwargs))
        try:
            key = jax.tree_util.tree_structure(converted)
            known = key in needs_values
        except TypeError:  # an unhashable static field: no record kept
            key, known = None, False
        if not known:
            try:
                return program(*converted[0], **converted[1])
            except jax.errors.JAXTypeError:
                if key is not None:
                    needs_values.add(key)
        return fallback(*args, **kwargs)

    wrapper.needs_values = needs_values
    return wrapper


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
    by_structure = compile_by_structure(program, program)

    @functools.wraps(fun)
    def wrapper(*args, **kwargs):
        if top_level():
            return by_structure(*args, **kwargs)
        with jax.ensure_compile_time_eval():
            return fun(*args, **kwargs)

    wrapper.program = program
    return wrapper
