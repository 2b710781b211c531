r"""Warnings for a model or solver too coarse for the speed.

A run with too few modes, too long a fixed step or too few saved instants
still finishes and gives finite numbers, just wrong ones. :func:`check_resolution`
compares the discretisation with the time scales of the problem and issues a
:class:`ResolutionWarning` (one per failed criterion, each saying what to
change). :func:`~maglev_jax.solvers.adaptive.simulate` calls it on concrete inputs, and
:func:`~maglev_jax.studies.sweep.speed_sweep` and
:func:`~maglev_jax.studies.montecarlo.run_study` once for their fastest speed (every
criterion below gets worse as the speed grows). Under ``jax.jit``/``vmap`` the
inputs are tracers and nothing is checked.

Time scales, with ``V`` the speed:

* ``ω_max``: the highest natural frequency of the model, the largest of the
  beam's ``ω_N`` (highest retained mode) and the vehicle's largest
  ``|eig(A)|`` on rigid support (:func:`~maglev_jax.model.vehicle.state_space`);
* ``Ω_load = π V / L_min``: the driving frequency of a load crossing the
  shortest span ``L_min`` (half a sine over the span);
* ``λ_min``: the shortest roughness wavelength: the PSD's ``wavelength_min``
  in a Monte Carlo study; for a profile, ``2π / max |Ω_k|`` of a
  :class:`~maglev_jax.model.irregularity.CosineSum`, the band's ``wavelength_min``
  recorded on a sampled spectral profile, or else twice the grid spacing
  (the shortest wave the grid carries) of a sampled profile;
* ``Δt_save = t_end / (n_save − 1)``: the spacing of the saved instants, at
  which accelerations, peaks, RMS values and the ride index are evaluated.

Criteria (each failure is one warning):

1. modes: ``ω_N >= 2 Ω_load`` (a beam whose highest retained mode lies below
   twice the crossing frequency misses the quasi-static shape of the
   deflection);
2. fixed step (``solver.dt`` set): ``ω_max dt <= 2π/10`` (at least 10 steps per
   period of the fastest mode) and ``V dt <= λ_min/10`` (at least 10 steps
   while the vehicle travels the shortest wavelength); adaptive steps
   control their own error and are not checked;
3. saved instants: ``ω_max Δt_save <= π`` (the fastest mode below the Nyquist
   frequency of the saved instants) and ``V Δt_save <= λ_min/2`` (at least two
   saved instants per shortest wavelength: otherwise the body and frame
   accelerations alias).

The fast engine (:mod:`maglev_jax.solvers.fast`) takes the same policy for its
step in position: :func:`wavelength_step` (criterion 2) bounds the Monte Carlo
runner's step, and :func:`beam_frequency_max` gives the ``ω_N`` of its
stability check.

Not checked: the beam response to roughness wavelengths whose passing
frequency ``2π V / λ`` exceeds ``ω_N`` (the primary suspension filters it from
the car body, and the mode count is usually chosen for the deflection).
"""

from __future__ import annotations

import math
import warnings

import jax
import numpy as np

from .._checks import is_concrete
from .._eval import concrete_program, top_level
from ..model.coupling import CoupledSystem
from ..model.irregularity import CosineSum, HermiteProfile, LinearProfile
from ..model.vehicle import assemble
from .options import SolverConfig

__all__ = ["ResolutionWarning", "beam_frequency_max", "check_resolution", "resolution_issues", "shortest_wavelength",
           "wavelength_step"]

STEPS_PER_PERIOD = 10
"""Fixed steps per period of the fastest mode (criterion 2)."""
STEPS_PER_WAVELENGTH = 10
"""Fixed steps per shortest roughness wavelength (criterion 2)."""
SAVES_PER_WAVELENGTH = 2
"""Saved instants per shortest roughness wavelength (criterion 3)."""
MODE_MARGIN = 2.0
"""Highest retained mode over the crossing frequency ``π V / L_min`` (criterion 1)."""


class ResolutionWarning(UserWarning):
    """The mode count, the fixed time step or the saved instants are too coarse
    for the speed (see :mod:`maglev_jax.solvers.resolution` for the criteria)."""


