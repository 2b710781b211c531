"""Guideway roughness: PSD models, conversions, random profile generators, plot."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.integrate
import scipy.signal
import scipy.special

from maglev_jax.model.irregularity import (
    AMPLITUDES,
    CosineSum,
    HermiteProfile,
    Irregularity,
    LinearProfile,
    filter_profile,
    PeriodicProfile,
    grid_size,
    periodic_profile,
    sample_profile,
    spectral_profile,
)
from maglev_jax.model.profiles import ProfileGenerator
from maglev_jax.io.plots import plot_profile_psd
from maglev_jax.model.spectra import (
    DEFAULT_ROUGHNESS,
    FilterPSD,
    GermanPSD,
    PowerLaw,
    make_psd,
    time_domain,
    to_cycles_per_metre,
)

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("model_test_roughness")

A0 = 4.032e-7


def models():
    return {
        "power-1.5": PowerLaw(wavelength_min=0.5, wavelength_max=5.0, A=2e-7, w=1.5),
        "power-2": PowerLaw(wavelength_min=0.5, wavelength_max=100.0, A=A0, w=2.0),
        "power-2.5": PowerLaw(wavelength_min=5.0, wavelength_max=100.0, A=1e-7, w=2.5),
        "power-1": PowerLaw(wavelength_min=1.0, wavelength_max=100.0, A=1e-6, w=1.0),
        "filter": FilterPSD(wavelength_min=0.5, wavelength_max=200.0, strength=2e-6, r_f=0.5),
        "german-low": GermanPSD.low(),
        "german-high": GermanPSD.high(0.5, 300.0),
    }


def quad(f, a, b):
    """``∫_a^b f`` by adaptive quadrature in ``u = ln Ω`` (smooth for these spectra)."""
    g = lambda u: math.exp(u) * float(f(math.exp(u)))
    val, err = scipy.integrate.quad(g, math.log(a), math.log(b), epsabs=0.0, epsrel=1e-13, limit=200)
    return val


def band(psd):
    lo, hi = psd.band()
    return float(lo), float(hi)


# ---------------------------------------------------------------------------
# PSD models
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(models()))
def test_variance_and_band_integral_match_quadrature(name):
    psd = models()[name]
    lo, hi = band(psd)
    ref = quad(psd, lo, hi)
    assert float(psd.variance()) == pytest.approx(ref, rel=1e-8)
    # sub-intervals, including a very narrow one (no cancellation)
    for a, b in [(lo, math.sqrt(lo * hi)), (0.3 * lo + 0.7 * hi, hi), (1.7 * lo, 1.7 * lo * (1 + 1e-6))]:
        assert float(psd.band_integral(a, b)) == pytest.approx(quad(psd, a, b), rel=1e-8)
    # vectorised: the bins add up to the variance
    edges = np.geomspace(lo, hi, 33)
    assert float(jnp.sum(psd.band_integral(edges[:-1], edges[1:]))) == pytest.approx(ref, rel=1e-12)


def test_power_law_integral_continuous_and_differentiable_through_w1():
    f = lambda w: PowerLaw(wavelength_min=1.0, wavelength_max=100.0, A=1.0, w=w).variance()
    lo, hi = 2 * math.pi / 100, 2 * math.pi
    assert float(f(1.0)) == pytest.approx(math.log(hi / lo), rel=1e-14)
    assert float(f(1.0 + 1e-9)) == pytest.approx(float(f(1.0)), rel=1e-8)
    g = float(jax.grad(f)(1.0))
    fd = (float(f(1.0 + 1e-5)) - float(f(1.0 - 1e-5))) / 2e-5
    assert g == pytest.approx(fd, rel=1e-6)
    assert np.isfinite(g)


def test_fields_are_traced_jit_vmap_grad():
    v = jax.jit(lambda A: PowerLaw(wavelength_min=0.5, wavelength_max=100.0, A=A, w=2.0).variance())(A0)
    assert float(v) == pytest.approx(float(make_psd(**DEFAULT_ROUGHNESS).variance()), rel=1e-14)
    gA = jax.grad(lambda A: GermanPSD(wavelength_min=1.0, wavelength_max=100.0, A_v=A, omega_c=0.8246,
                                      omega_r=0.0206).variance())(1.0)
    assert float(gA) == pytest.approx(float(GermanPSD.low().variance()) / 4.032e-7, rel=1e-12)
    rs = jnp.array([0.1, 0.5, 2.0])
    out = jax.vmap(lambda r: FilterPSD(wavelength_min=1.0, wavelength_max=100.0, strength=1.0,
                                       r_f=r).stationary_variance())(rs)
    np.testing.assert_allclose(out, np.pi * np.asarray(rs) / 2, rtol=1e-14)


def test_power_law_slope():
    for w in (1.5, 2.0, 2.5):
        psd = PowerLaw(wavelength_min=0.5, wavelength_max=100.0, A=1e-7, w=w)
        om = np.geomspace(0.1, 10.0, 9)
        slope = np.polyfit(np.log(om), np.log(np.asarray(psd(om))), 1)[0]
        assert slope == pytest.approx(-w, abs=1e-12)


def test_filter_shape_and_stationary_variance():
    psd = FilterPSD(wavelength_min=0.5, wavelength_max=100.0, strength=3e-6, r_f=0.7)
    assert float(psd(0.7)) == pytest.approx(1.5e-6, rel=1e-14)
    assert float(psd(0.0)) == pytest.approx(3e-6, rel=1e-14)
    val, _ = scipy.integrate.quad(lambda o: float(psd(o)), 0, np.inf, epsrel=1e-12)
    assert float(psd.stationary_variance()) == pytest.approx(val, rel=1e-8)
    assert float(psd.stationary_variance()) == pytest.approx(3e-6 * math.pi * 0.7 / 2, rel=1e-14)


def test_german_medium_wave_asymptote():
    # S Ω²/A_v = 1 / ((1 + (Ω_r/Ω)²)(1 + (Ω/Ω_c)²)) → 1 only for Ω_r ≪ Ω ≪ Ω_c. With the
    # published corners Ω_c/Ω_r = 40, so the closest approach, at Ω = √(Ω_r Ω_c) ≈ 0.130,
    # is 1/(1 + Ω_r/Ω_c)² = 0.952: the published spectrum is within 5 %, not 1 %, of A_v/Ω².
    for psd in (GermanPSD.low(), GermanPSD.high()):
        om = 0.13
        ratio = float(psd(om)) * om**2 / float(psd.A_v)
        assert ratio == pytest.approx(1 / ((1 + (0.0206 / om) ** 2) * (1 + (om / 0.8246) ** 2)), rel=1e-13)
        assert 0.95 < ratio < 0.953
    # with well separated corners the asymptote is reached to 1 %
    wide = GermanPSD(wavelength_min=1.0, wavelength_max=100.0, A_v=4.032e-7, omega_c=100.0, omega_r=1e-3)
    om = math.sqrt(100.0 * 1e-3)
    assert float(wide(om)) == pytest.approx(4.032e-7 / om**2, rel=1e-2)
    # the long- and short-wave limits
    low = GermanPSD.low()
    assert float(low(1e-6)) == pytest.approx(4.032e-7 / 0.0206**2, rel=1e-6)
    assert float(low(1e3)) == pytest.approx(4.032e-7 * 0.8246**2 / 1e12, rel=1e-5)


def test_default_is_german_low_asymptote():
    d = make_psd(**DEFAULT_ROUGHNESS)
    assert isinstance(d, PowerLaw)
    assert float(d.A) == float(GermanPSD.low().A_v) and float(d.w) == 2.0
    lo, hi = band(d)
    assert (lo, hi) == pytest.approx((2 * math.pi / 100, 2 * math.pi / 0.5), rel=1e-15)
    assert float(d.variance()) == pytest.approx(A0 * (1 / lo - 1 / hi), rel=1e-14)


@pytest.mark.parametrize("name", ["power-2", "filter", "german-low"])
def test_conversions_keep_the_variance(name):
    psd = models()[name]
    lo, hi = band(psd)
    var = float(psd.variance())
    assert quad(lambda n: to_cycles_per_metre(psd, n), lo / (2 * math.pi), hi / (2 * math.pi)) == pytest.approx(
        var, rel=1e-8)
    V = 100.0
    assert quad(lambda w: time_domain(psd, w, V), V * lo, V * hi) == pytest.approx(var, rel=1e-8)
    assert float(to_cycles_per_metre(psd, 0.3)) == pytest.approx(2 * math.pi * float(psd(2 * math.pi * 0.3)))
    assert float(time_domain(psd, 50.0, V)) == pytest.approx(float(psd(0.5)) / V)


# ---------------------------------------------------------------------------
# make_psd
# ---------------------------------------------------------------------------


def test_make_psd_models():
    p = make_psd("power-law", A=1e-7, w=2.5, wavelength_min=1.0, wavelength_max=50.0, r_f=None)
    assert isinstance(p, PowerLaw) and float(p.w) == 2.5 and float(p.wavelength_max) == 50.0
    assert isinstance(make_psd(), PowerLaw)
    f = make_psd("filter", r_f=0.3, strength=1e-6, A=4e-7, w=2.0)  # unused keys are ignored
    assert isinstance(f, FilterPSD) and float(f.r_f) == 0.3
    lo = make_psd("german-low", wavelength_min=2.0)
    hi = make_psd("german-high")
    assert isinstance(lo, GermanPSD) and float(lo.A_v) == 4.032e-7 and float(lo.wavelength_min) == 2.0
    assert float(hi.A_v) == 1.080e-6 and float(hi.omega_c) == 0.8246 and float(hi.omega_r) == 0.0206
    assert float(hi.wavelength_min) == 1.0 and float(hi.wavelength_max) == 100.0


@pytest.mark.parametrize("model,kw,key", [
    ("power-law", dict(A=-1.0), "A"),
    ("power-law", dict(w=0.0), "w"),
    ("power-law", dict(wavelength_min=0.0), "wavelength_min"),
    ("power-law", dict(wavelength_min=10.0, wavelength_max=5.0), "wavelength_max"),
    ("filter", dict(r_f=-0.5, strength=1e-6), "r_f"),
    ("filter", dict(r_f=0.5, strength=float("nan")), "strength"),
    ("filter", dict(strength=1e-6), "r_f"),
    ("german-high", dict(wavelength_max=0.5), "wavelength_max"),
    ("power-law", dict(Amplitude=1.0), "Amplitude"),
])
def test_make_psd_bad_values_name_the_key(model, kw, key):
    with pytest.raises(ValueError, match=rf"roughness\.{key}"):
        make_psd(model, **kw)


def test_make_psd_unknown_model_lists_names():
    with pytest.raises(ValueError) as e:
        make_psd("gaussian")
    for name in ("power-law", "filter", "german-low", "german-high"):
        assert name in str(e.value)


def test_constructors_validate():
    with pytest.raises(ValueError, match=r"roughness\.A"):
        PowerLaw(wavelength_min=1.0, wavelength_max=10.0, A=0.0, w=2.0)
    with pytest.raises(ValueError, match=r"roughness\.omega_c"):
        GermanPSD(wavelength_min=1.0, wavelength_max=10.0, A_v=1.0, omega_c=0.01, omega_r=0.02)


# ---------------------------------------------------------------------------
# Spectral generator
# ---------------------------------------------------------------------------

POWER2 = PowerLaw(wavelength_min=1.0, wavelength_max=100.0, A=A0, w=2.0)
LENGTH, DX = 2000.0, 0.1


@pytest.fixture(scope="module")
def power2_samples():
    """64 realizations of POWER2 on x ∈ [0, 2000] m, dx = 0.1 m (default n_components = 3960)."""
    gen = jax.jit(jax.vmap(lambda k: sample_profile(spectral_profile(k, POWER2, length=LENGTH), 0.0, LENGTH, DX).h))
    keys = jax.random.split(jax.random.key(2024), 64)
    return np.concatenate([np.asarray(gen(keys[i:i + 16])) for i in range(0, 64, 16)])


def test_spectral_profile_deterministic_and_exact_variance():
    psd = models()["german-low"]
    x = jnp.linspace(0.0, 300.0, 1001)
    for amp in AMPLITUDES:
        a = spectral_profile(jax.random.key(7), psd, 512, amplitudes=amp)
        b = spectral_profile(jax.random.key(7), psd, 512, amplitudes=amp)
        c = spectral_profile(jax.random.key(8), psd, 512, amplitudes=amp)
        assert isinstance(a, CosineSum)
        assert np.array_equal(np.asarray(a(x)[0]), np.asarray(b(x)[0]))
        for f in ("amplitudes", "wavenumbers", "phases"):
            assert np.array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f)))
        assert not np.allclose(np.asarray(a(x)[0]), np.asarray(c(x)[0]))
        lo, hi = band(psd)
        d = (hi - lo) / 512
        k = np.floor((np.asarray(a.wavenumbers) - lo) / d)
        assert np.array_equal(k, np.arange(512))  # one wavenumber in each bin
    # fixed amplitudes: every realization carries exactly the band variance
    fixed = spectral_profile(jax.random.key(7), psd, 512, amplitudes="fixed")
    assert float(jnp.sum(fixed.amplitudes**2) / 2) == pytest.approx(float(psd.variance()), rel=1e-12)
    # Gaussian amplitudes (the default): only on average. Σ A_k²/2 = Σ p_k E_k with E_k ~ Exp(1)
    # has mean σ² and variance Σ p_k²; 4000 realizations, 4 standard errors.
    gen = jax.jit(jax.vmap(lambda k: jnp.sum(spectral_profile(k, psd, 512).amplitudes ** 2) / 2))
    v = np.asarray(gen(jax.random.split(jax.random.key(70), 4000)))
    p = np.asarray(fixed.amplitudes) ** 2 / 2
    st = sample_stats(v)
    assert abs(st["mean"] - p.sum()) < 4 * st["se_mean"]
    assert abs(st["var"] - np.sum(p**2)) < 4 * st["se_var"]


def test_spectral_profile_default_components():
    lo, hi = band(POWER2)
    cs = spectral_profile(jax.random.key(0), POWER2, length=LENGTH)
    n = cs.amplitudes.shape[0]
    assert (hi - lo) / n <= 2 * math.pi / (2 * LENGTH) < (hi - lo) / (n - 1)
    assert spectral_profile(jax.random.key(0), POWER2).amplitudes.shape == (1024,)


def test_spectral_profile_vmap_equals_loop_and_jit_traced_psd():
    keys = jax.random.split(jax.random.key(1), 8)
    batched = jax.vmap(lambda k: spectral_profile(k, POWER2, 256))(keys)
    for i, k in enumerate(keys):
        one = spectral_profile(k, POWER2, 256)
        for f in ("amplitudes", "wavenumbers", "phases"):
            np.testing.assert_array_equal(np.asarray(getattr(batched, f)[i]), np.asarray(getattr(one, f)))
    # traced PSD fields with a static component count; gradient of h wrt A is h/(2A)
    h_of_A = lambda A: spectral_profile(keys[0], PowerLaw(wavelength_min=1.0, wavelength_max=100.0, A=A, w=2.0),
                                        256)(3.0)[0]
    g = jax.jit(jax.grad(h_of_A))(A0)
    assert float(g) == pytest.approx(float(h_of_A(A0)) / (2 * A0), rel=1e-10)


def test_spectral_profile_slope_is_derivative():
    cs = spectral_profile(jax.random.key(3), models()["power-1.5"], 400)
    x = jnp.linspace(0.0, 50.0, 201)
    h, dh = cs(x)
    eps = 1e-5
    fd = (cs(x + eps)[0] - cs(x - eps)[0]) / (2 * eps)
    np.testing.assert_allclose(dh, fd, rtol=0, atol=1e-7 * float(jnp.max(jnp.abs(dh))))
    g = jax.vmap(jax.grad(lambda xx: cs(xx)[0]))(x)
    np.testing.assert_allclose(g, dh, rtol=1e-12, atol=1e-14 * float(jnp.max(jnp.abs(dh))))


def test_spectral_sample_variance(power2_samples):
    # Per realization the spatial variance of a Gaussian process scatters by sqrt(2π ∫S² dΩ / (L σ⁴))
    # ≈ sqrt(2π/(3 L Ω_min)) ≈ 13 % for S ∝ Ω⁻² (long waves dominate); over 64 realizations ≈ 1.6 %:
    # 5 % is ~3σ (the default Gaussian amplitudes; the fixed ones scatter less).
    ratio = np.mean(np.var(power2_samples, axis=1)) / float(POWER2.variance())
    assert ratio == pytest.approx(1.0, abs=0.05)
    psd = models()["power-1.5"]  # 0.5–5 m, 32 × 500 m: scatter ≈ 1 %
    gen = jax.vmap(lambda k: sample_profile(spectral_profile(k, psd, length=500.0), 0.0, 500.0, 0.05).h)
    h = np.asarray(gen(jax.random.split(jax.random.key(5), 32)))
    assert np.mean(np.var(h, axis=1)) / float(psd.variance()) == pytest.approx(1.0, abs=0.05)


def _log_bin_ratios(omega, s_est, psd, n_bins, drop=2):
    lo, hi = band(psd)
    edges = np.geomspace(lo, hi, n_bins + 1)
    ratios, counts = [], []
    for i in range(drop, n_bins - drop):
        m = (omega >= edges[i]) & (omega < edges[i + 1])
        counts.append(int(m.sum()))
        ratios.append(s_est[m].mean() / np.asarray(psd(omega[m])).mean())
    return np.array(ratios), np.array(counts)


def test_spectral_welch_matches_target(power2_samples):
    nperseg = 4096
    f, s_n = scipy.signal.welch(power2_samples, fs=1 / DX, nperseg=nperseg, axis=-1)
    omega, s_est = 2 * np.pi * f, s_n.mean(axis=0) / (2 * np.pi)  # one-sided m²/(rad/m)
    ratios, counts = _log_bin_ratios(omega, s_est, POWER2, n_bins=16)
    # Statistical scatter: Welch with K segments (50 % overlap) × R realizations has relative
    # std ≈ 1/sqrt(K R) per frequency and ≈ 1/sqrt(K R m) for a log bin holding m frequencies.
    K = (power2_samples.shape[1] - nperseg // 2) // (nperseg // 2)
    R = power2_samples.shape[0]
    scatter = 1 / np.sqrt(K * R * counts)
    assert K == 8 and counts.min() >= 2
    assert np.all(4 * scatter <= 0.15)  # the tolerance is at least 4× the expected scatter
    assert np.all(np.abs(ratios - 1) <= 0.15), ratios
    assert abs(np.mean(np.log(ratios))) <= 0.05
    assert 4 / np.sqrt(K * R * counts.sum()) <= 0.05


# ---------------------------------------------------------------------------
# Gaussian amplitudes: the scatter over realizations (MODEL.md section 5)
# ---------------------------------------------------------------------------

DEFAULT = make_psd(**DEFAULT_ROUGHNESS)  # power law w = 2, A = 4.032e-7, 0.5–100 m
SIGMA2 = float(DEFAULT.variance())
WINDOW = 143.0  # m: the paper case's window (two spans, car, tail) at 150 m/s
W_DX = 0.1  # grid of the window mean square (h² is band-limited to 2 Ω_max = 25 rad/m < π/W_DX)
N_REAL = 4000
TAU = np.linspace(0.0, WINDOW, 7151)  # dτ = 0.02 m, 12 points per shortest period of R² (π/Ω_max)


def sample_stats(v):
    """Mean and variance of a sample with their standard errors: ``s/√N`` and
    ``sqrt((m4 − s⁴)/N)`` (``m4`` the sample fourth central moment)."""
    v = np.asarray(v, float)
    n = v.size
    m, s2 = v.mean(), v.var(ddof=1)
    m4 = np.mean((v - m) ** 4)
    return {"mean": m, "se_mean": math.sqrt(s2 / n), "var": s2, "se_var": math.sqrt(max(m4 - s2**2, 0.0) / n),
            "cv": math.sqrt(s2) / m}


def var_window_mean_square(c2, T=WINDOW, tau=TAU):
    """``Var[V_T] = (2/T²) ∫_{−T}^{T} (T − |τ|) C(τ)² dτ`` of a Gaussian process of covariance ``C``
    (``c2`` = ``C(τ)²``, or its mean over random wavenumbers, on ``tau``)."""
    return 4 / T**2 * np.trapezoid((T - tau) * c2, tau)


def power2_covariance(psd, tau):
    """``R(τ) = ∫_band A Ω⁻² cos(Ωτ) dΩ = A [cos(Ω τ)/Ω + τ Si(Ω τ)]`` from ``Ω_max`` down to ``Ω_min``."""
    lo, hi = band(psd)
    A = float(psd.A)
    si = lambda w: scipy.special.sici(w * tau)[0]
    return A * (np.cos(lo * tau) / lo - np.cos(hi * tau) / hi - tau * (si(hi) - si(lo)))


def spectral_theory(psd, n, T=WINDOW):
    """``Var[V_T]`` for :func:`spectral_profile` with ``n`` bins (wavenumber uniform in each bin).

    Given the wavenumbers, Gaussian amplitudes make a Gaussian process of covariance
    ``C_Ω(τ) = Σ p_k cos(Ω_k τ)``, so ``Var = E_Ω[(2/T²)∫(T − |τ|) C_Ω² dτ]`` with
    ``E_Ω[C_Ω²] = (Σ p_k g_k)² + Σ p_k² (E cos²(Ω_k τ) − g_k²)``, where for ``Ω_k`` uniform on a bin of
    centre ``m_k`` and width ``d``: ``g_k = E cos(Ω_k τ) = cos(m_k τ) s₁``, ``E cos² = ½(1 + cos(2 m_k τ)
    s₂)``, ``s₁ = sinc(dτ/2)``, ``s₂ = sinc(dτ)``. Fixed amplitudes lack the fourth moment of the
    Gaussian ones (``E|c|⁴ = a⁴`` instead of ``2a⁴``), which removes ``Σ p_k² (1 + ½ E|I(2Ω_k)|²)``,
    ``|I(ω)| = |sin(ωT/2)/(ωT/2)|``: the mean square of each bin no longer scatters."""
    lo, hi = band(psd)
    d = (hi - lo) / n
    e0 = lo + d * np.arange(n)
    p = np.asarray(psd.band_integral(e0, np.append(e0[1:], hi)))
    mid = e0 + d / 2
    s1, s2 = np.sinc(d * TAU / (2 * np.pi)), np.sinc(d * TAU / np.pi)
    cos_sum = lambda w, f: sum(w[i:i + 512] @ np.cos(f * np.outer(mid[i:i + 512], TAU)) for i in range(0, n, 512))
    c2 = (s1 * cos_sum(p, 1.0)) ** 2 + 0.5 * (1 - s1**2) * np.sum(p**2) + 0.5 * (s2 - s1**2) * cos_sum(p**2, 2.0)
    gauss = var_window_mean_square(c2, T)
    u = np.linspace(0.0, 1.0, 257)
    sinc2 = np.trapezoid(np.sinc((e0[:, None] + d * u) * T / np.pi) ** 2, u, axis=1)  # E|I(2Ω_k)|²
    return {"gauss": gauss, "fixed": gauss - np.sum(p**2 * (1 + 0.5 * sinc2))}


def periodic_theory(psd, P, T=WINDOW):
    """``Var[V_T]`` for :func:`periodic_profile`: a periodic Gaussian process of covariance
    ``C(τ) = Σ_m p_m cos(Ω_m τ)`` (Gaussian), less ``Σ p_m² (1 + ½|I(2Ω_m)|²)`` (fixed). ``P`` must be a
    whole number of steps of ``TAU``: ``C`` on it is then one inverse real FFT."""
    prof = periodic_profile(jax.random.key(0), psd, P, amplitudes="fixed")
    p = 0.5 * (np.asarray(prof.coef_re) ** 2 + np.asarray(prof.coef_im) ** 2)
    om = prof.wavenumbers()
    n_fft = int(round(P / (TAU[1] - TAU[0])))
    assert abs(n_fft * (TAU[1] - TAU[0]) / P - 1) < 1e-12 and 2 * (prof.m0 + p.size) < n_fft
    spec = np.zeros(n_fft // 2 + 1)
    spec[prof.m0:prof.m0 + p.size] = p
    c = np.fft.irfft(spec, n_fft)[np.arange(TAU.size) % n_fft] * (n_fft / 2)  # periodic in τ
    gauss = var_window_mean_square(c**2, T)
    return {"gauss": gauss, "fixed": gauss - np.sum(p**2 * (1 + 0.5 * np.sinc(om * T / np.pi) ** 2)), "p": p}


@pytest.fixture(scope="module")
def window_theory():
    """``Var[V_T]`` over WINDOW of DEFAULT: the continuous Gaussian process (``gp``), the spectral
    generator with the window's default 570 bins, and the periodic one with ``P = T`` and ``8T``."""
    return {"gp": var_window_mean_square(power2_covariance(DEFAULT, TAU) ** 2),
            "spectral": spectral_theory(DEFAULT, 570),
            1: periodic_theory(DEFAULT, WINDOW), 8: periodic_theory(DEFAULT, 8 * WINDOW)}


