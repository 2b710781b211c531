"""Independent NumPy/SciPy reference implementation of the maglev-guideway model.

This module re-implements, with plain NumPy and SciPy only, the equations that
the JAX solver of ``maglev_jax`` integrates (see ``MODEL.md``): a flexible
guideway described by modal superposition, coupled to a vehicle (moving
forces, a sprung mass, or one or more six-degree-of-freedom maglev cars)
through linearised primary (magnet) and secondary suspensions.

It deliberately imports nothing from ``maglev_jax``: it is used

* by the test-suite, as an independent check of the JAX solver, and
* as the benchmark baseline that a Python user would write:
  :func:`scipy.integrate.solve_ivp` (DOP853 by default) with a vectorised
  NumPy right-hand side.

Conventions
-----------
SI units; every vertical displacement (beam deflection ``y``, frame heave
``z_f``, car heave ``z_v``) is positive downward; pitch ``theta_v`` is
positive when a point at a distance ``l`` ahead of the centre of gravity moves
by ``z_v + l * theta_v``; ``g = 9.81 m/s^2``.  Contact ``i`` is at
``x_i(t) = V t - d_i`` with ``d_i >= 0`` its offset behind the front contact,
so the front contact enters the guideway at ``t = 0``.  Mode shapes vanish off
the guideway (``x < 0`` or ``x > total length``): there the vehicle runs on
rigid ground.

Guideway models
---------------
* one simply supported span: ``phi_k = sin(k pi x / L)``;
* two equal continuous spans: antisymmetric ``sin(j pi x / L)`` on ``[0, 2L]``
  and symmetric modes with ``lambda L`` the roots of ``tan = tanh``, given by
  the paper's eq. (5) on ``[0, L]`` and eq. (6) on ``[L, 2L]``;
* any other set of spans: a Hermite-cubic Euler-Bernoulli finite-element
  model (consistent mass matrix, zero deflection at every support, ends free
  to rotate), with mode shapes interpolated by the element shape functions.

Because the slope of the mode shapes jumps where a contact enters or leaves
the guideway, the total derivative of the beam deflection under a contact is
discontinuous there; the equations are therefore integrated piecewise between
those instants.
"""

from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize

__all__ = [
    "G",
    "two_span_symmetric_roots",
    "ReferenceBeam",
    "beam_reference",
    "fe_frequencies",
    "static_deflection_reference",
    "matrices_6dof",
    "assemble_maglev_cars",
    "simulate_reference",
]

#: Gravitational acceleration (m/s^2).
G = 9.81


# ---------------------------------------------------------------------------
# Two-span closed form
# ---------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------
# Finite-element beam (Hermite cubic elements)
# ---------------------------------------------------------------------------
def _element_matrices(h, EI, m):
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
        ke, me = _element_matrices(nodes[e + 1] - nodes[e], EI, m)
        sl = slice(2 * e, 2 * e + 4)
        K[sl, sl] += ke
        M[sl, sl] += me
    return K, M


def _fe_modes(span_lengths, EI, m, n_modes, elements_per_span):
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
    omega, _, _, _ = _fe_modes(span_lengths, EI, m, int(n_modes), elements_per_span)
    return omega


# ---------------------------------------------------------------------------
# Beam object
# ---------------------------------------------------------------------------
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
    omega, Phi, Mk, nodes = _fe_modes(spans, EI, m, n, elements_per_span)
    lam = np.sqrt(omega / c)
    return ReferenceBeam(spans, EI, m, "fe", lam, omega, Mk,
                         {"nodes": nodes, "Phi": Phi})


# ---------------------------------------------------------------------------
# Static deflection
# ---------------------------------------------------------------------------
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
        ke, _ = _element_matrices(nodes[e + 1] - nodes[e], EI, 1.0)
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


