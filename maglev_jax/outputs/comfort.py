r"""Ride-comfort metrics (MODEL.md section 6): ISO 2631-1 frequency weighting
and weighted RMS, ISO 2631-1 comfort reactions, Sperling's ride index, a Welch
PSD estimate, a PSD-against-limit-curve check and smooth peak measures.

Every array function is pure ``jax.numpy``, differentiable (usable inside
``jax.grad``) and works on the last axis, so leading batch axes and
``jax.vmap`` are supported. Arguments that fix array shapes (``nperseg``,
``noverlap``, band limits, ...) must be concrete Python values.

Acceleration inputs are in m/s² throughout (the Sperling index converts to
cm/s² internally, as its definition requires).

UTACV ride criterion
--------------------
The paper compares the car-body acceleration PSD with the US DOT urban tracked
air cushion vehicle (UTACV) ride criterion. No citable source giving the
numbers of that curve was found, so no curve is shipped here:
:func:`psd_limit_check` takes the limit curve as data and users pass their own
(frequencies and PSD values read from the source they cite).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import MappingProxyType
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_int, check_positive, check_range, is_concrete

__all__ = [
    "ISO2631_COMFORT_BANDS",
    "ISO2631_WD",
    "ISO2631_WK",
    "ComfortBand",
    "iso2631_comfort_class",
    "iso2631_wd",
    "iso2631_weighting",
    "iso2631_wk",
    "iso2631_wk_magnitude",
    "psd_limit_check",
    "smooth_max",
    "softmax_peak",
    "sperling_factor",
    "sperling_wz",
    "sperling_wz_sinusoid",
    "weighted_rms",
    "welch_psd",
]

# ---------------------------------------------------------------------------
# ISO 2631-1 frequency weightings
# ---------------------------------------------------------------------------

_Q_BUTTERWORTH = 1.0 / math.sqrt(2.0)

#: Parameters of W_k (ISO 2631-1:1997 Annex A, Table A.1; the same values are
#: tabulated in ISO 8041, e.g. reproduced in the Larson Davis HVM200 Reference
#: Manual, Table 3.1): frequencies in Hz. Vertical (z) acceleration.
ISO2631_WK = MappingProxyType(dict(f1=0.4, q1=_Q_BUTTERWORTH, f2=100.0, q2=_Q_BUTTERWORTH, f3=12.5, f4=12.5,
                                   q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91, k=1.0))

#: Parameters of W_d (same table): horizontal (x, y) acceleration. The upward
#: step is absent (f5 = f6 = ∞).
ISO2631_WD = MappingProxyType(dict(f1=0.4, q1=_Q_BUTTERWORTH, f2=100.0, q2=_Q_BUTTERWORTH, f3=2.0, f4=2.0,
                                   q4=0.63, f5=math.inf, q5=1.0, f6=math.inf, q6=1.0, k=1.0))


def iso2631_weighting(f, *, f1, q1, f2, q2, f3, f4, q4, f5, q5, f6, q6, k=1.0):
    r"""Complex response of an ISO 2631-1 (Annex A) frequency weighting, the exact
    analogue filter, evaluated at ``s = 2πif`` (``ω_n = 2π f_n``):

    * band-limiting high pass ``H_h = s² / (s² + ω1 s/Q1 + ω1²)``
    * band-limiting low pass ``H_l = ω2² / (s² + ω2 s/Q2 + ω2²)``
    * acceleration–velocity transition
      ``H_t = (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)``
    * upward step
      ``H_s = (1 + s/(Q5 ω5) + s²/ω5²) / (1 + s/(Q6 ω6) + s²/ω6²) · ω5²/ω6²``

    ``H = K · H_h · H_l · H_t · H_s``. An infinite ``f3``/``f4`` or
    ``f5 = f6 = ∞`` drops the corresponding terms (factor 1), as in the
    standard's table.

    Arguments:
        f: frequency (Hz), any shape, ``>= 0``.
        f1 … q6, k: filter parameters (Hz and dimensionless), e.g.
            ``**ISO2631_WK``.

    Returns:
        Complex ``H(f)``, same shape as ``f``.
    """
    if (math.isinf(f5) or math.isinf(f6)) and not (math.isinf(f5) and math.isinf(f6)):
        raise ValueError(f"f5 and f6 must both be finite or both infinite, got f5={f5}, f6={f6}")
    for name, value in (("f1", f1), ("f2", f2), ("q1", q1), ("q2", q2), ("q4", q4), ("q5", q5), ("q6", q6)):
        check_positive(name, value)
    f = jnp.asarray(f, dtype=float)
    s = 2j * jnp.pi * f
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    h = k * s**2 / (s**2 + w1 * s / q1 + w1**2)
    h = h * w2**2 / (s**2 + w2 * s / q2 + w2**2)
    num_t = 1.0 if math.isinf(f3) else 1.0 + s / (2 * math.pi * f3)
    if math.isinf(f4):
        den_t = 1.0
    else:
        w4 = 2 * math.pi * f4
        den_t = 1.0 + s / (q4 * w4) + s**2 / w4**2
    h = h * num_t / den_t
    if not math.isinf(f5):
        w5, w6 = 2 * math.pi * f5, 2 * math.pi * f6
        h = h * (1.0 + s / (q5 * w5) + s**2 / w5**2) / (1.0 + s / (q6 * w6) + s**2 / w6**2) * (w5 / w6) ** 2
    return h


def iso2631_wk(f):
    r"""ISO 2631-1:1997 weighting W_k (vertical acceleration) as the exact
    analogue filter of Annex A (:func:`iso2631_weighting` with
    :data:`ISO2631_WK`: f1 = 0.4 Hz, Q1 = 1/√2, f2 = 100 Hz, Q2 = 1/√2,
    f3 = f4 = 12.5 Hz, Q4 = 0.63, f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz,
    Q6 = 0.91, K = 1).

    ``|W_k|`` = 0.482 at 1 Hz, 1.054 at 6.31 Hz and 0.0887 at 100 Hz, matching
    Table 3 of the standard.

    Arguments:
        f: frequency (Hz), any shape.

    Returns:
        Complex ``H(f)``.
    """
    return iso2631_weighting(f, **ISO2631_WK)


def iso2631_wk_magnitude(f):
    """``|W_k(f)|`` (see :func:`iso2631_wk`)."""
    return jnp.abs(iso2631_wk(f))


def iso2631_wd(f):
    """ISO 2631-1:1997 weighting W_d (horizontal acceleration), exact analogue
    filter (:func:`iso2631_weighting` with :data:`ISO2631_WD`)."""
    return iso2631_weighting(f, **ISO2631_WD)


def _check_signal(name, a, min_len=2):
    a = jnp.asarray(a, dtype=float)
    if a.ndim < 1 or a.shape[-1] < min_len:
        raise ValueError(f"{name} must have at least {min_len} samples along its last axis, got shape {a.shape}")
    return a


def weighted_rms(a, dt, weighting: Callable = iso2631_wk, remove_mean: bool = False):
    r"""Frequency-weighted RMS ``a_w`` of an acceleration record (ISO 2631-1
    eq. 1 applied to the weighted signal).

    The weighting is applied in the frequency domain: the record (the mean is
    kept unless ``remove_mean``) is zero-padded to ``2n`` samples so the
    filter's response does not wrap around, ``A = rfft(a)``, multiplied by
    ``H(f_k)`` at ``f_k = k / (2n dt)``, transformed back and cropped to the
    original ``n`` samples:

    ``a_w = sqrt( (1/n) Σ_j (irfft(H · rfft(a)))_j² )``.

    Arguments:
        a: acceleration samples (m/s²), ``(..., n)``, uniform step.
        dt: sample interval (s).
        weighting: callable ``f (Hz) -> complex H(f)``, e.g. :func:`iso2631_wk`
            or :func:`iso2631_wd`.
        remove_mean: subtract the record's mean first (W_k and W_d are zero at
            0 Hz, so this only changes the start-up transient).

    Returns:
        ``a_w`` (m/s²), shape ``(...)``.
    """
    check_positive("dt", dt)
    a = _check_signal("a", a)
    n = a.shape[-1]
    if remove_mean:
        a = a - jnp.mean(a, axis=-1, keepdims=True)
    nfft = 2 * n
    spec = jnp.fft.rfft(a, n=nfft, axis=-1)
    freqs = jnp.fft.rfftfreq(nfft, d=1.0) / dt
    y = jnp.fft.irfft(spec * weighting(freqs), n=nfft, axis=-1)[..., :n]
    return jnp.sqrt(jnp.mean(y**2, axis=-1))


# ---------------------------------------------------------------------------
# ISO 2631-1 Annex C.2.3 comfort reactions (public transport)
# ---------------------------------------------------------------------------


class ComfortBand(NamedTuple):
    """One comfort reaction of ISO 2631-1 Annex C.2.3: ``label`` applies when
    ``low (<|<=) a_w (<|<=) high`` (m/s²)."""

    label: str
    low: float
    high: float
    low_inclusive: bool = True
    high_inclusive: bool = True

    def contains(self, a_w: float) -> bool:
        lo_ok = a_w >= self.low if self.low_inclusive else a_w > self.low
        hi_ok = a_w <= self.high if self.high_inclusive else a_w < self.high
        return lo_ok and hi_ok


#: ISO 2631-1:1997 Annex C.2.3: likely reactions of passengers of public
#: transport to the overall weighted acceleration ``a_w`` (m/s²). The ranges
#: overlap as in the standard: "less than 0.315" and "greater than 2" are
#: strict, the others closed.
ISO2631_COMFORT_BANDS: tuple[ComfortBand, ...] = (
    ComfortBand("not uncomfortable", 0.0, 0.315, True, False),
    ComfortBand("a little uncomfortable", 0.315, 0.63),
    ComfortBand("fairly uncomfortable", 0.5, 1.0),
    ComfortBand("uncomfortable", 0.8, 1.6),
    ComfortBand("very uncomfortable", 1.25, 2.5),
    ComfortBand("extremely uncomfortable", 2.0, math.inf, False, False),
)


def iso2631_comfort_class(a_w) -> list[str]:
    """Comfort reactions of ISO 2631-1 Annex C.2.3 for a weighted RMS
    acceleration (plain Python, not traceable).

    Arguments:
        a_w: overall weighted RMS acceleration (m/s²), a finite scalar ``>= 0``.

    Returns:
        Every label of :data:`ISO2631_COMFORT_BANDS` whose range contains
        ``a_w``, in order of increasing discomfort (one or two labels, as the
        ranges overlap).
    """
    if not is_concrete(a_w):
        raise TypeError("iso2631_comfort_class needs a concrete value, not a traced array")
    if np.ndim(a_w) != 0:
        raise ValueError(f"a_w must be a scalar, got shape {np.shape(a_w)}")
    check_positive("a_w", a_w, allow_zero=True)
    value = float(a_w)
    return [band.label for band in ISO2631_COMFORT_BANDS if band.contains(value)]


# ---------------------------------------------------------------------------
# Sperling's ride index
# ---------------------------------------------------------------------------

_SPERLING_CONST = 0.896  # with b in cm/s² (3.57 with b in m/s²)


def sperling_factor(f, direction: str = "vertical"):
    r"""Sperling frequency correction factor ``F(f)`` (f in Hz).

    vertical: ``0.325 f²`` for ``0.5 <= f < 5.9``, ``400/f²`` for
    ``5.9 <= f < 20``, ``1`` for ``f >= 20``;
    lateral: ``0.8 f²`` for ``0.5 <= f < 5.4``, ``650/f²`` for
    ``5.4 <= f < 26``, ``1`` for ``f >= 26``.

    Below 0.5 Hz the low-frequency branch is continued (the index is defined
    from 0.5 Hz; :func:`sperling_wz` excludes those components).
    """
    if direction == "vertical":
        c_low, f_mid, c_mid, f_high = 0.325, 5.9, 400.0, 20.0
    elif direction == "lateral":
        c_low, f_mid, c_mid, f_high = 0.8, 5.4, 650.0, 26.0
    else:
        raise ValueError(f"direction must be 'vertical' or 'lateral', got {direction!r}")
    f = jnp.asarray(f, dtype=float)
    f_safe = jnp.where(f > 0, f, 1.0)
    return jnp.where(f < f_mid, c_low * f**2, jnp.where(f < f_high, c_mid / f_safe**2, 1.0))


def sperling_wz_sinusoid(amplitude, f, direction: str = "vertical"):
    r"""Sperling's ride index of a single harmonic component:

    ``Wz = 0.896 (b³ F(f) / f)^{1/10}``, ``b = 100 · amplitude`` (cm/s²),

    with ``F`` from :func:`sperling_factor`. This is Sperling's index in the
    form commonly quoted from Garg & Dukkipati, *Dynamics of Railway Vehicle
    Systems* (Academic Press, 1984), ride-index chapter (equivalently ``3.57 (a³ F/f)^{0.1}``
    with the amplitude ``a`` in m/s², or ``2.7 (z³ f⁵ F)^{0.1}`` with the
    displacement amplitude ``z`` in cm).

    Arguments:
        amplitude: acceleration amplitude (peak, m/s²), ``>= 0``.
        f: frequency (Hz), ``> 0``.
        direction: ``"vertical"`` or ``"lateral"``.

    Returns:
        ``Wz`` (dimensionless).
    """
    check_positive("amplitude", amplitude, allow_zero=True)
    check_positive("f", f)
    b = 100.0 * jnp.asarray(amplitude, dtype=float)
    f = jnp.asarray(f, dtype=float)
    return _SPERLING_CONST * (b**3 * sperling_factor(f, direction) / f) ** 0.1


def sperling_wz(a, dt, f_min: float = 0.5, f_max: float = 30.0, direction: str = "vertical"):
    r"""Sperling's ride index of an acceleration record, combining the
    harmonic components of its one-sided amplitude spectrum as
    ``Wz = (Σ_i Wz_i^{10})^{1/10}``:

    ``Wz = 0.896 (Σ_{f_min <= f_i <= f_max} b_i³ F(f_i) / f_i)^{1/10}``,

    ``f_i = i / (n dt)``, ``b_i = 100 · c_i |rfft(a)_i| / n`` (cm/s²) with
    ``c_i = 2`` except ``c = 1`` at 0 Hz and at the Nyquist bin, so a
    sinusoid of amplitude ``A`` at a bin frequency gives ``b = 100 A``
    (see :func:`sperling_wz_sinusoid` for the single-component form and its
    source). No window and no mean removal: components off the bin grid leak
    into neighbouring bins.

    Arguments:
        a: acceleration samples (m/s²), ``(..., n)``, uniform step.
        dt: sample interval (s).
        f_min, f_max: band of components included (Hz).
        direction: ``"vertical"`` or ``"lateral"`` (:func:`sperling_factor`).

    Returns:
        ``Wz``, shape ``(...)``.
    """
    check_positive("dt", dt)
    check_positive("f_min", f_min)
    check_positive("f_max", f_max)
    if f_max < f_min:
        raise ValueError(f"f_max must be >= f_min, got f_min={f_min}, f_max={f_max}")
    a = _check_signal("a", a)
    n = a.shape[-1]
    spec = jnp.fft.rfft(a, axis=-1)
    freqs = jnp.fft.rfftfreq(n, d=1.0) / dt
    scale = np.full(n // 2 + 1, 2.0 / n)
    scale[0] = 1.0 / n
    if n % 2 == 0:
        scale[-1] = 1.0 / n
    power = spec.real**2 + spec.imag**2  # |X|², smooth at X = 0
    b3 = (100.0 * jnp.asarray(scale)) ** 3 * power**1.5  # b_i³ in (cm/s²)³
    mask = (freqs >= f_min) & (freqs <= f_max)
    f_safe = jnp.where(mask, freqs, 1.0)
    terms = jnp.where(mask, b3 * sperling_factor(f_safe, direction) / f_safe, 0.0)
    return _SPERLING_CONST * jnp.sum(terms, axis=-1) ** 0.1


# ---------------------------------------------------------------------------
# Welch PSD and limit curves
# ---------------------------------------------------------------------------


def welch_psd(x, dt, nperseg: int, noverlap: int | None = None, window="hann"):
    r"""Welch estimate of the one-sided power spectral density, the same as
    ``scipy.signal.welch(x, fs=1/dt, window=window, nperseg=nperseg,
    noverlap=noverlap, detrend='constant', scaling='density',
    return_onesided=True)`` (``noverlap`` defaults to ``nperseg // 2``).

    The ``K = (n - noverlap) // (nperseg - noverlap)`` segments
    ``x_k[j] = x[k (nperseg - noverlap) + j]`` have their mean removed, are
    multiplied by the window ``w`` and transformed, ``X_k = rfft(w (x_k -
    mean x_k))``; then

    ``P(f_i) = c_i · dt · (1/K) Σ_k |X_k[i]|² / Σ_j w_j²``

    with ``c_i = 2`` except ``c = 1`` at 0 Hz and at the Nyquist bin
    (``nperseg`` even).

    Arguments:
        x: samples, ``(..., n)``; works on the last axis.
        dt: sample interval (s).
        nperseg: segment length, ``2 <= nperseg <= n``.
        noverlap: overlap in samples, ``0 <= noverlap < nperseg``.
        window: a window name/tuple for ``scipy.signal.get_window`` or an array
            of length ``nperseg``.

    Returns:
        ``(f, Pxx)``: frequencies (Hz), ``(nperseg // 2 + 1,)``, and the PSD
        (units of x² per Hz), ``(..., nperseg // 2 + 1)``.
    """
    check_positive("dt", dt)
    x = _check_signal("x", x)
    n = x.shape[-1]
    nperseg = check_int("nperseg", nperseg, 2, n)
    noverlap = nperseg // 2 if noverlap is None else check_int("noverlap", noverlap, 0, nperseg - 1)
    if isinstance(window, (str, tuple)):
        import scipy.signal  # imported here: the command-line start-up does not need it

        win = scipy.signal.get_window(window, nperseg)
    else:
        win = np.asarray(window, dtype=float)
        if win.shape != (nperseg,):
            raise ValueError(f"window must have shape ({nperseg},), got {win.shape}")
    step = nperseg - noverlap
    n_seg = (n - noverlap) // step
    idx = np.arange(n_seg)[:, None] * step + np.arange(nperseg)[None, :]
    segs = x[..., idx]  # (..., n_seg, nperseg)
    segs = segs - jnp.mean(segs, axis=-1, keepdims=True)
    spec = jnp.fft.rfft(segs * jnp.asarray(win), axis=-1)
    power = spec.real**2 + spec.imag**2
    scale = np.full(nperseg // 2 + 1, 2.0)
    scale[0] = 1.0
    if nperseg % 2 == 0:
        scale[-1] = 1.0
    scale = jnp.asarray(scale / np.sum(win**2)) * dt
    pxx = jnp.mean(power, axis=-2) * scale
    freqs = jnp.fft.rfftfreq(nperseg, d=1.0) / dt
    return freqs, pxx


def psd_limit_check(f, psd, limit_f, limit_psd):
    r"""Compare a PSD with a limit curve given as data, interpolated log-log:

    ``L(f) = exp(interp(ln f, ln limit_f, ln limit_psd))``,
    ``ratio = psd / L(f)``, ``max_ratio = max ratio``

    over the frequencies inside ``[limit_f[0], limit_f[-1]]``; a
    ``max_ratio <= 1`` means the PSD lies under the curve. No limit curve is
    shipped (see the module notes on the UTACV criterion).

    Arguments:
        f: frequencies of the PSD (Hz), ``(m,)`` (a 0 Hz bin is allowed; it
            lies outside any curve).
        psd: PSD values, ``(..., m)``, same units as ``limit_psd``.
        limit_f: curve frequencies (Hz), ``(k,)``, ``k >= 2``, strictly
            increasing and ``> 0``.
        limit_psd: curve values, ``(k,)``, ``> 0``.

    Returns:
        ``(ratio, max_ratio)``: ``ratio`` ``(..., m)``, NaN outside the
        curve's frequency range; ``max_ratio`` ``(...)`` (``-inf`` if no
        frequency is inside the range).
    """
    if is_concrete((limit_f, limit_psd)):
        lf = np.asarray(limit_f, dtype=float)
        lp = np.asarray(limit_psd, dtype=float)
        if lf.ndim != 1 or lf.shape != lp.shape or lf.size < 2:
            raise ValueError(f"limit_f and limit_psd must be 1-D with the same length >= 2, got "
                             f"{np.shape(limit_f)} and {np.shape(limit_psd)}")
        check_positive("limit_f", lf)
        check_positive("limit_psd", lp)
        if np.any(np.diff(lf) <= 0):
            raise ValueError("limit_f must be strictly increasing")
    f = jnp.asarray(f, dtype=float)
    psd = jnp.asarray(psd, dtype=float)
    limit_f = jnp.asarray(limit_f, dtype=float)
    limit_psd = jnp.asarray(limit_psd, dtype=float)
    if f.ndim != 1 or psd.shape[-1:] != f.shape:
        raise ValueError(f"f must be 1-D and match the last axis of psd, got {f.shape} and {psd.shape}")
    inside = (f >= limit_f[0]) & (f <= limit_f[-1])
    f_safe = jnp.where(inside, f, limit_f[0])
    limit = jnp.exp(jnp.interp(jnp.log(f_safe), jnp.log(limit_f), jnp.log(limit_psd)))
    ratio = jnp.where(inside, psd / limit, jnp.nan)
    max_ratio = jnp.max(jnp.where(inside, ratio, -jnp.inf), axis=-1)
    return ratio, max_ratio


# ---------------------------------------------------------------------------
# Smooth peaks
# ---------------------------------------------------------------------------


def smooth_max(x, p: float = 8.0, axis=None):
    r"""Smooth peak of ``|x|`` as the power mean

    ``M_p = (mean |x|^p)^{1/p}``, evaluated as
    ``m (mean (|x|/m)^p)^{1/p}`` with ``m = max |x|`` held constant in the
    derivative (exact, ``M_p`` being homogeneous of degree 1).

    ``n^{-1/p} max|x| <= M_p <= max|x|`` and ``M_p -> max|x|`` as ``p -> ∞``;
    it equals ``c`` for a constant ``|x| = c``. The gradient
    ``∂M_p/∂x_i = |x_i|^{p-1} sign(x_i) M_p^{1-p} / n`` reaches every
    non-zero sample. Not differentiable at ``x = 0`` everywhere.

    Arguments:
        x: samples.
        p: exponent, ``>= 1``.
        axis: axis or axes reduced (all by default).

    Returns:
        ``M_p`` with ``axis`` reduced.
    """
    check_range("p", p, 1.0, math.inf, high_open=True)
    x = jnp.asarray(x, dtype=float)
    m = jax.lax.stop_gradient(jnp.max(jnp.abs(x), axis=axis, keepdims=True))
    m = jnp.where(m > 0, m, 1.0)
    r = (x / m) ** 2
    val = m * jnp.mean(r ** (0.5 * p), axis=axis, keepdims=True) ** (1.0 / p)
    return jnp.squeeze(val, axis=axis) if axis is not None else val.reshape(())


def softmax_peak(x, beta: float, axis=None, absolute: bool = True):
    r"""Log-sum-exp soft maximum

    ``S_β = (1/β) ln Σ_i exp(β y_i)``, ``y = |x|`` (or ``x`` with
    ``absolute=False``),

    with ``max y <= S_β <= max y + ln(n)/β``; ``S_β -> max y`` as
    ``β -> ∞``. ``∂S_β/∂y_i = softmax(β y)_i > 0`` for every sample.

    Arguments:
        x: samples.
        beta: sharpness (1/units of x), ``> 0``.
        axis: axis or axes reduced (all by default).
        absolute: take the soft max of ``|x|``.

    Returns:
        ``S_β`` with ``axis`` reduced.
    """
    check_positive("beta", beta)
    x = jnp.asarray(x, dtype=float)
    y = jnp.abs(x) if absolute else x
    return jax.nn.logsumexp(beta * y, axis=axis) / beta
