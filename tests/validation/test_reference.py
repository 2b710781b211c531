"""Tests of the independent NumPy/SciPy reference implementation."""

import math

import numpy as np
import pytest

from maglev_jax.validation.reference import (
    G,
    assemble_maglev_cars,
    beam_reference,
    fe_frequencies,
    matrices_6dof,
    simulate_reference,
    static_deflection_reference,
    two_span_symmetric_roots,
)

# paper's guideway (Table 1)
L = 24.768
E = 35.6841e9
I2 = 0.5432
MPL = 3470.9
EI = E * I2
OMEGA1 = (math.pi / L) ** 2 * math.sqrt(EI / MPL)
F1 = OMEGA1 / (2 * math.pi)


def paper_config(speed=150.0, n_modes=10, tail_s=0.5):
    return {
        "guideway": {"rigid": False, "span_lengths": [L, L], "elastic_modulus": E,
                     "second_moment": I2, "mass_per_length": MPL,
                     "damping_ratio": 0.006, "n_modes": n_modes},
        "vehicle": {"type": "maglev-car", "length": 24.768, "car_mass": 29200.0,
                    "pitch_inertia": 1.75e6, "frame_mass_total": 32000.0,
                    "n_cars": 1, "car_spacing": None},
        "suspension": {"kp": 2.95e7, "cp": 537500.0, "ks": 170300.0, "cs": 21150.0},
        "simulation": {"speed": speed, "tail_s": tail_s},
    }


def moving_force_config(spans, speed, n_modes, load=1.0e5):
    return {
        "guideway": {"rigid": False, "span_lengths": spans, "elastic_modulus": E,
                     "second_moment": I2, "mass_per_length": MPL,
                     "damping_ratio": 0.0, "n_modes": n_modes},
        "vehicle": {"type": "moving-force", "loads": [load], "offsets": [0.0]},
        "suspension": {},
        "simulation": {"speed": speed, "tail_s": 0.0},
    }


# ---------------------------------------------------------------------------
# guideway modes
# ---------------------------------------------------------------------------
def test_tan_tanh_roots():
    r = two_span_symmetric_roots(3)
    np.testing.assert_allclose(np.round(r, 4), [3.9266, 7.0686, 10.2102])
    np.testing.assert_allclose(np.tan(r), np.tanh(r), rtol=0, atol=1e-12)


def test_two_span_frequency_ratios():
    one = beam_reference([L], 1, EI, MPL)
    two = beam_reference([L, L], 4, EI, MPL)
    assert two.method == "two-span"
    np.testing.assert_allclose(two.omega[0], one.omega[0], rtol=1e-4)
    np.testing.assert_allclose(two.omega / two.omega[0], [1.0, 1.5622, 4.000, 5.0625],
                               atol=1e-4)
    np.testing.assert_allclose(two.omega, two.lam**2 * math.sqrt(EI / MPL), rtol=1e-14)


def test_eq6_literal_matches_mirror():
    """Eq. (6) as printed equals the evaluated shape on [L, 2L] (low modes)."""
    beam = beam_reference([L, L], 6, EI, MPL)
    sym = beam._data["symmetric"]
    x = np.linspace(L, 2 * L, 101)
    phi, dphi = beam.shapes(x)
    for k in np.nonzero(sym)[0]:
        lam = beam.lam[k]
        u = lam * (x - L)
        cot = 1.0 / math.tan(lam * L)
        lit = np.cos(u) - np.cosh(u) - cot * (np.sin(u) - np.sinh(u))
        dlit = lam * (-np.sin(u) - np.sinh(u) - cot * (np.cos(u) - np.cosh(u)))
        np.testing.assert_allclose(phi[:, k], lit, rtol=0, atol=1e-8)
        np.testing.assert_allclose(dphi[:, k], dlit, rtol=0, atol=1e-8 * lam)


def test_shapes_zero_off_beam():
    for spans, method in (([L], "auto"), ([L, L], "auto"), ([L, 0.8 * L, L], "auto")):
        beam = beam_reference(spans, 5, EI, MPL, method=method)
        phi, dphi = beam.shapes(np.array([-1.0, -1e-9, beam.total_length + 1e-9, 1e3]))
        assert phi.shape == (4, 5)
        assert np.all(phi == 0) and np.all(dphi == 0)
        phi, _ = beam.shapes(np.concatenate([[0.0], np.cumsum(spans)]))
        np.testing.assert_allclose(phi, 0.0, atol=1e-12)


