r"""Stability of the vehicle–guideway loop: self-excited vibration (MODEL.md section 8).

With the vehicle standing — or frozen — with its front contact at ``X``, the coupled
system of :class:`~maglev_jax.model.coupling.CoupledSystem` (beam modes, vehicle DOFs,
the levitation law's internal states such as coil currents) is autonomous,

    ṡ = f(s; X),        s = (q, q̇, Y, Ẏ, w).

Its static equilibrium ``s*`` (the beam deflected under the static loads, the frames
following it, the currents settled) solves ``f(s*) = 0`` with zero velocities; it is
found by Newton's method (exact in one step for a linear law) and differentiated
implicitly (one Newton step left on the tape: ``ds*/dθ = −J⁻¹ ∂f/∂θ``). The Jacobian
``J = ∂f/∂s`` at ``s*`` by forward-mode differentiation gives the eigenvalues ``λ``; the
one of largest real part gives the **growth rate** ``Re λ`` (1/s, > 0: unstable) and its
**frequency** ``|Im λ|/2π``. The same on a :class:`~maglev_jax.model.guideway.RigidGuideway`
isolates the vehicle–controller loop.

``speed`` (default 0: standing) keeps the convective terms ``V φ'(x_i) q`` of the gap
rate of a vehicle frozen at ``X`` while moving at ``V`` (a quasi-static picture of the
running vehicle). Every function is a pure JAX function of the parameters: ``jax.grad``
of :attr:`Stability.growth_rate` with respect to the controller gains, suspension,
guideway or position works (the eigenvalue derivative of ``jnp.linalg.eig``; CPU).

:func:`simulate_standing` integrates the same frozen system in time from a perturbed
equilibrium, and :func:`fit_growth` measures a growth rate and frequency from a history:
the time-domain check of the eigenvalue analysis.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree

from .._checks import check_positive, is_concrete
from ..model.coupling import CoupledSystem
from ..model.guideway import AbstractGuideway, RigidGuideway
from .options import SolverError

__all__ = ["Stability", "default_position", "equilibrium", "jacobian", "stability", "stability_along",
           "simulate_standing", "fit_growth", "check_position", "stability_boundary"]

_NEWTON_STEPS = 12


class Stability(eqx.Module):
    """The linearised coupled system at one vehicle position.

    Fields:
        eigenvalues: all eigenvalues ``λ`` (1/s, complex), ``(n_state,)``, largest real part first.
        growth_rate: ``max Re λ`` (1/s); > 0 unstable.
        frequency_hz: ``|Im λ|/2π`` of that eigenvalue (Hz).
        position: the front contact's position ``X`` (m).
    """

    eigenvalues: jax.Array
    growth_rate: jax.Array
    frequency_hz: jax.Array
    position: jax.Array

    @property
    def stable(self):
        """``growth_rate < 0``."""
        return self.growth_rate < 0.0


def default_position(guideway, vehicle):
    """The vehicle centred on span 1: the contacts' centroid at its midspan (m, front contact)."""
    sys = CoupledSystem(guideway, vehicle, 1.0)
    return 0.5 * guideway.span_lengths()[0] + jnp.mean(sys.vehicle.offsets)


def check_position(guideway, position, name="stability.position"):
    """Raise ``ValueError`` unless the front contact stands on the guideway, ``[0, total length]``."""
    if is_concrete((guideway, position)):
        p = np.atleast_1d(np.asarray(position, float))
        total = float(guideway.total_length())
        if not np.all(np.isfinite(p)) or np.any(p < 0.0) or np.any(p > total):
            raise ValueError(f"{name} must lie on the guideway, in [0, {total:.6g}] m, got "
                             f"{p[0] if p.size == 1 else p}")
    return position


def _frozen(guideway, vehicle, position, speed):
    sys = CoupledSystem(guideway, vehicle, speed)
    x = jnp.asarray(position, float) - sys.vehicle.offsets
    on = (x > 0.0) & (x < guideway.total_length())
    return sys, x, on


def _flat_field(sys, x, on):
    s0 = sys.initial_state()
    flat0, unravel = ravel_pytree(s0)

    def f(flat):
        return ravel_pytree(sys.vector_field_at(x, unravel(flat), on))[0]

    return f, flat0, unravel


def _static_split(sys):
    """Index sets of the displacement-like unknowns (q, Y, w) and velocities (q̇, Ẏ) in the flat state."""
    n, nv, nw = sys.n_modes, sys.vehicle.n_dof, sys.n_law_states
    q = np.arange(n)
    Y = 2 * n + np.arange(nv)
    w = 2 * n + 2 * nv + np.arange(nw)
    return np.concatenate([q, Y, w]).astype(int)


