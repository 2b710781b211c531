r"""Step maps in blocks: the memory rule of the fast engine.

One step's map is a ``rows × cols`` matrix (:mod:`.maps`), ``s = rows · cols · 8``
bytes in float64 (``rows = N + n_o + n_f``, ``cols = N + 2 n_c n_nodes``: both grow
with the number of cars, so ``s`` grows with its square). The crossing's ``K``
maps take ``K s`` bytes; building a set of steps at once needs about
:data:`BUILD_FACTOR` ``× s`` per step (the map and its build's temporaries: the
mode shapes, the coupled rows at every node, the stage system of the implicit
method). With a budget ``β`` (:data:`MAP_BUDGET_BYTES` by default):

* whole maps when ``K s ≤ β``: built once per speed and parameter set, in build
  blocks of ``K_β = ⌊β / (BUILD_FACTOR · s)⌋`` steps, so the peak is at most
  ``K s + K_β · BUILD_FACTOR · s ≤ 2 β``;
* otherwise maps in blocks: the run builds the maps of ``K_b`` steps, runs the
  whole batch over them, and moves on (``lax.scan`` over blocks), with ``n_b =
  ⌈K / K_β⌉`` blocks of ``K_b = ⌈K / n_b⌉`` steps (the last padded with
  ``n_b K_b − K < n_b`` empty steps, masked out of the metrics); the maps then
  take at most ``K_b · BUILD_FACTOR · s ≤ β`` at any time, whatever the window
  and the number of cars, at the price of building them again for every batch.

The tail's steps (every contact off the beam) share one map. The profile inputs
of a batch (the FFT grid: ``8 (K' + k_max)`` numbers per run, and the sampling's
temporaries) are not maps and do not enter the rule: :func:`batch_split` cuts a
batch into parts whose inputs fit :data:`INPUT_BUDGET_BYTES`.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

__all__ = ["MAP_BUDGET_BYTES", "MAX_MAP_BYTES", "BUILD_FACTOR", "INPUT_BUDGET_BYTES", "map_layout", "block_plan",
           "block_geometry", "batch_split"]

MAP_BUDGET_BYTES = 2**30
"""Default memory budget ``β`` of the step maps (1 GiB)."""

MAX_MAP_BYTES = 4 * 2**30
"""Whole maps larger than this are refused (``blocks="whole"``); ``"auto"`` builds them in blocks instead."""

BUILD_FACTOR = 6
"""Bytes a step's build needs at its peak, in units of its map: XLA's buffer
assignment for a block of the paper's gl6 steps gives 4.8 for one car, 4.1, 3.8 and
3.3 for trains of 2, 4 and 8 cars (temporaries and output); 6 leaves a margin."""

INPUT_BUDGET_BYTES = 128 * 2**20
"""Default budget of the profile inputs of one part of a batch (128 MiB): larger
batches run in nearly equal parts whose inputs stay in the processor's cache
between their sampling and the scan (the paper's case: at most 170 runs a part;
parts of 128 ran 1.2–1.5 times faster per run than one part of 256 on the 2-core
benchmark machine)."""


def _itemsize() -> int:
    return jnp.zeros(()).dtype.itemsize


def map_layout(N: int, sizes: tuple, n_nodes: int) -> tuple[int, int]:
    """The shape of one step's map.

    Arguments:
        N: state size ``2 n + 2 n_v``.
        sizes: ``(n_p, n_body, n_pitch, n_frames, n_gap, n_contacts)``.
        n_nodes: distinct nodes per step.

    Returns:
        ``(rows, cols) = (N + n_o + n_f, N + 2 n_c n_nodes)`` with
        ``n_o = 2 n_p + n_body + n_pitch + n_frames + n_gap``.
    """
    n_p, nb, npi, nf, ng, nc = sizes
    return N + 2 * n_p + nb + npi + nf + ng + nf, N + 2 * nc * n_nodes


def block_plan(K: int, rows: int, cols: int, blocks="auto", budget: float | None = None) -> tuple[bool, int]:
    """Whole maps or maps in blocks, and the block length (the rule of the module docstring).

    Arguments:
        K: crossing steps.
        rows, cols: one step's map (:func:`map_layout`).
        blocks: ``"auto"``, ``"whole"`` or a number of steps per block (> 0).
        budget: ``β`` in bytes (default :data:`MAP_BUDGET_BYTES`).

    Returns:
        ``(blocked, K_b)``: whether the run builds the maps block by block, and the
        steps per block (for whole maps: per build block).

    Raises:
        ValueError: an unknown ``blocks``, or ``"whole"`` maps above :data:`MAX_MAP_BYTES`.
    """
    beta = float(MAP_BUDGET_BYTES if budget is None else budget)
    if not beta > 0:
        raise ValueError(f"the step maps' memory budget must be > 0 bytes, got {budget!r}")
    s = rows * cols * _itemsize()
    k_beta = int(min(max(1, beta // (BUILD_FACTOR * s)), max(K, 1)))
    if isinstance(blocks, (int, np.integer)) and not isinstance(blocks, bool):
        if blocks < 1:
            raise ValueError(f"blocks must be 'auto', 'whole' or a number of steps >= 1, got {blocks}")
        return True, _balanced(K, int(blocks))
    if blocks == "whole":
        if K * s > MAX_MAP_BYTES:
            raise ValueError(f"the fast engine's step maps for {K} steps would need {K * s / 2**30:.1f} GiB "
                             f"(limit {MAX_MAP_BYTES / 2**30:.0f} GiB for whole maps); use blocks='auto'")
        return False, k_beta
    if blocks != "auto":
        raise ValueError(f"blocks must be 'auto', 'whole' or a number of steps >= 1, got {blocks!r}")
    if K * s <= beta:
        return False, k_beta
    return True, _balanced(K, k_beta)


def _balanced(K: int, k_max: int) -> int:
    """Steps per block of ``⌈K / k_max⌉`` blocks of nearly equal length."""
    k_max = max(1, min(k_max, K))
    nb = math.ceil(K / k_max)
    return math.ceil(K / nb)


def block_geometry(x, on, h, Kb: int):
    """The step geometry of the crossing cut into blocks of ``Kb`` steps, the last
    padded with empty steps (every node at the crossing's last node, the last
    step's on-beam mask, ``h = 0``: the identity map of the state).

    Arguments:
        x: front-contact position of every node of every crossing step (m), ``(K, n_nodes)``.
        on: on-beam mask per step and contact, ``(K, n_c)``.
        h: time steps (s), ``(K,)``.
        Kb: steps per block.

    Returns:
        ``(x, on, h)`` shaped ``(n_b, Kb, …)``.
    """
    K = x.shape[0]
    nb = math.ceil(K / Kb)
    pad = nb * Kb - K
    x = np.concatenate([x, np.full((pad, x.shape[1]), x[-1, -1])])
    on = np.concatenate([on, np.broadcast_to(on[-1:], (pad, on.shape[1]))])
    h = jnp.concatenate([h, jnp.zeros(pad, h.dtype)])
    return (jnp.asarray(x.reshape(nb, Kb, -1)), jnp.asarray(on.reshape(nb, Kb, -1)), h.reshape(nb, Kb))


def batch_split(B: int, bytes_per_run: float, budget: float | None = None) -> int:
    """Runs per part of a batch: ``⌈B / ⌈B / B_β⌉⌉`` (nearly equal parts) with
    ``B_β = ⌊budget / bytes_per_run⌋`` the most whose profile inputs fit the budget.

    Arguments:
        B: batch size.
        bytes_per_run: the inputs of one run (bytes).
        budget: bytes (default :data:`INPUT_BUDGET_BYTES`).

    Returns:
        Runs per part (``B`` when the whole batch fits; at least 1).
    """
    beta = float(INPUT_BUDGET_BYTES if budget is None else budget)
    return _balanced(B, int(beta // max(bytes_per_run, 1.0)))
