r"""Runge–Kutta tableaus and one step of a linear ODE as an affine map.

For ``ż = A(t) z + f(t)`` with the state ``z = (q, q̇, Y, Ẏ)`` (positions and
velocities of the beam modes and of the vehicle), one step of length ``h`` of a
Runge–Kutta method with nodes ``c``, matrix ``a`` and weights ``b`` is linear in
the state and in the forcing at the step's distinct nodes:

    z⁺ = P z + Σ_m Q_m f_m.                                                 (2)

:func:`_rk_map` builds ``[P | Q]`` for an explicit method (``rk4``, Butcher's
``rk6``) by running its stages on coefficient matrices; :func:`_collocation_map`
solves the linear stage equations of the implicit Gauss–Legendre collocation
``gl6`` once (MODEL.md sections 2–4 give ``A`` and ``f``, see
:mod:`maglev_jax.solvers.fast`).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

__all__ = ["Tableau", "RK4", "RK6", "GL6", "TABLEAUS", "STABLE_THETA"]


class Tableau:
    """A Runge–Kutta tableau (static numbers).

    Arguments:
        name: the method's name (``"rk4"``, ``"rk6"``, ``"gl6"``).
        c: nodes, ``(s,)``.
        a: stage matrix, ``(s, s)`` (strictly lower triangular for an explicit method).
        b: weights, ``(s,)``.
        order: the method's order.
        implicit: whether the stages are coupled (solved by :func:`_collocation_map`).

    Attributes:
        nodes: the distinct positions inside the step, 0 and 1 always included
            (the outputs live at the ends).
        node_of_stage: index into ``nodes`` of each stage.
    """

    def __init__(self, name, c, a, b, order, implicit=False):
        self.name, self.order, self.implicit = name, order, bool(implicit)
        self.c = np.asarray(c, float)
        self.a = np.asarray(a, float)
        self.b = np.asarray(b, float)
        self.nodes = np.unique(np.concatenate([[0.0], self.c, [1.0]]))
        self.node_of_stage = np.searchsorted(self.nodes, self.c)


RK4 = Tableau("rk4", [0, 0.5, 0.5, 1], [[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]],
              [1 / 6, 1 / 3, 1 / 3, 1 / 6], 4)
"""The classic fourth-order method."""

RK6 = Tableau(
    "rk6",
    [0, 1 / 3, 2 / 3, 1 / 3, 1 / 2, 1 / 2, 1],
    [[0, 0, 0, 0, 0, 0, 0],
     [1 / 3, 0, 0, 0, 0, 0, 0],
     [0, 2 / 3, 0, 0, 0, 0, 0],
     [1 / 12, 1 / 3, -1 / 12, 0, 0, 0, 0],
     [-1 / 16, 9 / 8, -3 / 16, -3 / 8, 0, 0, 0],
     [0, 9 / 8, -3 / 8, -3 / 4, 1 / 2, 0, 0],
     [9 / 44, -9 / 11, 63 / 44, 18 / 11, 0, -16 / 11, 0]],
    [11 / 120, 0, 27 / 40, 27 / 40, -4 / 15, -4 / 15, 11 / 120], 6)
"""Butcher's seven-stage sixth-order method (1964)."""

_S15 = math.sqrt(15.0)
GL6 = Tableau(
    "gl6",
    [0.5 - _S15 / 10, 0.5, 0.5 + _S15 / 10],
    [[5 / 36, 2 / 9 - _S15 / 15, 5 / 36 - _S15 / 30],
     [5 / 36 + _S15 / 24, 2 / 9, 5 / 36 - _S15 / 24],
     [5 / 36 + _S15 / 30, 2 / 9 + _S15 / 15, 5 / 36]],
    [5 / 18, 4 / 9, 5 / 18], 6, implicit=True)
"""The three-stage Gauss–Legendre collocation method (order 6, A-stable,
``|R(iθ)| = 1`` exactly): no step limit from the highest beam mode."""

TABLEAUS = {"rk4": RK4, "rk6": RK6, "gl6": GL6}

STABLE_THETA = {"rk4": 2.5, "rk6": 0.5, "gl6": math.inf}
"""Largest ``ω_max Δt`` accepted per method. RK4 damps every mode up to its
imaginary-axis limit 2√2; Butcher's RK6 is very slightly anti-damping on the
imaginary axis (``|R(iθ)| − 1`` = 1.4e-7 at θ = 0.35, 2.4e-6 at 0.5, 5.4e-4 at 1),
which the structural damping outweighs only for small θ."""


