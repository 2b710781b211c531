"""A bracketing root finder for the mode tables (plain floats, no SciPy)."""

from __future__ import annotations

__all__ = ["bracketed_root"]


def bracketed_root(f, a: float, b: float) -> float:
    """The root of ``f`` in ``[a, b]`` (``f(a)`` and ``f(b)`` of opposite signs) by
    bisection down to adjacent floating-point numbers: the one of the two with the
    smaller ``|f|`` (at most 1100 halvings; some 60 on the beam's brackets).

    A bracketing root finder of its own, so that building a guideway needs no SciPy
    (whose optimisation package costs 0.3–0.4 s of every command's start-up).
    """
    a, b = float(a), float(b)
    fa, fb = float(f(a)), float(f(b))
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if fa * fb > 0.0:
        raise ValueError(f"no sign change of the function on [{a}, {b}]")
    for _ in range(1100):
        m = 0.5 * (a + b)
        if m <= a or m >= b:
            break
        fm = float(f(m))
        if fm == 0.0:
            return m
        if (fm < 0.0) == (fa < 0.0):
            a, fa = m, fm
        else:
            b, fb = m, fm
    return a if abs(fa) <= abs(fb) else b