def test_fe_single_span_frequencies():
    exact = (np.arange(1, 7) * math.pi / L) ** 2 * math.sqrt(EI / MPL)
    f40 = fe_frequencies([L], EI, MPL, 6, elements_per_span=40)
    err40 = f40 / exact - 1.0
    # Hermite cubics with consistent mass: omega_h / omega - 1 = (k pi h / L)^4 / 1440
    # (upper bound, fourth-order convergence)
    assert np.all(err40 > 0)
    np.testing.assert_allclose(err40[:2], 0.0, atol=1e-6)
    np.testing.assert_allclose(err40, (np.arange(1, 7) * math.pi / 40) ** 4 / 1440,
                               rtol=1e-2)
    f160 = fe_frequencies([L], EI, MPL, 6, elements_per_span=160)
    np.testing.assert_allclose(f160, exact, rtol=1e-6)


def test_fe_two_span_vs_closed_form():
    closed = beam_reference([L, L], 10, EI, MPL)
    fe = fe_frequencies([L, L], EI, MPL, 10)
    np.testing.assert_allclose(fe[:6], closed.omega[:6], rtol=1e-5)
    np.testing.assert_allclose(fe, closed.omega, rtol=5e-5)


def test_fe_mode_shapes_match_closed_form():
    closed = beam_reference([L, L], 6, EI, MPL)
    fe = beam_reference([L, L], 6, EI, MPL, method="fe")
    assert fe.method == "fe"
    x = np.linspace(0.0, 2 * L, 997)
    p1, d1 = closed.shapes(x)
    p2, d2 = fe.shapes(x)
    for k in range(6):
        c = (p1[:, k] @ p2[:, k]) / (p2[:, k] @ p2[:, k])  # sign and normalisation
        np.testing.assert_allclose(c * p2[:, k], p1[:, k], rtol=0,
                                   atol=2e-5 * np.abs(p1[:, k]).max())
        np.testing.assert_allclose(c * d2[:, k], d1[:, k], rtol=0,
                                   atol=5e-4 * np.abs(d1[:, k]).max())
        # generalised masses scale with the square of the normalisation
        np.testing.assert_allclose(c**2 * fe.Mk[k], closed.Mk[k], rtol=1e-5)


@pytest.mark.parametrize("spans,method", [([L], "auto"), ([L, L], "auto"),
                                          ([20.0, 30.0, 25.0], "auto")])
def test_generalised_mass_by_quadrature(spans, method):
    beam = beam_reference(spans, 8, EI, MPL, method=method)
    edges = np.concatenate([[0.0], np.cumsum(spans)])
    xg, wg = np.polynomial.legendre.leggauss(300)
    total = np.zeros(8)
    for a, b in zip(edges[:-1], edges[1:]):
        x = 0.5 * (b - a) * (xg + 1) + a
        phi, _ = beam.shapes(x)
        total += 0.5 * (b - a) * MPL * (wg @ phi**2)
    np.testing.assert_allclose(beam.Mk, total, rtol=1e-6)


# ---------------------------------------------------------------------------
# static deflection
# ---------------------------------------------------------------------------
def test_static_single_span_central_load():
    P = 1.0e5
    y = static_deflection_reference([L], EI, [P], [L / 2], [L / 2])
    np.testing.assert_allclose(y, P * L**3 / (48 * EI), rtol=1e-10)


def test_static_two_span_central_load():
    P = 1.0e5
    y = static_deflection_reference([L, L], EI, [P], [L / 2], np.array([L / 2, L, -1.0]))
    np.testing.assert_allclose(y[0], 23 * P * L**3 / (1536 * EI), rtol=1e-10)
    assert abs(y[1]) < 1e-18 and y[2] == 0.0
    # uplift of span 2 under a load on span 1
    assert static_deflection_reference([L, L], EI, [P], [L / 2], [1.5 * L]) < 0


def test_static_vs_modal_sum_unequal_spans():
    spans = [20.0, 30.0, 25.0]
    beam = beam_reference(spans, 60, EI, MPL, elements_per_span=40)
    a, P = 33.0, 1.0e5
    x = np.array([10.0, 33.0, 60.0])
    phi_a, _ = beam.shapes(np.array([a]))
    phi_x, _ = beam.shapes(x)
    modal = phi_x @ (phi_a[0] * P / (beam.Mk * beam.omega**2))
    exact = static_deflection_reference(spans, EI, [P], [a], x)
    np.testing.assert_allclose(modal, exact, rtol=1e-4)


