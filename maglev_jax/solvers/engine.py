r"""Fast fixed-step integration in the vehicle position, with the metrics
accumulated during the run (the engine behind large Monte Carlo studies).

The coupled system of MODEL.md sections 2–4 is *linear* in the state
``z = (q, q̇, Y, Ẏ)`` with coefficients that depend only on where the contacts
are. With the front contact at ``x = V t`` the equations read

    ż = A(x) z + b(x) + G(x) r(x),      r = (h(x_i), h'(x_i))_i,            (1)

where, for contact ``i`` with mode shapes ``φ_i = φ(x_i)`` (zero off the beam),
``y_i = φ_i q``, ``ẏ_i = φ_i q̇ + V φ_i' q`` (the total derivative) and
``F_i = k_p (z_i − y_i − h_i) + c_p (ż_i − ẏ_i − V h_i')``:

    q̈ = Σ_i φ_iᵀ (W_i + F_i) / M_k − 2 ξ ω q̇ − ω² q                (eq. 28)
    Ÿ = M⁻¹ (Σ_i e_i (k_p (y_i + h_i) + c_p (ẏ_i + V h_i')) − C Ẏ − K Y)   (eq. 35)

One Runge–Kutta step of (1) from ``x_k`` to ``x_{k+1}`` is therefore an affine
map

    z_{k+1} = P_k z_k + Q_k (r at the step's nodes) + c_k,                 (2)

for an explicit method (Butcher's sixth-order ``rk6``, ``rk4``) and equally for
the implicit three-stage Gauss–Legendre collocation ``gl6`` (the default): its
stage equations are linear in the stages, so they are solved once per step when
the maps are built. ``gl6`` is A-stable with ``|R(iθ)| = 1``: the highest beam
mode (``ω ∝ n²``) no longer limits the step, which only has to resolve what the
contacts sweep over (the mode shapes and the roughness wavelengths); an
explicit step must keep ``ω_max Δt`` below its stability bound.

whose matrices depend on the contact positions of the step, the speed and the
physical parameters, *not* on the irregularity. The step sequence in ``x`` is
fixed by the geometry (every step ends exactly where a contact enters or leaves
the beam, so no step straddles a jump of ``φ'``), ``P_k, Q_k, c_k`` are built once
per speed and parameter set — vectorised over the steps — and shared by every
roughness realization; the run itself is a ``lax.scan`` of (2). Under
``jax.vmap`` over realizations the state becomes a ``(batch, n)`` matrix and each
step one small matrix product with the batch as the long dimension.

The metrics are accumulated in the scan instead of saving histories:

* the maximum deflection at each probe, refined inside every step by the cubic
  Hermite interpolant of ``w = φ(x_p) q`` and ``ẇ = φ(x_p) q̇`` (error
  ``O(Δt⁴)``);
* ``∫ a² dt`` of the car-body heave and pitch accelerations and the frames (the
  trapezoidal rule on the step nodes, with the one-sided limits at the jumps),
  giving the RMS values and the ride index of eq. (30);
* the peak absolute accelerations and air-gap variation at the step nodes.

The window is the one of :func:`~maglev_jax.solvers.adaptive.simulate`: from the front
contact at ``x = 0`` until the last contact leaves, plus ``tail_s`` of free
vibration. Differentiable (``jax.grad``) in every physical parameter and the
speed; the geometry (span lengths, contact offsets) and the step counts are
static.
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_positive, is_concrete
from ..model.guideway import AbstractGuideway
from ..model.irregularity import PeriodicProfile, Smooth
from ..model.coupling import accel_rows
from ..outputs.response import static_envelope
from ..model.vehicle import assemble

__all__ = ["StepPlan", "StepMaps", "step_plan", "default_dx", "build_maps", "run_maps", "run_batch", "run_fast",
           "RK4", "RK6", "TABLEAUS", "FAST_METRICS"]

FAST_METRICS = ("max_deflection_m", "car_body_accel_rms_m_s2", "car_body_accel_peak_m_s2", "pitch_accel_rms",
                "frame_accel_peak_m_s2", "air_gap_variation_peak_m", "ride_index")

_DEFAULT_THETA = 0.35  # ω_max Δt at the default step
MAX_MAP_BYTES = 4 * 2**30  # refuse step maps larger than this


@dataclasses.dataclass(frozen=True, eq=False)
class StepPlan:
    """The step sequence of the crossing, in the front contact's position ``x``
    (plain numbers: a plan is static configuration, never traced).

    Fields:
        x: step nodes (m), ``(K + 1,)``, from 0 to the crossing length.
        on: whether contact ``i`` is on the beam during step ``k``, ``(K, n_c)``.
        n_tail: number of equal steps of the free-vibration tail.
        offsets: contact offsets ``d_i`` behind the front contact (m), ``(n_c,)``.
        total_length: guideway length (m).
        max_speed: the largest speed the tail's step count serves (m/s).
        uniform_h: for a *uniform* plan, the one step length ``h`` (m) of which the
            guideway length and every contact offset are whole multiples; the
            tail then also takes steps of ``h`` in position. ``None`` otherwise.
    """

    x: np.ndarray
    on: np.ndarray
    n_tail: int
    offsets: np.ndarray
    total_length: float
    max_speed: float | None
    uniform_h: float | None = None

    def tail_duration(self, speed, tail_s):
        """Length of the free-vibration tail (s): ``tail_s``, or for a uniform plan
        ``n_tail h / V`` (``tail_s`` rounded to whole steps at ``max_speed``)."""
        if self.uniform_h is None or not self.n_tail:
            return tail_s if self.n_tail else 0.0
        return self.n_tail * self.uniform_h / speed

    @property
    def n_steps(self) -> int:
        return int(self.x.shape[0] - 1 + self.n_tail)


def _geometry(guideway, vehicle):
    """Total guideway length and contact offsets as concrete numbers (they fix the
    step plan); evaluated eagerly even inside ``jax.jit`` when they are constants."""
    with jax.ensure_compile_time_eval():
        total = guideway.total_length()
        d = assemble(vehicle).offsets
    if not is_concrete((total, d)):
        raise ValueError("the fast engine needs concrete span lengths and contact offsets (they fix the step plan); "
                         "close over the guideway and vehicle geometry instead of tracing it")
    return float(total), np.asarray(d, float)


def _uniform_step(total, d, dx, tol=1e-9):
    """The largest ``h ≤ dx`` with ``total/h`` and every ``d_i/h`` whole numbers
    (searched as ``total/M``, ``M`` up to four times the least), or ``None``."""
    m0 = max(1, int(math.ceil(total / dx * (1 - 1e-12))))
    for M in range(m0, 4 * m0 + 1):
        h = total / M
        k = d / h
        if np.all(np.abs(k - np.round(k)) < tol * max(1.0, float(np.max(np.abs(k))))):
            return h
    return None


def step_plan(guideway, vehicle, dx: float, *, tail_s: float = 0.5, max_speed: float | None = None,
              uniform: bool | None = None) -> StepPlan:
    """The fixed steps of one crossing.

    Every contact entry (``x = d_i``) and exit (``x = L_total + d_i``) is a step
    boundary; each stretch between consecutive boundaries is cut into
    ``ceil(length/dx)`` equal steps. The tail gets ``ceil(max_speed·tail_s/dx)``
    equal steps (in time ``tail_s/n_tail`` each).

    When the guideway length and the contact offsets are whole multiples of a
    common step ``h ≤ dx`` (the paper's car: frames ``L_v/4`` apart on spans of
    ``L_v``), the plan can be *uniform*: every step is ``h`` long, the tail too
    (``round(max_speed·tail_s/h)`` steps, so the tail lasts ``tail_s`` to half a
    step at ``max_speed``), and every node of every contact lies on one grid of
    spacing ``h`` shifted by the method's nodes — the fast path samples a
    :class:`~maglev_jax.model.irregularity.PeriodicProfile` there by FFT.

    Arguments:
        guideway: the guideway (concrete geometry).
        vehicle: a vehicle model or assembled system.
        dx: largest step in position (m), > 0.
        tail_s: free-vibration tail (s), >= 0; concrete.
        max_speed: the largest speed the plan serves (m/s); sets the tail's step
            count. Needed when ``tail_s > 0``.
        uniform: ``True`` to require a uniform plan (an error if the geometry has
            no common step), ``False`` to never use one, ``None`` (default) for a
            uniform plan where the geometry allows.

    Returns:
        A :class:`StepPlan`.
    """
    check_positive("engine.dx", dx)
    check_positive("simulation.tail_s", tail_s, allow_zero=True)
    total, d = _geometry(guideway, vehicle)
    h_u = None if uniform is False else _uniform_step(total, d, dx)
    if uniform and h_u is None:
        raise ValueError("step_plan: the guideway length and contact offsets have no common step <= dx "
                         f"(dx = {dx:g} m); use uniform=None or False")
    if h_u is not None:
        dx = h_u
    end = total + float(np.max(d))
    cuts = np.unique(np.clip(np.concatenate([[0.0, end], d, total + d]), 0.0, end))
    keep = np.concatenate([[True], np.diff(cuts) > 1e-9 * max(end, 1.0)])
    cuts = cuts[keep]
    cuts[-1] = end
    nodes = [np.array([0.0])]
    for a, b in zip(cuts[:-1], cuts[1:]):
        n = max(1, int(math.ceil((b - a) / dx * (1 - 1e-12))))
        nodes.append(a + (b - a) * np.arange(1, n + 1) / n)
    x = np.concatenate(nodes)
    mid = 0.5 * (x[:-1] + x[1:])
    xc = mid[:, None] - d[None, :]
    on = (xc > 0.0) & (xc < total)
    if tail_s > 0:
        if max_speed is None:
            raise ValueError("step_plan: pass max_speed when tail_s > 0 (it sets the tail's step count)")
        check_positive("simulation.speed", max_speed)
        if h_u is not None:
            n_tail = max(1, int(round(float(max_speed) * float(tail_s) / h_u)))
        else:
            n_tail = max(1, int(math.ceil(float(max_speed) * float(tail_s) / dx * (1 - 1e-12))))
    else:
        n_tail = 0
    if h_u is not None:
        x = h_u * np.round(x / h_u)  # exact multiples of h
    return StepPlan(x=x, on=on, n_tail=n_tail, offsets=d, total_length=total,
                    max_speed=None if max_speed is None else float(max_speed), uniform_h=h_u)


A_STABLE_STEPS_PER_WAVELENGTH = 40
"""Default steps per wavelength of the highest mode shape for an A-stable method."""


def default_dx(guideway, speed, irregularity=None, theta: float = _DEFAULT_THETA, method: str = "gl6") -> float:
    """Default position step.

    For an explicit method (``rk4``, ``rk6``): ``ω_max Δt ≤ θ`` for the highest
    beam mode at ``speed`` (its stability and accuracy need it). For the
    A-stable ``gl6``, whose step the highest mode does not limit: the step
    resolves what the contacts sweep over, 40 steps per wavelength
    ``2π/λ_max`` of the highest mode shape (``λ_max`` its wavenumber), so the
    step shrinks only linearly with the mode number instead of quadratically.
    Either way, for a sampled profile, no longer than its sample spacing; a
    rough profile's shortest wavelength is the caller's to resolve (the Monte
    Carlo runner takes ``λ_min/10``).

    Arguments:
        guideway: the guideway (concrete parameters).
        speed: the lowest speed the plan serves (m/s), concrete.
        irregularity: the profile (its sample spacing bounds the step), or ``None``.
        theta: ``ω_max Δt`` at the chosen step of an explicit method (default 0.35:
            peak deflection within 1e-6 of a tight adaptive solution with the
            sixth-order method, measured on the paper's case).
        method: the integration method the step is for.

    Returns:
        ``dx`` (m).
    """
    check_positive("simulation.speed", speed)
    omega = np.asarray(guideway.frequencies(), float)
    w_max = float(np.max(omega)) if omega.size else 0.0
    if method in TABLEAUS and TABLEAUS[method].implicit and w_max > 0:
        k_max = float(np.max(np.asarray(guideway.wavenumbers(), float)))
        dx = 2 * np.pi / k_max / A_STABLE_STEPS_PER_WAVELENGTH
    else:
        dx = float(speed) * theta / w_max if w_max > 0 else float(speed) * 1e-3
    spacing = getattr(irregularity, "dx", None)
    if spacing is not None and is_concrete(spacing) and np.ndim(spacing) == 0:
        dx = min(dx, float(spacing))
    return dx


# ---------------------------------------------------------------------------
# the affine step map
# ---------------------------------------------------------------------------


def _full_rows(acc, n, nv, zero_kin):
    """Scatter acceleration rows into the full state order ``(q, q̇, Y, Ẏ)``; the
    kinematic rows take ``zero_kin`` (``(n, ...)`` and ``(nv, ...)`` blocks)."""
    return jnp.concatenate([zero_kin[0], acc[:n], zero_kin[1], acc[n:]])


class Tableau:
    """An explicit Runge–Kutta tableau (static): ``c`` nodes, ``a`` (lower
    triangular), ``b`` weights and its order."""

    def __init__(self, name, c, a, b, order, implicit=False):
        self.name, self.order, self.implicit = name, order, bool(implicit)
        self.c = np.asarray(c, float)
        self.a = np.asarray(a, float)
        self.b = np.asarray(b, float)
        # distinct positions inside the step, from 0 to 1 (the ends always: outputs live there)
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
    R = []
    for i in range(s):
        Rz = Aa[i].at[:, vel].add((h * c[i]) * Ap[i])  # A_i (z + h c_i D z), D: velocities into position slots
        Rf = [F[k][vel] if k == int(tab.node_of_stage[i]) else jnp.zeros((m, W)) for k in range(n_nodes)]
        R.append(jnp.concatenate([Rz] + Rf, 1))
    U = jnp.linalg.solve(S, jnp.concatenate(R)).reshape(s, m, cols)
    out = jnp.concatenate([jnp.eye(N), jnp.zeros((N, n_nodes * W))], 1)
    out = out.at[pos, vel].add(h)
    out = out.at[pos].add((h * h) * jnp.einsum("l,lmc->mc", jnp.asarray(ba), U))
    out = out.at[vel].add(h * jnp.einsum("l,lmc->mc", jnp.asarray(b), U))
    return out


def _hermite_max(w0, v0, w1, v1, dt):
    """Largest value on ``[0, dt]`` of the cubic with values ``w0, w1`` and slopes
    ``v0, v1`` at the ends (elementwise)."""
    m0, m1 = dt * v0, dt * v1
    dw = w0 - w1
    a = 6.0 * dw + 3.0 * (m0 + m1)
    b = -6.0 * dw - 4.0 * m0 - 2.0 * m1
    c = m0
    disc = jnp.maximum(b * b - 4.0 * a * c, 0.0)
    sq = jnp.sqrt(jnp.where(disc > 0, disc, 1.0)) * (disc > 0)
    qq = -0.5 * (b + jnp.where(b >= 0, sq, -sq))
    safe_a = jnp.where(jnp.abs(a) > 1e-300, a, 1.0)
    safe_q = jnp.where(jnp.abs(qq) > 1e-300, qq, 1.0)
    r1 = jnp.where(jnp.abs(a) > 1e-300, qq / safe_a, 0.0)
    r2 = jnp.where(jnp.abs(qq) > 1e-300, c / safe_q, 0.0)
    lin = jnp.where(jnp.abs(b) > 1e-300, -c / jnp.where(jnp.abs(b) > 1e-300, b, 1.0), 0.0)
    r1 = jnp.where(jnp.abs(a) > 1e-300, r1, lin)

    def p(s):
        s = jnp.clip(s, 0.0, 1.0)
        s2, s3 = s * s, s * s * s
        return (2 * s3 - 3 * s2 + 1) * w0 + (s3 - 2 * s2 + s) * m0 + (3 * s2 - 2 * s3) * w1 + (s3 - s2) * m1

    return jnp.maximum(jnp.maximum(w0, w1), jnp.maximum(p(r1), p(r2)))


# ---------------------------------------------------------------------------
# the step maps (built once per speed and parameter set) and the run
# ---------------------------------------------------------------------------


class StepMaps(eqx.Module):
    """Everything a run needs that does not depend on the irregularity.

    Fields:
        M: per step, the map of ``[z_k; r_k]`` to ``[z_{k+1}; o_{k+1}; f_k]``,
            ``(K', N + n_o + n_f, N + n_c·n_nodes·2)``: eq. (2) for the state, the
            outputs at the step's end ``o`` (deflection and its rate at the probes,
            body heave and pitch and frame accelerations, air-gap variations) and
            the frame accelerations at the step's start ``f`` (the one-sided value
            after a jump). ``r_k`` holds ``h``, ``h'`` at every node of the step,
            contact-major (contact, node, value).
        m: the constant part, ``(K', N + n_o + n_f)``.
        o_start, Ho_start: outputs at ``t = 0``, ``o = o_start + Ho_start r_0``.
        dts: time steps (s), ``(K',)``.
        xnodes: front-contact position of every node of every step (m), ``(K', n_nodes)``.
        offsets: contact offsets (m).
        static: maximum static deflection at the probes (m).
        lever_arms: suspension positions per body (m).
        sizes: static ``(n_p, n_body, n_pitch, n_frames, n_gap, n_contacts)``.
        grid: static, for a uniform plan: ``(h, node fractions, offsets in steps)``;
            else ``None``.
    """

    M: jax.Array
    m: jax.Array
    o_start: jax.Array
    Ho_start: jax.Array
    dts: jax.Array
    xnodes: jax.Array
    offsets: jax.Array
    static: jax.Array
    lever_arms: jax.Array
    sizes: tuple = eqx.field(static=True)
    grid: tuple | None = eqx.field(static=True, default=None)


def _resolve_plan(guideway, vehicle, speed, irregularity, tail_s, dx, plan, method):
    if plan is not None:
        if plan.n_tail and tail_s == 0:
            raise ValueError("the plan has tail steps but simulation.tail_s = 0")
        if tail_s > 0 and not plan.n_tail:
            raise ValueError("the plan has no tail steps but simulation.tail_s > 0")
        return plan
    if not is_concrete(speed):
        raise ValueError("pass a step plan (see step_plan) when the speed is traced")
    if dx is None:
        if not is_concrete(guideway):
            raise ValueError("pass dx or a step plan when the guideway is traced")
        dx = default_dx(guideway, speed, irregularity, method=method)
    return step_plan(guideway, vehicle, dx, tail_s=tail_s, max_speed=float(speed) if tail_s > 0 else None)


def _check_stability(guideway, V, plan, tail_s, method):
    """Refuse a step too long for the highest beam mode (concrete values only)."""
    with jax.ensure_compile_time_eval():
        omega = guideway.frequencies()
    if not is_concrete((omega, V)) or np.size(omega) == 0:
        return
    w_max = float(np.max(np.asarray(omega)))
    Vf = float(V)
    dt = float(np.max(np.diff(plan.x))) / Vf
    if plan.n_tail:
        dt = max(dt, (plan.uniform_h / Vf) if plan.uniform_h is not None else tail_s / plan.n_tail)
    theta = w_max * dt
    limit = STABLE_THETA[method]
    if theta > limit:
        raise ValueError(f"engine.dx gives ω_max Δt = {theta:.3g} for the highest mode ({w_max / (2 * np.pi):.4g} Hz) "
                         f"at {Vf:g} m/s; the {method} method needs <= {limit} (dx <= {limit * Vf / w_max:.4g} m)")


def build_maps(guideway: AbstractGuideway, vehicle, speed, *, tail_s: float = 0.5, probes=None,
               dx: float | None = None, plan: StepPlan | None = None, method: str = "gl6",
               irregularity=None) -> StepMaps:
    """Build the step maps of eq. (2) for one speed and parameter set.

    Arguments: as :func:`run_fast` (``irregularity`` only sets the default step).

    Returns:
        :class:`StepMaps` (a pytree: differentiable in every physical parameter and
        the speed).
    """
    if method not in TABLEAUS:
        raise ValueError(f"engine.method must be one of {sorted(TABLEAUS)}, got {method!r}")
    tab = TABLEAUS[method]
    check_positive("simulation.speed", speed)
    check_positive("simulation.tail_s", tail_s, allow_zero=True)
    plan = _resolve_plan(guideway, vehicle, speed, irregularity, tail_s, dx, plan, method)
    veh = assemble(vehicle)
    d = plan.offsets
    if d.shape[0] != veh.n_contacts:
        raise ValueError(f"the step plan has {d.shape[0]} contacts but the vehicle has {veh.n_contacts}")
    V = jnp.asarray(speed, float)
    probes = guideway.midspans() if probes is None else jnp.atleast_1d(jnp.asarray(probes, float))
    n, nv, nc = guideway.n_modes, veh.n_dof, veh.n_contacts
    N = 2 * n + 2 * nv
    cn = tab.nodes
    _check_stability(guideway, speed, plan, tail_s, method)
    est = plan.n_steps * (N + 4 * n + nv + 2 * nc) * (N + 2 * nc * cn.size) * 8 * 2
    if est > MAX_MAP_BYTES:
        raise ValueError(f"the fast engine's step maps for {plan.n_steps} steps would need about {est / 2**30:.1f} GiB "
                         f"(limit {MAX_MAP_BYTES / 2**30:.0f} GiB); raise dx or use the adaptive solver "
                         "(engine = 'diffrax')")
    nn = cn.shape[0]
    nt = plan.n_tail
    xk = plan.x
    K = xk.shape[0] - 1

    # linear systems at every node of every crossing step, and one for the tail (all off)
    xs = xk[:-1, None] + np.diff(xk)[:, None] * cn  # (K, nn)
    on = np.broadcast_to(plan.on[:, None, :], (K, nn, nc))
    phi, dphi = guideway.mode_shapes(jnp.asarray(xs[..., None] - d), jnp.asarray(on))  # (K, nn, nc, n)
    rows = jax.vmap(jax.vmap(lambda p, dp: accel_rows(guideway, veh, V, p, dp)))
    Aa, ba, Ga = rows(phi, dphi)  # (K, nn, n+nv, N), (K, nn, n+nv), (K, nn, n+nv, 2nc)
    z0 = jnp.zeros((nc, n))
    Aat, bat, Gat = accel_rows(guideway, veh, V, z0, z0)

    def forcing(ba_, Ga_):  # columns [b | G] in full state rows
        acc = jnp.concatenate([ba_[..., None], Ga_], -1)
        lead = acc.shape[:-2]
        return _full_rows(jnp.moveaxis(acc, -2, 0), n, nv,
                          (jnp.zeros((n,) + lead + (acc.shape[-1],)), jnp.zeros((nv,) + lead + (acc.shape[-1],))))

    Fk = jnp.moveaxis(forcing(ba, Ga), 0, -2)  # (K, nn, N, W)
    dt_cross = jnp.asarray(np.diff(xk)) / V
    mk = jax.vmap(lambda A_, F_, h_: _rk_map(tab, A_, F_, h_, n, nv))(Aa, Fk, dt_cross)
    W = 1 + 2 * nc
    parts = [mk]
    dts = [dt_cross]
    if plan.uniform_h is not None:
        tail_dx = jnp.asarray(plan.uniform_h)
    else:
        tail_dx = V * tail_s / max(nt, 1)
    if nt:
        Ft = jnp.moveaxis(forcing(bat, Gat), 0, -2)  # (N, W)
        ht = tail_dx / V
        mt = _rk_map(tab, jnp.broadcast_to(Aat, (nn,) + Aat.shape), jnp.broadcast_to(Ft, (nn,) + Ft.shape),
                     jnp.asarray(ht), n, nv)
        parts.append(jnp.broadcast_to(mt, (nt,) + mt.shape))
        dts.append(jnp.full((nt,), ht))
    M = jnp.concatenate(parts)  # (K', N, N + nn W)
    dts = jnp.concatenate(dts)
    Kp = M.shape[0]
    QF = M[:, :, N:].reshape(Kp, N, nn, W)
    P = M[:, :, :N]
    # profile columns, contact-major (contact, node, h/h')
    Qr = jnp.moveaxis(QF[..., 1:].reshape(Kp, N, nn, 2, nc), -1, 2).reshape(Kp, N, nc * nn * 2)
    c = jnp.sum(QF[..., 0], -1)

    # outputs: rows of the full state, then the acceleration rows of the vehicle DOFs
    body = np.asarray(veh.body_dof, int)
    pitch = np.asarray(veh.pitch_dof, int)
    has_body = veh.has_dofs and body.size > 0
    has_pitch = has_body and bool(np.all(pitch >= 0))
    frames = np.asarray(veh.contact_dof, int) if has_pitch else np.zeros(0, int)
    accd = np.concatenate([body, pitch if has_pitch else np.zeros(0, int), frames]) if has_body else np.zeros(0, int)
    nb, npi, nf = (body.size if has_body else 0), (body.size if has_pitch else 0), frames.size
    ng = nc if veh.has_dofs else 0
    phi_p, _ = guideway.mode_shapes(probes)  # (n_p, n)
    n_p = phi_p.shape[0]

    def out_rows(Aa_, ba_, Ga_, phi_c):
        """(H, Hr, h) for one node: ``o = H z + Hr r + h``."""
        Hw = jnp.concatenate([phi_p, jnp.zeros((n_p, n + 2 * nv))], 1)
        Hv = jnp.concatenate([jnp.zeros((n_p, n)), phi_p, jnp.zeros((n_p, 2 * nv))], 1)
        r_acc = n + accd
        H = [Hw, Hv, Aa_[r_acc]]
        Hr = [jnp.zeros((2 * n_p, 2 * nc)), Ga_[r_acc]]
        h = [jnp.zeros(2 * n_p), ba_[r_acc]]
        if ng:
            E = veh.input_matrix()
            H.append(jnp.concatenate([-phi_c, jnp.zeros((nc, n)), E.T, jnp.zeros((nc, nv))], 1))
            Hr.append(jnp.concatenate([-jnp.eye(nc), jnp.zeros((nc, nc))], 1))
            h.append(jnp.zeros(nc))
        return jnp.concatenate(H), jnp.concatenate(Hr), jnp.concatenate(h)

    orow = jax.vmap(out_rows)
    He, Hre, he = orow(Aa[:, -1], ba[:, -1], Ga[:, -1], phi[:, -1])
    Hs, Hrs, hs = orow(Aa[:, 0], ba[:, 0], Ga[:, 0], phi[:, 0])
    if nt:
        Ht, Hrt, htail = out_rows(Aat, bat, Gat, z0)
        He = jnp.concatenate([He, jnp.broadcast_to(Ht, (nt,) + Ht.shape)])
        Hre = jnp.concatenate([Hre, jnp.broadcast_to(Hrt, (nt,) + Hrt.shape)])
        he = jnp.concatenate([he, jnp.broadcast_to(htail, (nt,) + htail.shape)])
        Hs = jnp.concatenate([Hs, jnp.broadcast_to(Ht, (nt,) + Ht.shape)])
        Hrs = jnp.concatenate([Hrs, jnp.broadcast_to(Hrt, (nt,) + Hrt.shape)])
        hs = jnp.concatenate([hs, jnp.broadcast_to(htail, (nt,) + htail.shape)])
    fsl = slice(2 * n_p + nb + npi, 2 * n_p + nb + npi + nf)
    tail_x = xk[-1] + tail_dx * jnp.arange(1, nt + 1)
    x_front = jnp.concatenate([jnp.asarray(xk), tail_x])
    xnodes = x_front[:-1, None] + jnp.diff(x_front)[:, None] * jnp.asarray(cn)
    def at_node(Hr_, node):  # (…, rows, 2nc) acting on one node → contact-major columns
        lead = Hr_.shape[:-1]
        blk = jnp.moveaxis(Hr_.reshape(lead + (2, nc)), -1, -2)  # (…, nc, 2)
        full = jnp.zeros(lead + (nc, nn, 2)).at[..., node, :].set(blk)
        return full.reshape(lead + (nc * nn * 2,))

    Hf_z, Hf_r, hf = Hs[:, fsl], at_node(Hrs[:, fsl], 0), hs[:, fsl]
    Ho_r = at_node(Hre, nn - 1)
    rows_state = jnp.concatenate([P, Qr], -1)
    rows_out = jnp.concatenate([He @ P, He @ Qr + Ho_r], -1)
    rows_frame = jnp.concatenate([Hf_z, Hf_r], -1)
    return StepMaps(
        M=jnp.concatenate([rows_state, rows_out, rows_frame], 1),
        m=jnp.concatenate([c, jnp.einsum("kon,kn->ko", He, c) + he, hf], 1),
        o_start=hs[0], Ho_start=at_node(Hrs[0], 0),
        dts=dts, xnodes=xnodes, offsets=jnp.asarray(d),
        static=static_envelope(guideway, veh, probes),
        lever_arms=veh.lever_arms,
        sizes=(n_p, nb, npi, nf, ng, nc),
        grid=None if plan.uniform_h is None else (float(plan.uniform_h), tuple(float(v) for v in cn),
                                                  tuple(int(round(v / plan.uniform_h)) for v in d)),
    )


def _fft_ready(maps, irregularity):
    """Whether the profile can be sampled at every node by FFT: a uniform plan and
    a :class:`PeriodicProfile` whose period is a whole number of steps covering them."""
    if maps.grid is None or not isinstance(irregularity, PeriodicProfile):
        return False
    h, _, k_off = maps.grid
    n_fft = irregularity.period / h
    if abs(n_fft - round(n_fft)) > 1e-9 * n_fft:
        return False
    need = maps.dts.shape[0] + max(k_off) + 1
    m_hi = irregularity.m0 + irregularity.coef_re.shape[-1] - 1
    return round(n_fft) >= need and 2 * m_hi < round(n_fft)


def _profile_on_plan(maps, profile: PeriodicProfile):
    """``(h, h')`` at every node of every step and contact, ``(K', n_c, n_nodes, 2)``,
    from one inverse FFT per distinct node fraction (uniform plan)."""
    h, fr, k_off = maps.grid
    Kp = maps.dts.shape[0]
    k_max = max(k_off)
    n_fft = int(round(profile.period / h))
    need = Kp + k_max + 1
    grids = [jnp.stack(profile.on_grid((f - k_max) * h, n_fft, need), -1) for f in fr[:-1]]  # (need, 2) each
    per_contact = []
    for kc in k_off:  # node fraction 1 is the next step's 0
        j0 = k_max - kc
        nodes = [g[j0:j0 + Kp] for g in grids] + [grids[0][j0 + 1:j0 + 1 + Kp]]
        per_contact.append(jnp.stack(nodes, 1))  # (K', nn, 2)
    return jnp.stack(per_contact, 1)


def _profile_inputs(maps, irregularity):
    """Profile inputs of one run, ``(K', n_c, n_nodes, 2)`` (contact, node, ``h``/``h'``)."""
    nn = maps.xnodes.shape[-1]
    nc = maps.sizes[-1]
    if isinstance(irregularity, Smooth):
        return jnp.zeros((maps.dts.shape[0], nc, nn, 2))
    if _fft_ready(maps, irregularity):
        return _profile_on_plan(maps, irregularity)
    hh, dh = irregularity(maps.xnodes[..., None] - maps.offsets)  # (K', nn, nc)
    return jnp.moveaxis(jnp.stack([hh, dh], -1), 2, 1)  # (K', nc, nn, 2), contact-major


def _profile_inputs_batch(maps, profiles):
    """Profile inputs of a batch of runs, batch last.

    For :class:`PeriodicProfile` realizations on a uniform plan, the inverse FFTs
    of the whole batch are laid out once, ``(need, n_nodes − 1, 2, B)`` with the
    batch contiguous, and each step slices its inputs out of it inside the scan
    (no per-step array of every input is built); otherwise each realization is
    evaluated at the nodes and transposed to ``(K', n_nodes·2n_c, B)``.

    Returns:
        ``("grid", G)`` or ``("nodes", R)``.
    """
    Kp = maps.dts.shape[0]
    one = jax.tree_util.tree_map(lambda a: a[0], profiles)
    if not _fft_ready(maps, one):
        R = jax.vmap(lambda p: _profile_inputs(maps, p))(profiles)  # (B, K', nc, nn, 2)
        return "nodes", jnp.moveaxis(R.reshape(R.shape[0], Kp, -1), 0, -1)
    h, fr, k_off = maps.grid
    k_max = max(k_off)
    n_fft = int(round(one.period / h))
    need = Kp + k_max + 1
    grid = jax.vmap(lambda p: jnp.stack([jnp.stack(p.on_grid((f - k_max) * h, n_fft, need)) for f in fr[:-1]]))
    G = jnp.moveaxis(grid(profiles), 0, -1)  # (nn−1, 2, need, B)
    return "grid", jnp.moveaxis(G, 2, 0)  # (need, nn−1, 2, B)


def _grid_inputs(maps, G, k):
    """Step ``k``'s profile inputs ``(n_c·n_nodes·2, B)`` sliced from the FFT grid."""
    _, _, k_off = maps.grid
    k_max = max(k_off)
    cols = []
    for kc in k_off:
        blk = jax.lax.dynamic_slice_in_dim(G, k + (k_max - kc), 2, axis=0)  # (2, nn−1, 2, B)
        B = blk.shape[-1]
        cols += [blk[0].reshape(-1, B), blk[1, 0]]  # nodes 0 … nn−2, then the next step's node 0
    return jnp.concatenate(cols, 0)


def _integrate(maps: StepMaps, source, histories: bool):
    """The scan of eq. (2) with the batch as the last (contiguous) dimension.

    Arguments:
        maps: the step maps.
        source: ``("nodes", R)`` with the profile inputs ``(K', n_nodes·2n_c, B)``
            (node-major, then ``h``/``h'``, then contact), or ``("grid", G)``
            (see :func:`_profile_inputs_batch`).

    Returns:
        The metrics dict, every entry with a trailing batch axis.
    """
    n_p, nb, npi, nf, ng, nc = maps.sizes
    N = maps.M.shape[-1] - nc * maps.xnodes.shape[-1] * 2
    Kp = maps.dts.shape[0]
    kind, data = source
    B = data.shape[-1]
    if kind == "grid":
        inputs = lambda k: _grid_inputs(maps, data, k)  # noqa: E731
        xs_r = jnp.arange(Kp)
    else:
        inputs = lambda r: r  # noqa: E731
        xs_r = data
    n_o = 2 * n_p + nb + npi + nf + ng
    split = np.cumsum([n_p, n_p, nb + npi, nf])
    o0 = maps.o_start[:, None] + maps.Ho_start @ inputs(xs_r[0])
    w_prev, v_prev, a_prev, f_prev, g_prev = jnp.split(o0, split)

    def step(carry, inp):
        z, w0, v0, a0, wmax, sq, apeak, fpeak, gpeak = carry
        M, m, r_k, dt = inp
        y = M @ jnp.concatenate([z, inputs(r_k)]) + m[:, None]
        z1, o1, fs = y[:N], y[N:N + n_o], y[N + n_o:]
        w1, v1, a1, f1, g1 = jnp.split(o1, split)
        wmax = jnp.maximum(wmax, _hermite_max(w0, v0, w1, v1, dt))
        sq = sq + 0.5 * dt * (a0**2 + a1**2)
        apeak = jnp.maximum(apeak, jnp.abs(a1))
        fpeak = jnp.maximum(fpeak, jnp.maximum(jnp.abs(fs), jnp.abs(f1)))
        gpeak = jnp.maximum(gpeak, jnp.abs(g1))
        return (z1, w1, v1, a1, wmax, sq, apeak, fpeak, gpeak), ((w1, a1) if histories else None)

    init = (jnp.zeros((N, B)), w_prev, v_prev, a_prev, jnp.full((n_p, B), -jnp.inf), jnp.zeros((nb + npi, B)),
            jnp.abs(a_prev), jnp.abs(f_prev), jnp.abs(g_prev))
    (zT, _, _, _, wmax, sq, apeak, fpeak, gpeak), hist = jax.lax.scan(
        step, init, (maps.M, maps.m, xs_r, maps.dts))
    T = jnp.sum(maps.dts)
    static = maps.static[:, None]
    out = {"max_deflection_m": wmax, "static_deflection_m": jnp.broadcast_to(static, wmax.shape),
           "daf": wmax / static, "n_steps": jnp.full((B,), Kp)}
    finite = (jnp.all(jnp.isfinite(zT), 0) & jnp.all(jnp.isfinite(wmax), 0) & jnp.all(jnp.isfinite(sq), 0))
    if nb:
        a_rms = jnp.sqrt(sq / T)
        body_rms = a_rms[:nb]
        th_rms = a_rms[nb:] if npi else jnp.zeros((nb, B))
        arms = jnp.abs(maps.lever_arms)
        m = arms.shape[-1]
        out["car_body_accel_rms_m_s2"] = jnp.max(body_rms, 0)
        out["car_body_accel_peak_m_s2"] = jnp.max(apeak[:nb], 0)
        out["pitch_accel_rms"] = th_rms
        out["ride_index"] = jnp.mean((m * body_rms + jnp.sum(arms, -1)[:, None] * th_rms) / m**2, 0)
        out["frame_accel_peak_m_s2"] = jnp.max(fpeak, 0) if nf else jnp.full((B,), jnp.nan)
        out["air_gap_variation_peak_m"] = jnp.max(gpeak, 0)
    out["success"] = finite
    if histories:
        w_hist, a_hist = hist  # (K', n_p, B), (K', n_acc, B)
        out["t"] = jnp.broadcast_to(jnp.concatenate([jnp.zeros(1), jnp.cumsum(maps.dts)])[:, None], (Kp + 1, B))
        out["deflection"] = jnp.concatenate([w_prev[None], w_hist])
        if nb:
            a_all = jnp.concatenate([a_prev[None], a_hist])
            out["car_body_accel"] = a_all[:, :nb]
            out["pitch_accel"] = a_all[:, nb:] if npi else jnp.zeros_like(a_all[:, :nb])
    return out


def run_maps(maps: StepMaps, irregularity=None, *, histories: bool = False):
    """Integrate one crossing with prebuilt step maps; see :func:`run_fast`.

    Under ``jax.vmap`` over the irregularity the maps stay shared (unbatched);
    :func:`run_batch` lays a batch out more efficiently.
    """
    irregularity = Smooth() if irregularity is None else irregularity
    R = _profile_inputs(maps, irregularity)
    out = _integrate(maps, ("nodes", R.reshape(R.shape[0], -1, 1)), histories)
    return jax.tree_util.tree_map(lambda a: a[..., 0], out)


def run_batch(maps: StepMaps, profiles, *, histories: bool = False):
    """Integrate a batch of crossings, one per profile, with shared step maps.

    Arguments:
        maps: :class:`StepMaps` from :func:`build_maps`.
        profiles: a batch of profiles (an ``Irregularity`` pytree whose leaves
            have a leading batch axis, e.g. ``jax.vmap(generator)(keys)``).
        histories: as :func:`run_fast`.

    Returns:
        The metrics of :func:`run_fast`, each with a leading batch axis
        (histories: batch first, then time).
    """
    out = _integrate(maps, _profile_inputs_batch(maps, profiles), histories)
    return jax.tree_util.tree_map(lambda a: jnp.moveaxis(a, -1, 0), out)


def run_fast(guideway: AbstractGuideway, vehicle, speed, irregularity=None, *, tail_s: float = 0.5, probes=None,
             dx: float | None = None, plan: StepPlan | None = None, method: str = "gl6", histories: bool = False):
    r"""One crossing by fixed Runge–Kutta steps in position; the study's metrics.

    Arguments:
        guideway: any guideway with concrete geometry.
        vehicle: :class:`~maglev_jax.model.vehicle.MaglevCar`, ``SprungMass``,
            ``MovingForces`` or an assembled system.
        speed: ``V`` (m/s); may be traced (then pass ``plan``).
        irregularity: the profile ``h`` (``None``: smooth). Under ``jax.vmap`` over
            realizations the step maps are built once and shared.
        tail_s: free-vibration tail (s), >= 0, concrete.
        probes: deflection probes (m); default each midspan.
        dx: largest position step (m); default :func:`default_dx` at ``speed``.
        plan: a :class:`StepPlan` (overrides ``dx``), e.g. one shared by a sweep
            over speeds up to its ``max_speed``.
        method: ``"gl6"`` (default: Gauss–Legendre collocation, order 6,
            A-stable, the step not limited by the highest beam mode; its maps cost
            a linear solve per step to build), ``"rk6"`` (Butcher's explicit
            sixth-order method, ``ω_max Δt <= 0.5``) or ``"rk4"``.
        histories: also return ``t`` and, at every step node, ``deflection``
            ``(K'+1, n_p)``, ``car_body_accel`` and ``pitch_accel`` ``(K'+1, n_bodies)``.

    Returns:
        Dict: ``max_deflection_m`` ``(n_p,)``, ``static_deflection_m`` ``(n_p,)``,
        ``daf`` ``(n_p,)``; for a vehicle with a body, ``car_body_accel_rms_m_s2``
        and ``car_body_accel_peak_m_s2`` (worst body), ``pitch_accel_rms``
        ``(n_bodies,)``, ``ride_index`` (eq. 30), ``frame_accel_peak_m_s2``,
        ``air_gap_variation_peak_m``; ``n_steps``; ``success`` (the state stayed
        finite to the end).
    """
    maps = build_maps(guideway, vehicle, speed, tail_s=tail_s, probes=probes, dx=dx, plan=plan, method=method,
                      irregularity=irregularity)
    return run_maps(maps, irregularity, histories=histories)
