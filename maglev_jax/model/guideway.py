r"""Guideway block: modal Euler–Bernoulli beam (MODEL.md section 2).

The beam obeys ``EI y'''' + c ẏ + m ÿ = F(x, t)`` and is written as
``y(x, t) = Σ_k φ_k(x) q_k(t)`` with, for each mode,

    q̈_k + 2 ξ ω_k q̇_k + ω_k² q_k = Q_k(t),   Q_k = (1/M_k) Σ_i F_i φ_k(x_i),
    M_k = ∫ m φ_k² dx,   ω_k = λ_k² √(EI/m).

Every mode shape is stored span by span in the numerically stable basis

    φ(x) = a sin(μ ξ) + b cos(μ ξ) + c e^{-μ ξ} + d e^{-μ (r_j - ξ)},

with ``ξ = (x - X_j)/L`` the local coordinate of span ``j`` (start ``X_j``,
length ``r_j L``) in units of the reference span length ``L`` and
``μ = λ L``. The tables (``μ``, coefficients, normalised generalised mass)
depend only on the span *ratios*, so they are computed once in numpy and kept
static, while ``L``, ``EI``, ``m`` and ``ξ`` stay traced: ``jax.grad`` reaches
them all. (The derivative with respect to ``span_length`` is the derivative for
a uniform scaling of every span.)

Kinds:

* one span, simply supported: ``φ_k = sin(kπx/L)``;
* two equal continuous spans: antisymmetric ``sin(jπx/L)`` and symmetric modes
  with ``λL`` the exact roots of ``tan λL = tanh λL`` (MODEL.md's closed form);
* N spans, equal or unequal: roots of the 4N×4N support-condition determinant,
  null vectors by SVD, normalised to ``max |φ| = 1``;
* a rigid guideway (no beam modes) for vehicle-only studies.

Off the guideway (``x < 0`` or ``x >`` total length) ``φ = 0``.
"""

from __future__ import annotations

import abc
import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_int, check_positive, check_range
from ._roots import bracketed_root

__all__ = [
    "AbstractGuideway",
    "ModalBeam",
    "RigidGuideway",
    "make_guideway",
    "single_span",
    "two_span",
    "multi_span",
    "simple_beam_influence",
    "two_span_symmetric_roots",
]


# ---------------------------------------------------------------------------
# Mode tables (numpy, computed once per geometry)
# ---------------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def two_span_symmetric_roots(n: int) -> tuple[float, ...]:
    """First ``n`` positive roots ``μ = λL`` of ``tan μ = tanh μ``.

    Arguments:
        n: number of roots.

    Returns:
        Tuple of roots, ``(3.9266..., 7.0686..., 10.2102..., ...)``; root ``j``
        lies in ``(jπ, jπ + π/2)``.
    """
    f = lambda u: np.sin(u) * np.cosh(u) - np.cos(u) * np.sinh(u)  # noqa: E731
    g = lambda u: np.tan(u) - np.tanh(u)  # noqa: E731
    roots = []
    for j in range(1, n + 1):
        a, b = j * np.pi + 1e-9, j * np.pi + np.pi / 2 - 1e-9
        # sin cosh - cos sinh grows like e^u; use tan - tanh, continuous on (jπ, jπ+π/2)
        r = bracketed_root(g, a, b)
        assert abs(f(r)) / np.cosh(r) < 1e-10
        roots.append(float(r))
    return tuple(roots)


def _basis(mu, xi, r):
    """Basis functions and their first two ξ-derivatives (numpy), shape (..., 4).

    ``mu`` and ``xi`` broadcast together.
    """
    mu = np.asarray(mu, float)
    s, c = np.sin(mu * xi), np.cos(mu * xi)
    e1, e2 = np.exp(-mu * xi), np.exp(-mu * (r - xi))
    f0 = np.stack(np.broadcast_arrays(s, c, e1, e2), -1)
    m1 = np.asarray(mu)[..., None]
    f1 = m1 * np.stack(np.broadcast_arrays(c, -s, -e1, e2), -1)
    f2 = m1**2 * np.stack(np.broadcast_arrays(-s, -c, e1, e2), -1)
    return f0, f1, f2