def _rk_map(tab: Tableau, A_acc, F, h, n: int, nv: int):
    r"""One explicit Runge–Kutta step of ``ż = A(t) z + f(t)`` as an affine map.

    With stages ``k_i = A(c_i)(z + h Σ_j a_ij k_j) + f(c_i)`` and
    ``z⁺ = z + h Σ_i b_i k_i``, the step is linear in ``z`` and in the forcing:
    ``z⁺ = P z + Σ_nodes Q_m f_m``. Both are built by running the stages on
    coefficient matrices ``[∂/∂z | ∂/∂f]``; ``A`` is applied in its block form
    (identity rows for ``q``, ``Y``; the acceleration rows ``A_acc``).

    Arguments:
        tab: the tableau.
        A_acc: acceleration rows at the distinct nodes, ``(n_nodes, n + nv, N)``.
        F: forcing columns at the distinct nodes, full state rows, ``(n_nodes, N, W)``.
        h: step (s).
        n, nv: numbers of modes and vehicle DOFs (static).

    Returns:
        ``[P | Q]``, ``(N, N + n_nodes·W)``; ``Q`` node-major.
    """
    n_nodes, N, W = F.shape
    cols = N + n_nodes * W
    base = jnp.concatenate([jnp.eye(N), jnp.zeros((N, n_nodes * W))], 1)

    def apply_A(Aa, X):
        return jnp.concatenate([X[n:2 * n], Aa[:n] @ X, X[2 * n + nv:], Aa[n:] @ X])

    if tab.implicit:
        return _collocation_map(tab, A_acc, F, h, n, nv)

    ks = []
    for i in range(tab.c.shape[0]):
        node = int(tab.node_of_stage[i])
        X = base
        for j in range(i):
            if tab.a[i, j] != 0.0:
                X = X + (h * tab.a[i, j]) * ks[j]
        own = [jnp.zeros((N, N))] + [F[m] if m == node else jnp.zeros((N, W)) for m in range(n_nodes)]
        ks.append(apply_A(A_acc[node], X) + jnp.concatenate(own, 1))
    out = base
    for i in range(len(ks)):
        if tab.b[i] != 0.0:
            out = out + (h * tab.b[i]) * ks[i]
    assert out.shape == (N, cols)
    return out


def _collocation_map(tab: Tableau, A_acc, F, h, n: int, nv: int):
    r"""One step of an implicit Runge–Kutta method as an affine map (see :func:`_rk_map`).

    The stages ``k_i = A_i (z + h Σ_j a_ij k_j) + f_i`` are solved together. With
    positions ``p = (q, Y)`` and velocities ``v = (q̇, Ẏ)`` their position parts
    are ``v + h Σ_j a_ij k_j^v``, so only the acceleration parts ``u_i = k_i^v``
    are unknowns, ``s (n + nv)`` of them:

        u_i − Σ_l [h² (a²)_il A_i^p + h a_il A_i^v] u_l = A_i^p (p + h c_i v) + A_i^v v + f_i,

    ``A_i^p``, ``A_i^v`` the acceleration rows' position and velocity columns;
    then ``p⁺ = p + h v + h² Σ_l (bᵀa)_l u_l`` and ``v⁺ = v + h Σ_l b_l u_l``.

    Arguments:
        tab, A_acc, F, h, n, nv: as :func:`_rk_map`.

    Returns:
        ``[P | Q]``, ``(N, N + n_nodes·W)``; ``Q`` node-major.
    """
    n_nodes, N, W = F.shape
    cols = N + n_nodes * W
    s = tab.c.shape[0]
    m = n + nv
    pos = np.concatenate([np.arange(n), 2 * n + np.arange(nv)])
    vel = np.concatenate([n + np.arange(n), 2 * n + nv + np.arange(nv)])
    a, b, c = tab.a, tab.b, tab.c
    a2, ba = a @ a, b @ a
    Aa = [A_acc[int(k)] for k in tab.node_of_stage]  # (m, N) per stage
    Ap = [A[:, pos] for A in Aa]
    Av = [A[:, vel] for A in Aa]
    S = jnp.block([[(jnp.eye(m) if i == l else jnp.zeros((m, m))) - (h * h * a2[i, l]) * Ap[i] - (h * a[i, l]) * Av[i]
                    for l in range(s)] for i in range(s)])
    used = sorted({int(k) for k in tab.node_of_stage})  # the forcing of the other nodes (the ends) is not read
    R = []
    for i in range(s):
        Rz = Aa[i].at[:, vel].add((h * c[i]) * Ap[i])  # A_i (z + h c_i D z), D: velocities into position slots
        Rf = [F[k][vel] if k == int(tab.node_of_stage[i]) else jnp.zeros((m, W)) for k in used]
        R.append(jnp.concatenate([Rz] + Rf, 1))
    Uu = jnp.linalg.solve(S, jnp.concatenate(R)).reshape(s, m, N + len(used) * W)
    blocks = [Uu[..., :N]] + [Uu[..., N + used.index(k) * W:N + (used.index(k) + 1) * W] if k in used
                              else jnp.zeros((s, m, W)) for k in range(n_nodes)]
    U = jnp.concatenate(blocks, -1)
    assert U.shape == (s, m, cols)
    out = jnp.concatenate([jnp.eye(N), jnp.zeros((N, n_nodes * W))], 1)
    out = out.at[pos, vel].add(h)
    out = out.at[pos].add((h * h) * jnp.einsum("l,lmc->mc", jnp.asarray(ba), U))
    out = out.at[vel].add(h * jnp.einsum("l,lmc->mc", jnp.asarray(b), U))
    return out