@pytest.fixture(scope="module")
def spectral_window_ms():
    """``V_T`` of N_REAL realizations of :func:`spectral_profile` (default bins for the window,
    ``length=WINDOW``: 570) with Gaussian and with fixed amplitudes, by the trapezoid on a grid of
    ``W_DX``. The two options share wavenumbers and phases (same keys): one evaluation of the
    trigonometric factors for both, ``h`` at ``x = (b M + m) W_DX`` as the matrix product
    ``Σ_k A_k [cos(Ω_k b M W_DX + φ_k) cos(Ω_k m W_DX) − sin(…) sin(…)]`` (in float32, the angles
    reduced mod 2π in float64 first: relative errors ~1e-6, far below the sampling error)."""
    n_grid = grid_size(WINDOW, W_DX)
    M = int(math.ceil(math.sqrt(n_grid)))
    B = int(math.ceil(n_grid / M))
    w = np.zeros(B * M)
    w[:n_grid] = W_DX / WINDOW
    w[[0, n_grid - 1]] *= 0.5
    w = jnp.asarray(w)
    xb, xm = W_DX * M * jnp.arange(B, dtype=float), W_DX * jnp.arange(M, dtype=float)

    def both(key):
        g = spectral_profile(key, DEFAULT, length=WINDOW)
        f = spectral_profile(key, DEFAULT, length=WINDOW, amplitudes="fixed")
        om = g.wavenumbers
        f32 = lambda a: jnp.mod(a, 2 * jnp.pi).astype(jnp.float32)
        arg_b = f32(xb[:, None] * om + g.phases)  # (B, K)
        arg_m = f32(om[:, None] * xm)  # (K, M)
        amp = (jnp.stack([g.amplitudes, f.amplitudes]) / math.sqrt(SIGMA2)).astype(jnp.float32)[:, None, :]
        lc = (amp * jnp.cos(arg_b)).reshape(2 * B, -1)
        ls = (amp * jnp.sin(arg_b)).reshape(2 * B, -1)
        h = (lc @ jnp.cos(arg_m) - ls @ jnp.sin(arg_m)).reshape(2, B * M).astype(float)
        return jnp.sum(w * h * h, axis=-1) * SIGMA2

    keys = jax.random.split(jax.random.key(2025), N_REAL)
    v = np.asarray(jax.jit(lambda k: jax.lax.map(both, k, batch_size=32))(keys))
    n_bins = spectral_profile(keys[0], DEFAULT, length=WINDOW).amplitudes.shape[0]
    return {"gaussian": v[:, 0], "fixed": v[:, 1], "n_bins": n_bins}


