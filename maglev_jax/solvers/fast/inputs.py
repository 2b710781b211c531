r"""The profile inputs of a run: ``h(x − d_i)`` and ``h'(x − d_i)`` at every node
of every step, for every contact ``i``.

A :class:`~maglev_jax.model.irregularity.PeriodicProfile` on a uniform plan (every
node of every contact on one grid of spacing ``h`` shifted by the method's node
fractions, the period a whole number ``N`` of steps) is sampled by inverse real
FFTs. The spectrum holds the harmonics ``m ≤ m_hi`` only, and the points
``x_0 + j h`` of one node fraction split into ``D`` interleaved grids
``x_0 + s h + i D h`` (``s < D``) of ``N/D`` points each, which resolve every
harmonic as long as ``2 m_hi < N/D``: the samples come from ``D`` transforms of
``N/D`` points (the phase shift ``e^{i Ω_m s h}`` applied to the coefficients),
which on this hardware is several times faster than one transform of ``N``
points, for the same values:

    h(x_0 + (s + D i) h) = Re Σ_m c_m e^{i Ω_m (x_0 + s h)} e^{2π i m i/(N/D)}.   (3)

Any other profile is evaluated at the nodes directly.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ...model.irregularity import PeriodicProfile, Smooth

__all__ = ["fft_ready", "profile_inputs", "profile_inputs_batch", "grid_inputs", "node_inputs_batch",
           "decimation"]


def fft_ready(maps, irregularity):
    """Whether the profile can be sampled at every node by FFT.

    Arguments:
        maps: the step maps (or any layout with ``grid``, ``dts``).
        irregularity: the profile.

    Returns:
        ``True`` for a uniform plan and a :class:`PeriodicProfile` whose period is
        a whole number of steps covering every node and whose harmonics the FFT
        grid resolves.
    """
    if maps.grid is None or not isinstance(irregularity, PeriodicProfile):
        return False
    h, _, k_off = maps.grid
    n_fft = irregularity.period / h
    if abs(n_fft - round(n_fft)) > 1e-9 * n_fft:
        return False
    need = maps.dts.shape[0] + max(k_off) + 1
    m_hi = irregularity.m0 + irregularity.coef_re.shape[-1] - 1
    return round(n_fft) >= need and 2 * m_hi < round(n_fft)


def decimation(n_fft: int, m_hi: int) -> int:
    """The number ``D`` of interleaved grids of eq. (3): the largest power of two
    dividing ``n_fft`` with ``2 m_hi < n_fft/D`` (1 when none does).

    Arguments:
        n_fft: points per period.
        m_hi: the highest harmonic.

    Returns:
        ``D``.
    """
    D = 1
    while n_fft % (2 * D) == 0 and 2 * m_hi < n_fft // (2 * D):
        D *= 2
    return D


def _fft_grid(maps, profiles):
    """``h``, ``h'`` at the FFT grid of every node fraction, for a batch of
    :class:`PeriodicProfile` realizations, by eq. (3).

    Arguments:
        maps: the step maps (uniform plan).
        profiles: profiles with a leading batch axis ``B`` on the coefficients.

    Returns:
        ``(need, n_nodes − 1, 2, B)``: point ``j`` of fraction ``f`` at
        ``(j + f − k_max) h`` (``k_max`` the largest contact offset in steps), the
        batch contiguous.
    """
    h, fr, k_off = maps.grid
    k_max = max(k_off)
    need = maps.dts.shape[0] + k_max + 1
    n_fft = int(round(profiles.period / h))
    m0, n_c = profiles.m0, profiles.coef_re.shape[-1]
    D = decimation(n_fft, m0 + n_c - 1)
    nd = n_fft // D
    om = 2 * np.pi * (m0 + np.arange(n_c, dtype=float)) / profiles.period
    x0 = ((np.asarray(fr[:-1])[:, None] - k_max) + np.arange(D)[None, :]) * h  # (F, D)
    ph = x0[..., None] * om  # (F, D, n_c), constants: no trigonometry at run time
    cph, sph = jnp.asarray(np.cos(ph)), jnp.asarray(np.sin(ph))
    cr, ci = profiles.coef_re[:, None, None, :], profiles.coef_im[:, None, None, :]
    c = jax.lax.complex(cr * cph - ci * sph, cr * sph + ci * cph)  # (B, F, D, n_c)
    spec = jnp.stack([c, (1j * jnp.asarray(om)) * c], 3)  # (B, F, D, 2, n_c): h and h'
    spec = jnp.pad(spec, [(0, 0)] * 4 + [(m0, nd // 2 + 1 - (m0 + n_c))])
    x = jnp.fft.irfft(spec, n=nd) * (nd / 2.0)  # (B, F, D, 2, nd): point s + D i
    B, F = x.shape[0], x.shape[1]
    x = jnp.moveaxis(x, 2, -1).reshape(B, F, 2, nd * D)[..., :need]  # (B, F, 2, need)
    return jnp.transpose(x, (3, 1, 2, 0))


def _per_contact(maps, G, k0, n):
    """The inputs of steps ``k0 … k0 + n − 1`` sliced from the FFT grid.

    Arguments:
        maps: the step maps (uniform plan).
        G: the grid of :func:`_fft_grid`, ``(need, n_nodes − 1, 2, B)``.
        k0: first step (static).
        n: number of steps (static).

    Returns:
        ``(n, n_c, n_nodes, 2, B)``.
    """
    _, _, k_off = maps.grid
    k_max = max(k_off)
    per_contact = []
    for kc in k_off:  # node fraction 1 is the next step's 0
        j0 = k0 + k_max - kc
        per_contact.append(jnp.concatenate([G[j0:j0 + n], G[j0 + 1:j0 + 1 + n, :1]], 1))  # (n, nn, 2, B)
    return jnp.stack(per_contact, 1)


def profile_inputs(maps, irregularity):
    """Profile inputs of one run, ``h(x − d_i)`` and ``h'(x − d_i)`` at every node.

    Arguments:
        maps: the step maps (or any layout with ``dts``, ``xnodes``, ``offsets``,
            ``sizes``, ``grid``).
        irregularity: the profile (smooth: zeros; FFT-ready: eq. (3)).

    Returns:
        ``(K', n_c, n_nodes, 2)`` (contact, node, ``h``/``h'``).
    """
    nn = maps.xnodes.shape[-1]
    nc = maps.sizes[-1]
    Kp = maps.dts.shape[0]
    if isinstance(irregularity, Smooth):
        return jnp.zeros((Kp, nc, nn, 2))
    if fft_ready(maps, irregularity):
        one = jax.tree_util.tree_map(lambda a: a[None], irregularity)
        return _per_contact(maps, _fft_grid(maps, one), 0, Kp)[..., 0]
    hh, dh = irregularity(maps.xnodes[..., None] - maps.offsets)  # (K', nn, nc)
    return jnp.moveaxis(jnp.stack([hh, dh], -1), 2, 1)  # (K', nc, nn, 2), contact-major


def node_inputs_batch(xnodes, offsets, profiles):
    """Profile inputs of a batch of runs at given nodes, evaluated directly.

    Arguments:
        xnodes: front-contact position of every node (m), ``(S, n_nodes)``.
        offsets: contact offsets (m), ``(n_c,)``.
        profiles: the batch of profiles (leading batch axis on every leaf).

    Returns:
        ``(S, n_c·n_nodes·2, B)``, contact-major (contact, node, ``h``/``h'``).
    """
    def one(p):
        hh, dh = p(xnodes[..., None] - offsets)  # (S, nn, nc)
        return jnp.moveaxis(jnp.stack([hh, dh], -1), 2, 1).reshape(xnodes.shape[0], -1)

    return jnp.moveaxis(jax.vmap(one)(profiles), 0, -1)


def profile_inputs_batch(maps, profiles, *, lazy: bool = False):
    """Profile inputs of a batch of runs, batch last.

    For :class:`PeriodicProfile` realizations on a uniform plan, the grid of
    eq. (3) of the whole batch, ``(need, n_nodes − 1, 2, B)`` with the batch
    contiguous, from which each step slices its inputs inside the scan (no
    per-step array of every input is built); otherwise each realization is
    evaluated at the nodes, ``(K', n_nodes·2n_c, B)``, or with ``lazy`` left to
    the run, which evaluates it block by block.

    Arguments:
        maps: the step maps.
        profiles: the batch of profiles (leading batch axis on every leaf).
        lazy: return the profiles themselves when they are not FFT-ready.

    Returns:
        ``("grid", G)``, ``("nodes", R)`` or ``("profiles", profiles)``.
    """
    one = jax.tree_util.tree_map(lambda a: a[0], profiles)
    if fft_ready(maps, one):
        return "grid", _fft_grid(maps, profiles)
    if lazy:
        return "profiles", profiles
    return "nodes", node_inputs_batch(maps.xnodes, maps.offsets, profiles)


def grid_inputs(maps, G, k):
    """Step ``k``'s profile inputs from the FFT grid: contact ``i`` reads the grid's
    rows ``k + k_max − k_i`` (its nodes ``0 … n_nodes − 2``) and the next one (its last
    node, the next step's first), all gathered at once.

    Arguments:
        maps: the step maps (uniform plan).
        G: the grid of :func:`profile_inputs_batch`, ``(need, n_nodes − 1, 2, B)``.
        k: the step (traced).

    Returns:
        ``(n_c·n_nodes·2, B)``, contact-major.
    """
    _, _, k_off = maps.grid
    k_max = max(k_off)
    nc, F, B = len(k_off), G.shape[1], G.shape[-1]
    rows = jnp.take(G, k + jnp.asarray([k_max - kc + d for kc in k_off for d in (0, 1)]), axis=0, mode="clip")
    rows = rows.reshape(nc, 2, F * 2, B)
    return jnp.concatenate([rows[:, 0], rows[:, 1, :2]], 1).reshape(nc * (F + 1) * 2, B)
