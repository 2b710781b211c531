"""Realizations of the guideway profile: the common-random-numbers contract.

Realization ``r`` of a study with seed ``seed`` is the profile drawn with
:func:`realization_key` ``(seed, r)`` (MODEL.md section 5). Every study (Monte
Carlo, the rough optimisation objective, the reproduction, the benchmark, the
CLI's single rough run) takes its keys from here, so realization ``r`` is the
same profile everywhere.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_finite, check_int, check_positive
from .irregularity import Smooth, _check_amplitudes, filter_profile, sample_profile, spectral_profile
from .spectra import PSD, FilterPSD
from .vehicle import assemble

__all__ = ["ProfileGenerator", "realization_key", "realization_keys"]


def realization_key(seed, r):
    """The PRNG key of realization ``r`` of seed ``seed``: ``fold_in(PRNGKey(seed), r)``.

    Arguments:
        seed: integer seed of the study.
        r: realization index (integer, may be traced).

    Returns:
        A JAX PRNG key.
    """
    return jax.random.fold_in(jax.random.PRNGKey(seed), r)


def realization_keys(seed, rs):
    """The keys of realizations ``rs`` (an integer array or a count ``n`` for ``0..n-1``),
    stacked ``(len(rs), 2)``."""
    rs = jnp.arange(rs) if np.ndim(rs) == 0 else jnp.asarray(rs)
    return jax.vmap(lambda r: realization_key(seed, r))(rs)


class ProfileGenerator(eqx.Module):
    """Draws guideway profiles over a fixed stretch of track.

    The profile is built as a sum of cosines (spectral representation,
    :func:`~maglev_jax.model.irregularity.spectral_profile`) and, for speed, sampled on
    a grid of spacing ``dx`` with its exact slope and interpolated by cubic
    Hermite polynomials; the first-order filter model uses its exact (Gaussian)
    discretisation instead, whatever ``amplitudes`` says. ``psd = None`` gives a
    smooth guideway. The fast engine draws its periodic profiles with the same
    ``amplitudes`` (:func:`fast_chunk_runner`).

    Fields:
        psd: a :mod:`~maglev_jax.model.spectra` model, or ``None``.
        x0, length: stretch of track covered (m); static.
        dx: grid spacing (m); static.
        n_components: cosines in the spectral representation; static.
        amplitudes: ``"gaussian"`` (default: random Rayleigh amplitudes, every
            profile a sample of the Gaussian process) or ``"fixed"`` (each bin's
            exact power, random phases only); static.
    """

    psd: object
    x0: float = eqx.field(static=True)
    length: float = eqx.field(static=True)
    dx: float = eqx.field(static=True)
    n_components: int = eqx.field(static=True)
    amplitudes: str = eqx.field(static=True, default="gaussian")

    def __check_init__(self):
        if self.psd is not None and not isinstance(self.psd, PSD):
            raise TypeError(
                f"generator.psd must be a maglev_jax.model.spectra PSD or None, got {type(self.psd).__name__}")
        check_finite("generator.x0", self.x0)
        check_positive("generator.length", self.length)
        check_positive("generator.dx", self.dx)
        check_int("generator.n_components", self.n_components, 1)
        _check_amplitudes(self.amplitudes)

    def __call__(self, key):
        """The profile (an :class:`~maglev_jax.model.irregularity.Irregularity`) for ``key``."""
        if self.psd is None:
            return Smooth()
        if isinstance(self.psd, FilterPSD):
            return filter_profile(key, self.psd, self.x0, self.length, self.dx)
        cos = spectral_profile(key, self.psd, n_components=self.n_components, length=self.length,
                               amplitudes=self.amplitudes)
        return sample_profile(cos, self.x0, self.length, self.dx, wavelength_min=self.psd.wavelength_min)

    @staticmethod
    def covering(psd, guideway, vehicle, max_speed, tail_s, dx=None, n_components=None, amplitudes="gaussian"):
        """A generator whose stretch covers every contact over the whole window at
        speeds up to ``max_speed`` (m/s)."""
        check_positive("max_speed", max_speed)
        check_positive("tail_s", tail_s, allow_zero=True)
        sys = assemble(vehicle)
        d_max = float(np.max(np.asarray(sys.offsets)))
        x0 = -d_max - 1.0
        length = float(guideway.total_length()) + 2 * d_max + float(max_speed) * float(tail_s) + 2.0
        if psd is None:
            return ProfileGenerator(None, x0, length, 1.0, 1, amplitudes)
        lam_min = float(psd.wavelength_min)
        dx = lam_min / 10.0 if dx is None else float(dx)
        if n_components is None:
            om_min, om_max = (float(v) for v in psd.band())
            n_components = max(64, int(math.ceil((om_max - om_min) * 2 * length / (2 * np.pi))))
        return ProfileGenerator(psd, x0, length, dx, int(n_components), amplitudes)