def test_window_mean_square_theory(window_theory):
    """The reference numbers: coefficient of variation of ``V_T`` over 143 m of the default spectrum."""
    s2 = SIGMA2
    lo, hi = band(DEFAULT)
    # the closed-form autocovariance against quadrature
    for t in (0.0, 3.7, 41.0, 140.0):
        ref = scipy.integrate.quad(lambda o: float(DEFAULT(o)), lo, hi, weight="cos", wvar=t, limit=400,
                                   epsabs=0.0, epsrel=1e-11)[0]
        assert float(power2_covariance(DEFAULT, np.array([t]))[0]) == pytest.approx(ref, rel=1e-7, abs=1e-12 * s2)
    gp, sp = window_theory["gp"], window_theory["spectral"]
    cv = lambda v: math.sqrt(max(v, 0.0)) / s2
    assert cv(gp) == pytest.approx(0.416, abs=0.002)  # the Gaussian process of S
    assert cv(sp["gauss"]) == pytest.approx(0.434, abs=0.002)  # spectral_profile, Gaussian amplitudes
    assert cv(sp["fixed"]) == pytest.approx(0.270, abs=0.002)  # spectral_profile, fixed (the old rule)
    # finer bins: the Gaussian spectral representation tends to the process, the fixed one stays below
    fine = spectral_theory(DEFAULT, 2048)
    assert abs(fine["gauss"] / gp - 1) < 0.005 < 1 - fine["fixed"] / gp
    # harmonics of the window: the old rule has no scatter at all; Gaussian: Var = Σ p_m² exactly
    per = window_theory[1]
    assert abs(per["fixed"]) < 1e-9 * per["gauss"]
    assert per["gauss"] == pytest.approx(np.sum(per["p"] ** 2), rel=1e-6)
    assert cv(per["gauss"]) == pytest.approx(0.438, abs=0.002)
    # a period much longer than the window: the continuous process's value
    assert window_theory[8]["gauss"] == pytest.approx(gp, rel=0.002)  # 0.08 %
    assert cv(window_theory[8]["fixed"]) == pytest.approx(0.380, abs=0.002)  # still short of the process