@concrete_program
def _frequencies(guideway):
    return guideway.frequencies()


def beam_frequency_max(guideway) -> float | None:
    """Highest natural frequency ``ω_N`` of the retained beam modes (rad/s).

    Arguments:
        guideway: the guideway.

    Returns:
        ``ω_N``; 0 for a guideway without modes; ``None`` when the frequencies
        are traced (nothing can be checked then).
    """
    omega = _frequencies(guideway)
    if not is_concrete(omega):
        return None
    omega = np.asarray(omega, float)
    return float(np.max(omega)) if omega.size else 0.0


def wavelength_step(wavelength_min) -> float:
    """Longest step in position that resolves the shortest roughness wavelength
    (criterion 2): ``λ_min / STEPS_PER_WAVELENGTH`` (m).

    Arguments:
        wavelength_min: ``λ_min`` (m).

    Returns:
        The step (m).
    """
    return wavelength_min / STEPS_PER_WAVELENGTH


def shortest_wavelength(irregularity) -> float | None:
    """Shortest wavelength (m) an irregularity carries, or ``None`` (smooth or unknown).

    A :class:`~maglev_jax.model.irregularity.CosineSum` gives ``2π / max |Ω_k|``; a
    sampled spectral profile the band's shortest wavelength it records (at least
    twice its grid spacing); any other sampled profile (``HermiteProfile``/
    ``LinearProfile``) twice its grid spacing.
    """
    if irregularity is None or not is_concrete(irregularity):
        return None
    if isinstance(irregularity, CosineSum):
        om = np.abs(np.asarray(irregularity.wavenumbers, float))
        om = om[np.asarray(irregularity.amplitudes, float).reshape(om.shape) != 0] if om.size else om
        return 2 * math.pi / float(np.max(om)) if om.size and np.max(om) > 0 else None
    if isinstance(irregularity, HermiteProfile) and irregularity.wavelength_min is not None:
        # a band-limited profile: its own shortest wave, or the grid's where that is coarser
        return max(float(irregularity.wavelength_min), 2.0 * float(np.max(np.asarray(irregularity.dx, float))))
    if isinstance(irregularity, (HermiteProfile, LinearProfile)):
        return 2.0 * float(np.max(np.asarray(irregularity.dx, float)))
    return None


def resolution_issues(guideway, vehicle, speed, *, solver=None, tail_s=0.5, irregularity=None,
                      wavelength_min=None) -> list[str]:
    """The criteria of the module docstring that fail, as messages.

    Arguments:
        guideway, vehicle, speed, solver, tail_s, irregularity: as
            :func:`~maglev_jax.solvers.adaptive.simulate` (concrete values; anything traced
            returns ``[]``).
        wavelength_min: shortest roughness wavelength (m); default from
            ``irregularity`` (:func:`shortest_wavelength`).

    Returns:
        List of messages (empty when everything is fine).
    """
    solver = SolverConfig() if solver is None else solver
    if not is_concrete((guideway, vehicle, speed, tail_s, irregularity, wavelength_min)):
        return []
    if top_level():  # the model's numbers by one compiled program (_numbers)
        return _issues(guideway, vehicle, speed, solver, tail_s, irregularity, wavelength_min)
    # concrete inputs closed over by a jitted function: evaluate now, not staged
    with jax.ensure_compile_time_eval():
        return _issues(guideway, vehicle, speed, solver, tail_s, irregularity, wavelength_min)


@concrete_program
def _numbers(guideway, vehicle):
    """The model's numbers the criteria read, computed by one compiled program (on
    concrete values; not some sixty array operations compiled one by one).

    Returns:
        ``(ω, spans, crossing, rigid)``: the beam's frequencies (rad/s), the span
        lengths (m), the crossing length (m: the crossing time at unit speed) and
        the vehicle's rigid-track ``(M, C, K)`` (a nonlinear law by its
        small-signal law; ``None`` without DOFs).
    """
    veh = assemble(vehicle)
    rigid = veh.linearized().rigid_track_matrices() if veh.has_dofs else None
    crossing = CoupledSystem(guideway, veh, 1.0).crossing_time()
    return guideway.frequencies(), guideway.span_lengths(), crossing, rigid


