r"""The fixed step sequence of a crossing, in the front contact's position.

The window is the one of :func:`~maglev_jax.solvers.adaptive.simulate`, taken
from :class:`~maglev_jax.model.coupling.CoupledSystem` at unit speed (so its
times are front-contact positions ``x = V t``): from ``x = 0`` until the last
contact leaves (``crossing_time``), plus ``tail_s`` of free vibration. Every
instant at which a contact enters or leaves the beam (``jump_times``, where
``φ'`` jumps) is a step boundary, and which contacts are on the beam during a
step is ``on_guideway`` at its midpoint.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..._checks import check_positive, is_concrete
from ..._eval import concrete_program
from ...model.coupling import CoupledSystem
from ...model.levitation import require_linear
from ...model.vehicle import assemble
from ..resolution import beam_frequency_max, wavelength_step
from .tableaus import TABLEAUS

__all__ = ["StepPlan", "step_plan", "default_dx", "linear_vehicle", "A_STABLE_STEPS_PER_WAVELENGTH"]

_DEFAULT_THETA = 0.35  # ω_max Δt at the default step

A_STABLE_STEPS_PER_WAVELENGTH = 40
"""Default steps per wavelength of the highest mode shape for an A-stable method."""


def linear_vehicle(vehicle):
    """The assembled vehicle, refused unless its levitation law is linear (the
    fast engine steps the linear rows of :func:`~maglev_jax.model.coupling.accel_rows`).

    Arguments:
        vehicle: a vehicle model or assembled system.

    Returns:
        The :class:`~maglev_jax.model.vehicle.VehicleSystem`.

    Raises:
        NonlinearVehicleError: for a nonlinear levitation law.
    """
    return require_linear(assemble(vehicle), "the fast engine",
                          'the adaptive solver (maglev_jax.simulate, engine="diffrax")')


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
        """Length of the free-vibration tail (s).

        Arguments:
            speed: the run's speed ``V`` (m/s).
            tail_s: the requested tail (s).

        Returns:
            ``tail_s``, or for a uniform plan ``n_tail h / V`` (``tail_s`` rounded
            to whole steps at ``max_speed``); 0 without tail steps.
        """
        if self.uniform_h is None or not self.n_tail:
            return tail_s if self.n_tail else 0.0
        return self.n_tail * self.uniform_h / speed

    def _key(self):
        return (self.x.shape, self.x.tobytes(), self.on.shape, self.on.tobytes(), int(self.n_tail),
                np.asarray(self.offsets, float).tobytes(), float(self.total_length), self.max_speed, self.uniform_h)

    def __eq__(self, other):
        """Equal plans (the same numbers) are one static configuration: a jitted
        function keyed on a plan compiles once for all of them."""
        return isinstance(other, StepPlan) and self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    @property
    def n_steps(self) -> int:
        """Steps of the crossing and the tail, ``K + n_tail``."""
        return int(self.x.shape[0] - 1 + self.n_tail)


@concrete_program
def _window(guideway, vehicle):
    """The window's geometry at unit speed (its times are front-contact positions),
    by one compiled program on concrete values: guideway length, contact offsets,
    crossing length and the positions where a contact enters or leaves the beam
    (:class:`~maglev_jax.model.coupling.CoupledSystem`)."""
    veh = linear_vehicle(vehicle)
    unit = CoupledSystem(guideway, veh, 1.0)
    return guideway.total_length(), veh.offsets, unit.crossing_time(), unit.jump_times()


@concrete_program
def _on_beam(guideway, vehicle, x):
    """Which contacts are on the beam with the front contact at ``x`` (m), ``(K, 1)``."""
    return CoupledSystem(guideway, linear_vehicle(vehicle), 1.0).on_guideway(x)


def _geometry(guideway, vehicle):
    """Total guideway length, contact offsets, crossing length and jump positions
    (concrete numbers: they fix the step plan; evaluated even inside ``jax.jit``
    when they are constants)."""
    total, d, end, jumps = _window(guideway, vehicle)
    if not is_concrete((total, d, end, jumps)):
        raise ValueError("the fast engine needs concrete span lengths and contact offsets (they fix the step plan); "
                         "close over the guideway and vehicle geometry instead of tracing it")
    return float(total), np.asarray(d, float), float(end), np.asarray(jumps, float)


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


def _crossing_nodes(guideway, vehicle, end, jumps, dx):
    """Step nodes from 0 to the crossing length with every contact entry and exit a
    node; each stretch between them cut into ``ceil(length/dx)`` equal steps.

    Arguments:
        guideway, vehicle: the system.
        end: crossing length (m).
        jumps: front-contact positions of every contact entry and exit (m).
        dx: largest step (m).

    Returns:
        ``(x, on)``: the nodes ``(K + 1,)`` and the on-beam mask per step ``(K, n_c)``.
    """
    cuts = np.unique(np.clip(np.concatenate([[0.0, end], jumps]), 0.0, end))
    keep = np.concatenate([[True], np.diff(cuts) > 1e-9 * max(end, 1.0)])
    cuts = cuts[keep]
    cuts[-1] = end
    nodes = [np.array([0.0])]
    for a, b in zip(cuts[:-1], cuts[1:]):
        n = max(1, int(math.ceil((b - a) / dx * (1 - 1e-12))))
        nodes.append(a + (b - a) * np.arange(1, n + 1) / n)
    x = np.concatenate(nodes)
    on = np.asarray(_on_beam(guideway, vehicle, 0.5 * (x[:-1] + x[1:])[:, None]))
    return x, on


def step_plan(guideway, vehicle, dx: float, *, tail_s: float = 0.5, max_speed: float | None = None,
              uniform: bool | None = None, tail_dx: float | None = None) -> StepPlan:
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
        vehicle: a vehicle model or assembled system, with a linear levitation law.
        dx: largest step in position (m), > 0.
        tail_s: free-vibration tail (s), >= 0; concrete.
        max_speed: the largest speed the plan serves (m/s); sets the tail's step
            count. Needed when ``tail_s > 0``.
        uniform: ``True`` to require a uniform plan (an error if the geometry has
            no common step), ``False`` to never use one, ``None`` (default) for a
            uniform plan where the geometry allows.
        tail_dx: the tail's largest step in position at ``max_speed`` (m; default
            ``dx``), for a plan that is not uniform: the tail, free vibration with no
            contact on the beam, can take longer steps than the crossing.

    Returns:
        A :class:`StepPlan`.

    Raises:
        NonlinearVehicleError: for a nonlinear levitation law.
    """
    check_positive("engine.dx", dx)
    check_positive("simulation.tail_s", tail_s, allow_zero=True)
    total, d, end, jumps = _geometry(guideway, vehicle)
    h_u = None if uniform is False else _uniform_step(total, d, dx)
    if uniform and h_u is None:
        raise ValueError("step_plan: the guideway length and contact offsets have no common step <= dx "
                         f"(dx = {dx:g} m); use uniform=None or False")
    if h_u is not None:
        dx = h_u
    x, on = _crossing_nodes(guideway, vehicle, end, jumps, dx)
    if tail_s > 0:
        if max_speed is None:
            raise ValueError("step_plan: pass max_speed when tail_s > 0 (it sets the tail's step count)")
        check_positive("simulation.speed", max_speed)
        if h_u is not None:
            n_tail = max(1, int(round(float(max_speed) * float(tail_s) / h_u)))
        else:
            tdx = dx if tail_dx is None else float(check_positive("engine.tail_dx", tail_dx))
            n_tail = max(1, int(math.ceil(float(max_speed) * float(tail_s) / tdx * (1 - 1e-12))))
    else:
        n_tail = 0
    if h_u is not None:
        x = h_u * np.round(x / h_u)  # exact multiples of h
    return StepPlan(x=x, on=on, n_tail=n_tail, offsets=d, total_length=total,
                    max_speed=None if max_speed is None else float(max_speed), uniform_h=h_u)