def test_spectral_window_mean_square_is_gaussian(spectral_window_ms, window_theory):
    """Across realizations, ``V_T = (1/T)∫_0^T h² dx`` of :func:`spectral_profile` has the mean ``σ²`` and
    the variance of Gaussian-process theory, to 4 standard errors of the sample; the fixed amplitudes
    of the old rule have the right mean but understate the variance by far (they fail the test)."""
    s2 = SIGMA2
    assert spectral_window_ms["n_bins"] == 570
    gp, th = window_theory["gp"], window_theory["spectral"]
    g = sample_stats(spectral_window_ms["gaussian"])
    f = sample_stats(spectral_window_ms["fixed"])
    for st in (g, f):
        assert abs(st["mean"] - s2) < 4 * st["se_mean"]
    # Gaussian amplitudes: the generator's exact value and the continuous process's (8 % apart)
    assert abs(g["var"] - th["gauss"]) < 4 * g["se_var"], (g, th)
    assert abs(g["var"] - gp) < 4 * g["se_var"], (g, gp)
    # fixed amplitudes: their own theory, far below the Gaussian process
    assert abs(f["var"] - th["fixed"]) < 4 * f["se_var"], (f, th)
    assert gp - f["var"] > 4 * f["se_var"] and f["var"] < 0.5 * gp
    assert g["var"] - f["var"] > 4 * math.hypot(g["se_var"], f["se_var"])