# ---------------------------------------------------------------------------
# Vehicle matrices
# ---------------------------------------------------------------------------
def matrices_6dof(m_v, I_v, m_f, L_v, kp, cp, ks, cs):
    """Mass, damping and stiffness matrices of one car, eqs. (32)-(34).

    Written out literally as in the paper's appendix, for the state
    ``Y = [z_f1, z_f2, z_f3, z_f4, z_v, theta_v]``.

    Arguments:
        m_v: car-body mass (kg).
        I_v: car-body pitch inertia (kg m^2).
        m_f: mass of one levitation frame (kg).
        L_v: car length (m).
        kp, cp: primary (magnet) stiffness (N/m) and damping (N s/m) per frame.
        ks, cs: secondary stiffness (N/m) and damping (N s/m) per frame.

    Returns:
        ``(M, G, K)``, each a ``(6, 6)`` array.
    """
    a, b = 3.0 / 8.0 * L_v, 1.0 / 8.0 * L_v
    r = 5.0 / 16.0 * L_v**2
    M = np.diag([m_f, m_f, m_f, m_f, m_v, I_v]).astype(float)
    Gm = np.array([
        [cs + cp, 0, 0, 0, -cs, -a * cs],
        [0, cs + cp, 0, 0, -cs, -b * cs],
        [0, 0, cs + cp, 0, -cs, b * cs],
        [0, 0, 0, cs + cp, -cs, a * cs],
        [-cs, -cs, -cs, -cs, 4 * cs, 0],
        [-a * cs, -b * cs, b * cs, a * cs, 0, r * cs],
    ], dtype=float)
    K = np.array([
        [ks + kp, 0, 0, 0, -ks, -a * ks],
        [0, ks + kp, 0, 0, -ks, -b * ks],
        [0, 0, ks + kp, 0, -ks, b * ks],
        [0, 0, 0, ks + kp, -ks, a * ks],
        [-ks, -ks, -ks, -ks, 4 * ks, 0],
        [-a * ks, -b * ks, b * ks, a * ks, 0, r * ks],
    ], dtype=float)
    return M, Gm, K


def assemble_maglev_cars(n_cars, m_v, I_v, m_f, L_v, kp, cp, ks, cs):
    """General per-frame assembly of ``n_cars`` independent 6-DOF cars.

    DOFs ``[car 0: z_f1..z_f4, z_v, theta_v, car 1: ...]``; frame ``i`` of a
    car sits at ``l_i = (3/8, 1/8, -1/8, -3/8) L_v`` from the car's centre of
    gravity.  With ``r_i = z_v + l_i theta_v - z_fi`` (secondary stretch) the
    equations ``m_f z''_fi = -F_i + S_i``, ``m_v z''_v = -sum S_i``,
    ``I_v theta''_v = -sum l_i S_i`` become ``M Y'' + G Y' + K Y = E u`` with
    ``u_i = kp_i (y_i + s_i) + cp_i (y'_i + s'_i)`` (eq. 35).

    Arguments:
        n_cars: number of cars.
        m_v, I_v: car-body mass (kg) and pitch inertia (kg m^2).
        m_f: mass of one frame (kg).
        L_v: car length (m).
        kp, cp, ks, cs: per-frame primary/secondary stiffness and damping;
            scalars or arrays of length ``4 n_cars`` (car 0 frames 0..3,
            car 1 frames 0..3, ...).

    Returns:
        ``(M, G, K, E)``: ``M, G, K`` of shape ``(6 n_cars, 6 n_cars)`` and the
        frame-selection matrix ``E`` of shape ``(6 n_cars, 4 n_cars)``.
    """
    nc = int(n_cars)
    nf = 4 * nc
    nd = 6 * nc
    kp, cp, ks, cs = (np.broadcast_to(np.asarray(v, dtype=float), (nf,)).copy()
                      for v in (kp, cp, ks, cs))
    ell = np.tile(np.array([3.0, 1.0, -1.0, -3.0]) / 8.0 * L_v, nc)
    car = np.repeat(np.arange(nc), 4)
    fidx = 6 * car + np.tile(np.arange(4), nc)
    E = np.zeros((nd, nf))
    E[fidx, np.arange(nf)] = 1.0
    B = np.zeros((nf, nd))  # r = B Y
    B[np.arange(nf), 6 * car + 4] = 1.0
    B[np.arange(nf), 6 * car + 5] = ell
    B[np.arange(nf), fidx] = -1.0
    A = E.T
    K = A.T @ (kp[:, None] * A) + B.T @ (ks[:, None] * B)
    Gm = A.T @ (cp[:, None] * A) + B.T @ (cs[:, None] * B)
    mdiag = np.tile(np.array([m_f, m_f, m_f, m_f, m_v, I_v], dtype=float), nc)
    return np.diag(mdiag), Gm, K, E


