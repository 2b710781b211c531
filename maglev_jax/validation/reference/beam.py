"""Modal model of the guideway: mode shapes, slopes, frequencies and generalised masses.

* one simply supported span: ``phi_k = sin(k pi x / L)``;
* two equal continuous spans: antisymmetric ``sin(j pi x / L)`` on ``[0, 2L]``
  and symmetric modes with ``lambda L`` the roots of ``tan = tanh``, given by
  the paper's eq. (5) on ``[0, L]`` and eq. (6) on ``[L, 2L]``;
* any other set of spans: the finite-element model of :mod:`.fe`, with mode
  shapes interpolated by the element shape functions.
"""

from __future__ import annotations

import math

import numpy as np

from .fe import fe_modes

__all__ = ["two_span_symmetric_roots", "ReferenceBeam", "beam_reference"]


def two_span_symmetric_roots(n: int) -> np.ndarray:
    """First roots of ``tan(x) = tanh(x)`` with ``x > 0``.

    These are the values ``lambda_k L`` of the symmetric modes of a beam of two
    equal continuous spans (each of length ``L``).

    Arguments:
        n: number of roots wanted (``n >= 0``).

    Returns:
        Array of shape ``(n,)`` with the roots in increasing order
        (3.9266, 7.0686, 10.2102, ...).
    """
    n = int(n)

    import scipy.optimize  # on first use: the command line's start-up does not need it

    # sin(x) - cos(x) tanh(x) has the same roots as tan - tanh but no poles;
    # the k-th root lies in [k pi, k pi + pi/2].
    def g(x):
        return math.sin(x) - math.cos(x) * math.tanh(x)

    roots = [
        scipy.optimize.brentq(g, k * math.pi, k * math.pi + 0.5 * math.pi,
                              xtol=1e-15, rtol=4.0 * np.finfo(float).eps,
                              maxiter=200)
        for k in range(1, n + 1)
    ]
    return np.asarray(roots, dtype=float)


class ReferenceBeam:
    """Modal model of the guideway (build it with :func:`beam_reference`).

    Attributes:
        span_lengths: span lengths (m).
        total_length: sum of the spans (m).
        lam: wavenumbers ``lambda_k`` (1/m), ``omega_k = lambda_k^2 sqrt(EI/m)``.
        omega: natural circular frequencies (rad/s), increasing.
        Mk: generalised masses ``int m phi_k^2 dx`` (kg).
        method: ``"single"``, ``"two-span"`` or ``"fe"``.
        EI, m: flexural rigidity and mass per unit length.
    """

    def __init__(self, span_lengths, EI, m, method, lam, omega, Mk, data):
        self.span_lengths = np.asarray(span_lengths, dtype=float)
        self.total_length = float(self.span_lengths.sum())
        self.EI = float(EI)
        self.m = float(m)
        self.method = method
        self.lam = np.asarray(lam, dtype=float)
        self.omega = np.asarray(omega, dtype=float)
        self.Mk = np.asarray(Mk, dtype=float)
        self._data = data

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        return len(self.omega)

    def _shapes_on(self, x):
        """Mode shapes and slopes from the formulas, x clipped onto the beam."""
        x = np.clip(np.asarray(x, dtype=float), 0.0, self.total_length)[..., None]
        if self.method == "single":
            lam = self.lam
            return np.sin(lam * x), lam * np.cos(lam * x)
        if self.method == "two-span":
            dd = self._data
            L = dd["L"]
            lam_a, lam_s = dd["lam_a"], dd["lam_s"]
            # antisymmetric modes: sin(lam x) on [0, 2L]
            phi_a = np.sin(lam_a * x)
            dphi_a = lam_a * np.cos(lam_a * x)
            # symmetric modes: eq. (5) on [0, L]; eq. (6) on [L, 2L].  At the
            # roots cot(lam L) = coth(lam L), and eq. (6) then equals
            # phi(2L - x) with phi from eq. (5); that identity is used to
            # evaluate it without the cancellation cosh - coth * sinh, and
            # sinh(lam u)/sinh(lam L), cosh(lam u)/sinh(lam L) are formed from
            # exponentials of non-positive arguments (no overflow).
            right = x > L
            u = np.where(right, 2.0 * L - x, x)
            sgn = np.where(right, -1.0, 1.0)
            lu = lam_s * u
            e = np.exp(lam_s * (u - L)) * dd["inv_den"]
            em = np.exp(-2.0 * lu)
            phi_s = np.sin(lu) * dd["inv_sinL"] - e * (1.0 - em)
            dphi_s = sgn * lam_s * (np.cos(lu) * dd["inv_sinL"] - e * (1.0 + em))
            perm = dd["perm"]
            return (np.concatenate([phi_a, phi_s], axis=-1)[..., perm],
                    np.concatenate([dphi_a, dphi_s], axis=-1)[..., perm])
        # finite elements
        nodes = self._data["nodes"]
        Phi = self._data["Phi"]
        x = x[..., 0]
        e = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
        h = nodes[e + 1] - nodes[e]
        xi = (x - nodes[e]) / h
        xi2, xi3 = xi * xi, xi * xi * xi
        N = np.stack([1 - 3 * xi2 + 2 * xi3, h * (xi - 2 * xi2 + xi3),
                      3 * xi2 - 2 * xi3, h * (xi3 - xi2)], axis=-1)
        dN = np.stack([(-6 * xi + 6 * xi2) / h, 1 - 4 * xi + 3 * xi2,
                       (6 * xi - 6 * xi2) / h, 3 * xi2 - 2 * xi], axis=-1)
        dofs = 2 * e[..., None] + np.arange(4)
        P = Phi[dofs]  # x.shape + (4, n)
        phi = np.einsum("...a,...ak->...k", N, P)
        dphi = np.einsum("...a,...ak->...k", dN, P)
        return phi, dphi

    def shapes(self, x):
        """Mode shapes and their slopes at arbitrary points.

        Arguments:
            x: positions along the guideway (m), any shape.

        Returns:
            ``(phi, dphi)``, each of shape ``x.shape + (n_modes,)``: the mode
            shapes and ``d phi / dx``; both are zero off the beam
            (``x < 0`` or ``x > total_length``).
        """
        x = np.asarray(x, dtype=float)
        phi, dphi = self._shapes_on(x)
        on = ((x >= 0.0) & (x <= self.total_length))[..., None]
        return np.where(on, phi, 0.0), np.where(on, dphi, 0.0)

    def deflection(self, x, q):
        """Beam deflection ``y(x) = sum_k phi_k(x) q_k``.

        Arguments:
            x: positions (m), shape ``(p,)``.
            q: modal coordinates, shape ``(n_modes,)`` or ``(nt, n_modes)``.

        Returns:
            Deflection (m, positive down), shape ``(p,)`` or ``(nt, p)``.
        """
        phi, _ = self.shapes(np.asarray(x, dtype=float))
        return np.asarray(q) @ phi.T


