r"""Power spectral densities of the guideway irregularity (MODEL.md section 5).

Convention, used by every model here: a **one-sided** PSD ``S(Ω)`` in
m²/(rad/m) of the profile ``h(x)`` (m, positive downward), with the wavenumber
``Ω = 2π/λ`` in rad/m, so that the variance of ``h`` carried by a band is

    σ² = ∫_{Ω_min}^{Ω_max} S(Ω) dΩ,   Ω_min = 2π/λ_max,   Ω_max = 2π/λ_min.

Conversions (:func:`to_cycles_per_metre`, :func:`time_domain`):

    S_n(n) = 2π S(2π n)        (n in cycles/m, one-sided per cycle/m),
    S_t(ω) = S(ω/V) / V        (ω in rad/s at speed V, one-sided per rad/s);

both keep the variance over the corresponding band unchanged.

Models (equinox modules with traced float fields: jit, vmap and grad pass
through every field):

* :class:`PowerLaw`, eq. 13 of the paper, ``S = A / Ω^w``; ``w = 1.5`` (short
  waves), ``2`` (medium) or ``2.5`` (long waves).
* :class:`FilterPSD`, the first-order filter of eq. 12,
  ``(1/r_f) h' + h = W(x)`` driven by white noise of one-sided PSD ``strength``:
  ``S = strength / (1 + (Ω/r_f)²)``. This is a different spectrum from the
  power law; the paper uses both.
* :class:`GermanPSD`, ``S = A_v Ω_c² / ((Ω² + Ω_r²)(Ω² + Ω_c²))`` with
  ``Ω_c = 0.8246``, ``Ω_r = 0.0206`` rad/m and ``A_v = 4.032e-7`` (low
  disturbance) or ``1.080e-6`` (high disturbance). This is the German
  high-speed track vertical-profile spectrum as widely reproduced in the
  vehicle–track dynamics literature (e.g. W. Zhai, *Vehicle–Track Coupled
  Dynamics: Theory and Applications*, Springer 2020), with the numbers of
  MODEL.md. It is used here as a one-sided PSD in m²/(rad/m), MODEL.md's
  convention. The one- or two-sided convention of the original Deutsche Bahn
  document could not be checked against a primary source; if the published
  numbers are two-sided, the variances computed here are twice the intended
  ones (a two-sided reading halves the variance).

The ``__call__`` of every model returns the model's formula at any ``Ω``; it is
*not* masked to the band. The band ``[λ_min, λ_max]`` enters through
:meth:`PSD.band`, :meth:`PSD.variance` and the profile generators.

Default (:data:`DEFAULT_ROUGHNESS`): a power law with ``w = 2`` and
``A = 4.032e-7`` m·rad over wavelengths 0.5–100 m. ``A`` is the medium-wave
asymptote of the German low-disturbance spectrum: for ``Ω_r ≪ Ω ≪ Ω_c``,
``S → A_v / Ω²``. The two spectra are not the same: since ``Ω_c/Ω_r ≈ 40`` only,
the German spectrum is at most 0.952 of the asymptote (at ``Ω = √(Ω_r Ω_c) ≈
0.13`` rad/m) and falls as ``Ω⁻⁴`` above ``Ω_c`` (wavelengths below about 7.6 m),
so the default power law carries more short-wave roughness than German-low.
Its variance is ``A (1/Ω_min − 1/Ω_max) ≈ 6.38e-6`` m² (σ ≈ 2.5 mm).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_positive, is_concrete

__all__ = [
    "PSD",
    "PowerLaw",
    "FilterPSD",
    "GermanPSD",
    "to_cycles_per_metre",
    "time_domain",
    "make_psd",
    "MODELS",
    "profile_psd_estimate",
    "DEFAULT_ROUGHNESS",
]

#: Default roughness: power law, w = 2, A = German-low medium-wave asymptote, 0.5–100 m.
DEFAULT_ROUGHNESS = dict(model="power-law", A=4.032e-7, w=2.0, wavelength_min=0.5, wavelength_max=100.0)

#: Model names accepted by :func:`make_psd`.
MODELS = ("power-law", "filter", "german-low", "german-high")

GERMAN_OMEGA_C = 0.8246  # rad/m
GERMAN_OMEGA_R = 0.0206  # rad/m
GERMAN_A_LOW = 4.032e-7  # m·rad
GERMAN_A_HIGH = 1.080e-6  # m·rad


def _as_float(value):
    """Field converter: a float array, or the value unchanged when it is not a number
    (a string, a bool, ``None``), for ``__check_init__`` to refuse by name."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or value is None:
        return value
    try:
        return jnp.asarray(value, float)
    except (TypeError, ValueError):
        return value