@pytest.mark.parametrize("k", [1, 8])
def test_periodic_window_mean_square_is_gaussian(k, window_theory):
    """:func:`periodic_profile` with period ``P = k T``: a periodic Gaussian process of covariance
    ``Σ p_m cos(Ω_m τ)``; for ``P = 8T`` also the continuous process's value. With ``P = T`` the fixed
    amplitudes give every realization exactly ``σ²``."""
    s2 = SIGMA2
    P = k * WINDOW
    n_fft = int(round(P / W_DX))
    n = n_fft if k == 1 else int(round(WINDOW / W_DX)) + 1  # one whole period, or the trapezoid on [0, T]
    wts = np.full(n, 1.0 / n) if k == 1 else np.r_[0.5, np.ones(n - 2), 0.5] / (n - 1)
    wts = jnp.asarray(wts)

    def vt(key, amp):
        h, _ = periodic_profile(key, DEFAULT, P, amplitudes=amp).on_grid(0.0, n_fft, n)
        return jnp.sum(wts * h * h)

    keys = jax.random.split(jax.random.key(31 + k), N_REAL)
    v = np.asarray(jax.jit(jax.vmap(lambda kk: jnp.stack([vt(kk, a) for a in AMPLITUDES])))(keys))
    g, f = sample_stats(v[:, 0]), sample_stats(v[:, 1])
    th = window_theory[k]
    assert abs(g["mean"] - s2) < 4 * g["se_mean"]
    assert abs(g["var"] - th["gauss"]) < 4 * g["se_var"], (g, th)
    if k == 1:
        assert f["cv"] < 1e-9 and f["mean"] == pytest.approx(s2, rel=1e-12)
        prof = periodic_profile(keys[0], DEFAULT, P)  # V_T = Σ|c_m|²/2 exactly over a whole period
        assert float(vt(keys[0], "gaussian")) == pytest.approx(
            0.5 * float(jnp.sum(prof.coef_re**2 + prof.coef_im**2)), rel=1e-12)
    else:
        gp = window_theory["gp"]
        assert abs(g["var"] - gp) < 4 * g["se_var"], (g, gp)
        assert abs(f["mean"] - s2) < 4 * f["se_mean"]
        assert abs(f["var"] - th["fixed"]) < 4 * f["se_var"], (f, th)
        assert gp - f["var"] > 4 * f["se_var"]  # the old rule fails the Gaussian criterion
    assert g["var"] - f["var"] > 4 * math.hypot(g["se_var"], f["se_var"])


