r"""Two-span moving-force DAF against an independent finite-element model.

A constant force ``P`` crosses a two-span continuous Euler–Bernoulli beam (equal
spans ``L``, simply supported ends, continuous over the middle support, no damping)
at speed ``V``. The reference is a finite-element model written here in numpy/scipy
and sharing nothing with ``maglev_jax`` but the beam's data:

* Hermite cubic beam elements (deflection and slope per node), ``ne`` per span,
  element stiffness ``EI/h³ [12, 6h, ...]`` and consistent mass ``m h/420 [156, 22h,
  ...]``; the three supports are constraints (their deflection DOFs removed), the
  slopes stay free (continuity over the middle support, zero moment at the ends);
* the moving force distributed to its element's four DOFs with the Hermite shape
  functions at the force's position (the consistent load: nodal deflections of the
  static solution are then exact, e.g. ``23 P L³/(1536 EI)`` at midspan for a
  central load);
* the response by FE modal superposition over *all* FE modes
  (``scipy.linalg.eigh``, ``Φᵀ M Φ = I``), each modal equation integrated by the
  Newmark average-acceleration rule from rest, ``n_steps`` steps over the crossing
  ``2L/V``; the midspan deflection's maximum refined by a parabola through the
  largest sample and its neighbours; the static envelope by static solves for 8001
  load positions, refined the same way.

Convergence of the FE model (the basis of the tolerance), maximum deflection at the
first midspan, relative change from (ne, n_steps) = (16, 4000) to (32, 8000) and to
(64, 32000) [measured]: α = 0.3: 1.0e-5, 1.4e-5; α = 0.6: 1.0e-6, 1.6e-6; α = 1.0:
2.6e-5, 2.6e-5; the FE values at (32, 8000) and (64, 32000) differ by at most 3.5e-6.
The library's modal solution with 30 modes moves by at most 1.2e-5 when it gets 60.
The tolerance, 1e-4 on the maximum and on the DAF, is about twice the sum of the
bound on the FE change (the coarse model's error, an upper bound of the fine one's:
≤ 4e-5, checked in the test) and the library's truncation (≤ 1.2e-5). The speed parameter is
``α = V / (2 f_1 L)`` with ``f_1 = (π/L)² √(EI/m) / 2π``, the first (antisymmetric)
two-span frequency, written here from the closed form.
"""

import math

import jax
import numpy as np
import pytest
import scipy.linalg as sl

import maglev_jax as mj
from paperdata import EI, E, I, L, M

pytestmark = pytest.mark.xdist_group("validation_test_two_span_independent")

P = 1.0e5
N_MODES = 30
SOLVER = mj.SolverConfig(method="dopri8", rtol=1e-10, atol=1e-15, n_save=8001)
F1 = (math.pi / L) ** 2 * math.sqrt(EI / M) / (2 * math.pi)  # Hz
FINE, COARSE = (32, 8000), (16, 4000)
TOL = 1e-4
FE_CONVERGENCE = 4e-5


# -- the finite-element model ---------------------------------------------------------