# ---------------------------------------------------------------------------
# Simulation
# ---------------------------------------------------------------------------
def _vehicle_model(veh, sus):
    """Generic linear vehicle description used by the right-hand side."""
    vtype = veh["type"]
    if vtype == "moving-force":
        P = np.atleast_1d(np.asarray(veh["loads"], dtype=float))
        d = np.atleast_1d(np.asarray(veh.get("offsets", np.zeros_like(P)), dtype=float))
        if d.shape != P.shape:
            raise ValueError("loads and offsets must have the same length")
        nc = len(P)
        return dict(d=d, W=P, kc=np.zeros(nc), cc=np.zeros(nc),
                    Minv=np.zeros(0), K=np.zeros((0, 0)), G=np.zeros((0, 0)),
                    E=np.zeros((0, nc)), n_cars=0)
    if vtype == "sprung-mass":
        mass = float(veh["mass"])
        k = float(veh["stiffness"])
        c = float(veh.get("damping", 0.0))
        return dict(d=np.zeros(1), W=np.array([mass * G]), kc=np.array([k]),
                    cc=np.array([c]), Minv=np.array([1.0 / mass]),
                    K=np.array([[k]]), G=np.array([[c]]), E=np.ones((1, 1)),
                    n_cars=1)
    if vtype == "maglev-car":
        nc = int(veh.get("n_cars", 1))
        L_v = float(veh["length"])
        spacing = veh.get("car_spacing", None)
        spacing = L_v if spacing is None else float(spacing)
        m_v = float(veh["car_mass"])
        I_v = float(veh["pitch_inertia"])
        mft = float(veh["frame_mass_total"])
        m_f = mft / 4.0
        nf = 4 * nc
        kp, cp, ks, cs = (np.broadcast_to(np.asarray(sus[key], dtype=float), (nf,)).copy()
                          for key in ("kp", "cp", "ks", "cs"))
        M, Gm, K, E = assemble_maglev_cars(nc, m_v, I_v, m_f, L_v, kp, cp, ks, cs)
        d = (np.repeat(np.arange(nc), 4) * spacing
             + np.tile(np.arange(4), nc) * L_v / 4.0)
        W = np.full(nf, (m_v + mft) * G / 4.0)
        return dict(d=d, W=W, kc=kp, cc=cp, Minv=1.0 / np.diag(M), K=K, G=Gm,
                    E=E, n_cars=nc)
    raise ValueError(f"unknown vehicle type {vtype!r}")


