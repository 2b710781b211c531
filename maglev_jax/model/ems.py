r"""Controlled electromagnetic levitation (EMS), MODEL.md section 8.

Each levitation frame hangs on an electromagnet under the guideway. With the
conventions of MODEL.md section 1 (down positive) and the air-gap variation
``e = z − y − s`` of the coupling, frame ``i`` has

* the **gap** ``δ = δ₀ + e``, its rate ``δ̇ = ė`` (the coupling's total derivative);
* the **magnet force** (attraction) ``F_m = C_e i²/δ²``, ``C_e = μ₀ N² A_p / 4``;
  the law returns ``ΔF = F_m − W`` (``W`` the frame's static load), exactly where
  the linear law has ``F``: the frame feels ``−ΔF``, the guideway ``W + ΔF``;
* the **coil**, inductance ``L_e(δ) = 2 C_e/δ``, voltage ``u = R i + d(L_e i)/dt``
  driven by a current loop of gain ``k_I`` with resistance feed-forward
  ``u = R i + k_I (i_ref − i)``:

      di/dt = (k_I / L_e(δ)) (i_ref − i) + (i/δ) δ̇,                   (8.1)

  or an **ideal** loop (``k_I → ∞``), ``i = i_ref``;
* the **PD gap controller** ``i_ref = i₀ + k_P (δ − δ₀) + k_D σ`` with ``σ = ż``
  (``derivative="absolute"``, the magnet's absolute velocity) or ``σ = δ̇``
  (``derivative="gap"``), limited to ``[0, i_max]`` where ``current_max`` is given;
  ``i₀ = δ₀ √(W/C_e)`` is the equilibrium current.

The internal state of a finite loop is the current deviation ``ĩ = i − i₀`` per
frame (zero at static equilibrium, like every other state). Linearised at
equilibrium ``ΔF ≈ F_i ĩ − F_δ e`` with ``F_i = 2W/i₀``, ``F_δ = 2W/δ₀``: with
gap-rate feedback and an ideal loop the law is the paper's linear primary with
``k_p = F_i k_P − F_δ``, ``c_p = F_i k_D`` (:func:`equivalent_gains` inverts it).

**Contact.** ``δ ≤ δ_min`` (``gap_min``) means the magnet strikes the guideway. The
runs report it (:func:`~maglev_jax.outputs.response.contact_events`); the force is
evaluated at ``max(δ, δ_floor)``, ``δ_floor = max(δ_min, δ₀/20)``, so that a run
through a contact stays finite (its histories after the contact time are not
physical), never a silent NaN. The fixed-step engine stops a run at its first contact
(:meth:`EMSLevitation.in_contact`; :func:`~maglev_jax.solvers.fast.nonlinear.run_fixed_step`).
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_positive, is_concrete
from .levitation import AbstractLevitation, LinearPrimary

__all__ = ["EMSLevitation", "MU0", "DERIVATIVES", "magnet_coefficient", "equilibrium_current",
           "force_sensitivities", "equivalent_gains", "equivalent_linear"]

MU0 = 4.0e-7 * np.pi
"""Vacuum permeability μ₀ (H/m), MODEL.md section 8."""

DERIVATIVES = ("absolute", "gap")
"""What the controller's derivative term feeds back: the magnet's absolute velocity
``ż`` or the gap rate ``δ̇``."""

GAP_FLOOR_FRACTION = 0.05
"""``δ_floor = max(δ_min, GAP_FLOOR_FRACTION · δ₀)``: where the force is held when the gap closes."""


def magnet_coefficient(turns, pole_area):
    """``C_e = μ₀ N² A_p / 4`` (N m²/A²): ``F_m = C_e i²/δ²``."""
    return MU0 * jnp.asarray(turns, float) ** 2 * jnp.asarray(pole_area, float) / 4.0


def equilibrium_current(weights, turns, pole_area, nominal_gap):
    """``i₀ = δ₀ √(W / C_e)`` (A): the current that carries the static load ``W`` at the nominal gap."""
    return jnp.asarray(nominal_gap, float) * jnp.sqrt(jnp.asarray(weights, float)
                                                      / magnet_coefficient(turns, pole_area))


def force_sensitivities(weights, turns, pole_area, nominal_gap):
    """``(F_i, F_δ) = (2W/i₀, 2W/δ₀)``: ``ΔF ≈ F_i ĩ − F_δ e`` at equilibrium (N/A, N/m)."""
    W = jnp.asarray(weights, float)
    i0 = equilibrium_current(W, turns, pole_area, nominal_gap)
    return 2.0 * W / i0, 2.0 * W / jnp.asarray(nominal_gap, float)


def equivalent_gains(kp, cp, weights, turns=270.0, pole_area=0.115, nominal_gap=0.010):
    """Gap-controller gains whose small-signal magnet equals a linear primary ``(k_p, c_p)``.

    With gap-rate feedback and an ideal current loop, ``k_p = F_i k_P − F_δ`` and
    ``c_p = F_i k_D`` (MODEL.md section 8), so ``k_P = (k_p + F_δ)/F_i``, ``k_D = c_p/F_i``.

    Arguments:
        kp, cp: linear primary stiffness (N/m) and damping (N s/m) per frame.
        weights: static load per frame ``W`` (N).
        turns, pole_area, nominal_gap: the magnet (N, A_p in m², δ₀ in m).

    Returns:
        ``(gap_gain, velocity_gain)``: ``k_P`` (A/m) and ``k_D`` (A s/m).
    """
    Fi, Fd = force_sensitivities(weights, turns, pole_area, nominal_gap)
    return (jnp.asarray(kp, float) + Fd) / Fi, jnp.asarray(cp, float) / Fi


class EMSLevitation(AbstractLevitation):
    """The electromagnet, its coil and PD gap controller, one per contact (module docstring).

    Every field is a scalar (all frames alike) or one value per frame.

    Fields:
        turns: coil turns ``N`` (> 0).
        pole_area: pole area ``A_p`` (m², > 0).
        nominal_gap: ``δ₀`` (m, > 0).
        gap_gain: ``k_P`` (A/m).
        velocity_gain: ``k_D`` (A s/m).
        current_gain: ``k_I`` (V/A, > 0); ignored with ``ideal=True``.
        gap_min: ``δ_min`` (m, in ``[0, δ₀)``): contact at or below it.
        current_max: ``i_max`` (A, > 0), or ``None``: no limit.
        loads: static load per frame ``W`` (N); set by the vehicle's assembly
            (:meth:`bind`), ``None`` before.
        derivative: static, ``"absolute"`` or ``"gap"`` (:data:`DERIVATIVES`).
        ideal: static, ``True`` for an ideal current loop (``i = i_ref``, no coil state).
    """

    turns: jax.Array
    pole_area: jax.Array
    nominal_gap: jax.Array
    gap_gain: jax.Array
    velocity_gain: jax.Array
    current_gain: jax.Array
    gap_min: jax.Array
    current_max: jax.Array | None
    loads: jax.Array | None
    derivative: str = eqx.field(static=True)
    ideal: bool = eqx.field(static=True)
    is_linear: ClassVar[bool] = False

    def __init__(self, turns=270.0, pole_area=0.115, nominal_gap=0.010, gap_gain=5500.0, velocity_gain=50.0,
                 current_gain=65.0, *, derivative="absolute", ideal=False, gap_min=0.0, current_max=None,
                 loads=None):
        if derivative not in DERIVATIVES:
            raise ValueError(f"levitation.derivative must be one of {', '.join(DERIVATIVES)}, got {derivative!r}")
        self.derivative = derivative
        self.ideal = bool(ideal)
        for name, v in (("turns", turns), ("pole_area", pole_area), ("nominal_gap", nominal_gap)):
            check_positive(f"levitation.{name}", v)
        if not self.ideal:
            check_positive("levitation.current_gain", current_gain)
        check_positive("levitation.gap_min", gap_min, allow_zero=True)
        if current_max is not None:
            check_positive("levitation.current_max", current_max)
        if is_concrete((gap_min, nominal_gap)) and np.any(np.asarray(gap_min) >= np.asarray(nominal_gap)):
            raise ValueError(f"levitation.gap_min must be in [0, levitation.nominal_gap) = [0, "
                             f"{float(np.min(nominal_gap)):.6g}) m, got {np.asarray(gap_min)}")
        self.turns = jnp.asarray(turns, float)
        self.pole_area = jnp.asarray(pole_area, float)
        self.nominal_gap = jnp.asarray(nominal_gap, float)
        self.gap_gain = jnp.asarray(gap_gain, float)
        self.velocity_gain = jnp.asarray(velocity_gain, float)
        self.current_gain = jnp.asarray(current_gain if current_gain is not None else 0.0, float)
        self.gap_min = jnp.asarray(gap_min, float)
        self.current_max = None if current_max is None else jnp.asarray(current_max, float)
        self.loads = None if loads is None else jnp.asarray(loads, float)

    # -- magnet ------------------------------------------------------------
    @property
    def coefficient(self):
        """``C_e = μ₀ N² A_p / 4`` (N m²/A²)."""
        return magnet_coefficient(self.turns, self.pole_area)

    def bind(self, weights):
        return eqx.tree_at(lambda m: m.loads, self, jnp.asarray(weights, float), is_leaf=lambda x: x is None)

    def _loads(self):
        if self.loads is None:
            raise ValueError("EMSLevitation has no static loads: assemble it with a vehicle (levitation=...) "
                             "or call bind(weights)")
        return self.loads

    def equilibrium_current(self):
        """``i₀ = δ₀ √(W/C_e)`` per frame (A)."""
        return equilibrium_current(self._loads(), self.turns, self.pole_area, self.nominal_gap)

    def gap(self, gap_variation):
        """Absolute gap ``δ = δ₀ + e`` (m)."""
        return self.nominal_gap + gap_variation

    def in_contact(self, gap_variation):
        """``δ₀ + e ≤ δ_min`` per frame: the magnet touches the guideway."""
        return self.gap(gap_variation) <= self.gap_min

    def inductance(self, gap):
        """``L_e(δ) = 2 C_e / δ`` (H) at absolute gap ``δ``."""
        return 2.0 * self.coefficient / gap

    def _floor(self):
        return jnp.maximum(self.gap_min, GAP_FLOOR_FRACTION * self.nominal_gap)

    # -- controller --------------------------------------------------------
    def reference_current(self, gap, gap_rate, velocity):
        """``i_ref = i₀ + k_P e + k_D σ``, limited to ``[0, i_max]`` when a limit is given (A)."""
        sigma = velocity if self.derivative == "absolute" else gap_rate
        i_ref = self.equilibrium_current() + self.gap_gain * gap + self.velocity_gain * sigma
        if self.current_max is not None:
            i_ref = jnp.clip(i_ref, 0.0, self.current_max)
        return i_ref

    def current(self, state, gap, gap_rate, velocity):
        """Coil current (A): ``i₀ + ĩ`` for a finite loop, ``i_ref`` for an ideal one
        (or when ``state`` is ``None``: the quasi-static current)."""
        if self.ideal or state is None:
            return self.reference_current(gap, gap_rate, velocity)
        return self.equilibrium_current() + state

    # -- the law -----------------------------------------------------------
    def force(self, gap, gap_rate, velocity, state=None):
        i = self.current(state, gap, gap_rate, velocity)
        delta = jnp.maximum(self.gap(gap), self._floor())
        return self.coefficient * i**2 / delta**2 - self._loads()

    def state_size(self, n_contacts: int) -> int:
        return 0 if self.ideal else n_contacts

    def state_rate(self, state, gap, gap_rate, velocity):
        """Eq. (8.1): ``dĩ/dt = (k_I/L_e(δ)) (i_ref − i) + (i/δ) δ̇``."""
        if self.ideal:
            return state
        i = self.equilibrium_current() + state
        delta = jnp.maximum(self.gap(gap), self._floor())
        i_ref = self.reference_current(gap, gap_rate, velocity)
        return self.current_gain / self.inductance(delta) * (i_ref - i) + i / delta * gap_rate

    def outputs(self, state, gap, gap_rate, velocity) -> dict:
        return {"current": self.current(state, gap, gap_rate, velocity), "gap": self.gap(gap)}

    def linearized(self, n_contacts: int) -> LinearPrimary:
        """The ideal-loop small-signal law ``k = F_i k_P − F_δ``, ``c = F_i k_D`` (the
        absolute-velocity feedback folded into the damping)."""
        Fi, Fd = force_sensitivities(self._loads(), self.turns, self.pole_area, self.nominal_gap)
        shape = (n_contacts,)
        return LinearPrimary(jnp.broadcast_to(Fi * self.gap_gain - Fd, shape),
                             jnp.broadcast_to(Fi * self.velocity_gain, shape))


def equivalent_linear(kp, cp, weights, *, turns=270.0, pole_area=0.115, nominal_gap=0.010, **kwargs):
    """An :class:`EMSLevitation` with gap-rate feedback whose small-signal law is ``(k_p, c_p)``
    (ideal loop unless ``current_gain`` is given in ``kwargs``; see :func:`equivalent_gains`)."""
    kP, kD = equivalent_gains(kp, cp, weights, turns, pole_area, nominal_gap)
    kwargs.setdefault("ideal", "current_gain" not in kwargs)
    kwargs.setdefault("derivative", "gap")
    return EMSLevitation(turns, pole_area, nominal_gap, kP, kD, kwargs.pop("current_gain", 65.0), **kwargs)
