"""Hermite-cubic Euler-Bernoulli finite-element model of a continuous beam.

Consistent mass matrix; zero deflection at every support, ends free to rotate.
Used for guideways that are neither one span nor two equal spans, and for the
exact static deflection under point loads.
"""

from __future__ import annotations

import numpy as np

__all__ = ["element_matrices", "fe_modes", "fe_frequencies"]


def element_matrices(h, EI, m):
    """Stiffness and consistent mass matrices of one Hermite beam element."""
    k = EI / h**3 * np.array([[12.0, 6 * h, -12.0, 6 * h],
                              [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                              [-12.0, -6 * h, 12.0, -6 * h],
                              [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    mm = m * h / 420.0 * np.array([[156.0, 22 * h, 54.0, -13 * h],
                                   [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                   [54.0, 13 * h, 156.0, -22 * h],
                                   [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    return k, mm


def _fe_nodes(span_lengths, elements_per_span):
    spans = np.asarray(span_lengths, dtype=float)
    supports = np.concatenate([[0.0], np.cumsum(spans)])
    pieces = [np.linspace(supports[j], supports[j + 1], int(elements_per_span) + 1)[:-1]
              for j in range(len(spans))]
    nodes = np.concatenate(pieces + [supports[-1:]])
    support_nodes = np.arange(len(spans) + 1) * int(elements_per_span)
    return nodes, support_nodes


def _fe_assemble(nodes, EI, m):
    """Dense global stiffness and mass matrices (DOFs: w0, theta0, w1, ...)."""
    nn = len(nodes)
    K = np.zeros((2 * nn, 2 * nn))
    M = np.zeros((2 * nn, 2 * nn))
    for e in range(nn - 1):
        ke, me = element_matrices(nodes[e + 1] - nodes[e], EI, m)
        sl = slice(2 * e, 2 * e + 4)
        K[sl, sl] += ke
        M[sl, sl] += me
    return K, M


def fe_modes(span_lengths, EI, m, n_modes, elements_per_span):
    """Lowest FE modes: (omega, nodal mode matrix (2 nn, n), Mk, nodes)."""
    nodes, support_nodes = _fe_nodes(span_lengths, elements_per_span)
    K, M = _fe_assemble(nodes, EI, m)
    ndof = K.shape[0]
    fixed = 2 * support_nodes
    free = np.setdiff1d(np.arange(ndof), fixed)
    if n_modes > len(free):
        raise ValueError(f"n_modes={n_modes} exceeds the {len(free)} free FE DOFs; "
                         "increase elements_per_span")
    # Solve M v = mu K v for the largest mu = 1/omega^2: the lowest
    # frequencies are then obtained to full relative precision (the direct
    # problem K v = omega^2 M v loses accuracy as the mesh is refined).
    nfree = len(free)
    import scipy.linalg  # on first use: the command line's start-up does not need it
    mu, vec = scipy.linalg.eigh(M[np.ix_(free, free)], K[np.ix_(free, free)],
                                subset_by_index=[nfree - n_modes, nfree - 1])
    mu = mu[::-1]
    vec = vec[:, ::-1]
    w2 = 1.0 / mu
    Phi = np.zeros((ndof, n_modes))
    Phi[free] = vec
    # normalise: largest nodal deflection = +1
    w = Phi[0::2]
    imax = np.argmax(np.abs(w), axis=0)
    scale = w[imax, np.arange(n_modes)]
    Phi = Phi / scale
    Mk = np.einsum("ik,ij,jk->k", Phi, M, Phi)
    omega = np.sqrt(np.maximum(w2, 0.0))
    return omega, Phi, Mk, nodes


def fe_frequencies(span_lengths, EI, m, n_modes, elements_per_span=40) -> np.ndarray:
    """Natural circular frequencies of a continuous beam from the FE model.

    Hermite-cubic Euler-Bernoulli elements with a consistent mass matrix;
    zero deflection at every support, ends free to rotate.

    Arguments:
        span_lengths: lengths of the spans (m), left to right.
        EI: flexural rigidity (N m^2).
        m: mass per unit length (kg/m).
        n_modes: number of (lowest) frequencies wanted.
        elements_per_span: number of equal elements in each span.

    Returns:
        Array of shape ``(n_modes,)``: the lowest circular frequencies (rad/s)
        in increasing order.
    """
    omega, _, _, _ = fe_modes(span_lengths, EI, m, int(n_modes), elements_per_span)
    return omega
