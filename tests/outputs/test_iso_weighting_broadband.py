r"""ISO 2631-1 weighted RMS of broadband records against an independent digital filter.

``maglev_jax.outputs.comfort.weighted_rms`` weights a record in the frequency domain
(zero-padded FFT times the analogue response ``H(f)`` of ``iso2631_wk`` /
``iso2631_wd``). Here the same records are weighted in the time domain by a filter
built in this file from ISO 2631-1:1997 Annex A alone:

* the analogue transfer function of each factor (band-limiting high pass and low
  pass, acceleration–velocity transition, upward step) is written as numerator and
  denominator polynomials in ``s`` from the standard's formulas and **its own table
  values** (typed below, not read from ``ISO2631_WK`` / ``ISO2631_WD``);
  ``numpy.polymul`` assembles the whole ``H(s)`` for the analogue check;
* each factor is discretised by ``scipy.signal.bilinear`` with the frequency
  pre-warped at ``F_WARP`` and the factors are run in cascade with
  ``scipy.signal.lfilter`` from rest. (The bilinear transform is a substitution
  ``s -> 2 f_s' (z - 1)/(z + 1)``, so the cascade *is* the bilinear transform of the
  polymul product; the product's 8th-order digital polynomial itself is too badly
  conditioned at kHz rates, poles at 0.4 Hz lying within 1e-3 of ``z = 1``.)

Tolerance. Both sides are the same linear filter from rest over the same samples;
they differ only by the bilinear transform's frequency warping, the digital
response at ``f`` being the analogue one at ``f_a = (f_s'/π) tan(π f / f_s)``
(exact at ``F_WARP``, ``f_a/f − 1 ≈ (π f/f_s)²/3`` elsewhere, the digital response
forced to 0 at Nyquist). For each record the warping error of the RMS is predicted
from this file's own analogue and digital responses on the record's spectrum,

``ε = sqrt(Σ_k |H_d(f_k) A_k|² / Σ_k |H_a(f_k) A_k|²) − 1``  (2n-point grid),

and the library must agree with the digital filter within ``2 |ε| + 5e-5`` (the
50 ppm cover the start-up and end transients, which ``ε`` weighs slightly
differently; measured residuals after removing ``ε``: ≤ 1e-6 for the zero-mean
records, ≤ 4e-5 for the record with an offset). At ``f_s = 4 kHz`` ``|ε|`` is at
most 2.3e-4 (W_k, white noise), so the tolerances are 5e-5 – 5e-4, at least 2.9
times smaller than the change of the RMS that a 5 % error in any one Q or corner
frequency makes on at least one of the records (W_d's f2, the weakest; 5 times or
more for every other parameter; checked below: ``test_tolerance_reveals_*``).
"""

import math

import numpy as np
import pytest
import scipy.signal as ss

import maglev_jax as mj  # noqa: F401  (float64)
from maglev_jax.outputs.comfort import (
    ISO2631_WD,
    ISO2631_WK,
    iso2631_wd,
    iso2631_weighting,
    iso2631_wk,
    weighted_rms,
)

pytestmark = pytest.mark.xdist_group("outputs_test_iso_weighting_broadband")

# ISO 2631-1:1997 Annex A, Table A.1 (frequencies in Hz), typed from the standard.
# W_d has no upward step (f5 = f6 = ∞).
_QB = 1.0 / math.sqrt(2.0)
STANDARD = {
    "wk": dict(f1=0.4, q1=_QB, f2=100.0, q2=_QB, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91),
    "wd": dict(f1=0.4, q1=_QB, f2=100.0, q2=_QB, f3=2.0, f4=2.0, q4=0.63, f5=None, q5=None, f6=None, q6=None),
}
LIBRARY = {"wk": (iso2631_wk, ISO2631_WK), "wd": (iso2631_wd, ISO2631_WD)}

FS = 4000.0  # Hz
DT = 1.0 / FS
DURATION = 30.0  # s
N = int(DURATION * FS)
F_WARP = 8.0  # Hz, where the bilinear transform is made exact (near the peak of W_k)
MARGIN = 5e-5