def _condition_matrix(mu, ratios: tuple[float, ...]) -> np.ndarray:
    """Support conditions for wavenumbers ``μ`` (array ``(n_mu,)``): ``(n_mu, 4N, 4N)``.

    Rows: zero deflection at both supports of every span, zero moment at the two
    ends, continuity of slope and moment over every interior support.
    """
    mu = np.atleast_1d(np.asarray(mu, float))
    n = len(ratios)
    A = np.zeros((mu.size, 4 * n, 4 * n))
    m1, m2 = mu[:, None], mu[:, None] ** 2
    row = 0
    for j, r in enumerate(ratios):
        f0a, f1a, f2a = _basis(mu, 0.0, r)
        f0b, f1b, f2b = _basis(mu, r, r)
        cols = slice(4 * j, 4 * j + 4)
        A[:, row, cols] = f0a  # zero deflection at the left support of span j
        A[:, row + 1, cols] = f0b  # ... and at its right support
        row += 2
        if j == 0:
            A[:, row, cols] = f2a / m2  # zero moment at the left end
            row += 1
        if j == n - 1:
            A[:, row, cols] = f2b / m2  # zero moment at the right end
            row += 1
        else:
            _, g1, g2 = _basis(mu, 0.0, ratios[j + 1])
            nxt = slice(4 * j + 4, 4 * j + 8)
            A[:, row, cols], A[:, row, nxt] = f1b / m1, -g1 / m1  # slope continuity
            A[:, row + 1, cols], A[:, row + 1, nxt] = f2b / m2, -g2 / m2  # moment continuity
            row += 2
    return A


def _normalised_det(mu, ratios):
    """Sign of the determinant of the row-normalised condition matrix times the
    geometric mean of its singular values: same zeros and sign changes as the
    determinant, O(1) in size for any number of spans."""
    A = _condition_matrix(mu, ratios)
    A = A / np.linalg.norm(A, axis=2, keepdims=True)
    sign, logabs = np.linalg.slogdet(A)
    d = sign * np.exp(logabs / A.shape[-1])
    return d if np.ndim(mu) else float(d[0])


def _gauss_mass(mu, coef, ratios) -> float:
    """``∫ f² dξ`` over all spans by 200-point Gauss–Legendre quadrature per span."""
    xg, wg = np.polynomial.legendre.leggauss(200)
    total = 0.0
    for j, r in enumerate(ratios):
        xi = 0.5 * r * (xg + 1.0)
        f0, _, _ = _basis(mu, xi, r)
        total += 0.5 * r * np.sum(wg * (f0 @ coef[j]) ** 2)
    return float(total)


@functools.lru_cache(maxsize=None)
def _multi_span_table(ratios: tuple[float, ...], n_modes: int):
    """Roots, coefficients and normalised masses for an N-span continuous beam."""
    r_min = min(ratios)
    # each band between consecutive kπ/r holds up to N roots; scan finely enough to
    # separate them, a block of wavenumbers at a time
    step = 0.01 * r_min / len(ratios) ** 0.5
    roots: list[float] = []
    lo = 0.05
    f = lambda u: _normalised_det(u, ratios)  # noqa: E731
    while len(roots) < n_modes:
        grid = lo + step * np.arange(513)
        d = _normalised_det(grid, ratios)
        for k in np.flatnonzero(d[:-1] * d[1:] <= 0.0):
            if len(roots) == n_modes:
                break
            if d[k] == 0.0:
                roots.append(float(grid[k]))
            elif d[k + 1] != 0.0:
                roots.append(bracketed_root(f, grid[k], grid[k + 1]))
        lo = grid[-1]
    coefs, masses = [], []
    for mu in roots:
        A = _condition_matrix(mu, ratios)[0]
        _, sv, vt = np.linalg.svd(A)
        v = vt[-1].reshape(len(ratios), 4)
        # normalise: max |φ| = 1, positive at its largest excursion
        xs = [np.linspace(0, r, 801) for r in ratios]
        vals = np.concatenate([_basis(mu, x, r)[0] @ v[j] for j, (x, r) in enumerate(zip(xs, ratios))])
        v = v / vals[np.argmax(np.abs(vals))]
        coefs.append(v)
        masses.append(_gauss_mass(mu, v, ratios))
    return tuple(roots), np.stack(coefs, 1), tuple(masses)  # coef: (n_spans, n_modes, 4)