def equilibrium(guideway, vehicle, position, *, speed=0.0):
    """Static equilibrium ``s*`` of the frozen coupled system, as a flat state vector.

    Newton's method on ``f(s) = 0`` over the displacements and internal states (the
    velocities are zero), ``_NEWTON_STEPS`` steps without gradient and one with it
    (implicit differentiation).

    Returns:
        ``(s*, residual)``: the flat state ``(q, q̇, Y, Ẏ, w)`` and ``max |f(s*)|``.
    """
    sys, x, on = _frozen(guideway, vehicle, position, speed)
    f, flat0, _ = _flat_field(sys, x, on)
    idx = _static_split(sys)
    # the static unknowns (q, Y, w) are driven by the rows of (q̈, Ÿ, ẇ)
    rows = np.concatenate([sys.n_modes + np.arange(sys.n_modes),
                           2 * sys.n_modes + sys.vehicle.n_dof + np.arange(sys.vehicle.n_dof),
                           2 * sys.n_modes + 2 * sys.vehicle.n_dof + np.arange(sys.n_law_states)]).astype(int)

    def residual(u):
        return f(flat0.at[idx].set(u))[rows]

    def newton(u):
        J = jax.jacfwd(residual)(u)
        return u - jnp.linalg.solve(J, residual(u))

    u = jnp.zeros(idx.size)
    if idx.size:
        u_sg = jax.lax.stop_gradient(jax.lax.fori_loop(0, _NEWTON_STEPS, lambda _, v: newton(v), u))
        u = newton(u_sg)
    s = flat0.at[idx].set(u)
    return s, jnp.max(jnp.abs(f(s))) if s.size else jnp.zeros(())


def jacobian(guideway, vehicle, position, *, speed=0.0):
    """``J = ∂f/∂s`` of the frozen coupled system at its static equilibrium, ``(n_state, n_state)``,
    in the flat order ``(q, q̇, Y, Ẏ, w)``."""
    sys, x, on = _frozen(guideway, vehicle, position, speed)
    f, _, _ = _flat_field(sys, x, on)
    s, _ = equilibrium(guideway, vehicle, position, speed=speed)
    return jax.jacfwd(f)(s)


def _sorted_eigenvalues(J):
    lam = jnp.linalg.eigvals(J)
    order = jnp.argsort(-jnp.real(lam))
    return lam[order]


def stability(guideway: AbstractGuideway, vehicle, position=None, *, speed=0.0, rigid: bool = False) -> Stability:
    """Eigenvalues, growth rate and frequency of the coupled system linearised at the
    static equilibrium with the front contact at ``position`` (MODEL.md section 8).

    Arguments:
        guideway: any guideway; with ``rigid=True`` it is replaced by a rigid one of the
            same spans (the vehicle–controller loop alone).
        vehicle: a vehicle model (e.g. a :class:`~maglev_jax.model.vehicle.MaglevCar`
            with an :class:`~maglev_jax.model.ems.EMSLevitation`) or an assembled system.
        position: front contact (m, on the guideway); default :func:`default_position`.
        speed: ``V`` (m/s, >= 0) for the convective gap-rate terms (0: standing).
        rigid: analyse on a rigid guideway.

    Returns:
        :class:`Stability`.
    """
    check_positive("stability.speed", speed, allow_zero=True)
    if rigid:
        guideway = RigidGuideway(guideway.span_lengths(), guideway.n_spans)
    position = default_position(guideway, vehicle) if position is None else jnp.asarray(position, float)
    check_position(guideway, position)
    lam = _sorted_eigenvalues(jacobian(guideway, vehicle, position, speed=speed))
    if lam.shape[0] == 0:
        raise ValueError("the coupled system has no states to analyse (a rigid guideway with moving forces)")
    top = lam[0]
    return Stability(lam, jnp.real(top), jnp.abs(jnp.imag(top)) / (2.0 * jnp.pi), position)


def stability_along(guideway, vehicle, positions, *, speed=0.0, rigid=False) -> Stability:
    """:func:`stability` at each of ``positions`` (vmapped): every field gains a leading axis."""
    positions = jnp.atleast_1d(jnp.asarray(positions, float))
    check_position(guideway, positions, "stability.positions")
    return jax.vmap(lambda p: stability(guideway, vehicle, p, speed=speed, rigid=rigid))(positions)