def _atan_diff(b, a, c):
    """``atan(b/c) − atan(a/c)`` for ``a, b ≥ 0``, ``c > 0``, without cancellation
    when ``a ≈ b``: ``atan2((b − a) c, c² + a b)``."""
    return jnp.arctan2((b - a) * c, c * c + a * b)


def _check_band(wavelength_min, wavelength_max):
    check_positive("roughness.wavelength_min", wavelength_min)
    check_positive("roughness.wavelength_max", wavelength_max)
    _check_greater("roughness.wavelength_max", wavelength_max, "roughness.wavelength_min", wavelength_min)


def _check_greater(name, value, other_name, other):
    """Raise ``ValueError`` unless ``value > other`` element-wise (concrete values only)."""
    if is_concrete((value, other)) and not np.all(np.asarray(value, float) > np.asarray(other, float)):
        raise ValueError(f"{name} must be > {other_name} ({np.asarray(other, float)}), "
                         f"got {np.asarray(value, float)}")


class PSD(eqx.Module):
    """Abstract one-sided PSD ``S(Ω)`` in m²/(rad/m) over a wavelength band.

    Fields:
        wavelength_min: shortest wavelength ``λ_min`` (m), ``Ω_max = 2π/λ_min``.
        wavelength_max: longest wavelength ``λ_max`` (m), ``Ω_min = 2π/λ_max``.
    """

    wavelength_min: jax.Array = eqx.field(converter=_as_float)
    wavelength_max: jax.Array = eqx.field(converter=_as_float)

    def __call__(self, omega):
        """``S(Ω)`` (m²/(rad/m)) at wavenumbers ``omega`` (rad/m); not masked to the band."""
        raise NotImplementedError

    def band(self):
        """The band in wavenumber.

        Returns:
            ``(Ω_min, Ω_max) = (2π/λ_max, 2π/λ_min)`` in rad/m.
        """
        return 2 * jnp.pi / self.wavelength_max, 2 * jnp.pi / self.wavelength_min

    def band_integral(self, a, b):
        """``∫_a^b S(Ω) dΩ`` (m²) in closed form, for ``0 < a ≤ b`` (rad/m); broadcasts."""
        raise NotImplementedError

    def variance(self):
        """Variance of ``h`` over the band, ``σ² = ∫_{Ω_min}^{Ω_max} S dΩ`` (m²)."""
        return self.band_integral(*self.band())


class PowerLaw(PSD):
    r"""Power law, eq. 13: ``S(Ω) = A / Ω^w``.

    Fields:
        wavelength_min, wavelength_max: the band (m).
        A: roughness coefficient, m^(3−w)·rad^(w−1) (m·rad for ``w = 2``).
        w: waviness exponent (> 0); 1.5 short, 2 medium, 2.5 long waves.

    The band integral is ``A (b^{1−w} − a^{1−w})/(1 − w)``, and ``A ln(b/a)`` for
    ``w = 1``; it is evaluated as ``A a^{1−w} expm1((1−w) ln(b/a))/(1−w)`` so that
    it is continuous (and differentiable in ``w``) through ``w = 1``.
    """

    A: jax.Array = eqx.field(converter=_as_float)
    w: jax.Array = eqx.field(converter=_as_float)

    def __check_init__(self):
        _check_band(self.wavelength_min, self.wavelength_max)
        check_positive("roughness.A", self.A)
        check_positive("roughness.w", self.w)

    def __call__(self, omega):
        omega = jnp.asarray(omega, float)
        return self.A * omega ** (-self.w)

    def band_integral(self, a, b):
        a = jnp.asarray(a, float)
        b = jnp.asarray(b, float)
        eps = 1.0 - self.w
        L = jnp.log(b / a)
        small = jnp.abs(eps) < 1e-7
        eps_safe = jnp.where(small, 1.0, eps)
        y = eps * L
        factor = jnp.where(small, L * (1.0 + y / 2 + y * y / 6), jnp.expm1(eps_safe * L) / eps_safe)
        return self.A * a**eps * factor