@functools.lru_cache(maxsize=None)
def _single_span_table(n_modes: int):
    mu = tuple(k * np.pi for k in range(1, n_modes + 1))
    coef = np.zeros((1, n_modes, 4))
    coef[0, :, 0] = 1.0
    return mu, coef, (0.5,) * n_modes


@functools.lru_cache(maxsize=None)
def _two_span_table(n_modes: int):
    """MODEL.md's closed form: antisymmetric ``sin(jπx/L)``; symmetric
    ``sin(λx)/sin(λL) − sinh(λx)/sinh(λL)`` on [0, L] and its mirror on [L, 2L]."""
    n_sym = n_modes // 2 + 1
    sym = two_span_symmetric_roots(n_sym)
    candidates = [(j * np.pi, "anti") for j in range(1, n_modes + 1)] + [(u, "sym") for u in sym]
    candidates.sort()
    coef = np.zeros((2, n_modes, 4))
    mus = []
    for k, (mu, kind) in enumerate(candidates[:n_modes]):
        mus.append(mu)
        if kind == "anti":
            j = round(mu / np.pi)
            coef[0, k, 0] = 1.0
            coef[1, k, 0] = (-1.0) ** j
        else:
            e = np.exp(-mu)
            den = 1.0 - e * e
            # span 1: sin(μξ)/sin μ − sinh(μξ)/sinh μ
            coef[0, k] = [1.0 / np.sin(mu), 0.0, e / den, -1.0 / den]
            # span 2: mirror f(1 − ξ) = cos μξ − cot μ sin μξ − sinh(μ(1−ξ))/sinh μ
            coef[1, k] = [-1.0 / np.tan(mu), 1.0, -1.0 / den, e / den]
    masses = tuple(_gauss_mass(mu, coef[:, k], (1.0, 1.0)) for k, mu in enumerate(mus))
    return tuple(mus), coef, masses


# ---------------------------------------------------------------------------
# Static influence (exact, flexibility method)
# ---------------------------------------------------------------------------


def simple_beam_influence(x, a, length, EI):
    """Static deflection at ``x`` of a simply supported beam under a unit load at ``a``.

    ``G(x, a) = u (ℓ − v)(2ℓv − v² − u²) / (6 EI ℓ)`` with ``u = min(x, a)``,
    ``v = max(x, a)`` (Maxwell–Betti symmetric). Positive downward.
    """
    u = jnp.minimum(x, a)
    v = jnp.maximum(x, a)
    return u * (length - v) * (2 * length * v - v**2 - u**2) / (6.0 * EI * length)


# ---------------------------------------------------------------------------
# Guideway modules
# ---------------------------------------------------------------------------


