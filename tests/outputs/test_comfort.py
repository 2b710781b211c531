"""Ride-comfort metrics: ISO 2631-1 weighting, comfort classes, Sperling index,
Welch PSD, limit-curve check and smooth peaks."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.signal

from maglev_jax.outputs import comfort as cf

# ---------------------------------------------------------------------------
# ISO 2631-1 W_k
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("f, expected", [(1.0, 0.482), (6.31, 1.054), (100.0, 0.089)])
def test_wk_reference_values(f, expected):
    """MODEL.md section 6 reference values."""
    assert float(cf.iso2631_wk_magnitude(f)) == pytest.approx(expected, rel=5e-3)


# ISO 2631-1:1997 Table 3 (W_k factors ×1000 at the nominal one-third-octave
# band centres: 418, 531, 967, 988, 768, 405), as transcribed in public sources;
# the exact Annex A filter reproduces the whole column to 3 significant figures.
@pytest.mark.parametrize("f, expected", [(0.5, 0.418), (2.0, 0.531), (4.0, 0.967), (10.0, 0.988),
                                         (16.0, 0.768), (31.5, 0.405)])
def test_wk_table3_values(f, expected):
    assert float(cf.iso2631_wk_magnitude(f)) == pytest.approx(expected, rel=5e-3)


# ISO 2631-1:1997 Table 3, W_d column at 0.5, 1, 2, 4 and 8 Hz.
@pytest.mark.parametrize("f, expected", [(0.5, 0.853), (1.0, 1.011), (2.0, 0.890), (4.0, 0.512), (8.0, 0.253)])
def test_wd_table3_values(f, expected):
    assert float(jnp.abs(cf.iso2631_wd(f))) == pytest.approx(expected, rel=5e-3)


def test_wk_limits_and_shape():
    h = cf.iso2631_wk(jnp.array([[0.0, 1e-4], [1e4, 5.0]]))
    assert h.shape == (2, 2) and jnp.iscomplexobj(h)
    assert abs(complex(h[0, 0])) == 0.0
    assert abs(complex(h[0, 1])) < 1e-6 and abs(complex(h[1, 0])) < 1e-4


def sinusoid(f0, cycles, amplitude=1.0, per_cycle=200, phase=0.3):
    t_end = cycles / f0
    n = cycles * per_cycle
    dt = t_end / n
    t = np.arange(n) * dt
    return amplitude * np.sin(2 * np.pi * f0 * t + phase), dt


@pytest.mark.parametrize("f0, cycles", [(1.0, 60), (6.31, 100)])
def test_weighted_rms_of_sinusoid(f0, cycles):
    amp = 1.7
    a, dt = sinusoid(f0, cycles, amp)
    expected = float(cf.iso2631_wk_magnitude(f0)) * amp / math.sqrt(2.0)
    assert float(cf.weighted_rms(a, dt)) == pytest.approx(expected, rel=5e-3)


def test_weighted_rms_keeps_mean_unless_asked_and_batches():
    a, dt = sinusoid(4.0, 40)
    # W_k(0) = 0: a constant offset only adds a start-up transient.
    w0 = float(cf.weighted_rms(a, dt))
    w1 = float(cf.weighted_rms(a + 0.5, dt))
    w2 = float(cf.weighted_rms(a + 0.5, dt, remove_mean=True))
    assert w2 == pytest.approx(w0, rel=1e-9)
    assert w1 != pytest.approx(w0, rel=1e-6)
    batch = np.stack([a, 2 * a, a + 0.5])
    out = cf.weighted_rms(batch, dt)
    vm = jax.vmap(cf.weighted_rms, in_axes=(0, None))(jnp.asarray(batch), dt)
    np.testing.assert_allclose(out, [w0, 2 * w0, w1], rtol=1e-12)
    np.testing.assert_allclose(vm, out, rtol=1e-12)


def test_weighted_rms_validation():
    with pytest.raises(ValueError, match="dt"):
        cf.weighted_rms(np.ones(8), 0.0)
    with pytest.raises(ValueError, match="a must have"):
        cf.weighted_rms(np.ones(1), 0.01)


# ---------------------------------------------------------------------------
# Comfort classes
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("a_w, labels", [
    (0.0, ["not uncomfortable"]),
    (0.2, ["not uncomfortable"]),
    (0.315, ["a little uncomfortable"]),
    (0.55, ["a little uncomfortable", "fairly uncomfortable"]),
    (0.7, ["fairly uncomfortable"]),
    (0.9, ["fairly uncomfortable", "uncomfortable"]),
    (1.3, ["uncomfortable", "very uncomfortable"]),
    (2.0, ["very uncomfortable"]),
    (2.2, ["very uncomfortable", "extremely uncomfortable"]),
    (3.0, ["extremely uncomfortable"]),
])
def test_comfort_classes(a_w, labels):
    assert cf.iso2631_comfort_class(a_w) == labels


def test_comfort_bands_data_and_validation():
    bands = cf.ISO2631_COMFORT_BANDS
    assert [b.label for b in bands][0] == "not uncomfortable" and len(bands) == 6
    assert (bands[2].low, bands[2].high) == (0.5, 1.0)
    for bad in (-0.1, float("nan")):
        with pytest.raises(ValueError, match="a_w"):
            cf.iso2631_comfort_class(bad)
    # a 0-d array is accepted
    assert cf.iso2631_comfort_class(jnp.asarray(0.1)) == ["not uncomfortable"]


# ---------------------------------------------------------------------------
# Sperling
# ---------------------------------------------------------------------------


# Hand-worked: Wz = 0.896 (b³ F(f) / f)^(1/10), b in cm/s².
#  * 0.1 m/s² = 10 cm/s² at 2 Hz: F = 0.325·2² = 1.3, b³F/f = 1000·1.3/2 = 650,
#    650^0.1 = e^(0.1·6.476972) = 1.911135, Wz = 0.896·1.911135 = 1.712377.
#  * 0.5 m/s² = 50 cm/s² at 10 Hz: F = 400/10² = 4, b³F/f = 125000·4/10 = 50000,
#    50000^0.1 = 10^0.469897 = 2.950509, Wz = 2.643656.
#  * 0.2 m/s² = 20 cm/s² at 25 Hz: F = 1, b³F/f = 8000/25 = 320,
#    320^0.1 = e^(0.1·5.768321) = 1.780389, Wz = 1.595229.
HAND = [(0.1, 2.0, 1.712376839934818), (0.5, 10.0, 2.643656409261879), (0.2, 25.0, 1.5952288946723987)]


@pytest.mark.parametrize("amp, f, expected", HAND)
def test_sperling_sinusoid_hand_values(amp, f, expected):
    assert float(cf.sperling_wz_sinusoid(amp, f)) == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("amp, f, expected", HAND)
def test_sperling_record_matches_sinusoid(amp, f, expected):
    n, dt = 2000, 0.005  # 0.1 Hz bins: 2, 10 and 25 Hz are bin frequencies
    t = np.arange(n) * dt
    a = amp * np.cos(2 * np.pi * f * t + 0.7)
    assert float(cf.sperling_wz(a, dt)) == pytest.approx(expected, rel=1e-9)
    assert float(cf.sperling_wz(a + 0.3, dt)) == pytest.approx(expected, rel=1e-9)  # 0 Hz excluded


def test_sperling_two_components_and_band():
    n, dt = 1000, 0.01
    t = np.arange(n) * dt
    a = 0.1 * np.sin(2 * np.pi * 2.0 * t) + 0.3 * np.sin(2 * np.pi * 8.0 * t)
    w1 = float(cf.sperling_wz_sinusoid(0.1, 2.0))
    w2 = float(cf.sperling_wz_sinusoid(0.3, 8.0))
    assert float(cf.sperling_wz(a, dt)) == pytest.approx((w1**10 + w2**10) ** 0.1, rel=1e-9)
    assert float(cf.sperling_wz(a, dt, f_max=5.0)) == pytest.approx(w1, rel=1e-9)
    # lateral factor: 0.8 f² below 5.4 Hz, 650/f² up to 26 Hz
    np.testing.assert_allclose(cf.sperling_factor(jnp.array([2.0, 10.0, 30.0]), "lateral"),
                               [3.2, 6.5, 1.0], rtol=1e-12)
    with pytest.raises(ValueError, match="direction"):
        cf.sperling_factor(1.0, "longitudinal")


# ---------------------------------------------------------------------------
# Welch PSD
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("nperseg, noverlap", [(64, None), (100, None), (255, None), (256, 200), (128, 0)])
def test_welch_matches_scipy(nperseg, noverlap):
    rng = np.random.default_rng(nperseg)
    x = rng.normal(size=(3, 2, 1537)) + 0.4
    dt = 0.0037
    f, p = cf.welch_psd(x, dt, nperseg, noverlap)
    nov = nperseg // 2 if noverlap is None else noverlap
    fs, ps = scipy.signal.welch(x, fs=1 / dt, window="hann", nperseg=nperseg, noverlap=nov,
                                detrend="constant", scaling="density", return_onesided=True)
    np.testing.assert_allclose(f, fs, rtol=1e-10)
    np.testing.assert_allclose(p, ps, rtol=1e-10, atol=1e-14 * np.max(ps))


def test_welch_vmap_and_window_array():
    rng = np.random.default_rng(1)
    x = jnp.asarray(rng.normal(size=(4, 600)))
    _, p_batch = cf.welch_psd(x, 0.01, 128)
    p_vmap = jax.vmap(lambda r: cf.welch_psd(r, 0.01, 128)[1])(x)
    np.testing.assert_allclose(p_vmap, p_batch, rtol=1e-12)
    win = scipy.signal.get_window("hamming", 128)
    _, p_arr = cf.welch_psd(x, 0.01, 128, window=win)
    _, ps = scipy.signal.welch(np.asarray(x), fs=100.0, window="hamming", nperseg=128)
    np.testing.assert_allclose(p_arr, ps, rtol=1e-10)
    with pytest.raises(ValueError, match="nperseg"):
        cf.welch_psd(x, 0.01, 601)
    with pytest.raises(ValueError, match="noverlap"):
        cf.welch_psd(x, 0.01, 128, 128)


# ---------------------------------------------------------------------------
# Limit curve
# ---------------------------------------------------------------------------


def test_psd_limit_check_loglog():
    limit_f, limit_psd = [1.0, 10.0, 20.0], [1e-2, 1e-4, 1e-4]
    f = jnp.array([0.0, 1.0, math.sqrt(10.0), 15.0, 30.0])
    psd = jnp.array([[5.0, 5e-3, 2e-3, 1e-4, 1.0]])
    ratio, worst = cf.psd_limit_check(f, psd, limit_f, limit_psd)
    assert np.isnan(ratio[0, 0]) and np.isnan(ratio[0, -1])
    np.testing.assert_allclose(ratio[0, 1:4], [0.5, 2.0, 1.0], rtol=1e-12)  # L(√10) = 1e-3
    assert float(worst[0]) == pytest.approx(2.0, rel=1e-12)
    with pytest.raises(ValueError, match="increasing"):
        cf.psd_limit_check(f, psd, [1.0, 1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="limit_psd"):
        cf.psd_limit_check(f, psd, [1.0, 2.0], [1.0, 0.0])


# ---------------------------------------------------------------------------
# Smooth peaks
# ---------------------------------------------------------------------------


def test_smooth_max_approaches_max():
    rng = np.random.default_rng(3)
    x = rng.normal(size=500)
    m = np.max(np.abs(x))
    vals = [float(cf.smooth_max(x, p)) for p in (2.0, 8.0, 32.0, 128.0, 1024.0)]
    assert all(v <= m * (1 + 1e-12) for v in vals)
    assert all(b > a for a, b in zip(vals, vals[1:]))
    assert vals[-1] == pytest.approx(m, rel=1e-2)
    assert float(cf.smooth_max(np.full(7, -3.0), 6.0)) == pytest.approx(3.0, rel=1e-12)
    assert float(cf.softmax_peak(x, 1e3)) == pytest.approx(m, abs=np.log(500) / 1e3)
    np.testing.assert_allclose(cf.smooth_max(np.stack([x, 2 * x]), 8.0, axis=-1),
                               [vals[1], 2 * vals[1]], rtol=1e-12)
    g = jax.grad(lambda v: cf.smooth_max(v, 8.0))(jnp.asarray(x))
    s = jax.grad(lambda v: cf.softmax_peak(v, 2.0))(jnp.asarray(x))
    assert np.all(np.abs(np.asarray(g)) > 0) and np.all(np.abs(np.asarray(s)) > 0)
    with pytest.raises(ValueError, match="p"):
        cf.smooth_max(x, 0.5)
    with pytest.raises(ValueError, match="beta"):
        cf.softmax_peak(x, 0.0)


# ---------------------------------------------------------------------------
# Gradients against central differences
# ---------------------------------------------------------------------------

RNG = np.random.default_rng(7)
SIGNAL = RNG.normal(size=400) * 0.3 + 0.2 * np.sin(2 * np.pi * 3.0 * np.arange(400) * 0.01)
DT = 0.01

METRICS = {
    "weighted_rms": lambda a: cf.weighted_rms(a, DT),
    "sperling_wz": lambda a: cf.sperling_wz(a, DT),
    "smooth_max": lambda a: cf.smooth_max(a, 8.0),
    "softmax_peak": lambda a: cf.softmax_peak(a, 3.0),
    "welch_band_power": lambda a: jnp.sum(cf.welch_psd(a, DT, 64)[1][3:12]),
}


@pytest.mark.parametrize("name", list(METRICS))
def test_gradient_against_central_differences(name):
    fun = jax.jit(METRICS[name])
    x = jnp.asarray(SIGNAL)
    g = np.asarray(jax.jit(jax.grad(METRICS[name]))(x))
    h = 1e-5
    for i in (0, 57, 211, 399):
        e = jnp.zeros_like(x).at[i].set(h)
        fd = (float(fun(x + e)) - float(fun(x - e))) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-5, abs=1e-12), (name, i, g[i], fd)
    assert np.all(np.isfinite(g))