def test_gaussian_amplitudes_are_rayleigh_and_independent():
    """``A_k/a_k = R_k`` with ``R_k²`` ~ Exp(1), independent of the phases and wavenumbers the two
    options share (the amplitudes' key must not be the phases'); 8000 realizations, 4 standard errors."""
    keys = jax.random.split(jax.random.key(5), 8000)
    draw = jax.jit(jax.vmap(lambda k: [spectral_profile(k, POWER2, 64, amplitudes=a) for a in AMPLITUDES]
                            + [periodic_profile(k, POWER2, 300.0, amplitudes=a) for a in AMPLITUDES]))
    g, f, pg, pf = jax.tree_util.tree_map(np.asarray, draw(keys))
    np.testing.assert_array_equal(g.wavenumbers, f.wavenumbers)
    np.testing.assert_array_equal(g.phases, f.phases)
    # periodic: the same phase, c_gauss = R c_fixed with R > 0
    mag_f = np.hypot(pf.coef_re, pf.coef_im)
    r_p = (pg.coef_re * pf.coef_re + pg.coef_im * pf.coef_im) / mag_f**2
    np.testing.assert_allclose(pg.coef_im * pf.coef_re - pg.coef_re * pf.coef_im, 0.0, atol=1e-12 * mag_f.max() ** 2)
    assert np.all(r_p >= 0)
    cases = [((g.amplitudes / f.amplitudes) ** 2, g.phases, [g.wavenumbers]),
             (r_p**2, np.arctan2(pf.coef_im, pf.coef_re), [])]
    for r2, phase, extra in cases:
        n = r2.shape[0]
        st = sample_stats(r2.reshape(-1))
        assert abs(st["mean"] - 1) < 4 * st["se_mean"] and abs(st["var"] - 1) < 4 * st["se_var"]
        p3 = math.exp(-3)  # Exp(1): P(R² > 3) = e⁻³
        assert abs(np.mean(r2 > 3.0) - p3) < 4 * math.sqrt(p3 * (1 - p3) / r2.size)
        # uncorrelated with the phase (and wavenumber) of its bin: |ρ| < 4/√N in the first bins
        for j in range(4):
            for other in (np.cos(phase[:, j]), np.sin(phase[:, j]), np.cos(2 * phase[:, j]), *(e[:, j] for e in extra)):
                assert abs(np.corrcoef(r2[:, j], other)[0, 1]) < 4 / math.sqrt(n)


def test_fast_engine_scatter_gaussian_exceeds_fixed():
    """The fast Monte Carlo engine on rigid track (paper car, 150 m/s, tail 0.1 s, 128 runs): the two
    amplitude rules give the same mean square car-body acceleration (it is linear in the bin powers)
    but the fixed rule's scatter over realizations is far smaller (RMS std ≈ 0.021 vs 0.007 m/s²)."""
    import maglev_jax as mj
    from maglev_jax.studies.montecarlo import fast_chunk_runner

    cfg = mj.Config.from_dict({"guideway": {"rigid": True}, "simulation": {"tail_s": 0.1}})
    g, v = cfg.build()
    keys = jax.vmap(lambda r: jax.random.fold_in(jax.random.PRNGKey(0), r))(jnp.arange(128))
    ms = {}
    for amp in AMPLITUDES:
        gen = ProfileGenerator.covering(cfg.psd(), g, v, 150.0, cfg.tail_s, amplitudes=amp)
        assert gen.amplitudes == amp
        run, info = fast_chunk_runner(g, v, 150.0, gen, tail_s=cfg.tail_s)
        assert info["profile"].startswith(f"periodic spectral, {amp} amplitudes, period")
        o = jax.device_get(run(keys))
        assert np.all(o["success"])
        ms[amp] = sample_stats(np.asarray(o["car_body_accel_rms_m_s2"]) ** 2)
    g_, f_ = ms["gaussian"], ms["fixed"]
    assert abs(g_["mean"] - f_["mean"]) < 4 * math.hypot(g_["se_mean"], f_["se_mean"])
    assert g_["var"] - f_["var"] > 4 * math.hypot(g_["se_var"], f_["se_var"]) and g_["cv"] > 2 * f_["cv"]