def simulate_reference(config: dict, t_eval=None, probes=None,
                       irregularity: Optional[Callable] = None, rtol=1e-10,
                       atol=1e-14, method="DOP853", n_eval=2001,
                       beam_method="auto", elements_per_span=40) -> dict:
    """Simulate the coupled vehicle-guideway system with ``solve_ivp``.

    State ``[q, q', Y, Y']`` (modal coordinates of the beam and vehicle DOFs),
    all zero at ``t = 0``.  Modal equations
    ``q''_k + 2 xi omega_k q'_k + omega_k^2 q_k = (1/M_k) sum_i P_i phi_k(x_i)``
    with ``P_i = W_i + F_i`` (``P_i`` for moving forces) and the primary force
    ``F_i = kp_i (z_i - y_i - s_i) + cp_i (z'_i - y'_i - s'_i)``, where
    ``y'_i = sum phi_k(x_i) q'_k + V sum phi'_k(x_i) q_k`` is the total
    derivative (``simulation["gap_rate"] = "partial"`` drops its second term,
    the paper's literal notation).  The time axis is split at the instants where a contact enters
    (``x_i = 0``) or leaves (``x_i = total length``) the guideway and each
    piece is integrated separately, restarting from the previous final state.

    Arguments:
        config: configuration dict with sections ``"guideway"``,
            ``"vehicle"``, ``"suspension"`` (maglev-car only) and
            ``"simulation"`` (see the package documentation).  The spans
            are ``guideway["span_lengths"]`` (or ``span_length`` repeated
            ``n_spans`` times); ``simulation["probes"]``, when present and
            not ``None``, is used if ``probes`` is not given.
        t_eval: increasing output times (s); default
            ``linspace(0, t_end, n_eval)``.  Times beyond ``t_end`` extend the
            integration.
        probes: positions (m) where the deflection is reported; default: the
            midspan of every span.
        irregularity: optional vectorised callable ``h(x) -> (h, dh_dx)`` giving
            the guideway irregularity (m, positive down) and its slope at
            positions ``x`` (any shape); default zero.
        rtol, atol: tolerances passed to ``solve_ivp``.
        method: ``solve_ivp`` method.
        n_eval: number of default output times.
        beam_method, elements_per_span: passed to :func:`beam_reference`
            (``"fe"`` forces the finite-element guideway model).

    Returns:
        dict of NumPy arrays: ``"t"`` (nt,), ``"q"``, ``"qd"`` (nt, n_modes),
        ``"Y"``, ``"Yd"``, ``"Ydd"`` (nt, n_dof; accelerations from the
        right-hand side), ``"deflection"`` (nt, n_probes), ``"probes"``,
        ``"contact_x"`` (nt, n_contacts), ``"contact_force"`` (nt, n_contacts;
        ``W_i + F_i``, or ``P_i`` for moving forces, whether or not the contact
        is on the guideway), ``"air_gap"`` (nt, n_contacts;
        ``z - y - s``, vehicles with DOFs only), ``"t_end"``, ``"jump_times"``
        (entry/exit instants inside the window), ``"nfev"`` (total
        right-hand-side evaluations), ``"omega"``, ``"Mk"``; for maglev cars
        also ``"car_body_accel"``, ``"pitch_accel"`` (nt, n_cars) and
        ``"frame_accel"`` (nt, 4 n_cars); for the sprung mass
        ``"car_body_accel"`` (nt, 1).
    """
    gw = config["guideway"]
    veh = config["vehicle"]
    sus = config.get("suspension", {}) or {}
    sim = config["simulation"]
    V = float(sim["speed"])
    tail = float(sim.get("tail_s", 0.5))
    gap_rate = sim.get("gap_rate", "total")
    if gap_rate not in ("total", "partial"):
        raise ValueError(f"simulation.gap_rate must be 'total' or 'partial', got {gap_rate!r}")
    convective = gap_rate == "total"
    if V <= 0:
        raise ValueError("speed must be positive")

    if gw.get("span_lengths") is not None:
        spans = np.atleast_1d(np.asarray(gw["span_lengths"], dtype=float))
    elif gw.get("span_length") is not None:
        sl = np.atleast_1d(np.asarray(gw["span_length"], dtype=float))
        ns = int(gw.get("n_spans", len(sl)) or len(sl))
        spans = np.broadcast_to(sl, (ns,)).copy() if len(sl) == 1 else sl
    else:
        spans = np.zeros(0)
    Ltot = float(spans.sum())
    n_modes = int(gw.get("n_modes", 0) or 0)
    rigid = bool(gw.get("rigid", False)) or n_modes == 0
    if rigid:
        beam = None
        n = 0
        omega = np.zeros(0)
        Mk = np.zeros(0)
        xi = 0.0
    else:
        EI = float(gw["elastic_modulus"]) * float(gw["second_moment"])
        beam = beam_reference(spans, n_modes, EI, float(gw["mass_per_length"]),
                              method=beam_method,
                              elements_per_span=elements_per_span)
        n = beam.n_modes
        omega = beam.omega
        Mk = beam.Mk
        xi = float(gw.get("damping_ratio", 0.0))

    vm = _vehicle_model(veh, sus)
    d, W, kc, cc = vm["d"], vm["W"], vm["kc"], vm["cc"]
    Minv, Kv, Gv, E = vm["Minv"], vm["K"], vm["G"], vm["E"]
    nd = len(Minv)
    ncon = len(d)
    Et = E.T
    twoxiw = 2.0 * xi * omega
    w2 = omega**2

    t_end = (Ltot + (d.max() if ncon else 0.0)) / V + tail
    if t_eval is None:
        t_eval = np.linspace(0.0, t_end, int(n_eval))
    t_eval = np.atleast_1d(np.asarray(t_eval, dtype=float))
    if np.any(np.diff(t_eval) < 0) or (len(t_eval) and t_eval[0] < 0):
        raise ValueError("t_eval must be non-negative and increasing")
    t_final = max(t_end, float(t_eval[-1]) if len(t_eval) else 0.0)

    if probes is None:
        probes = sim.get("probes", None)
    if probes is None:
        probes = (np.concatenate([[0.0], np.cumsum(spans)[:-1]]) + 0.5 * spans
                  if len(spans) else np.zeros(0))
    probes = np.atleast_1d(np.asarray(probes, dtype=float))

    # segment boundaries: contact entry / exit instants
    jumps = np.concatenate([d / V, (Ltot + d) / V]) if (beam is not None) else np.zeros(0)
    jumps = np.sort(jumps[(jumps > 0.0) & (jumps < t_final)])
    if len(jumps):
        keep = np.concatenate([[True], np.diff(jumps) > 1e-12 * t_final])
        jumps = jumps[keep]
        jumps = jumps[(jumps > 1e-12 * t_final) & (jumps < t_final * (1 - 1e-12))]
    bounds = np.concatenate([[0.0], jumps, [t_final]])
    nseg = len(bounds) - 1

    if irregularity is None:
        def irr(x):
            z = np.zeros_like(x)
            return z, z
    else:
        def irr(x):
            h, dh = irregularity(x)
            return (np.broadcast_to(np.asarray(h, dtype=float), x.shape),
                    V * np.broadcast_to(np.asarray(dh, dtype=float), x.shape))

    def make_rhs(on):
        onf = on.astype(float)[:, None]

        def rhs_batch(t, Z):
            """t (k,), Z (k, N) -> (Zdot (k, N), extras)."""
            q = Z[:, :n]
            qd = Z[:, n:2 * n]
            Y = Z[:, 2 * n:2 * n + nd]
            Yd = Z[:, 2 * n + nd:]
            x = V * t[:, None] - d[None, :]
            if n:
                phi, dphi = beam._shapes_on(x)          # (k, nc, n)
                phi = phi * onf
                dphi = dphi * onf
                y = (phi @ q[:, :, None])[..., 0]
                yd = (phi @ qd[:, :, None])[..., 0]
                if convective:  # total derivative (MODEL.md section 4); "partial": the paper's literal dy/dt
                    yd = yd + V * (dphi @ q[:, :, None])[..., 0]
            else:
                y = np.zeros_like(x)
                yd = np.zeros_like(x)
            s, sd = irr(x)
            z = Y @ E
            zd = Yd @ E
            F = kc * (z - y - s) + cc * (zd - yd - sd)
            P = W + F
            Ydd = (-(Y @ Kv.T) - Yd @ Gv.T + (kc * (y + s) + cc * (yd + sd)) @ Et) * Minv
            if n:
                Q = (P[:, None, :] @ phi)[:, 0, :] / Mk
                qdd = Q - twoxiw * qd - w2 * q
            else:
                qdd = np.zeros_like(q)
            Zdot = np.concatenate([qd, qdd, Yd, Ydd], axis=1)
            return Zdot, dict(x=x, P=P, gap=z - y - s, Ydd=Ydd)

        def fun(t, z):
            return rhs_batch(np.array([t]), z[None, :])[0][0]

        return fun, rhs_batch

    N = 2 * n + 2 * nd
    z0 = np.zeros(N)
    nt = len(t_eval)
    Zout = np.zeros((nt, N))
    Ydd = np.zeros((nt, nd))
    Pout = np.zeros((nt, ncon))
    gap = np.zeros((nt, ncon))
    seg_of = np.clip(np.searchsorted(bounds, t_eval, side="right") - 1, 0, nseg - 1)
    nfev = 0
    for k in range(nseg):
        a, b = bounds[k], bounds[k + 1]
        tm = 0.5 * (a + b)
        xm = V * tm - d
        on = (xm > 0.0) & (xm < Ltot) if beam is not None else np.zeros(ncon, bool)
        fun, rhs_batch = make_rhs(on)
        sol = scipy.integrate.solve_ivp(fun, (a, b), z0, method=method, rtol=rtol,
                                        atol=atol, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{a}, {b}]: {sol.message}")
        nfev += sol.nfev
        idx = np.nonzero(seg_of == k)[0]
        if len(idx):
            ts = t_eval[idx]
            Zs = sol.sol(ts).T
            Zout[idx] = Zs
            Zdot, ex = rhs_batch(ts, Zs)
            Ydd[idx] = ex["Ydd"]
            Pout[idx] = ex["P"]
            gap[idx] = ex["gap"]
        z0 = sol.y[:, -1].copy()

    q = Zout[:, :n]
    qd = Zout[:, n:2 * n]
    Y = Zout[:, 2 * n:2 * n + nd]
    Yd = Zout[:, 2 * n + nd:]
    if beam is not None:
        deflection = beam.deflection(probes, q)
    else:
        deflection = np.zeros((nt, len(probes)))
    all_jumps = (np.sort(np.concatenate([d / V, (Ltot + d) / V]))
                 if beam is not None else np.zeros(0))
    out = {
        "t": t_eval,
        "q": q,
        "qd": qd,
        "Y": Y,
        "Yd": Yd,
        "Ydd": Ydd,
        "deflection": deflection,
        "probes": probes,
        "contact_x": V * t_eval[:, None] - d[None, :],
        "contact_force": Pout,
        "t_end": t_end,
        "jump_times": all_jumps[(all_jumps > 0) & (all_jumps < t_final)],
        "nfev": int(nfev),
        "omega": np.array(omega),
        "Mk": np.array(Mk),
    }
    if nd:
        out["air_gap"] = gap
    if veh["type"] == "maglev-car":
        nc = vm["n_cars"]
        car = Ydd.reshape(nt, nc, 6)
        out["car_body_accel"] = car[:, :, 4]
        out["pitch_accel"] = car[:, :, 5]
        out["frame_accel"] = car[:, :, :4].reshape(nt, 4 * nc)
    elif veh["type"] == "sprung-mass":
        out["car_body_accel"] = Ydd[:, :1]
    return out