def simulate_standing(guideway, vehicle, position=None, duration=10.0, *, perturbation=None, speed=0.0,
                      n_save=4001, rtol=1e-9, atol=1e-12, max_steps=1_000_000):
    """Integrate the frozen coupled system in time from its perturbed static equilibrium.

    Arguments:
        position: front contact (m); default :func:`default_position`.
        duration: time span (s, > 0).
        perturbation: flat state added to the equilibrium (``(n_state,)``, the order of
            :func:`jacobian`); default 1e-5 m on the first beam mode's coordinate (on a
            rigid guideway: on the first vehicle DOF).
        speed: as :func:`stability`.
        n_save: saved instants.

    Returns:
        ``(t, states)``: ``(n_save,)`` and ``(n_save, n_state)`` (the deviation from equilibrium).

    Raises:
        SolverError: the integration failed.
    """
    import diffrax  # here, not at import (see solvers/adaptive.py)

    check_positive("duration", duration)
    position = default_position(guideway, vehicle) if position is None else position
    check_position(guideway, position)
    sys, x, on = _frozen(guideway, vehicle, position, speed)
    f, flat0, _ = _flat_field(sys, x, on)
    s_eq, _ = equilibrium(guideway, vehicle, position, speed=speed)
    if perturbation is None:
        perturbation = jnp.zeros_like(s_eq).at[0 if sys.n_modes else 0].set(1e-5)
    ts = jnp.linspace(0.0, duration, n_save)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, s, args: f(s)), diffrax.Tsit5(), t0=0.0, t1=duration, dt0=None,
        y0=s_eq + perturbation, saveat=diffrax.SaveAt(ts=ts),  # the loop is not stiff: |λ| <= a few 100 1/s
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol), max_steps=max_steps, throw=False)
    if is_concrete(sol.result) and sol.result != diffrax.RESULTS.successful:
        raise SolverError(f"the standing-vehicle integration failed ({sol.result}); raise max_steps")
    return ts, sol.ys - s_eq


def fit_growth(t, signal, *, skip: float = 0.0):
    """Growth rate and frequency of the dominant oscillation in a history, from its peaks.

    The local maxima of ``|signal|`` after ``t = skip`` (refined by a parabola through
    each peak and its neighbours) give the frequency (one over twice the mean spacing
    of successive extrema) and the growth rate (least-squares slope of ``log`` peak
    height against time).

    Returns:
        ``(growth_rate, frequency_hz)`` (1/s, Hz) as floats.

    Raises:
        ValueError: fewer than four extrema to fit.
    """
    t = np.asarray(t, float)
    y = np.asarray(signal, float)
    keep = t >= skip
    t, y = t[keep], y[keep]
    a = np.abs(y)
    k = np.nonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:]))[0] + 1
    if k.size < 4:
        raise ValueError(f"fit_growth needs at least four extrema after t = {skip} s, found {k.size}")
    y0, y1, y2 = a[k - 1], a[k], a[k + 1]
    den = y0 - 2.0 * y1 + y2
    off = np.where(den != 0.0, 0.5 * (y0 - y2) / np.where(den != 0.0, den, 1.0), 0.0)
    dt = t[1] - t[0]
    tp = t[k] + off * dt
    hp = y1 - 0.25 * (y0 - y2) * off
    rate = np.polyfit(tp, np.log(hp), 1)[0]
    freq = 1.0 / (2.0 * np.mean(np.diff(tp)))
    return float(rate), float(freq)


def stability_boundary(growth_rate_of, low, high, *, tol=1e-6, max_iter=80):
    """The parameter value where the growth rate changes sign, by bisection.

    Arguments:
        growth_rate_of: ``p -> growth rate`` (1/s), e.g.
            ``lambda k: stability(g, car_with(k), X).growth_rate``.
        low, high: a bracket, the growth rate of opposite signs at its ends.
        tol: bracket width to stop at (in the parameter's unit).
        max_iter: most bisection steps.

    Returns:
        ``(p, (low, high))``: the midpoint of the final bracket and the bracket.

    Raises:
        ValueError: the growth rates at ``low`` and ``high`` have the same sign.
    """
    lo, hi = float(low), float(high)
    g_lo, g_hi = float(growth_rate_of(lo)), float(growth_rate_of(hi))
    if np.sign(g_lo) == np.sign(g_hi):
        raise ValueError(f"stability_boundary: the growth rate has the same sign at {lo:g} ({g_lo:.4g} 1/s) and "
                         f"{hi:g} ({g_hi:.4g} 1/s); widen the bracket")
    for _ in range(max_iter):
        if hi - lo <= tol:
            break
        mid = 0.5 * (lo + hi)
        g_mid = float(growth_rate_of(mid))
        if np.sign(g_mid) == np.sign(g_lo):
            lo, g_lo = mid, g_mid
        else:
            hi = mid
    return 0.5 * (lo + hi), (lo, hi)
