"""Exact static deflection of a continuous beam under point loads."""

from __future__ import annotations

import numpy as np

from .fe import element_matrices

__all__ = ["static_deflection_reference"]


def static_deflection_reference(span_lengths, EI, loads, positions, x) -> np.ndarray:
    """Exact static deflection of a continuous beam under point loads.

    The beam is pinned at every support (zero deflection, free rotation).
    Hermite-cubic elements are exact for a beam loaded only at its nodes, so a
    finite-element model with nodes at the supports, at the load positions and
    at the evaluation points gives the exact Euler-Bernoulli solution (to
    round-off).

    Arguments:
        span_lengths: span lengths (m).
        EI: flexural rigidity (N m^2).
        loads: point loads (N, positive down), shape ``(nl,)``.
        positions: load positions (m), shape ``(nl,)``; loads off the beam are
            ignored.
        x: evaluation points (m), any shape.

    Returns:
        Deflection (m, positive down) with the shape of ``x``; zero off the beam.
    """
    spans = np.atleast_1d(np.asarray(span_lengths, dtype=float))
    supports = np.concatenate([[0.0], np.cumsum(spans)])
    Ltot = supports[-1]
    loads = np.atleast_1d(np.asarray(loads, dtype=float))
    positions = np.atleast_1d(np.asarray(positions, dtype=float))
    x = np.asarray(x, dtype=float)
    xf = x.ravel()
    on_l = (positions >= 0) & (positions <= Ltot)
    on_x = (xf >= 0) & (xf <= Ltot)
    cand = np.sort(np.concatenate([supports, positions[on_l], xf[on_x]]))
    tol = 1e-12 * Ltot
    keep = np.concatenate([[True], np.diff(cand) > tol])
    nodes = cand[keep]
    # snap supports exactly
    sup_idx = np.array([np.argmin(np.abs(nodes - s)) for s in supports])
    nodes[sup_idx] = supports
    nn = len(nodes)
    ndof = 2 * nn
    # banded (upper) storage, bandwidth 3
    ab = np.zeros((4, ndof))
    for e in range(nn - 1):
        ke, _ = element_matrices(nodes[e + 1] - nodes[e], EI, 1.0)
        for a in range(4):
            for b in range(a, 4):
                i, j = 2 * e + a, 2 * e + b
                ab[3 + i - j, j] += ke[a, b]
    f = np.zeros(ndof)
    li = _nearest(nodes, positions[on_l])
    np.add.at(f, 2 * li, loads[on_l])
    # constraints: zero deflection at supports
    for s in sup_idx:
        d = 2 * s
        for off in range(1, 4):
            if d + off < ndof:
                ab[3 - off, d + off] = 0.0
            if d - off >= 0:
                ab[3 - off, d] = 0.0
        ab[3, d] = 1.0
        f[d] = 0.0
    import scipy.linalg  # on first use: the command line's start-up does not need it
    u = scipy.linalg.solveh_banded(ab, f)
    out = np.zeros(xf.shape)
    xi = _nearest(nodes, xf[on_x])
    out[on_x] = u[2 * xi]
    return out.reshape(x.shape)


def _nearest(nodes, pts):
    """Index of the node nearest to each point (nodes sorted)."""
    i = np.clip(np.searchsorted(nodes, pts), 1, len(nodes) - 1)
    left = nodes[i - 1]
    right = nodes[i]
    return np.where(np.abs(pts - left) <= np.abs(right - pts), i - 1, i)