def fe_matrices(ne):
    """Stiffness and consistent mass of the two spans, ``ne`` elements each, with the
    deflection DOFs of the three supports removed; the free DOF indices (DOF ``2i``
    is the deflection of node ``i``, ``2i + 1`` its slope) and the element length."""
    h = L / ne
    n_dof = 2 * (2 * ne + 1)
    k_e = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    m_e = M * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                  [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    K = np.zeros((n_dof, n_dof))
    Mm = np.zeros((n_dof, n_dof))
    for e in range(2 * ne):
        d = slice(2 * e, 2 * e + 4)
        K[d, d] += k_e
        Mm[d, d] += m_e
    free = np.setdiff1d(np.arange(n_dof), [0, 2 * ne, 4 * ne])  # w = 0 at x = 0, L, 2L
    return K[np.ix_(free, free)], Mm[np.ix_(free, free)], free, h


def fe_loads(x, ne, h, free):
    """Consistent nodal loads of ``P`` at each position of ``x`` (rows), on the free DOFs."""
    x = np.asarray(x, float)
    e = np.clip((x // h).astype(int), 0, 2 * ne - 1)
    s = (x - e * h) / h
    shape = np.stack([1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3), 3 * s**2 - 2 * s**3, h * (s**3 - s**2)], -1)
    F = np.zeros((x.size, 2 * (2 * ne + 1)))
    F[np.arange(x.size)[:, None], 2 * e[:, None] + np.arange(4)] = P * shape
    return F[:, free]


def parabolic_max(y):
    j = int(np.argmax(y))
    if 0 < j < y.size - 1:
        ym, y0, yp = y[j - 1], y[j], y[j + 1]
        c = ym - 2 * y0 + yp
        if c < 0:
            return y0 - 0.125 * (ym - yp) ** 2 / c
    return float(y[j])


def fe_crossing(ne, n_steps, V):
    """``(max deflection at x = L/2 over the crossing, static envelope there)`` (m)."""
    K, Mm, free, h = fe_matrices(ne)
    w2, Phi = sl.eigh(K, Mm)
    probe = int(np.flatnonzero(free == 2 * (ne // 2))[0])  # deflection DOF of the node at L/2
    dt = 2 * L / V / n_steps
    Q = fe_loads(V * dt * np.arange(n_steps + 1), ne, h, free) @ Phi  # modal forces
    c0 = 4.0 / dt**2
    q, v = np.zeros(w2.size), np.zeros(w2.size)
    a = Q[0] - w2 * q
    w = np.empty(n_steps + 1)
    w[0] = 0.0
    phi_p = Phi[probe]
    for n in range(1, n_steps + 1):  # Newmark, γ = 1/2, β = 1/4
        qn = (Q[n] + c0 * q + (4.0 / dt) * v + a) / (w2 + c0)
        an = c0 * (qn - q) - (4.0 / dt) * v - a
        v = v + 0.5 * dt * (a + an)
        q, a = qn, an
        w[n] = phi_p @ q
    static = np.linalg.solve(K, fe_loads(np.linspace(0.0, 2 * L, 8001), ne, h, free).T)[probe]
    return parabolic_max(w), parabolic_max(static)


def fe_modes(ne):
    K, Mm, free, h = fe_matrices(ne)
    w2, Phi = sl.eigh(K, Mm)
    return np.sqrt(w2), Phi, free, h


# -- the library's modal solution -------------------------------------------------------


@pytest.fixture(scope="module")
def library_run():
    beam = mj.two_span(L, E, I, M, 0.0, N_MODES)
    run = jax.jit(lambda V: mj.simulate(beam, mj.MovingForces([P]), V, tail_s=0.0, solver=SOLVER))
    return run


@pytest.mark.parametrize("alpha", [0.3, 0.6, 1.0])
def test_two_span_moving_force_matches_finite_elements(library_run, alpha):
    """Maximum deflection at the first midspan and DAF of ``mj.simulate`` (30 modes)
    against the FE model, within 1e-4 (module docstring). Catches wrong two-span mode
    shapes or frequencies (e.g. a symmetric root or an antisymmetric mode out of
    place, a wrong ``tan μ = tanh μ`` root) and a wrong modal mass (the response
    scales as ``1/M_k``: a 5 % error moves the maximum by several per cent), and a
    wrong static envelope in the DAF. Measured library/FE − 1 (maximum and DAF
    alike): +7.8e-6, +4.0e-6, −4.5e-6 at α = 0.3, 0.6, 1.0 (DAF 1.2351, 1.5222,
    1.4271); the static envelopes agree to 1.5e-9."""
    V = alpha * 2 * F1 * L
    fine_max, fine_static = fe_crossing(*FINE, V)
    coarse_max, _ = fe_crossing(*COARSE, V)
    assert abs(coarse_max / fine_max - 1.0) <= FE_CONVERGENCE  # the FE model is converged well inside TOL
    r = library_run(V)
    assert bool(r.success)
    np.testing.assert_allclose(float(r.probes[0]), L / 2, rtol=1e-14)
    assert float(r.static_deflection[0]) == pytest.approx(fine_static, rel=1e-7)
    assert float(r.max_deflection()[0]) == pytest.approx(fine_max, rel=TOL)
    assert float(r.daf()[0]) == pytest.approx(fine_max / fine_static, rel=TOL)
    assert fine_max / fine_static > 1.2  # a dynamic case: the amplification is far above the tolerance


def test_two_span_frequencies_and_modal_masses_match_finite_elements():
    """The first eight frequencies and the mass-normalised modal products
    ``φ_k(a) φ_k(b) / M_k`` (independent of the shapes' normalisation and sign) at four
    points of both spans, library against FE with 32 elements per span. The FE error
    converges as ``h⁴``: with ``Δ`` the change from 16 to 32 elements, the 32-element
    model's own error is ``Δ/15``, and the library must lie within ``Δ/4`` of it, mode
    by mode (measured: frequencies ``Δ`` = 1e-6 – 3.1e-4 relative, library − FE
    6e-8 – 2.1e-5, i.e. ``Δ/15``; products ``Δ`` = 3.9e-6 – 1.2e-3 of the mode's
    largest product, library − FE 2.6e-7 – 8.4e-5). Catches swapped or wrong
    symmetric/antisymmetric roots (the order is anti, sym, anti, sym, ...:
    ``μ = π, 3.9266, 2π, 7.0686``), a wrong modal mass or a wrong shape."""
    n = 8
    beam = mj.two_span(L, E, I, M, 0.0, n)
    w_lib = np.asarray(beam.frequencies())
    fine, coarse = fe_modes(32), fe_modes(16)
    c = math.sqrt(EI / M) / L**2  # ω = μ² c
    np.testing.assert_allclose(w_lib[:4], np.array([math.pi, 3.926602312, 2 * math.pi, 7.068582745]) ** 2 * c,
                               rtol=1e-9)
    change = np.abs(fine[0][:n] / coarse[0][:n] - 1.0)
    assert np.all(change < 1e-3)
    assert np.all(np.abs(w_lib / fine[0][:n] - 1.0) <= change / 4)

    fractions = np.array([0.25, 0.5, 1.25, 1.625])  # node positions of both meshes (units of L)
    phi = np.asarray(beam.mode_shapes(fractions * L)[0])  # (4, n)
    lib = np.einsum("ak,bk->kab", phi, phi) / np.asarray(beam.modal_masses())[:, None, None]

    def fe_products(modes, ne):
        _, Phi, free, _ = modes
        rows = [int(np.flatnonzero(free == 2 * round(f * ne))[0]) for f in fractions]
        v = Phi[rows, :n]  # M-normalised: M_k = 1
        return np.einsum("ak,bk->kab", v, v)

    pf, pc = fe_products(fine, 32), fe_products(coarse, 16)
    scale = np.max(np.abs(pf), axis=(1, 2))
    delta = np.max(np.abs(pf - pc), axis=(1, 2)) / scale
    err = np.max(np.abs(lib - pf), axis=(1, 2)) / scale
    assert np.all(delta < 2e-3)
    assert np.all(err <= delta / 4), (err, delta)
