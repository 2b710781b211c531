"""Input validation shared by every public constructor.

Checks run only on concrete values: inside ``jax.jit``/``vmap``/``grad`` the
values are tracers and are taken as already validated (the constructors that
built them checked them first).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import jax
import numpy as np


def is_concrete(value) -> bool:
    """True when ``value`` holds no JAX tracer, so it can be inspected."""
    leaves = jax.tree_util.tree_leaves(value)
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in leaves)


def _not_a_number(value) -> bool:
    """A string, bytes, ``None`` or a bool, also inside (nested) lists and tuples:
    numpy would turn a bool into 0/1, so it is refused explicitly."""
    if isinstance(value, (list, tuple)):
        return any(_not_a_number(v) for v in value)
    return isinstance(value, (str, bytes, bool, np.bool_, dict)) or value is None


def _as_array(name: str, value) -> np.ndarray:
    if _not_a_number(value):
        raise TypeError(f"{name} must be a number, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {value!r}") from None
    return arr


def _describe(value) -> str:
    arr = np.asarray(value)
    if arr.ndim == 0:
        return repr(float(arr))
    return np.array2string(arr, threshold=8)


def check_positive(name: str, value, *, allow_zero: bool = False):
    """Raise ``ValueError`` unless every element of ``value`` is finite and > 0
    (>= 0 with ``allow_zero``)."""
    if not is_concrete(value):
        return value
    arr = _as_array(name, value)
    bound = ">= 0" if allow_zero else "> 0"
    ok = np.all(np.isfinite(arr)) and (np.all(arr >= 0) if allow_zero else np.all(arr > 0))
    if not ok:
        raise ValueError(f"{name} must be finite and {bound}, got {_describe(arr)}")
    return value


def check_range(name: str, value, low: float, high: float, *, low_open=False, high_open=False):
    """Raise ``ValueError`` unless ``low (<|<=) value (<|<=) high`` element-wise."""
    if not is_concrete(value):
        return value
    arr = _as_array(name, value)
    lo_ok = arr > low if low_open else arr >= low
    hi_ok = arr < high if high_open else arr <= high
    if not (np.all(np.isfinite(arr)) and np.all(lo_ok) and np.all(hi_ok)):
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise ValueError(f"{name} must be in {lb}{low}, {high}{hb}, got {_describe(arr)}")
    return value


def check_int(name: str, value, low: int, high: int | None = None) -> int:
    """Return ``value`` as an int, raising unless ``low <= value (<= high)``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and math.isfinite(value) and value == int(value):
            value = int(value)
        else:
            raise TypeError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if value < low or (high is not None and value > high):
        rng = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{name} must be an integer {rng}, got {value}")
    return value


def check_length(name: str, value: Sequence, n: int, what: str):
    """Raise ``ValueError`` unless ``len(value) == n``."""
    if np.ndim(value) != 1 or len(value) != n:
        raise ValueError(f"{name} must have {n} entries ({what}), got {np.shape(value)}")
    return value


def check_finite(name: str, value):
    """Raise ``ValueError`` unless every element of ``value`` is finite (concrete values only)."""
    if not is_concrete(value):
        return value
    arr = _as_array(name, value)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {_describe(arr)}")
    return value


def check_same_shape(names: Sequence[str], values: Sequence, min_last: int = 1):
    """Raise ``ValueError`` unless all ``values`` share one shape with at least
    ``min_last`` entries along the last axis (shapes are static: safe under tracing)."""
    shapes = [np.shape(v) for v in values]
    if any(s != shapes[0] for s in shapes):
        listed = ", ".join(f"{n} {s}" for n, s in zip(names, shapes))
        raise ValueError(f"{', '.join(names)} must have the same shape, got {listed}")
    if len(shapes[0]) == 0 or shapes[0][-1] < min_last:
        raise ValueError(f"{names[0]} must have at least {min_last} entries along its last axis, got shape "
                         f"{shapes[0]}")
    return values