def annex_a_factors(p):
    """The factors of ``H(s)`` as ``(numerator, denominator)`` polynomials in ``s``
    (highest power first), ``ω_n = 2π f_n``:

    high pass ``s² / (s² + ω1 s/Q1 + ω1²)``, low pass ``ω2² / (s² + ω2 s/Q2 + ω2²)``,
    transition ``(1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)``, upward step
    ``(ω5²/ω6²) (1 + s/(Q5 ω5) + s²/ω5²) / (1 + s/(Q6 ω6) + s²/ω6²)``."""
    w = {k: 2 * math.pi * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6") if p[k] is not None}
    w1, w2, w3, w4 = w["f1"], w["f2"], w["f3"], w["f4"]
    out = [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / p["q1"], w1**2])),
        (np.array([w2**2]), np.array([1.0, w2 / p["q2"], w2**2])),
        (np.array([1.0 / w3, 1.0]), np.array([1.0 / w4**2, 1.0 / (p["q4"] * w4), 1.0])),
    ]
    if p["f5"] is not None:
        w5, w6 = w["f5"], w["f6"]
        out.append((np.array([1.0 / w5**2, 1.0 / (p["q5"] * w5), 1.0]) * (w5 / w6) ** 2,
                    np.array([1.0 / w6**2, 1.0 / (p["q6"] * w6), 1.0])))
    return out


def annex_a_polynomials(p):
    """The whole ``H(s) = b(s)/a(s)`` by ``numpy.polymul`` of the factors."""
    b, a = np.array([1.0]), np.array([1.0])
    for bf, af in annex_a_factors(p):
        b, a = np.polymul(b, bf), np.polymul(a, af)
    return b, a


def digital_sections(p, fs=FS, f_warp=F_WARP):
    """Each factor through ``scipy.signal.bilinear`` with the frequency pre-warped at
    ``f_warp``: ``f_s' = π f_w / tan(π f_w / f_s)``."""
    fs_w = math.pi * f_warp / math.tan(math.pi * f_warp / fs)
    return [ss.bilinear(b, a, fs=fs_w) for b, a in annex_a_factors(p)]


def digital_rms(sections, x):
    y = np.asarray(x, float)
    for b, a in sections:
        y = ss.lfilter(b, a, y)  # from rest (zero initial state)
    return float(np.sqrt(np.mean(y**2)))


def warping_error(p, sections, x, fs=FS):
    """``ε`` of the module docstring: this file's digital over its analogue response,
    weighted by the record's spectrum on the zero-padded grid."""
    n = x.shape[-1]
    spec = np.fft.rfft(x, 2 * n)
    f = np.fft.rfftfreq(2 * n, 1.0 / fs)
    b, a = annex_a_polynomials(p)
    h_a = np.polyval(b, 2j * np.pi * f) / np.polyval(a, 2j * np.pi * f)
    h_d = np.ones_like(h_a)
    for bd, ad in sections:
        h_d = h_d * ss.freqz(bd, ad, worN=f, fs=fs)[1]
    return math.sqrt(np.sum(np.abs(h_d * spec) ** 2) / np.sum(np.abs(h_a * spec) ** 2)) - 1.0


@pytest.fixture(scope="module")
def records():
    """Broadband records of 30 s at 4 kHz: Gaussian white noise, Gaussian noise
    band-limited to 0.2–60 Hz, a logarithmic chirp 0.3 → 80 Hz, and white noise
    riding on a 3 m/s² offset (kept: ``remove_mean=False``)."""
    rng = np.random.default_rng(2631)
    t = np.arange(N) * DT
    white = rng.standard_normal(N)
    spec = np.fft.rfft(rng.standard_normal(N))
    f = np.fft.rfftfreq(N, DT)
    spec[(f < 0.2) | (f > 60.0)] = 0.0
    band = np.fft.irfft(spec, N)
    band /= np.std(band)
    chirp = ss.chirp(t, f0=0.3, t1=DURATION, f1=80.0, method="logarithmic")
    return {"white": white, "band": band, "chirp": chirp, "offset": white + 3.0}


@pytest.mark.parametrize("name", ["wk", "wd"])
def test_analogue_response_is_the_annex_a_filter(name):
    """``iso2631_wk`` / ``iso2631_wd`` against ``b(s)/a(s)`` of the standard's table,
    0.01 Hz – 1 kHz, to 1e-12 relative. Catches a wrong Q, corner frequency or gain
    in ``ISO2631_WK`` / ``ISO2631_WD`` or in the formula (this test has its own
    table values)."""
    f = np.geomspace(0.01, 1000.0, 400)
    b, a = annex_a_polynomials(STANDARD[name])
    want = np.polyval(b, 2j * np.pi * f) / np.polyval(a, 2j * np.pi * f)
    got = np.asarray(LIBRARY[name][0](f))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)


def _tolerance(eps):
    return 2.0 * abs(eps) + MARGIN