def _old_spectral_profile(key, psd, n):
    """The generator before the ``amplitudes`` option, verbatim."""
    lo, hi = psd.band()
    d_omega = (hi - lo) / n
    k_u, k_phi = jax.random.split(key)
    u = jax.random.uniform(k_u, (n,), dtype=float)
    phases = jax.random.uniform(k_phi, (n,), dtype=float, minval=0.0, maxval=2 * jnp.pi)
    idx = jnp.arange(n, dtype=float)
    edges_lo = lo + idx * d_omega
    edges_hi = jnp.where(idx == n - 1, hi, lo + (idx + 1) * d_omega)
    power = jnp.maximum(psd.band_integral(edges_lo, edges_hi), 0.0)
    return jnp.sqrt(2.0 * power), lo + (idx + u) * d_omega, phases


def _old_periodic_profile(key, psd, P):
    """The periodic generator before the ``amplitudes`` option, verbatim."""
    lo, hi = (float(v) for v in psd.band())
    d_om = 2 * math.pi / P
    m_lo = max(1, int(math.ceil(lo / d_om - 0.5)))
    m_hi = int(math.floor(hi / d_om + 0.5))
    m = np.arange(m_lo, m_hi + 1, dtype=float)
    a = np.maximum((m - 0.5) * d_om, lo)
    b = np.minimum((m + 0.5) * d_om, hi)
    amp = jnp.sqrt(2.0 * jnp.maximum(psd.band_integral(jnp.asarray(a), jnp.asarray(b)), 0.0))
    phase = jax.random.uniform(key, (m.size,), dtype=float, minval=0.0, maxval=2 * jnp.pi)
    return amp * jnp.cos(phase), amp * jnp.sin(phase), m_lo


@pytest.mark.parametrize("name", ["power-2", "german-low"])
def test_fixed_amplitudes_reproduce_the_old_profiles_bitwise(name):
    psd = models()[name]
    for key in (jax.random.key(123), jax.random.PRNGKey(9)):
        new = spectral_profile(key, psd, 300, amplitudes="fixed")
        for field, ref in zip(("amplitudes", "wavenumbers", "phases"), _old_spectral_profile(key, psd, 300)):
            np.testing.assert_array_equal(np.asarray(getattr(new, field)), np.asarray(ref))
        x = jnp.linspace(-3.0, 250.0, 777)
        np.testing.assert_array_equal(np.asarray(new(x)[0]),
                                      np.asarray(CosineSum(*_old_spectral_profile(key, psd, 300))(x)[0]))
        newp = periodic_profile(key, psd, 409.6, amplitudes="fixed")
        re, im, m0 = _old_periodic_profile(key, psd, 409.6)
        assert isinstance(newp, PeriodicProfile) and newp.m0 == m0
        np.testing.assert_array_equal(np.asarray(newp.coef_re), np.asarray(re))
        np.testing.assert_array_equal(np.asarray(newp.coef_im), np.asarray(im))
    # under jit and vmap as in a study
    keys = jax.random.split(jax.random.key(4), 5)
    new = jax.jit(jax.vmap(lambda k: spectral_profile(k, psd, 300, amplitudes="fixed")))(keys)
    old = jax.jit(jax.vmap(lambda k: _old_spectral_profile(k, psd, 300)))(keys)
    for field, ref in zip(("amplitudes", "wavenumbers", "phases"), old):
        np.testing.assert_array_equal(np.asarray(getattr(new, field)), np.asarray(ref))


def test_profile_generator_passes_the_amplitudes():
    key = jax.random.key(12)
    for amp in AMPLITUDES:
        gen = ProfileGenerator(POWER2, -2.0, 50.0, 0.1, 64, amp)
        ref = sample_profile(spectral_profile(key, POWER2, 64, amplitudes=amp), -2.0, 50.0, 0.1)
        np.testing.assert_array_equal(np.asarray(gen(key).h), np.asarray(ref.h))
    assert ProfileGenerator(POWER2, -2.0, 50.0, 0.1, 64).amplitudes == "gaussian"
    assert not np.allclose(np.asarray(ProfileGenerator(POWER2, -2.0, 50.0, 0.1, 64)(key).h),
                           np.asarray(ProfileGenerator(POWER2, -2.0, 50.0, 0.1, 64, "fixed")(key).h))


@pytest.mark.parametrize("bad", ["Gaussian", "rayleigh", "", None, 1])
def test_bad_amplitudes_name_the_option(bad):
    for make in (lambda: spectral_profile(jax.random.key(0), POWER2, 16, amplitudes=bad),
                 lambda: periodic_profile(jax.random.key(0), POWER2, 200.0, amplitudes=bad),
                 lambda: ProfileGenerator(POWER2, 0.0, 100.0, 0.1, 16, bad)):
        with pytest.raises(ValueError, match=r"roughness\.amplitudes") as e:
            make()
        assert "'gaussian'" in str(e.value) and "'fixed'" in str(e.value)
    assert AMPLITUDES == ("gaussian", "fixed")


# ---------------------------------------------------------------------------
# Sampled profiles
# ---------------------------------------------------------------------------


class Cubic(Irregularity):
    c: jax.Array

    def __call__(self, x):
        x = jnp.asarray(x, float)
        c = self.c
        return c[0] + c[1] * x + c[2] * x**2 + c[3] * x**3, c[1] + 2 * c[2] * x + 3 * c[3] * x**2