@concrete_program
def _wavenumbers(guideway):
    return guideway.wavenumbers()


def default_dx(guideway, speed, irregularity=None, theta: float = _DEFAULT_THETA, method: str = "gl6", *,
               wavelength_min=None) -> float:
    """Default position step.

    For an explicit method (``rk4``, ``rk6``): ``ω_max Δt ≤ θ`` for the highest
    beam mode at ``speed`` (its stability and accuracy need it). For the
    A-stable ``gl6``, whose step the highest mode does not limit: the step
    resolves what the contacts sweep over, 40 steps per wavelength
    ``2π/λ_max`` of the highest mode shape (``λ_max`` its wavenumber), so the
    step shrinks only linearly with the mode number instead of quadratically.
    Either way, for a sampled profile, no longer than its sample spacing, and
    with ``wavelength_min`` no longer than
    :func:`~maglev_jax.solvers.resolution.wavelength_step` (``λ_min/10``, what the
    Monte Carlo runner passes for a rough profile).

    Arguments:
        guideway: the guideway (concrete parameters).
        speed: the lowest speed the plan serves (m/s), concrete.
        irregularity: the profile (its sample spacing bounds the step), or ``None``.
        theta: ``ω_max Δt`` at the chosen step of an explicit method (default 0.35:
            peak deflection within 1e-6 of a tight adaptive solution with the
            sixth-order method, measured on the paper's case).
        method: the integration method the step is for.
        wavelength_min: the shortest roughness wavelength to resolve (m), or ``None``.

    Returns:
        ``dx`` (m).
    """
    check_positive("simulation.speed", speed)
    w_max = beam_frequency_max(guideway)
    if w_max is None:
        raise ValueError("default_dx needs a concrete guideway; pass dx or a step plan")
    if method in TABLEAUS and TABLEAUS[method].implicit and w_max > 0:
        k_max = float(np.max(np.asarray(_wavenumbers(guideway), float)))
        dx = 2 * np.pi / k_max / A_STABLE_STEPS_PER_WAVELENGTH
    else:
        dx = float(speed) * theta / w_max if w_max > 0 else float(speed) * 1e-3
    spacing = getattr(irregularity, "dx", None)
    if spacing is not None and is_concrete(spacing) and np.ndim(spacing) == 0:
        dx = min(dx, float(spacing))
    if wavelength_min is not None:
        dx = min(dx, wavelength_step(float(wavelength_min)))
    return dx