class FilterPSD(PSD):
    r"""First-order filter spectrum of eq. 12, ``(1/r_f) h' + h = W(x)``.

    With ``W`` white of one-sided PSD ``strength`` (m²/(rad/m)), the transfer
    function ``1/(1 + iΩ/r_f)`` gives

        S(Ω) = strength / (1 + (Ω/r_f)²),

    i.e. an Ornstein–Uhlenbeck profile with autocovariance ``σ² e^{−r_f |ξ|}``,
    ``σ² = strength π r_f / 2`` over ``[0, ∞)`` (:meth:`stationary_variance`).

    Fields:
        wavelength_min, wavelength_max: the band (m) for :meth:`variance` and the
            spectral generator (the exact generator
            :func:`~maglev_jax.model.irregularity.filter_profile` ignores it).
        strength: one-sided PSD of ``W`` (m²/(rad/m)), ``S(0)``.
        r_f: corner wavenumber (rad/m).

    Band integral: ``strength r_f [atan(b/r_f) − atan(a/r_f)]``.
    """

    strength: jax.Array = eqx.field(converter=_as_float)
    r_f: jax.Array = eqx.field(converter=_as_float)

    def __check_init__(self):
        _check_band(self.wavelength_min, self.wavelength_max)
        check_positive("roughness.strength", self.strength)
        check_positive("roughness.r_f", self.r_f)

    def __call__(self, omega):
        omega = jnp.asarray(omega, float)
        return self.strength / (1.0 + (omega / self.r_f) ** 2)

    def band_integral(self, a, b):
        a = jnp.asarray(a, float)
        b = jnp.asarray(b, float)
        return self.strength * self.r_f * _atan_diff(b, a, self.r_f)

    def stationary_variance(self):
        """Variance of the stationary filter output, ``∫_0^∞ S dΩ = strength π r_f / 2`` (m²)."""
        return self.strength * jnp.pi * self.r_f / 2


class GermanPSD(PSD):
    r"""German high-speed track vertical-profile spectrum (see the module docstring
    for the source and its one-/two-sided caveat):

        S(Ω) = A_v Ω_c² / ((Ω² + Ω_r²)(Ω² + Ω_c²)).

    Fields:
        wavelength_min, wavelength_max: the band (m).
        A_v: roughness coefficient (m·rad); 4.032e-7 low, 1.080e-6 high disturbance.
        omega_c: upper corner ``Ω_c`` (rad/m), 0.8246.
        omega_r: lower corner ``Ω_r`` (rad/m), 0.0206.

    By partial fractions, with ``k = A_v Ω_c²/(Ω_c² − Ω_r²)``,

        ∫_a^b S dΩ = k [ (atan(b/Ω_r) − atan(a/Ω_r))/Ω_r − (atan(b/Ω_c) − atan(a/Ω_c))/Ω_c ].
    """

    A_v: jax.Array = eqx.field(converter=_as_float)
    omega_c: jax.Array = eqx.field(converter=_as_float)
    omega_r: jax.Array = eqx.field(converter=_as_float)

    def __check_init__(self):
        _check_band(self.wavelength_min, self.wavelength_max)
        check_positive("roughness.A_v", self.A_v)
        check_positive("roughness.omega_r", self.omega_r)
        check_positive("roughness.omega_c", self.omega_c)
        _check_greater("roughness.omega_c", self.omega_c, "roughness.omega_r", self.omega_r)

    def __call__(self, omega):
        omega = jnp.asarray(omega, float)
        o2 = omega * omega
        return self.A_v * self.omega_c**2 / ((o2 + self.omega_r**2) * (o2 + self.omega_c**2))

    def band_integral(self, a, b):
        a = jnp.asarray(a, float)
        b = jnp.asarray(b, float)
        oc, orr = self.omega_c, self.omega_r
        k = self.A_v * oc**2 / (oc**2 - orr**2)
        return k * (_atan_diff(b, a, orr) / orr - _atan_diff(b, a, oc) / oc)

    @classmethod
    def low(cls, wavelength_min=1.0, wavelength_max=100.0) -> "GermanPSD":
        """Low-disturbance spectrum, ``A_v = 4.032e-7`` m·rad, over ``[λ_min, λ_max]`` (m)."""
        return cls(wavelength_min=wavelength_min, wavelength_max=wavelength_max, A_v=GERMAN_A_LOW,
                   omega_c=GERMAN_OMEGA_C, omega_r=GERMAN_OMEGA_R)

    @classmethod
    def high(cls, wavelength_min=1.0, wavelength_max=100.0) -> "GermanPSD":
        """High-disturbance spectrum, ``A_v = 1.080e-6`` m·rad, over ``[λ_min, λ_max]`` (m)."""
        return cls(wavelength_min=wavelength_min, wavelength_max=wavelength_max, A_v=GERMAN_A_HIGH,
                   omega_c=GERMAN_OMEGA_C, omega_r=GERMAN_OMEGA_R)


def to_cycles_per_metre(psd: PSD, n):
    """PSD per cycle/m: ``S_n(n) = 2π S(2π n)``.

    Arguments:
        psd: a :class:`PSD`.
        n: spatial frequency (cycles/m).

    Returns:
        ``S_n`` in m²/(cycle/m); ``∫ S_n dn`` over ``[Ω_min, Ω_max]/(2π)`` is the variance.
    """
    n = jnp.asarray(n, float)
    return 2 * jnp.pi * psd(2 * jnp.pi * n)