class AbstractGuideway(eqx.Module):
    """Interface every guideway offers to the coupling and the solvers (MODEL.md section 2).

    A guideway is a set of ``n_modes`` modal coordinates ``q_k`` with
    ``q̈_k + 2 ξ_k ω_k q̇_k + ω_k² q_k = (1/M_k) Σ_i P_i φ_k(x_i)`` (eq. 28) over
    ``n_spans`` spans; a subclass gives the modal data and the mode shapes.
    ``n_modes`` and ``n_spans`` are static (``eqx.field(static=True)``) in a subclass.
    """

    n_modes: eqx.AbstractVar[int]
    n_spans: eqx.AbstractVar[int]

    @abc.abstractmethod
    def span_lengths(self) -> jax.Array:
        """Length of each span (m), ``(n_spans,)``."""

    @abc.abstractmethod
    def frequencies(self) -> jax.Array:
        """Circular natural frequencies ``ω_k`` (rad/s), ``(n_modes,)``."""

    @abc.abstractmethod
    def modal_masses(self) -> jax.Array:
        """Modal masses ``M_k = ∫ μ φ_k² dx`` (kg), ``(n_modes,)``."""

    @abc.abstractmethod
    def damping_ratios(self) -> jax.Array:
        """Modal damping ratios ``ξ_k``, ``(n_modes,)``."""

    @abc.abstractmethod
    def mode_shapes(self, x, on=None):
        """Mode shapes and their slopes at positions ``x``.

        Arguments:
            x: positions along the guideway (m), any shape.
            on: optional boolean mask of ``x``'s shape: which points are on the
                guideway (decided by the caller between jump times); default
                ``0 < x < total_length()``.

        Returns:
            ``(φ, φ')`` each of shape ``x.shape + (n_modes,)``; zero off the guideway.
        """

    @abc.abstractmethod
    def static_deflection(self, x, positions, loads):
        """Static deflection (m, down positive) at ``x`` under point ``loads`` (N) at
        ``positions`` (m): the reference of the DAF (MODEL.md section 6)."""

    def wavenumbers(self) -> jax.Array:
        """Spatial wavenumbers of the mode shapes (1/m), ``(n_modes,)``: they set the
        fast engine's default step. A guideway that does not give them needs an
        explicit ``dx`` there."""
        raise NotImplementedError(f"{type(self).__name__} does not give its mode shapes' wavenumbers; pass dx "
                                  "to the fast engine")

    def supports(self) -> jax.Array:
        """Support positions ``X_0 = 0, …, X_N`` (m)."""
        lengths = self.span_lengths()
        return jnp.concatenate([jnp.zeros(1, lengths.dtype), jnp.cumsum(lengths)])

    def total_length(self) -> jax.Array:
        return jnp.sum(self.span_lengths())

    def midspans(self) -> jax.Array:
        """Default probes: the middle of each span (m)."""
        s = self.supports()
        return 0.5 * (s[:-1] + s[1:])


class RigidGuideway(AbstractGuideway):
    """A rigid track of ``n_spans × span_length`` metres: no beam modes.

    The length only sets the simulated window (MODEL.md section 4), so a ride
    study on rigid track covers the same distance as one on the beam.
    """

    span_length: jax.Array
    n_spans: int = eqx.field(static=True)
    n_modes: int = eqx.field(static=True)

    def __init__(self, span_length, n_spans):
        self.span_length = span_length
        self.n_spans = n_spans
        self.n_modes = 0

    def __check_init__(self):
        check_positive("guideway.span_length", self.span_length)
        check_int("guideway.n_spans", self.n_spans, 1)

    def span_lengths(self):
        return jnp.broadcast_to(jnp.asarray(self.span_length, float), (self.n_spans,))

    def frequencies(self):
        return jnp.zeros((0,))

    def wavenumbers(self):
        return jnp.zeros((0,))

    def modal_masses(self):
        return jnp.zeros((0,))

    def damping_ratios(self):
        return jnp.zeros((0,))

    def mode_shapes(self, x, on=None):
        x = jnp.asarray(x)
        z = jnp.zeros(x.shape + (0,), x.dtype if jnp.issubdtype(x.dtype, jnp.floating) else float)
        return z, z

    def static_deflection(self, x, positions, loads):
        return jnp.zeros(jnp.shape(x))