# ---------------------------------------------------------------------------
# vehicle matrices
# ---------------------------------------------------------------------------
def test_matrices_6dof_vs_assembly():
    args = dict(m_v=29200.0, I_v=1.75e6, m_f=8000.0, L_v=24.768, kp=2.95e7,
                cp=537500.0, ks=170300.0, cs=21150.0)
    M, Gm, K = matrices_6dof(**args)
    M2, G2, K2, Esel = assemble_maglev_cars(1, **args)
    np.testing.assert_allclose(M2, M, rtol=1e-14)
    np.testing.assert_allclose(G2, Gm, rtol=1e-14, atol=1e-9)
    np.testing.assert_allclose(K2, K, rtol=1e-14, atol=1e-9)
    np.testing.assert_array_equal(Esel, np.vstack([np.eye(4), np.zeros((2, 4))]))
    np.testing.assert_allclose(K, K.T)
    # two cars with per-frame arrays equal to the scalars: block diagonal
    arr = {k: (np.full(8, v) if k in ("kp", "cp", "ks", "cs") else v)
           for k, v in args.items()}
    M3, G3, K3, _ = assemble_maglev_cars(2, **arr)
    Z = np.zeros((6, 6))
    np.testing.assert_allclose(K3, np.block([[K, Z], [Z, K]]), atol=1e-9)
    np.testing.assert_allclose(G3, np.block([[Gm, Z], [Z, Gm]]), atol=1e-9)
    np.testing.assert_allclose(M3, np.block([[M, Z], [Z, M]]))


# ---------------------------------------------------------------------------
# moving force validation (Fryba)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("alpha,daf", [(0.1, 1.0965), (0.3, 1.4105), (1.0, 1.5481)])
def test_fryba_single_span_daf(alpha, daf):
    P = 1.0e5
    V = alpha * 2 * F1 * L
    res = simulate_reference(moving_force_config([L], V, 12, P), n_eval=4001, rtol=1e-9)
    assert res["t_end"] == pytest.approx(L / V)
    got = res["deflection"][:, 0].max() / (P * L**3 / (48 * EI))
    assert got == pytest.approx(daf, rel=2e-3)
    np.testing.assert_allclose(res["contact_force"], P)


def test_fryba_series_single_span():
    """Time history at midspan against Fryba's closed-form series."""
    P, alpha = 1.0e5, 0.3
    V = alpha * 2 * F1 * L
    n = 12
    t = np.linspace(0.0, L / V, 301)
    res = simulate_reference(moving_force_config([L], V, n, P), t_eval=t, rtol=1e-10)
    Om = math.pi * V / L
    k = np.arange(1, n + 1)[:, None]
    series = ((np.sin(k * Om * t) - alpha / k * np.sin(k**2 * OMEGA1 * t))
              / (k**2 * (k**2 - alpha**2)) * np.sin(k * math.pi / 2)).sum(0)
    y = 2 * P * L**3 / (math.pi**4 * EI) * series
    np.testing.assert_allclose(res["deflection"][:, 0], y, rtol=0,
                               atol=1e-7 * np.abs(y).max())


@pytest.mark.parametrize("alpha,daf", [(0.3, 1.238), (1.0, 1.431)])
def test_two_span_moving_force_daf(alpha, daf):
    P = 1.0e5
    V = alpha * 2 * F1 * L
    res = simulate_reference(moving_force_config([L, L], V, 12, P), n_eval=4001, rtol=1e-9)
    assert res["t_end"] == pytest.approx(2 * L / V)
    got = res["deflection"][:, 0].max() / (23 * P * L**3 / (1536 * EI))
    assert got == pytest.approx(daf, rel=5e-3)


def test_closed_form_and_fe_simulations_agree():
    V = 0.3 * 2 * F1 * L
    cfg = moving_force_config([L, L], V, 6)
    a = simulate_reference(cfg, n_eval=501, rtol=1e-10)
    b = simulate_reference(cfg, n_eval=501, rtol=1e-10, beam_method="fe",
                           elements_per_span=80)
    np.testing.assert_allclose(b["deflection"], a["deflection"], rtol=0,
                               atol=1e-5 * np.abs(a["deflection"]).max())


