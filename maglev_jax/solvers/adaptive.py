"""Integration of the coupled system with diffrax.

:func:`simulate` is a pure function of its array arguments: it can be wrapped
in ``jax.jit``, ``jax.vmap`` and ``jax.grad`` with respect to every physical
parameter of the guideway and the vehicle, the speed, the tail length and the
irregularity. Only :class:`SolverConfig`, the mode count and the model kinds are
static.

The time window runs from ``t = 0`` (front contact at ``x = 0``) until the last
contact leaves the guideway, plus ``tail_s`` of free vibration. The slope of the
mode shapes jumps when a contact enters or leaves the beam (``t = d_i/V`` and
``(L + d_i)/V``), so the window is integrated piecewise between those instants
(one ``lax.scan`` over the segments, each a ``diffeqsolve``): no step straddles
a discontinuity, each segment restarts the solver cleanly, and which contacts
are on the beam is decided once per segment rather than by rounding at the
support. Derivatives with respect to the speed flow through the segment
boundaries.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_positive, is_concrete
from .._eval import compile_by_structure
from .options import SOLVERS, SolverConfig, SolverError, failure_message
from ..model.coupling import CoupledSystem
from ..model.guideway import AbstractGuideway
from ..model.irregularity import Irregularity
from ..model.vehicle import AbstractVehicle, VehicleSystem
from ..outputs.response import Response, response_from_states
from .resolution import check_resolution

__all__ = ["SolverConfig", "SolverError", "ensure_success", "simulate", "window"]

def _integrate_segments(sys, bounds, ts, solver):
    """Integrate segment by segment between consecutive ``bounds``.

    Returns:
        ``(states at ts, segment index of each ts, accepted steps)``.
    """
    import diffrax  # here, not at import: a study on the fast engine never loads it

    n_seg = bounds.shape[0] - 1
    term = diffrax.ODETerm(sys.vector_field)
    method = getattr(diffrax, SOLVERS[solver.method])()
    if solver.dt is None:
        controller = diffrax.PIDController(rtol=solver.rtol, atol=solver.atol, dtmax=solver.dtmax)
        dt0 = None
    else:
        controller = diffrax.ConstantStepSize()
        dt0 = solver.dt
    adjoint = diffrax.RecursiveCheckpointAdjoint() if solver.adjoint == "reverse" else diffrax.ForwardMode()

    def segment(state, k):
        a, b = bounds[k], bounds[k + 1]
        on = sys.on_guideway(0.5 * (a + b))
        sol = diffrax.diffeqsolve(
            term, method, t0=a, t1=b, dt0=dt0, y0=state, args=on,
            saveat=diffrax.SaveAt(ts=jnp.clip(ts, a, b), t1=True),
            stepsize_controller=controller, max_steps=solver.max_steps, throw=False, adjoint=adjoint,
        )
        final = jax.tree_util.tree_map(lambda y: y[-1], sol.ys)
        saved = jax.tree_util.tree_map(lambda y: y[:-1], sol.ys)
        ok = sol.result == diffrax.RESULTS.successful
        return final, (saved, sol.stats["num_accepted_steps"], ok)

    _, (saved, steps, ok) = jax.lax.scan(segment, sys.initial_state(), jnp.arange(n_seg))
    # each saved instant is taken from the segment that contains it
    seg = jnp.clip(jnp.searchsorted(bounds[1:-1], ts, side="right"), 0, n_seg - 1)
    pick = jnp.arange(ts.shape[0])
    states = jax.tree_util.tree_map(lambda y: y[seg, pick], saved)
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(y)) for y in jax.tree_util.tree_leaves(states)]))
    return states, seg, jnp.sum(steps), jnp.all(ok) & finite


def window(guideway, vehicle, speed, tail_s=0.5):
    """End time of the default window: crossing time plus the free-vibration tail (s)."""
    sys = CoupledSystem(guideway, vehicle, speed)
    return sys.crossing_time() + tail_s


def _check_types(guideway, vehicle, irregularity, solver):
    if not isinstance(guideway, AbstractGuideway):
        raise TypeError(f"guideway must be a maglev_jax guideway (an AbstractGuideway such as ModalBeam or "
                        f"RigidGuideway), got "
                        f"{type(guideway).__name__}")
    if not isinstance(vehicle, (AbstractVehicle, VehicleSystem)):
        raise TypeError(f"vehicle must be a maglev_jax vehicle (an AbstractVehicle such as MaglevCar, SprungMass, "
                        f"MovingForces, or a VehicleSystem), got {type(vehicle).__name__}")
    if irregularity is not None and not isinstance(irregularity, Irregularity):
        raise TypeError(f"irregularity must be a maglev_jax Irregularity (or None), got {type(irregularity).__name__}")
    if not isinstance(solver, SolverConfig):
        raise TypeError(f"solver must be a SolverConfig (or None), got {type(solver).__name__}")


def _check_inputs(speed, tail_s, probes, guideway):
    check_positive("simulation.speed", speed)
    check_positive("simulation.tail_s", tail_s, allow_zero=True)
    if probes is not None and is_concrete((probes, guideway)):
        p = np.atleast_1d(np.asarray(probes, float))
        total = float(guideway.total_length())
        if p.ndim != 1 or not np.all(np.isfinite(p)) or np.any(p < 0) or np.any(p > total):
            raise ValueError(f"probes must lie on the guideway, in [0, {total:.6g}] m, got {p}")


def simulate(guideway, vehicle, speed, *, irregularity=None, tail_s=0.5, probes=None,
             solver: SolverConfig | None = None) -> Response:
    """Simulate the vehicle crossing the guideway at constant speed.

    Arguments:
        guideway: :class:`~maglev_jax.model.guideway.ModalBeam` or
            :class:`~maglev_jax.model.guideway.RigidGuideway`.
        vehicle: :class:`~maglev_jax.model.vehicle.MaglevCar`,
            :class:`~maglev_jax.model.vehicle.SprungMass`,
            :class:`~maglev_jax.model.vehicle.MovingForces` (or an assembled
            :class:`~maglev_jax.model.vehicle.VehicleSystem`).
        speed: ``V`` (m/s), > 0.
        irregularity: profile ``h(x)`` (an :class:`~maglev_jax.model.irregularity.Irregularity`);
            ``None`` for a smooth guideway.
        tail_s: free-vibration time after the last contact leaves (s), >= 0.
        probes: deflection probe positions (m); default each midspan.
        solver: :class:`SolverConfig` (default ``SolverConfig()``).

    Returns:
        :class:`~maglev_jax.outputs.response.Response`.

    Raises:
        ValueError, TypeError: bad input (the message names the parameter).
        SolverError: the solver failed (concrete inputs only; under ``jax.jit``
            read ``Response.success`` or call :func:`ensure_success`).

    Warns:
        ResolutionWarning: the mode count, fixed step or saved instants are too
            coarse for the speed (concrete inputs only; see
            :mod:`maglev_jax.solvers.resolution`).

    On concrete inputs the crossing runs as one compiled program per structure, with
    the Python floats among the inputs as its arguments: a second call with other
    numbers (speed, tail, suspension) reuses it (docs/performance.md).
    """
    solver = SolverConfig() if solver is None else solver
    _check_types(guideway, vehicle, irregularity, solver)
    _check_inputs(speed, tail_s, probes, guideway)
    probes = None if probes is None else jnp.atleast_1d(jnp.asarray(probes, float))
    if is_concrete((guideway, vehicle, speed, tail_s, irregularity, probes)):
        check_resolution(guideway, vehicle, speed, solver=solver, tail_s=tail_s, irregularity=irregularity,
                         stacklevel=2)
        resp = _run_compiled(guideway, vehicle, speed, irregularity, tail_s, probes, solver)
        if is_concrete(resp.success) and not bool(resp.success):  # (a tracer inside an outer jax.jit)
            raise SolverError(failure_message(solver))
        return resp
    return _run(guideway, vehicle, speed, irregularity, tail_s, probes, solver)


def _run(guideway, vehicle, speed, irregularity, tail_s, probes, solver):
    """The crossing of :func:`simulate` (inputs checked): MODEL.md section 5's system
    integrated segment by segment, then the response's outputs."""
    sys = CoupledSystem(guideway, vehicle, speed, irregularity)
    probes = guideway.midspans() if probes is None else probes
    t1 = sys.crossing_time() + tail_s
    ts = jnp.linspace(0.0, 1.0, solver.n_save) * t1
    bounds = jnp.concatenate([jnp.zeros(1), jnp.clip(sys.jump_times(), 0.0, t1), t1[None]])
    states, seg, n_steps, success = _integrate_segments(sys, bounds, ts, solver)
    on = jax.vmap(lambda k: sys.on_guideway(0.5 * (bounds[k] + bounds[k + 1])))(seg)
    return response_from_states(sys, ts, states, on, probes, n_steps, success)