@pytest.mark.parametrize("signal", ["white", "band", "chirp", "offset"])
@pytest.mark.parametrize("name", ["wk", "wd"])
def test_weighted_rms_matches_the_digital_annex_a_filter(records, name, signal):
    """``weighted_rms`` of a broadband record equals the RMS of the record run through
    the bilinear-transformed Annex A filter from rest, within ``2|ε| + 5e-5`` (module
    docstring). Catches a wrong frequency axis (a dt scaling: 2 % in dt moves the
    RMS of the white record by 1e-2), a missing zero padding (circular wrap-around:
    the offset record's start-up transient disappears, −18 % for W_k), and a wrong
    Q or corner frequency of the weighting. Measured ``a_w,lib / a_w,dig − 1``
    (tolerance): W_k +2.3e-4 (5.0e-4) white, +7.4e-5 (2.0e-4) band, +2.5e-5 (1.0e-4)
    chirp, +1.05e-4 (1.9e-4) offset; W_d +2.8e-5 (1.05e-4), +6.5e-6 (6.3e-5),
    +5.4e-7 (5.1e-5), +7.8e-6 (6.4e-5)."""
    x = records[signal]
    weighting, _ = LIBRARY[name]
    sections = digital_sections(STANDARD[name])
    eps = warping_error(STANDARD[name], sections, x)
    assert abs(eps) < 3e-4  # the set-up is in the regime where the bilinear filter is accurate
    lib = float(weighted_rms(x, DT, weighting))
    dig = digital_rms(sections, x)
    assert dig > 0.04
    assert lib / dig - 1.0 == pytest.approx(0.0, abs=_tolerance(eps)), (lib, dig, eps)


@pytest.mark.parametrize("name", ["wk", "wd"])
def test_weighted_rms_with_the_mean_removed(records, name):
    """``remove_mean=True`` on the offset record: the digital filter of the record less
    its mean. Catches a mean removed on the wrong axis or not at all (the offset's
    start-up transient would stay: +51 % for W_k)."""
    x = records["offset"]
    weighting, _ = LIBRARY[name]
    sections = digital_sections(STANDARD[name])
    xm = x - np.mean(x)
    eps = warping_error(STANDARD[name], sections, xm)
    lib = float(weighted_rms(x, DT, weighting, remove_mean=True))
    dig = digital_rms(sections, xm)
    assert lib / dig - 1.0 == pytest.approx(0.0, abs=_tolerance(eps)), (lib, dig, eps)


def _defects(name):
    """5 % errors in each Q and corner frequency of the library's parameters."""
    params = dict(LIBRARY[name][1])
    keys = ["q1", "q2", "q4", "f1", "f2", "f3", "f4"] + (["q5", "q6", "f5", "f6"] if name == "wk" else [])
    return [(k, {**params, k: params[k] * 1.05}) for k in keys]


@pytest.mark.parametrize("name", ["wk", "wd"])
def test_tolerance_reveals_a_five_percent_parameter_error(records, name):
    """The comparison above has teeth: ``weighted_rms`` with a weighting whose Q or
    corner frequency is 5 % off (passed in as ``weighting=``) fails it on at least
    one record, by a factor of at least 2 (measured: 2.9 for W_d's f2, the weakest,
    5.1 for W_k's f2, 8.8 or more for every other parameter). Catches a tolerance too loose to see such defects."""
    sections = digital_sections(STANDARD[name])
    dig = {s: digital_rms(sections, x) for s, x in records.items()}
    tol = {s: _tolerance(warping_error(STANDARD[name], sections, x)) for s, x in records.items()}
    for key, params in _defects(name):
        def weighting(f, params=params):
            return iso2631_weighting(f, **params)

        worst = max(abs(float(weighted_rms(x, DT, weighting)) / dig[s] - 1.0) / tol[s] for s, x in records.items())
        assert worst > 2.0, (key, worst)


def test_tolerance_reveals_dt_scaling_and_wrap_around(records):
    """The same for the two implementation defects, imitated with numpy on the white
    and offset records: a frequency axis scaled by 2 % (``f_k = k/(2n · 1.02 dt)``)
    and no zero padding (an ``n``-point circular convolution)."""
    p = STANDARD["wk"]
    sections = digital_sections(p)
    b, a = annex_a_polynomials(p)

    def fft_rms(x, n_fft, dt_axis):
        f = np.fft.rfftfreq(n_fft, dt_axis)
        h = np.polyval(b, 2j * np.pi * f) / np.polyval(a, 2j * np.pi * f)
        y = np.fft.irfft(np.fft.rfft(x, n_fft) * h, n_fft)[: x.size]
        return float(np.sqrt(np.mean(y**2)))

    for s in ("white", "offset"):
        x = records[s]
        dig, tol = digital_rms(sections, x), _tolerance(warping_error(p, sections, x))
        assert abs(fft_rms(x, 2 * N, DT) / dig - 1.0) <= tol  # the correct scheme, in numpy, passes
        assert abs(fft_rms(x, 2 * N, 1.02 * DT) / dig - 1.0) > 2 * tol
    x = records["offset"]
    dig, tol = digital_rms(sections, x), _tolerance(warping_error(p, sections, x))
    assert abs(fft_rms(x, N, DT) / dig - 1.0) > 100 * tol