def test_hermite_reproduces_cosine_sum():
    psd = models()["power-2"]  # λ_min = 0.5 m
    cs = spectral_profile(jax.random.key(11), psd, length=300.0)
    dx = float(psd.wavelength_min) / 10
    hp = sample_profile(cs, 10.0, 300.0, dx)
    assert isinstance(hp, HermiteProfile) and hp.h.shape == (grid_size(300.0, dx),)
    # grid values are the profile's own values
    xg = 10.0 + dx * np.arange(hp.h.shape[0])
    h_ref, dh_ref = cs(jnp.asarray(xg))
    np.testing.assert_allclose(hp.h, h_ref, rtol=0, atol=1e-11 * float(jnp.max(jnp.abs(h_ref))))
    np.testing.assert_allclose(hp.dh, dh_ref, rtol=0, atol=1e-11 * float(jnp.max(jnp.abs(dh_ref))))
    # between grid points
    x = jnp.asarray(np.random.default_rng(0).uniform(10.0, 310.0, 4000))
    h, dh = hp(x)
    h_ref, dh_ref = cs(x)
    err = lambda a, b: float(jnp.max(jnp.abs(a - b)) / jnp.max(jnp.abs(b)))
    assert err(h, h_ref) < 1e-3
    assert err(dh, dh_ref) < 1e-2
    # C¹ and differentiable: jax.grad of h matches the returned slope
    g = jax.vmap(jax.grad(lambda xx: hp(xx)[0]))(x[:50])
    np.testing.assert_allclose(g, dh[:50], rtol=1e-9, atol=1e-12)


def test_hermite_exact_for_cubics_and_holds_outside():
    cub = Cubic(c=jnp.array([1e-3, -2e-4, 3e-5, -1e-6]))
    hp = sample_profile(cub, -5.0, 20.0, 0.7)  # generic (non-CosineSum) sampling path
    x = jnp.linspace(-5.0, -5.0 + 0.7 * (hp.h.shape[0] - 1), 333)
    h, dh = hp(x)
    h_ref, dh_ref = cub(x)
    np.testing.assert_allclose(h, h_ref, rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(dh, dh_ref, rtol=1e-11, atol=1e-16)
    h_out, dh_out = hp(jnp.array([-100.0, 1e4]))
    np.testing.assert_allclose(h_out, [hp.h[0], hp.h[-1]], rtol=1e-15)
    np.testing.assert_array_equal(dh_out, [0.0, 0.0])


def test_linear_profile_slope_is_segment_slope():
    hs = jnp.array([0.0, 1.0, -1.0, 2.0, 2.0])
    lp = LinearProfile(x0=jnp.asarray(1.0), dx=jnp.asarray(0.5), h=hs)
    x = jnp.array([1.25, 1.6, 2.1, 2.9, 0.0, 5.0])
    h, dh = lp(x)
    np.testing.assert_allclose(h, [0.5, 0.6, -0.4, 2.0, 0.0, 2.0], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(dh, [2.0, -4.0, 6.0, 0.0, 0.0, 0.0], rtol=1e-13)


def test_grid_size():
    assert grid_size(1000.0, 0.05) == 20001
    assert grid_size(0.3, 0.1) == 4
    assert grid_size(1.05, 0.1) == 12
    with pytest.raises(ValueError, match=r"roughness\.dx"):
        grid_size(1.0, 0.0)


# ---------------------------------------------------------------------------
# Filter (eq. 12) generator
# ---------------------------------------------------------------------------

FILTER = FilterPSD(wavelength_min=1.0, wavelength_max=100.0, strength=2e-6, r_f=0.5)
F_DX = 0.1


@pytest.fixture(scope="module")
def filter_samples():
    gen = jax.jit(jax.vmap(lambda k: filter_profile(k, FILTER, 0.0, 2000.0, F_DX).h))
    return np.asarray(gen(jax.random.split(jax.random.key(99), 32)))


def test_filter_profile_variance_and_correlation(filter_samples):
    # per realization the variance scatters by sqrt(2/(r_f L)) ≈ 4.5 %; over 32 ≈ 0.8 %
    s2 = float(FILTER.stationary_variance())
    assert np.mean(np.var(filter_samples, axis=1)) / s2 == pytest.approx(1.0, abs=0.05)
    rho = np.mean([np.corrcoef(h[:-1], h[1:])[0, 1] for h in filter_samples])
    assert rho == pytest.approx(math.exp(-0.5 * F_DX), abs=0.02)


def test_filter_profile_welch(filter_samples):
    nperseg = 1024
    f, s_n = scipy.signal.welch(filter_samples, fs=1 / F_DX, nperseg=nperseg, axis=-1)
    omega, s_est = 2 * np.pi * f, s_n.mean(axis=0) / (2 * np.pi)
    # per-frequency scatter 1/sqrt(K R) with K = 38 segments, R = 32: ≈ 2.9 % (15 % ≈ 5σ)
    K = (filter_samples.shape[1] - nperseg // 2) // (nperseg // 2)
    assert 4 / np.sqrt(K * filter_samples.shape[0]) <= 0.15
    sel = (omega >= omega[2]) & (omega <= np.pi / F_DX / 8)  # skip the detrended lowest bins
    ratio = s_est[sel] / np.asarray(FILTER(omega[sel]))
    assert sel.sum() > 50
    assert np.all(np.abs(ratio - 1) <= 0.15), (ratio.min(), ratio.max())


def test_filter_profile_deterministic_and_linear():
    a = filter_profile(jax.random.key(4), FILTER, 5.0, 10.0, 0.5)
    b = filter_profile(jax.random.key(4), FILTER, 5.0, 10.0, 0.5)
    assert isinstance(a, LinearProfile) and a.h.shape == (21,)
    np.testing.assert_array_equal(a.h, b.h)
    x = jnp.array([5.2, 9.9, 14.7])
    _, dh = a(x)
    i = np.floor((np.asarray(x) - 5.0) / 0.5).astype(int)
    np.testing.assert_allclose(dh, (np.asarray(a.h)[i + 1] - np.asarray(a.h)[i]) / 0.5, rtol=1e-12)


# ---------------------------------------------------------------------------
# Plot
# ---------------------------------------------------------------------------


def test_plot_profile_psd(tmp_path):
    psd = make_psd(**DEFAULT_ROUGHNESS)
    hp = eqx.filter_vmap(lambda k: sample_profile(spectral_profile(k, psd, length=200.0), 0.0, 200.0, 0.05))(
        jax.random.split(jax.random.key(0), 2))
    x = 0.05 * np.arange(hp.h.shape[-1])
    out = plot_profile_psd(x, np.asarray(hp.h), psd, tmp_path / "psd.png")
    assert out.exists() and out.stat().st_size > 0
    out1 = plot_profile_psd(x, np.asarray(hp.h[0]), psd, tmp_path / "one.png", n_realizations_label="one",
                            welch_kwargs=dict(nperseg=1024))
    assert out1.stat().st_size > 0