def _run_compiled(guideway, vehicle, speed, irregularity, tail_s, probes, solver):
    """:func:`_run` on concrete inputs as one compiled program, cached by the inputs'
    structure, shapes and static fields, with their Python floats (the speed and the
    tail included) as arguments (:func:`~maglev_jax._eval.compile_by_structure`): a
    second crossing of the same kinds of guideway, vehicle and profile (another speed,
    suspension, tail or profile draw) runs the program already compiled, instead of
    tracing and compiling the segment scan and the outputs operation by operation. A
    model whose trace needs concrete numbers runs operation by operation."""
    return _compiled_run(guideway, vehicle, _number(speed), irregularity, _number(tail_s), probes, solver)


def _number(x):
    """A Python number (not a bool) as a float: an argument of the compiled crossing."""
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else x


_jitted_run = eqx.filter_jit(_run)
# _jitted_run looked up at each call (not bound here), so that it can be replaced as one object
_compiled_run = compile_by_structure(lambda *a: _jitted_run(*a), _run)


def ensure_success(response, solver: SolverConfig | None = None):
    """Raise :class:`SolverError` unless ``response.success`` holds for every run.

    Under ``jax.jit`` :func:`simulate` cannot raise; call this on the result
    (or read ``response.success``, one flag per run in a batch).
    """
    if not bool(jnp.all(response.success)):
        raise SolverError(failure_message(solver or SolverConfig()))
    return response