class ModalBeam(AbstractGuideway):
    r"""Uniform Euler–Bernoulli beam continuous over ``n_spans`` spans, pinned at
    every support, by modal superposition.

    Fields (traced unless marked static):
        span_length: reference span length ``L`` (m); span ``j`` is
            ``span_ratios[j] · L``.
        elastic_modulus: ``E`` (Pa).
        second_moment: ``I`` (m⁴).
        mass_per_length: ``m`` (kg/m).
        damping_ratio: modal damping ratio ``ξ`` (same for all modes).
        n_modes, n_spans, kind, span_ratios, mu, coef, unit_mass: static
            geometry tables (see the module docstring).
    """

    span_length: jax.Array
    elastic_modulus: jax.Array
    second_moment: jax.Array
    mass_per_length: jax.Array
    damping_ratio: jax.Array
    n_modes: int = eqx.field(static=True)
    n_spans: int = eqx.field(static=True)
    kind: str = eqx.field(static=True)
    span_ratios: tuple[float, ...] = eqx.field(static=True)
    mu: tuple[float, ...] = eqx.field(static=True)
    coef: tuple = eqx.field(static=True)
    unit_mass: tuple[float, ...] = eqx.field(static=True)

    def __check_init__(self):
        check_positive("guideway.span_length", self.span_length)
        check_positive("guideway.elastic_modulus", self.elastic_modulus)
        check_positive("guideway.second_moment", self.second_moment)
        check_positive("guideway.mass_per_length", self.mass_per_length)
        check_range("guideway.damping_ratio", self.damping_ratio, 0.0, 1.0, high_open=True)

    # -- geometry ---------------------------------------------------------
    def span_lengths(self):
        return jnp.asarray(self.span_length, float) * jnp.asarray(self.span_ratios)

    @property
    def flexural_rigidity(self):
        return self.elastic_modulus * self.second_moment

    # -- modal quantities -------------------------------------------------
    def wavenumbers(self):
        """``λ_k`` (rad/m)."""
        return jnp.asarray(self.mu) / self.span_length

    def frequencies(self):
        """Natural circular frequencies ``ω_k = λ_k² √(EI/m)`` (rad/s)."""
        return self.wavenumbers() ** 2 * jnp.sqrt(self.flexural_rigidity / self.mass_per_length)

    def modal_masses(self):
        """Generalised masses ``M_k = ∫ m φ_k² dx`` (kg)."""
        return self.mass_per_length * self.span_length * jnp.asarray(self.unit_mass)

    def damping_ratios(self):
        return jnp.full((self.n_modes,), 1.0) * self.damping_ratio

    def mode_shapes(self, x, on=None):
        """Mode shapes and x-derivatives at positions ``x``.

        Arguments:
            x: positions (m), any shape.
            on: optional boolean mask of the shape of ``x`` saying which points
                are on the beam. The coupling passes it for an interval over
                which no contact crosses an end of the guideway, so the
                on/off decision never depends on rounding at ``x = 0`` or at
                the far end. Default: ``0 <= x <= total length``.

        Returns:
            ``(φ, φ')`` each of shape ``x.shape + (n_modes,)``; zero off the beam.
        """
        L = self.span_length
        ratios = jnp.asarray(self.span_ratios)
        starts = jnp.concatenate([jnp.zeros(1), jnp.cumsum(ratios)[:-1]])
        total = float(np.sum(self.span_ratios))
        xh = jnp.asarray(x) / L
        if on is None:
            on = (xh >= 0.0) & (xh <= total)
        # clamp onto the beam with unit derivative inside (off-beam values are masked below)
        xh = jnp.where(xh < 0.0, 0.0, jnp.where(xh > total, total, xh))
        j = jnp.clip(jnp.searchsorted(jnp.asarray(np.cumsum(self.span_ratios)[:-1]), xh, side="right"),
                     0, self.n_spans - 1)
        r = ratios[j][..., None]
        xi = jnp.minimum(xh - starts[j], ratios[j])[..., None]
        mu = jnp.asarray(self.mu)
        c = jnp.asarray(self.coef)[j]  # (..., n_modes, 4)
        s, co = jnp.sin(mu * xi), jnp.cos(mu * xi)
        e1, e2 = jnp.exp(-mu * xi), jnp.exp(-mu * (r - xi))
        phi = c[..., 0] * s + c[..., 1] * co + c[..., 2] * e1 + c[..., 3] * e2
        dphi = (mu / L) * (c[..., 0] * co - c[..., 1] * s - c[..., 2] * e1 + c[..., 3] * e2)
        mask = on[..., None]
        return jnp.where(mask, phi, 0.0), jnp.where(mask, dphi, 0.0)

    # -- statics ----------------------------------------------------------
    def static_deflection(self, x, positions, loads):
        """Exact static deflection of the continuous beam under point loads.

        Flexibility method: the beam is simply supported over its whole length;
        the interior support reactions ``R`` make the deflection vanish at the
        interior supports, ``F R = δ₀``. Loads off the beam carry nothing.

        Arguments:
            x: evaluation points (m), shape ``(n_x,)`` or scalar.
            positions: load positions (m), shape ``(n_loads,)``.
            loads: load magnitudes (N, positive downward), shape ``(n_loads,)``.

        Returns:
            Deflection at ``x`` (m, positive downward).
        """
        EI = self.flexural_rigidity
        total = self.total_length()
        x = jnp.asarray(x)
        positions = jnp.asarray(positions)
        loads = jnp.where((positions >= 0) & (positions <= total), jnp.asarray(loads), 0.0)
        pos = jnp.clip(positions, 0.0, total)
        G = lambda a, b: simple_beam_influence(a[..., :, None], b[..., None, :], total, EI)  # noqa: E731
        y0 = G(jnp.atleast_1d(x), pos) @ loads
        if self.n_spans == 1:
            return y0.reshape(x.shape)
        interior = self.supports()[1:-1]
        F = G(interior, interior)
        d0 = G(interior, pos) @ loads
        R = jnp.linalg.solve(F, d0)
        y = y0 - G(jnp.atleast_1d(x), interior) @ R
        return y.reshape(x.shape)


