"""Guideway block: frequencies, mode shapes, orthogonality, statics (MODEL.md section 2)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.validation import reference as ref

from paperdata import EI, E, I, L, M


def gram(beam, n_gauss=200):
    """∫ m φ_i φ_j dx / sqrt(M_i M_j) by Gauss–Legendre per span."""
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    s = np.asarray(beam.supports())
    G = 0.0
    for a, b in zip(s[:-1], s[1:]):
        x = 0.5 * (b - a) * (xg + 1) + a
        phi, _ = beam.mode_shapes(jnp.asarray(x))
        phi = np.asarray(phi)
        G = G + 0.5 * (b - a) * (phi * wg[:, None]).T @ phi
    Mk = np.asarray(beam.modal_masses()) / float(beam.mass_per_length)
    return G / np.sqrt(np.outer(Mk, Mk))


BEAMS = {
    "1 span": lambda: mj.single_span(L, E, I, M, 0.0, 8),
    "2 spans": lambda: mj.two_span(L, E, I, M, 0.0, 10),
    "3 equal spans": lambda: mj.make_guideway(3, L, E, I, M, 0.0, 10),
    "3 unequal spans": lambda: mj.multi_span([20.0, 30.0, 25.0], E, I, M, 0.0, 10),
    "5 equal spans": lambda: mj.make_guideway(5, L, E, I, M, 0.0, 12),
    "2 unequal spans": lambda: mj.multi_span([L, 30.0], E, I, M, 0.0, 8),
}


def test_single_span_frequencies_and_masses():
    b = mj.single_span(L, E, I, M, 0.006, 6)
    k = np.arange(1, 7)
    np.testing.assert_allclose(b.frequencies(), (k * np.pi / L) ** 2 * np.sqrt(EI / M), rtol=1e-13)
    np.testing.assert_allclose(b.modal_masses(), M * L / 2, rtol=1e-13)


def test_two_span_roots_ratios_and_first_frequency():
    np.testing.assert_allclose(mj.two_span_symmetric_roots(3), [3.9266, 7.0686, 10.2102], atol=5e-5)
    b1 = mj.single_span(L, E, I, M, 0.0, 4)
    b2 = mj.two_span(L, E, I, M, 0.0, 4)
    w = np.asarray(b2.frequencies())
    np.testing.assert_allclose(w / w[0], [1.0, 1.5622, 4.000, 5.0625], atol=5e-5)
    np.testing.assert_allclose(w[0], b1.frequencies()[0], rtol=1e-14)


def test_two_span_static_closed_form():
    P = 1.0e5
    b2 = mj.two_span(L, E, I, M, 0.0, 4)
    y = b2.static_deflection(L / 2, jnp.array([L / 2]), jnp.array([P]))
    np.testing.assert_allclose(y, 23 * P * L**3 / (1536 * EI), rtol=1e-12)
    b1 = mj.single_span(L, E, I, M, 0.0, 4)
    y1 = b1.static_deflection(L / 2, jnp.array([L / 2]), jnp.array([P]))
    np.testing.assert_allclose(y1, P * L**3 / (48 * EI), rtol=1e-12)


@pytest.mark.parametrize("spans", [[L, L, L], [20.0, 30.0, 25.0], [10.0, 40.0]])
def test_static_deflection_matches_fe(spans):
    b = mj.multi_span(spans, E, I, M, 0.0, 4)
    pos = np.array([3.0, 17.0, 29.5])
    loads = np.array([1e5, 2e5, 5e4])
    x = np.linspace(0, sum(spans), 23)
    mine = np.asarray(b.static_deflection(jnp.asarray(x), jnp.asarray(pos), jnp.asarray(loads)))
    theirs = ref.static_deflection_reference(spans, EI, loads, pos, x)
    np.testing.assert_allclose(mine, theirs, atol=1e-10 * np.max(np.abs(theirs)))


@pytest.mark.parametrize("name", list(BEAMS))
def test_mass_orthogonality(name):
    G = gram(BEAMS[name]())
    np.testing.assert_allclose(G, np.eye(G.shape[0]), atol=1e-9)


@pytest.mark.parametrize("name", list(BEAMS))
def test_support_conditions(name):
    b = BEAMS[name]()
    s = np.asarray(b.supports())
    eps = 1e-7 * float(b.span_length)
    phi, _ = b.mode_shapes(jnp.asarray(s))
    np.testing.assert_allclose(phi, 0.0, atol=1e-9)  # zero deflection at every support
    # curvature from the derivative of φ' (forward-mode, exact)
    curv = jax.vmap(jax.jacfwd(lambda x: b.mode_shapes(x)[1]))
    scale = np.asarray(b.wavenumbers())[None, :] ** 2
    ends = np.asarray(curv(jnp.asarray([eps, s[-1] - eps])))
    np.testing.assert_allclose(ends / scale, 0.0, atol=2e-5)  # zero moment at the ends (|φ''(ε)| ~ μ ε)
    if s.size > 2:
        eps = 1e-10 * float(b.span_length)  # the jump in φ' across ±ε is O(ε φ'')
        xl = jnp.asarray(s[1:-1] - eps)
        xr = jnp.asarray(s[1:-1] + eps)
        _, dl = b.mode_shapes(xl)
        _, dr = b.mode_shapes(xr)
        slope_scale = np.asarray(b.wavenumbers())[None, :]
        np.testing.assert_allclose(np.asarray(dl - dr) / slope_scale, 0.0, atol=1e-6)  # slope continuity
        np.testing.assert_allclose(np.asarray(curv(xl) - curv(xr)) / scale, 0.0, atol=1e-5)  # moment continuity


@pytest.mark.parametrize("spans", [[L] * 3, [L] * 5, [20.0, 30.0, 25.0], [L, 30.0], [15.0, 30.0, 30.0, 15.0]])
def test_multi_span_frequencies_against_fe(spans):
    b = mj.multi_span(spans, E, I, M, 0.0, 6)
    fe = ref.fe_frequencies(spans, EI, M, 6, elements_per_span=40)
    np.testing.assert_allclose(b.frequencies(), fe, rtol=5e-3)
    # and far tighter than the 0.5 % criterion
    np.testing.assert_allclose(b.frequencies(), fe, rtol=1e-5)


def test_general_solver_reproduces_two_span_closed_form():
    closed = mj.two_span(L, E, I, M, 0.0, 10)
    general = mj.multi_span([L, L], E, I, M, 0.0, 10)
    np.testing.assert_allclose(general.frequencies(), closed.frequencies(), rtol=1e-12)
    x = jnp.linspace(0, 2 * L, 101)
    pc, _ = closed.mode_shapes(x)
    pg, _ = general.mode_shapes(x)
    pc, pg = np.asarray(pc), np.asarray(pg)
    scale = np.sum(pc * pg, 0) / np.sum(pg * pg, 0)
    np.testing.assert_allclose(pc, pg * scale, atol=1e-10)
    # the generalised masses scale with the square of the normalisation
    np.testing.assert_allclose(closed.modal_masses(), general.modal_masses() * scale**2, rtol=1e-10)


@pytest.mark.parametrize("n_spans", [1, 2, 3])
def test_modal_static_converges_to_exact(n_spans):
    """Σ φ_k(x) φ_k(a) / (M_k ω_k²) → exact influence as modes are added (error ∝ n⁻³)."""
    b = mj.make_guideway(n_spans, L, E, I, M, 0.0, 4)
    a, x = 0.37 * L, 0.5 * L
    exact = float(b.static_deflection(x, jnp.array([a]), jnp.array([1.0])))
    errs = []
    for n in (4 * n_spans, 8 * n_spans, 16 * n_spans):  # whole frequency bands of n_spans modes
        bn = mj.make_guideway(n_spans, L, E, I, M, 0.0, n)
        pa, _ = bn.mode_shapes(jnp.array(a))
        px, _ = bn.mode_shapes(jnp.array(x))
        modal = float(jnp.sum(pa * px / (bn.modal_masses() * bn.frequencies() ** 2)))
        errs.append(abs(modal - exact) / exact)
    assert errs[-1] < 1e-4
    assert all(e2 < e1 for e1, e2 in zip(errs, errs[1:]))


def test_mode_shapes_zero_off_the_guideway():
    b = mj.two_span(L, E, I, M, 0.0, 6)
    phi, dphi = b.mode_shapes(jnp.array([-1.0, -1e-9, 2 * L + 1e-9, 3 * L]))
    assert np.all(np.asarray(phi) == 0) and np.all(np.asarray(dphi) == 0)


def test_rigid_guideway():
    r = mj.make_guideway(2, L, rigid=True)
    assert r.n_modes == 0
    np.testing.assert_allclose(r.total_length(), 2 * L)
    phi, dphi = r.mode_shapes(jnp.array([1.0, 2.0]))
    assert phi.shape == (2, 0)


@pytest.mark.parametrize(
    "kwargs, key",
    [
        (dict(span_length=-1.0), "guideway.span_length"),
        (dict(elastic_modulus=0.0), "guideway.elastic_modulus"),
        (dict(second_moment=float("nan")), "guideway.second_moment"),
        (dict(mass_per_length=float("inf")), "guideway.mass_per_length"),
        (dict(damping_ratio=1.5), "guideway.damping_ratio"),
        (dict(n_modes=0), "guideway.n_modes"),
        (dict(n_spans=0), "guideway.n_spans"),
        (dict(n_spans=3, span_length=[20.0, 30.0]), "guideway.span_length"),
    ],
)
def test_bad_guideway_input(kwargs, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        mj.make_guideway(**kwargs)