# ---------------------------------------------------------------------------
# vehicles with degrees of freedom
# ---------------------------------------------------------------------------
def test_sprung_mass_on_rigid_guideway_harmonic_irregularity():
    m, k, c = 5750.0, 1595e3, 2.0e4
    V, a, wl = 20.0, 1e-3, 10.0
    w = 2 * math.pi * V / wl
    cfg = {"guideway": {"rigid": True, "span_lengths": [25.0], "n_modes": 0},
           "vehicle": {"type": "sprung-mass", "mass": m, "stiffness": k, "damping": c},
           "suspension": {}, "simulation": {"speed": V, "tail_s": 10.0}}

    def irr(x):
        return a * np.sin(2 * math.pi * x / wl), a * 2 * math.pi / wl * np.cos(2 * math.pi * x / wl)

    t = np.linspace(8.0, 11.25, 2001)
    res = simulate_reference(cfg, t_eval=t, irregularity=irr, rtol=1e-10)
    H = abs((k + 1j * c * w) / (k - m * w**2 + 1j * c * w))
    z = res["Y"][:, 0]
    assert z.max() == pytest.approx(H * a, rel=2e-3)
    assert np.all(res["deflection"] == 0)
    np.testing.assert_allclose(res["air_gap"][:, 0], z - irr(res["contact_x"][:, 0])[0])
    # force balance: m z'' = -F and contact force = W + F
    F = res["contact_force"][:, 0] - m * G
    np.testing.assert_allclose(m * res["car_body_accel"][:, 0], -F, rtol=1e-10, atol=1e-9)


def test_maglev_car_paper_case():
    res = simulate_reference(paper_config(150.0), rtol=1e-8)
    nt = len(res["t"])
    assert res["Y"].shape == (nt, 6) and res["q"].shape == (nt, 10)
    assert res["contact_force"].shape == (nt, 4)
    assert res["frame_accel"].shape == (nt, 4)
    for key in ("Y", "Yd", "Ydd", "q", "deflection", "contact_force", "air_gap"):
        assert np.all(np.isfinite(res[key])), key
    peak = res["deflection"].max(axis=0)
    assert np.all((1e-4 < peak) & (peak < 1e-1))
    np.testing.assert_allclose(res["jump_times"],
                               np.array([1, 2, 3, 8, 9, 10, 11]) * L / 4 / 150.0)
    assert res["nfev"] > 0
    # vehicle at rest before contact on the beam starts to move and the total
    # contact force at t=0 equals the static weight
    np.testing.assert_allclose(res["contact_force"][0].sum(), (29200 + 32000) * G)
    # momentum balance of the whole vehicle: sum of masses x accelerations
    m_f = 8000.0
    F = res["contact_force"] - (29200 + 32000) * G / 4
    lhs = m_f * res["frame_accel"].sum(1) + 29200.0 * res["car_body_accel"][:, 0]
    np.testing.assert_allclose(lhs, -F.sum(1), rtol=0, atol=1e-8 * np.abs(F).max())


def test_per_frame_parameters_and_two_cars():
    t = np.linspace(0.0, 0.95 * L / 150.0, 101)  # before car 2 reaches the beam
    cfg = paper_config(150.0, n_modes=6, tail_s=0.1)
    a = simulate_reference(cfg, t_eval=t, rtol=1e-10)
    cfg2 = paper_config(150.0, n_modes=6, tail_s=0.1)
    cfg2["suspension"] = {k: np.full(4, v) for k, v in cfg["suspension"].items()}
    b = simulate_reference(cfg2, t_eval=t, rtol=1e-10)
    np.testing.assert_allclose(b["deflection"], a["deflection"], rtol=1e-12, atol=1e-15)
    cfg3 = paper_config(150.0, n_modes=6, tail_s=0.1)
    cfg3["vehicle"]["n_cars"] = 2
    cfg3["suspension"] = {k: np.full(8, v) for k, v in cfg["suspension"].items()}
    c = simulate_reference(cfg3, t_eval=t, rtol=1e-10)
    assert c["Y"].shape == (101, 12) and c["car_body_accel"].shape == (101, 2)
    assert c["contact_x"].shape == (101, 8)
    np.testing.assert_allclose(c["t_end"], (2 * L + 1.75 * L) / 150.0 + 0.1)
    # causality: until car 2 enters, car 1 and the beam move as for one car,
    # and car 2 stays at rest
    scale = np.abs(a["deflection"]).max()
    np.testing.assert_allclose(c["deflection"], a["deflection"], rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(c["Y"][:, :6], a["Y"], rtol=0,
                               atol=1e-7 * np.abs(a["Y"]).max())
    np.testing.assert_allclose(c["Y"][:, 6:], 0.0, atol=1e-20)
    full = simulate_reference(cfg3, n_eval=501, rtol=1e-8)
    assert np.all(np.isfinite(full["deflection"]))
    assert 1e-4 < full["deflection"].max() < 1e-1