def _beam(kind, table, ratios, span_length, elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes):
    mu, coef, unit_mass = table
    coef = tuple(tuple(tuple(float(v) for v in row) for row in span) for span in np.asarray(coef))
    return ModalBeam(
        span_length=jnp.asarray(span_length, float),
        elastic_modulus=jnp.asarray(elastic_modulus, float),
        second_moment=jnp.asarray(second_moment, float),
        mass_per_length=jnp.asarray(mass_per_length, float),
        damping_ratio=jnp.asarray(damping_ratio, float),
        n_modes=n_modes,
        n_spans=len(ratios),
        kind=kind,
        span_ratios=tuple(float(r) for r in ratios),
        mu=tuple(float(m) for m in mu),
        coef=coef,
        unit_mass=tuple(float(m) for m in unit_mass),
    )


def _check_common(span_length, elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes):
    check_positive("guideway.span_length", span_length)
    check_positive("guideway.elastic_modulus", elastic_modulus)
    check_positive("guideway.second_moment", second_moment)
    check_positive("guideway.mass_per_length", mass_per_length)
    check_range("guideway.damping_ratio", damping_ratio, 0.0, 1.0, high_open=True)
    return check_int("guideway.n_modes", n_modes, 1, 200)


def single_span(span_length, elastic_modulus, second_moment, mass_per_length, damping_ratio=0.0, n_modes=10):
    """Simply supported single span, ``φ_k = sin(kπx/L)``, ``M_k = mL/2``."""
    n_modes = _check_common(span_length, elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes)
    return _beam("single-span", _single_span_table(n_modes), (1.0,), span_length, elastic_modulus,
                 second_moment, mass_per_length, damping_ratio, n_modes)