def beam_reference(span_lengths, n_modes, EI, m, method="auto",
                   elements_per_span=40) -> ReferenceBeam:
    """Build the modal model of a continuous guideway.

    Arguments:
        span_lengths: span lengths (m), left to right (a scalar means one span).
        n_modes: number of lowest modes kept.
        EI: flexural rigidity (N m^2).
        m: mass per unit length (kg/m).
        method: ``"auto"`` (closed form for one span and for two equal spans,
            finite elements otherwise) or ``"fe"`` (always finite elements).
        elements_per_span: FE elements per span (FE method only).

    Returns:
        A :class:`ReferenceBeam`.
    """
    spans = np.atleast_1d(np.asarray(span_lengths, dtype=float))
    n = int(n_modes)
    if method not in ("auto", "fe"):
        raise ValueError(f"unknown method {method!r}")
    if np.any(spans <= 0):
        raise ValueError("span lengths must be positive")
    c = math.sqrt(EI / m)
    if method == "auto" and len(spans) == 1:
        L = spans[0]
        lam = np.arange(1, n + 1) * math.pi / L
        Mk = np.full(n, m * L / 2.0)
        return ReferenceBeam(spans, EI, m, "single", lam, lam**2 * c, Mk, {})
    if (method == "auto" and len(spans) == 2
            and abs(spans[0] - spans[1]) <= 1e-12 * spans[0]):
        L = spans[0]
        lam_a = np.arange(1, n + 1) * math.pi / L
        lam_s = two_span_symmetric_roots(n) / L
        lam_all = np.concatenate([lam_a, lam_s])
        sym_all = np.concatenate([np.zeros(n, bool), np.ones(n, bool)])
        order = np.argsort(lam_all, kind="stable")[:n]
        lam = lam_all[order]
        sym = sym_all[order]
        lam_s = lam[sym]
        data = {"symmetric": sym, "L": L, "lam_a": lam[~sym], "lam_s": lam_s,
                "inv_sinL": 1.0 / np.sin(lam_s * L),
                "inv_den": 1.0 / (-np.expm1(-2.0 * lam_s * L)),
                "perm": np.argsort(np.concatenate([np.nonzero(~sym)[0],
                                                   np.nonzero(sym)[0]]))}
        beam = ReferenceBeam(spans, EI, m, "two-span", lam, lam**2 * c,
                             np.ones(n), data)
        # generalised masses: antisymmetric m L exactly; symmetric by
        # Gauss-Legendre quadrature on span 1 (the mode is symmetric).
        ng = max(200, 20 * n)
        xg, wg = np.polynomial.legendre.leggauss(ng)
        xg = 0.5 * L * (xg + 1.0)
        wg = 0.5 * L * wg
        phi, _ = beam._shapes_on(xg)
        Mk_sym = 2.0 * m * (wg @ phi**2)
        beam.Mk = np.where(sym, Mk_sym, m * L)
        return beam
    omega, Phi, Mk, nodes = fe_modes(spans, EI, m, n, elements_per_span)
    lam = np.sqrt(omega / c)
    return ReferenceBeam(spans, EI, m, "fe", lam, omega, Mk,
                         {"nodes": nodes, "Phi": Phi})