def time_domain(psd: PSD, omega, speed):
    """PSD seen by a point moving at ``speed``: ``S_t(ω) = S(ω/V)/V``.

    Arguments:
        psd: a :class:`PSD`.
        omega: circular frequency ``ω = V Ω`` (rad/s).
        speed: ``V`` (m/s).

    Returns:
        ``S_t`` in m²/(rad/s), one-sided; ``∫ S_t dω`` over ``V [Ω_min, Ω_max]`` is the variance.
    """
    omega = jnp.asarray(omega, float)
    speed = jnp.asarray(speed, float)
    return psd(omega / speed) / speed


_PARAMS = ("A", "w", "r_f", "strength", "wavelength_min", "wavelength_max")


def make_psd(model: str = "power-law", **params) -> PSD:
    """Build a PSD from the keys of a TOML ``[roughness]`` section.

    Arguments:
        model: ``"power-law"`` (:class:`PowerLaw`), ``"filter"``
            (:class:`FilterPSD`), ``"german-low"`` or ``"german-high"``
            (:class:`GermanPSD`).
        **params: any of ``A``, ``w``, ``r_f``, ``strength``,
            ``wavelength_min``, ``wavelength_max``; ``None`` values are ignored.
            Keys a model does not use are validated and otherwise ignored
            (``A``/``w`` for the filter, ``A``/``w``/``r_f``/``strength`` for the
            German spectra, whose coefficients are fixed).
            Missing keys: power law ``A``, ``w`` and band from
            :data:`DEFAULT_ROUGHNESS`; filter band from
            :data:`DEFAULT_ROUGHNESS`, ``r_f`` and ``strength`` required; German
            band 1–100 m.

    Returns:
        The :class:`PSD`.

    Raises:
        ValueError: unknown model (the message lists the allowed names), unknown
            key, missing required key, or a bad value (the message names
            ``roughness.<key>``).
    """
    if model not in MODELS:
        raise ValueError(f"roughness.model must be one of {', '.join(repr(m) for m in MODELS)}; got {model!r}")
    p = {k: v for k, v in params.items() if v is not None}
    for key in p:
        if key not in _PARAMS:
            raise ValueError(f"roughness.{key} is not a PSD parameter (known: {', '.join(_PARAMS)})")
    for key in ("A", "w", "r_f", "strength", "wavelength_min", "wavelength_max"):
        if key in p:
            check_positive(f"roughness.{key}", p[key])
    if model == "power-law":
        kw = {k: p.get(k, DEFAULT_ROUGHNESS[k]) for k in ("A", "w", "wavelength_min", "wavelength_max")}
        return PowerLaw(**kw)
    if model == "filter":
        for key in ("r_f", "strength"):
            if key not in p:
                raise ValueError(f"roughness.{key} is required for model 'filter'")
        return FilterPSD(wavelength_min=p.get("wavelength_min", DEFAULT_ROUGHNESS["wavelength_min"]),
                         wavelength_max=p.get("wavelength_max", DEFAULT_ROUGHNESS["wavelength_max"]),
                         strength=p["strength"], r_f=p["r_f"])
    band = {k: p[k] for k in ("wavelength_min", "wavelength_max") if k in p}
    return GermanPSD.low(**band) if model == "german-low" else GermanPSD.high(**band)


def profile_psd_estimate(x, h, nperseg: int | None = None, **welch_kwargs):
    """Welch estimate of a profile's one-sided PSD in this module's convention:
    computed per cycle/m (``fs = 1/dx``) and converted by ``S(Ω) = S_n(n)/(2π)`` at
    ``Ω = 2πn`` (MODEL.md section 5). The one estimator behind the tests, the
    figures and the notebooks.

    Arguments:
        x: uniform grid (m), ``(n,)``.
        h: profiles (m), ``(n,)`` or ``(realizations, n)``; the estimates are averaged.
        nperseg: Welch segment length (default: the largest power of two ≤ n/4, at most 8192).
        **welch_kwargs: further keyword arguments of ``scipy.signal.welch``.

    Returns:
        ``(omega, S)``: wavenumbers (rad/m, the zero bin dropped) and the PSD (m²/(rad/m)).
    """
    x = np.asarray(x, float)
    h = np.atleast_2d(np.asarray(h, float))
    n = h.shape[-1]
    if nperseg is None:
        nperseg = int(min(8192, 2 ** max(3, int(np.floor(np.log2(max(n // 4, 8)))))))
    import scipy.signal  # on first use: 0.5 s of start-up otherwise

    freq, s_n = scipy.signal.welch(h, fs=1.0 / float(x[1] - x[0]), axis=-1, nperseg=nperseg, **welch_kwargs)
    return 2 * np.pi * freq[1:], s_n.mean(axis=0)[1:] / (2 * np.pi)