def two_span(span_length, elastic_modulus, second_moment, mass_per_length, damping_ratio=0.0, n_modes=10):
    """Two equal continuous spans with MODEL.md's exact closed-form modes."""
    n_modes = _check_common(span_length, elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes)
    return _beam("two-span", _two_span_table(n_modes), (1.0, 1.0), span_length, elastic_modulus,
                 second_moment, mass_per_length, damping_ratio, n_modes)


def multi_span(span_lengths, elastic_modulus, second_moment, mass_per_length, damping_ratio=0.0, n_modes=10):
    """N continuous spans (equal or unequal) from the support-condition determinant.

    Arguments:
        span_lengths: sequence of N span lengths (m). The first one is the traced
            reference length; the ratios of the others to it are static.
    """
    if np.ndim(span_lengths) > 1:
        raise ValueError(f"guideway.span_length must be a 1-D list of span lengths (m), got shape "
                         f"{np.shape(span_lengths)}")
    lengths = np.asarray(check_positive("guideway.span_length", np.atleast_1d(span_lengths)), dtype=float)
    if lengths.size < 1:
        raise ValueError("guideway.span_length must list at least one span")
    n_modes = _check_common(lengths, elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes)
    ratios = tuple(float(v) for v in lengths / lengths[0])
    table = _single_span_table(n_modes) if len(ratios) == 1 else _multi_span_table(ratios, n_modes)
    return _beam("multi-span", table, ratios, lengths[0], elastic_modulus, second_moment,
                 mass_per_length, damping_ratio, n_modes)


def make_guideway(n_spans=2, span_length=24.768, elastic_modulus=35.6841e9, second_moment=0.5432,
                  mass_per_length=3470.9, damping_ratio=0.006, n_modes=10, rigid=False):
    """Build the guideway a parameter file describes (defaults: the paper's Table 1).

    Arguments:
        n_spans: number of spans (1–64).
        span_length: one length (m) for equal spans, or a list of ``n_spans`` lengths.
        elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes:
            as :class:`ModalBeam`.
        rigid: a :class:`RigidGuideway` of the same length instead of a beam.

    Returns:
        One span → :func:`single_span`; two equal spans → :func:`two_span`;
        otherwise :func:`multi_span` (equal spans keep ``span_length`` traced).
    """
    n_spans = check_int("guideway.n_spans", n_spans, 1, 64)
    if np.ndim(span_length) > 1:
        raise ValueError(f"guideway.span_length must be one number or a 1-D list of n_spans lengths (m), got "
                         f"shape {np.shape(span_length)}")
    if np.ndim(span_length) > 0:
        lengths = np.asarray(check_positive("guideway.span_length", span_length), dtype=float).ravel()
        if lengths.size != n_spans:
            raise ValueError(
                f"guideway.span_length lists {lengths.size} spans but guideway.n_spans = {n_spans}; "
                "give one length or exactly n_spans lengths"
            )
        check_positive("guideway.span_length", lengths)
        if not np.all(lengths == lengths[0]):
            if rigid:
                raise ValueError("guideway.span_length must be one number for a rigid guideway")
            return multi_span(lengths, elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes)
        span_length = lengths[0]
    if rigid:
        # the beam values are unused on rigid track, but an invalid value is still an error
        _check_common(span_length, elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes)
        return RigidGuideway(span_length=jnp.asarray(span_length, float), n_spans=n_spans)
    if n_spans == 1:
        return single_span(span_length, elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes)
    if n_spans == 2:
        return two_span(span_length, elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes)
    n_modes = _check_common(span_length, elastic_modulus, second_moment, mass_per_length, damping_ratio, n_modes)
    ratios = (1.0,) * n_spans
    return _beam("multi-span", _multi_span_table(ratios, n_modes), ratios, span_length, elastic_modulus,
                 second_moment, mass_per_length, damping_ratio, n_modes)
