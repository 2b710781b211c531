"""Solver options and the solver's error type, shared by every engine.

:class:`SolverConfig` is static configuration (kept out of the traced values);
:class:`SolverError` is raised when an integration does not reach the end of its window.
"""

from __future__ import annotations

import equinox as eqx

from .._checks import check_int, check_positive, check_range

__all__ = ["SOLVERS", "SolverConfig", "SolverError", "failure_message"]

SOLVERS = {"tsit5": "Tsit5", "dopri5": "Dopri5", "dopri8": "Dopri8"}
"""The adaptive methods: their names and diffrax's classes (imported where a run is
built: a command on the fast engine does not load diffrax)."""


class SolverConfig(eqx.Module):
    """Static solver settings.

    Fields:
        method: ``"tsit5"`` (default), ``"dopri5"`` or ``"dopri8"``.
        rtol, atol: tolerances of the adaptive PID step-size controller.
        max_steps: limit on accepted + rejected steps; reaching it is an error.
        n_save: number of equally spaced saved instants over the window.
        dtmax: optional largest step (s).
        dt: fixed step (s) instead of adaptive steps (``rtol``/``atol`` unused);
            each segment between jumps ends with a shorter step onto its end.
        adjoint: ``"reverse"`` (default, recursive checkpointing: ``jax.grad``)
            or ``"forward"`` (``diffrax.ForwardMode``: ``jax.jvp``/``jax.jacfwd``
            only; cheaper than reverse mode for a few parameters).
    """

    method: str = eqx.field(static=True, default="tsit5")
    rtol: float = eqx.field(static=True, default=1e-8)
    atol: float = eqx.field(static=True, default=1e-12)
    max_steps: int = eqx.field(static=True, default=200_000)
    n_save: int = eqx.field(static=True, default=2001)
    dtmax: float | None = eqx.field(static=True, default=None)
    dt: float | None = eqx.field(static=True, default=None)
    adjoint: str = eqx.field(static=True, default="reverse")

    def __check_init__(self):
        for name in ("method", "adjoint"):
            if not isinstance(getattr(self, name), str):
                raise TypeError(f"solver.{name} must be a string, got {getattr(self, name)!r}")
        if self.method not in SOLVERS:
            raise ValueError(f"solver.method must be one of {sorted(SOLVERS)}, got {self.method!r}")
        check_range("solver.rtol", self.rtol, 0.0, 1.0, low_open=True)
        check_positive("solver.atol", self.atol)
        check_int("solver.max_steps", self.max_steps, 1)
        check_int("solver.n_save", self.n_save, 3)
        if self.dtmax is not None:
            check_positive("solver.dtmax", self.dtmax)
        if self.dt is not None:
            check_positive("solver.dt", self.dt)
        if self.adjoint not in ("reverse", "forward"):
            raise ValueError(f"solver.adjoint must be 'reverse' or 'forward', got {self.adjoint!r}")


class SolverError(RuntimeError):
    """The integration did not reach the end of the window (step limit, step-size
    collapse or a non-finite state)."""


def failure_message(solver):
    return (f"the solver did not finish the window (max_steps = {solver.max_steps} reached, step size "
            f"collapsed or the state became non-finite); raise simulation max_steps, loosen rtol "
            f"(now {solver.rtol:g}) or check the parameters")