def _vehicle_frequency_max(rigid) -> float:
    """Largest ``|λ|`` of the vehicle's state matrix on rigid track (rad/s), the
    ``A`` of :func:`~maglev_jax.model.vehicle.state_space`, in numpy.

    Arguments:
        rigid: the rigid-track ``(M, C, K)`` of the vehicle (with DOFs).

    Returns:
        ``max |eig(A)|``, ``A = [[0, I], [−M⁻¹K, −M⁻¹C]]``.
    """
    M, C, K = (np.asarray(a, float) for a in rigid)
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def _issues(guideway, vehicle, speed, solver, tail_s, irregularity, wavelength_min):
    V = float(np.max(np.asarray(speed, float)))
    omega, spans, crossing, rigid = jax.device_get(_numbers(guideway, vehicle))
    omega_beam = float(np.max(omega)) if np.size(omega) else 0.0
    omega_veh = 0.0 if rigid is None else _vehicle_frequency_max(rigid)
    omega_max = max(omega_beam, omega_veh)
    lam = wavelength_min if wavelength_min is not None else shortest_wavelength(irregularity)
    lam = None if lam is None else float(lam)
    t_end = float(crossing) / V + float(tail_s)
    dt_save = t_end / (solver.n_save - 1)
    issues = []

    if guideway.n_modes:
        L_min = float(np.min(spans))
        omega_load = math.pi * V / L_min
        if omega_beam < MODE_MARGIN * omega_load:
            issues.append(
                f"guideway.n_modes = {guideway.n_modes} is too few for V = {V:g} m/s: the highest mode "
                f"({omega_beam / (2 * math.pi):.4g} Hz) is below {MODE_MARGIN:g}x the crossing frequency "
                f"pi V / L_min ({omega_load / (2 * math.pi):.4g} Hz); raise guideway.n_modes")
    if solver.dt is not None:
        dt = float(solver.dt)
        if omega_max * dt > 2 * math.pi / STEPS_PER_PERIOD:
            issues.append(
                f"solver.dt = {dt:.3g} s gives {2 * math.pi / (omega_max * dt):.3g} steps per period of the "
                f"fastest mode ({omega_max / (2 * math.pi):.4g} Hz); use dt <= "
                f"{2 * math.pi / (STEPS_PER_PERIOD * omega_max):.3g} s or adaptive steps")
        if lam is not None and V * dt > wavelength_step(lam):
            issues.append(
                f"solver.dt = {dt:.3g} s gives {lam / (V * dt):.3g} steps per shortest roughness wavelength "
                f"({lam:.4g} m) at V = {V:g} m/s; use dt <= {lam / (STEPS_PER_WAVELENGTH * V):.3g} s")
    if omega_max * dt_save > math.pi:
        issues.append(
            f"simulation.n_save = {solver.n_save} saved instants ({dt_save:.3g} s apart) alias the fastest mode "
            f"({omega_max / (2 * math.pi):.4g} Hz); use n_save >= {math.ceil(t_end * omega_max / math.pi) + 1}")
    if lam is not None and V * dt_save > lam / SAVES_PER_WAVELENGTH:
        issues.append(
            f"simulation.n_save = {solver.n_save} saved instants are {V * dt_save:.3g} m of travel apart at "
            f"V = {V:g} m/s, more than half the shortest roughness wavelength ({lam:.4g} m): accelerations "
            f"alias; use n_save >= {math.ceil(SAVES_PER_WAVELENGTH * V * t_end / lam) + 1}")
    return issues


def check_resolution(guideway, vehicle, speed, *, solver=None, tail_s=0.5, irregularity=None,
                     wavelength_min=None, stacklevel: int = 2) -> list[str]:
    """Warn (:class:`ResolutionWarning`) for every failed criterion of
    :func:`resolution_issues`; same arguments.

    Returns:
        The messages warned.
    """
    issues = resolution_issues(guideway, vehicle, speed, solver=solver, tail_s=tail_s,
                               irregularity=irregularity, wavelength_min=wavelength_min)
    for msg in issues:
        warnings.warn(msg, ResolutionWarning, stacklevel=stacklevel + 1)
    return issues
