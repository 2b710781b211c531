r"""Guideway irregularity input (MODEL.md section 5).

The coupling needs the profile ``h(x)`` and its slope ``h'(x)`` at the contact
positions: ``s_i = h(x_i)``, ``ṡ_i = V h'(x_i)``. A profile is any
:class:`Irregularity` module (a pytree, so realisations can be vmapped over).
Displacements are positive downward like every other vertical quantity.

Profiles:

* :class:`Smooth`: ``h = 0``.
* :class:`CosineSum`: ``Σ a_k cos(Ω_k x + φ_k)``, smooth, exact ``h'``.
* :class:`HermiteProfile`: cubic Hermite interpolation of samples of ``h`` and
  ``h'`` on a uniform grid (C¹), built by :func:`sample_profile`.
* :class:`LinearProfile`: piecewise-linear interpolation of samples of ``h``,
  built by :func:`filter_profile`.

Random generators, pure functions of a ``jax.random`` key (jit and vmap over
keys), for the spectra of :mod:`maglev_jax.model.spectra`:

* :func:`spectral_profile`: spectral representation (one random wavenumber per
  bin) for any :class:`~maglev_jax.model.spectra.PSD`;
* :func:`filter_profile`: exact discretisation of the first-order filter of
  eq. 12 (:class:`~maglev_jax.model.spectra.FilterPSD`), an exact Gaussian path;
* :func:`periodic_profile`: spectral representation on the harmonics of a
  period ``P`` (fixed wavenumbers ``2π m/P``), a :class:`PeriodicProfile` that
  can be sampled on any grid of spacing ``P/N`` exactly by one inverse real FFT
  (the fast engine's profiles).

Amplitudes (``amplitudes=``, :data:`AMPLITUDES`; MODEL.md section 5). Both
spectral generators give bin ``k``, of power ``p_k = ∫_bin S dΩ``, the Fourier
coefficient ``c_k`` of ``h = Σ_k Re(c_k e^{i Ω_k x})``:

* ``"gaussian"`` (default): ``c_k = a_k (ξ₁ + i ξ₂)/√2``, ``ξ`` independent
  ``N(0, 1)``, ``a_k = sqrt(2 p_k)``; drawn as ``c_k = a_k R_k e^{i φ_k}`` with a
  Rayleigh ``R_k = sqrt(E_k)``, ``E_k ~ Exp(1)`` (``E[R_k²] = 1``) and a uniform
  ``φ_k``, the same law. ``E[h²]`` is the band variance and every realization
  is a sample of the Gaussian process (given the wavenumbers), so the scatter
  of a response over realizations, its percentiles and exceedances are those
  of the Gaussian process;
* ``"fixed"``: ``c_k = a_k e^{i φ_k}``, each bin's exact power with a random
  phase only (the classical spectral representation, this package's rule
  before the option existed, reproduced bit for bit for the same key). The
  PSD is right but every realization carries the same power in every bin:
  with a few long-wave bins holding most of the variance (``S ∝ Ω⁻²``), the
  scatter over realizations is understated. Over a 143 m window of the default
  power law, the coefficient of variation of the window's mean square
  ``(1/T)∫h²dx`` is 0.27 with the window's default 570 bins instead of 0.43
  with Gaussian amplitudes (0.42 for the Gaussian process of the continuous
  PSD); on the harmonics of a period equal to the window it is 0 instead of
  0.44. In a fast-engine study of the paper's car on rigid track at 150 m/s
  the standard deviation of the car-body RMS acceleration over 2000
  realizations is 0.0092 m/s² with fixed amplitudes, 0.0186 with Gaussian
  ones.

For the same key the two options share the wavenumbers and phases; the
Gaussian one multiplies each amplitude by ``R_k``, drawn from an
independent stream, ``fold_in(key, _AMPLITUDE_STREAM)`` (common random numbers
between the options).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_finite, check_int, check_positive, check_same_shape, is_concrete
from .spectra import PSD, FilterPSD

__all__ = [
    "Irregularity",
    "Smooth",
    "CosineSum",
    "HermiteProfile",
    "LinearProfile",
    "spectral_profile",
    "sample_profile",
    "filter_profile",
    "grid_size",
    "PeriodicProfile",
    "periodic_profile",
    "AMPLITUDES",
]

#: Amplitude rules of the random spectral generators: ``"gaussian"`` (default,
#: complex Gaussian Fourier coefficients) and ``"fixed"`` (each bin's exact power,
#: random phases only).
AMPLITUDES = ("gaussian", "fixed")


def _check_amplitudes(amplitudes) -> str:
    """``amplitudes`` if it is one of :data:`AMPLITUDES`, else ``ValueError``."""
    if not isinstance(amplitudes, str) or amplitudes not in AMPLITUDES:
        raise ValueError(f"roughness.amplitudes must be one of {', '.join(repr(a) for a in AMPLITUDES)}, "
                         f"got {amplitudes!r}")
    return amplitudes


#: ``fold_in`` datum of the Rayleigh amplitude factors' key. Not a small integer:
#: with partitionable Threefry, ``fold_in(key, i)`` is ``split(key, n)[i]``, so
#: ``fold_in(key, 1)`` would be the phases' key ``split(key)[1]`` and the amplitudes
#: would be functions of the phases.
_AMPLITUDE_STREAM = 0x5261796C


def _rayleigh(key, amplitudes: str, n: int):
    """Amplitude factors ``R_k``: Rayleigh with ``E[R²] = 1`` (``sqrt`` of an
    ``Exp(1)`` variate, drawn from ``fold_in(key, _AMPLITUDE_STREAM)``,
    independent of the phases and wavenumbers) for ``"gaussian"``, ``None`` for
    ``"fixed"``."""
    if amplitudes == "fixed":
        return None
    return jnp.sqrt(jax.random.exponential(jax.random.fold_in(key, _AMPLITUDE_STREAM), (n,), dtype=float))


class Irregularity(eqx.Module):
    """A guideway profile: ``profile(x) -> (h, dh_dx)`` with the shape of ``x``."""

    def __call__(self, x):
        raise NotImplementedError


class Smooth(Irregularity):
    """A perfectly smooth guideway, ``h = 0``."""

    def __call__(self, x):
        z = jnp.zeros_like(jnp.asarray(x, float))
        return z, z


class CosineSum(Irregularity):
    """``h(x) = Σ_k a_k cos(Ω_k x + φ_k)``: smooth and exactly differentiable in x.

    Fields:
        amplitudes: ``a_k`` (m), ``(n,)``.
        wavenumbers: ``Ω_k`` (rad/m), ``(n,)``.
        phases: ``φ_k`` (rad), ``(n,)``.
    """

    amplitudes: jax.Array
    wavenumbers: jax.Array
    phases: jax.Array

    def __check_init__(self):
        names = ("irregularity.amplitudes", "irregularity.wavenumbers", "irregularity.phases")
        values = (self.amplitudes, self.wavenumbers, self.phases)
        check_same_shape(names, values)
        for n, v in zip(names, values):
            check_finite(n, v)

    def __call__(self, x):
        x = jnp.asarray(x, float)
        arg = x[..., None] * self.wavenumbers + self.phases
        h = jnp.sum(self.amplitudes * jnp.cos(arg), -1)
        dh = -jnp.sum(self.amplitudes * self.wavenumbers * jnp.sin(arg), -1)
        return h, dh


# ---------------------------------------------------------------------------
# Spectral representation
# ---------------------------------------------------------------------------


def spectral_profile(key, psd: PSD, n_components: int | None = None, length: float | None = None,
                     amplitudes: str = "gaussian") -> CosineSum:
    r"""Random profile with the target PSD by the spectral representation.

    The band ``[Ω_min, Ω_max]`` of ``psd`` is split into ``N`` equal bins of
    width ``ΔΩ = (Ω_max − Ω_min)/N``; component ``k`` has

        Ω_k = Ω_min + (k + u_k) ΔΩ,   u_k ~ U(0, 1),
        φ_k ~ U(0, 2π),
        a_k = sqrt(2 p_k),   p_k = ∫_{Ω_min + kΔΩ}^{Ω_min + (k+1)ΔΩ} S dΩ,

    and ``h = Σ A_k cos(Ω_k x + φ_k)`` with

    * ``amplitudes="gaussian"`` (default): ``A_k = a_k R_k``, ``R_k`` Rayleigh with
      ``E[R_k²] = 1`` (``R_k = sqrt(E_k)``, ``E_k ~ Exp(1)``), i.e. the complex
      Fourier coefficient ``A_k e^{iφ_k} = a_k (ξ₁ + i ξ₂)/√2`` is Gaussian: given
      the wavenumbers the profile is a Gaussian process with covariance
      ``Σ p_k cos(Ω_k τ)``, and ``E[h²] = Σ p_k = psd.variance()``;
    * ``amplitudes="fixed"``: ``A_k = a_k``, random phases only: the variance
      ``Σ a_k²/2 = psd.variance()`` holds exactly in every realization, which
      understates the scatter of anything computed from the profile over
      realizations (MODEL.md section 5). Bit for bit the profiles of this
      function before the option existed.

    Either way the expected PSD is ``S`` averaged over each bin, and the random
    wavenumber inside each bin keeps the profile from repeating with period
    ``2π/ΔΩ``. For the same key the options share ``Ω_k`` and ``φ_k``
    (``split(key)``); the ``R_k`` come from ``fold_in(key, _AMPLITUDE_STREAM)``.

    Arguments:
        key: a ``jax.random`` key.
        psd: the target :class:`~maglev_jax.model.spectra.PSD` (its fields may be traced
            when ``n_components`` is given).
        n_components: number of bins ``N`` (a Python int: it sets array shapes).
            Default: the smallest ``N`` with ``ΔΩ ≤ 2π/(2 length)`` when ``length``
            is given (finer than the wavenumber resolution ``2π/length`` of a
            record of that length; needs a concrete ``psd``), else 1024.
        length: length of guideway (m) the profile will be used over; only sets
            the default ``n_components``.
        amplitudes: ``"gaussian"`` (default) or ``"fixed"`` (:data:`AMPLITUDES`).

    Returns:
        A :class:`CosineSum` (exact ``h`` and ``h'``).
    """
    amplitudes = _check_amplitudes(amplitudes)
    if n_components is None:
        if length is None:
            n_components = 1024
        else:
            check_positive("roughness.length", length)
            lam = (psd.wavelength_min, psd.wavelength_max)
            if not is_concrete((lam, length)):
                raise ValueError("spectral_profile: pass n_components explicitly when psd or length is traced")
            width = 2 * math.pi / float(np.asarray(lam[0])) - 2 * math.pi / float(np.asarray(lam[1]))
            n_components = max(1, int(math.ceil(width * float(np.asarray(length)) / math.pi * (1 - 1e-12))))
    n = check_int("roughness.n_components", n_components, 1)
    lo, hi = psd.band()
    d_omega = (hi - lo) / n
    k_u, k_phi = jax.random.split(key)
    u = jax.random.uniform(k_u, (n,), dtype=float)
    phases = jax.random.uniform(k_phi, (n,), dtype=float, minval=0.0, maxval=2 * jnp.pi)
    idx = jnp.arange(n, dtype=float)
    edges_lo = lo + idx * d_omega
    edges_hi = jnp.where(idx == n - 1, hi, lo + (idx + 1) * d_omega)
    power = jnp.maximum(psd.band_integral(edges_lo, edges_hi), 0.0)
    amp = jnp.sqrt(2.0 * power)
    r = _rayleigh(key, amplitudes, n)
    if r is not None:
        amp = amp * r
    return CosineSum(amplitudes=amp, wavenumbers=lo + (idx + u) * d_omega, phases=phases)


# ---------------------------------------------------------------------------
# Sampled profiles
# ---------------------------------------------------------------------------


def grid_size(length, dx) -> int:
    """Number of points of a grid ``x0 + j dx`` covering ``[x0, x0 + length]``.

    Arguments:
        length: length (m), concrete.
        dx: spacing (m), concrete.

    Returns:
        ``n = ceil(length/dx) + 1`` (a relative 1e-12 slack absorbs round-off in
        ``length/dx``).
    """
    check_positive("roughness.length", length)
    check_positive("roughness.dx", dx)
    if not is_concrete((length, dx)):
        raise ValueError("roughness.length and roughness.dx must be concrete numbers (they set the grid size)")
    ratio = float(np.asarray(length)) / float(np.asarray(dx))
    return int(math.ceil(ratio * (1 - 1e-12))) + 1


def _locate(x, x0, dx, n):
    """Segment index ``i`` in ``[0, n−2]``, local coordinate ``s`` in ``[0, 1]`` and
    the inside-the-grid mask for points ``x``."""
    t = (jnp.asarray(x, float) - x0) / dx
    i = jnp.clip(jnp.floor(t), 0, n - 2).astype(int)
    s = jnp.clip(t - i, 0.0, 1.0)
    inside = (t >= 0) & (t <= n - 1)
    return i, s, inside


def _check_grid(x0, dx, names, samples):
    """Finite ``x0``, positive ``dx``, and samples of one shape with >= 2 points."""
    check_finite("irregularity.x0", x0)
    check_positive("irregularity.dx", dx)
    check_same_shape(names, samples, min_last=2)
    for n, v in zip(names, samples):
        check_finite(n, v)


class HermiteProfile(Irregularity):
    r"""Cubic Hermite interpolation of ``h`` and ``h'`` sampled on ``x_j = x0 + j dx``.

    On segment ``[x_i, x_{i+1}]`` with ``s = (x − x_i)/dx``,

        h = H00(s) h_i + H10(s) dx h'_i + H01(s) h_{i+1} + H11(s) dx h'_{i+1},
        H00 = 2s³ − 3s² + 1,  H10 = s³ − 2s² + s,  H01 = −2s³ + 3s²,  H11 = s³ − s²,

    and ``h'`` is the exact derivative of that cubic: the profile is C¹ and exact
    for cubics; the error in ``h`` is ``O(dx⁴ h⁽⁴⁾)``, in ``h'`` ``O(dx³ h⁽⁴⁾)``.
    Outside the grid the end values are held (``h`` = end sample, ``h' = 0``).

    Fields:
        x0: first grid point (m).
        dx: grid spacing (m).
        h: samples of ``h`` (m), ``(n,)``, ``n ≥ 2``.
        dh: samples of ``h'``, ``(n,)``.
        wavelength_min: static; the shortest wavelength (m) of the sampled profile's
            content when it is known (a band-limited spectral profile), else ``None``
            (then only the grid's ``2 dx`` bounds it). Read by the resolution check.
    """

    x0: jax.Array
    dx: jax.Array
    h: jax.Array
    dh: jax.Array
    wavelength_min: float | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        _check_grid(self.x0, self.dx, ("irregularity.h", "irregularity.dh"), (self.h, self.dh))

    def __call__(self, x):
        n = self.h.shape[-1]
        i, s, inside = _locate(x, self.x0, self.dx, n)
        h0, h1 = self.h[i], self.h[i + 1]
        m0, m1 = self.dx * self.dh[i], self.dx * self.dh[i + 1]
        s2, s3 = s * s, s * s * s
        h = (2 * s3 - 3 * s2 + 1) * h0 + (s3 - 2 * s2 + s) * m0 + (3 * s2 - 2 * s3) * h1 + (s3 - s2) * m1
        dh = ((6 * s2 - 6 * s) * (h0 - h1) + (3 * s2 - 4 * s + 1) * m0 + (3 * s2 - 2 * s) * m1) / self.dx
        return h, jnp.where(inside, dh, 0.0)


class LinearProfile(Irregularity):
    r"""Piecewise-linear interpolation of ``h`` sampled on ``x_j = x0 + j dx``.

    ``h = h_i + s (h_{i+1} − h_i)`` with ``s = (x − x_i)/dx``, and ``h'`` is the
    slope of the segment, ``(h_{i+1} − h_i)/dx`` (the right-hand segment at an
    interior grid point). Outside the grid the end values are held (``h`` = end
    sample, ``h' = 0``).

    Fields:
        x0: first grid point (m).
        dx: grid spacing (m).
        h: samples of ``h`` (m), ``(n,)``, ``n ≥ 2``.
    """

    x0: jax.Array
    dx: jax.Array
    h: jax.Array

    def __check_init__(self):
        _check_grid(self.x0, self.dx, ("irregularity.h",), (self.h,))

    def __call__(self, x):
        n = self.h.shape[-1]
        i, s, inside = _locate(x, self.x0, self.dx, n)
        h0, h1 = self.h[i], self.h[i + 1]
        return h0 + s * (h1 - h0), jnp.where(inside, (h1 - h0) / self.dx, 0.0)


def _cosine_sum_on_grid(profile: CosineSum, x0, dx, n: int):
    """``h``, ``h'`` of a :class:`CosineSum` at ``x0 + j dx``, ``j < n``, as one
    complex matrix product. With ``j = b M + m``,

        Σ_k a_k e^{i(Ω_k x_j + φ_k)} = Σ_k [a_k e^{i(Ω_k (x0 + b M dx) + φ_k)}] e^{i Ω_k m dx},

    a ``(B×K) @ (K×M)`` product: ``K (B + M) ≈ 2 K √n`` sines and cosines instead
    of ``K n``. ``h`` is the real part; ``h'`` the real part of the same sum
    weighted by ``i Ω_k``."""
    m_size = max(1, int(math.ceil(math.sqrt(n))))
    b_size = int(math.ceil(n / m_size))
    a, om, ph = profile.amplitudes, profile.wavenumbers, profile.phases
    xb = x0 + dx * m_size * jnp.arange(b_size, dtype=float)
    arg = xb[:, None] * om + ph
    cr, ci = a * jnp.cos(arg), a * jnp.sin(arg)  # (B, K): real and imaginary parts of c
    xm = dx * jnp.arange(m_size, dtype=float)
    arg_m = om[:, None] * xm
    er, ei = jnp.cos(arg_m), jnp.sin(arg_m)  # (K, M)
    # real matrix products (complex ones are far slower on CPU)
    h = (cr @ er - ci @ ei).reshape(-1)[:n]
    dh = -((cr * om) @ ei + (ci * om) @ er).reshape(-1)[:n]
    return h, dh


def _on_grid(profile: Irregularity, x0, dx, n: int, chunk: int = 1024):
    """``h``, ``h'`` of any profile at ``x0 + j dx``, ``j < n``."""
    if isinstance(profile, CosineSum) and jnp.ndim(profile.amplitudes) == 1:
        return _cosine_sum_on_grid(profile, x0, dx, n)
    n_chunks = int(math.ceil(n / chunk))
    x = x0 + dx * jnp.arange(n_chunks * chunk, dtype=float).reshape(n_chunks, chunk)
    h, dh = jax.lax.map(profile, x)
    return h.reshape(-1)[:n], dh.reshape(-1)[:n]


def sample_profile(profile: Irregularity, x0, length, dx, wavelength_min=None) -> HermiteProfile:
    """Sample a profile's ``h`` and ``h'`` on a uniform grid for Hermite interpolation.

    The grid is ``x_j = x0 + j dx``, ``j = 0 … n−1``, ``n = ceil(length/dx) + 1``.
    A :class:`CosineSum` is evaluated by a matrix product (same values to
    round-off, far fewer sines and cosines); any other profile is called in
    chunks of points.

    Arguments:
        profile: any :class:`Irregularity`.
        x0: start of the grid (m); may be traced.
        length: length covered (m); a concrete number (it sets ``n``).
        dx: spacing (m); a concrete number. ``dx = λ_min/10`` reproduces a
            spectral profile to about 1e-3 in ``h`` and 1e-2 in ``h'``.
        wavelength_min: the shortest wavelength of ``profile``'s content (m), e.g.
            the PSD band's, recorded on the result for the resolution check
            (ignored when traced).

    Returns:
        A :class:`HermiteProfile` with samples ``h(x_j)``, ``h'(x_j)``.
    """
    n = grid_size(length, dx)
    x0 = jnp.asarray(x0, float)
    dx_a = jnp.asarray(float(np.asarray(dx)), float)
    h, dh = _on_grid(profile, x0, dx_a, n)
    lam = float(np.asarray(wavelength_min)) if wavelength_min is not None and is_concrete(wavelength_min) else None
    return HermiteProfile(x0=x0, dx=dx_a, h=h, dh=dh, wavelength_min=lam)


# ---------------------------------------------------------------------------
# First-order filter (eq. 12), exact discretisation
# ---------------------------------------------------------------------------


def filter_profile(key, psd: FilterPSD, x0, length, dx) -> LinearProfile:
    r"""Exact sample path of the filter of eq. 12 on ``x_j = x0 + j dx``.

    ``(1/r_f) h' + h = W(x)`` with white ``W`` is an Ornstein–Uhlenbeck process in
    ``x`` with autocovariance ``σ² e^{−r_f |ξ|}``, ``σ² = psd.stationary_variance()
    = strength π r_f / 2``. Its exact discretisation is the AR(1) recursion

        h_0 ~ N(0, σ²),   h_{j+1} = a h_j + σ sqrt(1 − a²) ξ_j,
        a = exp(−r_f dx),  ξ_j ~ N(0, 1),

    run by ``jax.lax.scan``: the samples have exactly the stationary law at any
    ``dx`` (no discretisation error at the grid points). The band of ``psd`` is
    not used.

    An OU path is continuous but nowhere differentiable, so ``h'`` does not
    exist; the returned :class:`LinearProfile` uses the segment slope
    ``(h_{j+1} − h_j)/dx``, a slope band-limited by ``dx`` (its variance grows
    like ``1/dx``: choose ``dx`` for the shortest wavelength that matters).

    Arguments:
        key: a ``jax.random`` key.
        psd: a :class:`~maglev_jax.model.spectra.FilterPSD` (fields may be traced).
        x0: start of the grid (m); may be traced.
        length: length covered (m); concrete (sets ``n = ceil(length/dx) + 1``).
        dx: spacing (m); concrete.

    Returns:
        A :class:`LinearProfile`.
    """
    n = grid_size(length, dx)
    dx_a = jnp.asarray(float(np.asarray(dx)), float)
    sigma = jnp.sqrt(psd.stationary_variance())
    a = jnp.exp(-psd.r_f * dx_a)
    b = sigma * jnp.sqrt(-jnp.expm1(-2 * psd.r_f * dx_a))  # σ sqrt(1 − a²)
    xi = jax.random.normal(key, (n,), dtype=float)

    def step(h, z):
        h_next = a * h + b * z
        return h_next, h_next

    h0 = sigma * xi[0]
    _, rest = jax.lax.scan(step, h0, xi[1:])
    h = jnp.concatenate([h0[None], rest])
    return LinearProfile(x0=jnp.asarray(x0, float), dx=dx_a, h=h)


# ---------------------------------------------------------------------------
# Periodic spectral representation (sampled exactly by FFT)
# ---------------------------------------------------------------------------


class PeriodicProfile(Irregularity):
    r"""``h(x) = Σ_m Re(c_m e^{i Ω_m x})`` on the harmonics ``Ω_m = 2π m/P``,
    ``m = m0 … m0 + n − 1``: smooth, exactly differentiable, periodic with period
    ``P``.

    Calling it sums the components (exact at any ``x``); :meth:`on_grid` gives
    the same values on a grid of spacing ``P/N`` by one inverse real FFT of size
    ``N`` (``h`` and ``h'`` together cost ``O(N log N)`` instead of ``O(n N)``).

    Fields:
        coef_re, coef_im: real and imaginary parts of ``c_m`` (m), ``(n,)``.
        period: ``P`` (m), static.
        m0: first harmonic, static.
    """

    coef_re: jax.Array
    coef_im: jax.Array
    period: float = eqx.field(static=True)
    m0: int = eqx.field(static=True)

    def wavenumbers(self) -> np.ndarray:
        """``Ω_m = 2π m/P`` (rad/m), static."""
        n = self.coef_re.shape[-1]
        return 2 * np.pi * (self.m0 + np.arange(n, dtype=float)) / self.period

    def __call__(self, x):
        x = jnp.asarray(x, float)
        om = jnp.asarray(self.wavenumbers())
        arg = x[..., None] * om
        c, s = jnp.cos(arg), jnp.sin(arg)
        h = jnp.sum(self.coef_re * c - self.coef_im * s, -1)
        dh = -jnp.sum(om * (self.coef_re * s + self.coef_im * c), -1)
        return h, dh

    def on_grid(self, x0, n_fft: int, n: int | None = None):
        """``h``, ``h'`` at ``x0 + j P/n_fft``, ``j < n`` (default ``n_fft``), by
        inverse real FFTs.

        Arguments:
            x0: first point (m); may be traced.
            n_fft: points per period (static); needs ``n_fft/2 > m0 + n − 1`` (the
                grid resolves the shortest wave).
            n: number of points returned (≤ ``n_fft``).

        Returns:
            ``(h, h')``, each ``(n,)``.
        """
        n_c = self.coef_re.shape[-1]
        m_hi = self.m0 + n_c - 1
        if not (2 * m_hi < n_fft):
            raise ValueError(f"on_grid: n_fft = {n_fft} does not resolve harmonic {m_hi} (needs n_fft > {2 * m_hi})")
        n = n_fft if n is None else n
        om = self.wavenumbers()
        if is_concrete(x0):  # static shift: phase factors as constants, no trigonometry at run time
            ph = om * float(np.asarray(x0))
            cos_ph, sin_ph = jnp.asarray(np.cos(ph)), jnp.asarray(np.sin(ph))
        else:
            ph = jnp.asarray(om) * jnp.asarray(x0, float)
            cos_ph, sin_ph = jnp.cos(ph), jnp.sin(ph)
        cr = self.coef_re * cos_ph - self.coef_im * sin_ph
        ci = self.coef_re * sin_ph + self.coef_im * cos_ph
        c = jax.lax.complex(cr, ci)
        pad = (self.m0, n_fft // 2 + 1 - (m_hi + 1))
        spec_h = jnp.pad(c, pad)
        spec_d = jnp.pad(1j * jnp.asarray(om) * c, pad)
        scale = n_fft / 2.0
        h = jnp.fft.irfft(spec_h, n=n_fft) * scale
        dh = jnp.fft.irfft(spec_d, n=n_fft) * scale
        return h[:n], dh[:n]


def periodic_profile(key, psd: PSD, period: float, amplitudes: str = "gaussian") -> PeriodicProfile:
    r"""Random profile with the target PSD on the harmonics of ``period``.

    The harmonics ``Ω_m = 2π m/P`` inside the band ``[Ω_min, Ω_max]`` each take
    the power ``p_m`` of their bin ``[Ω_m − ΔΩ/2, Ω_m + ΔΩ/2] ∩ band``
    (``ΔΩ = 2π/P``), ``a_m = sqrt(2 p_m)``, ``φ_m ~ U(0, 2π)``:

    * ``amplitudes="gaussian"`` (default): ``c_m = a_m R_m e^{i φ_m}``, ``R_m``
      Rayleigh with ``E[R_m²] = 1`` (``sqrt`` of an ``Exp(1)`` variate), i.e.
      ``c_m = a_m (ξ₁ + i ξ₂)/√2`` with ``ξ`` independent ``N(0, 1)``: the profile
      is a periodic Gaussian process with covariance ``Σ_m p_m cos(Ω_m τ)`` and
      ``E[h²]`` is the band variance. Over a window of length ``T ≪ P`` its
      statistics approach those of the Gaussian process of PSD ``S``.
    * ``amplitudes="fixed"``: ``c_m = a_m e^{i φ_m}``, random phases only: the
      variance ``Σ a_m²/2`` is the band's exactly in every realization (and the
      mean square over a whole period does not scatter at all), which
      understates the scatter over realizations (MODEL.md section 5). Bit for
      bit the profiles of this function before the option existed.

    Either way the expected PSD is ``S`` averaged over each bin. The profile
    repeats with period ``P``: choose ``P`` longer than the stretch of track a
    run sees. For the same key the options share the phases (drawn from
    ``key``); the ``R_m`` come from ``fold_in(key, _AMPLITUDE_STREAM)``.

    Arguments:
        key: a ``jax.random`` key.
        psd: the target :class:`~maglev_jax.model.spectra.PSD` (concrete band).
        period: ``P`` (m), concrete.
        amplitudes: ``"gaussian"`` (default) or ``"fixed"`` (:data:`AMPLITUDES`).

    Returns:
        A :class:`PeriodicProfile`.
    """
    amplitudes = _check_amplitudes(amplitudes)
    check_positive("roughness.period", period)
    with jax.ensure_compile_time_eval():
        band = psd.band()
    if not is_concrete(band):
        raise ValueError("periodic_profile: the PSD's band must be concrete (it sets the harmonics)")
    lo, hi = (float(np.asarray(v)) for v in band)
    P = float(period)
    d_om = 2 * math.pi / P
    m_lo = max(1, int(math.ceil(lo / d_om - 0.5)))
    m_hi = int(math.floor(hi / d_om + 0.5))
    if m_hi < m_lo:
        raise ValueError(f"roughness.period = {P:g} m is too short for the band (no harmonic inside it)")
    m = np.arange(m_lo, m_hi + 1, dtype=float)
    a = np.maximum((m - 0.5) * d_om, lo)
    b = np.minimum((m + 0.5) * d_om, hi)
    power = jnp.maximum(psd.band_integral(jnp.asarray(a), jnp.asarray(b)), 0.0)
    amp = jnp.sqrt(2.0 * power)
    r = _rayleigh(key, amplitudes, m.size)
    if r is not None:
        amp = amp * r
    phase = jax.random.uniform(key, (m.size,), dtype=float, minval=0.0, maxval=2 * jnp.pi)
    return PeriodicProfile(coef_re=amp * jnp.cos(phase), coef_im=amp * jnp.sin(phase), period=P, m0=m_lo)
