"""simulate on concrete inputs runs one compiled program per structure
(maglev_jax/solvers/adaptive.py: _run_compiled): a second crossing with other numbers
compiles nothing and equals the crossing with every input traced; a model whose trace
needs concrete numbers runs operation by operation instead."""

import contextlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax._eval import compile_by_structure
from maglev_jax.solvers import adaptive

SOLVER = mj.SolverConfig(rtol=1e-9, atol=1e-13, n_save=801)


@contextlib.contextmanager
def compilations():
    """The XLA compilations made inside the block (names of the compile-time events)."""
    seen = []

    def listener(name, secs, **kwargs):
        if "backend_compile" in name:
            seen.append(name)

    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        yield seen
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)


def test_a_second_crossing_compiles_nothing_and_equals_the_traced_one():
    g = mj.paper_guideway(2, 4)
    first = mj.paper_car(suspension=mj.paper_suspension(ks=1.8e5, cs=2.2e4))
    mj.simulate(g, first, 100.0, solver=SOLVER)  # compiles the crossing of this structure
    car = mj.paper_car(suspension=mj.paper_suspension(ks=1.9e5, cs=2.3e4))
    with compilations() as seen:
        r = mj.simulate(g, car, 120.0, tail_s=0.3, solver=SOLVER)  # other speed, tail and suspension
    assert seen == [], seen  # a defect compiling the numbers in (or recompiling per call) fails here
    ref = jax.jit(lambda g, car, V, tail: mj.simulate(g, car, V, tail_s=tail, solver=SOLVER))(
        g, car, jnp.asarray(120.0), jnp.asarray(0.3))
    for name in ("t", "deflection", "Y", "car_body_accel"):
        np.testing.assert_allclose(getattr(r, name), getattr(ref, name), rtol=1e-12, atol=1e-18, err_msg=name)
    assert bool(r.success) and float(r.speed) == 120.0


def test_a_model_that_needs_values_runs_operation_by_operation(monkeypatch):
    """A trace that stops on a concrete-value error (a model reading a number in Python)
    falls back to the operation-by-operation run, with the same result; the structure is
    remembered, so the failing trace is not tried again."""
    # a light case (one span, two modes, two moving forces): the fallback runs operation by operation
    g, car = mj.paper_guideway(1, 2), mj.MovingForces([2e5, 2e5], [0.0, 6.0])
    want = mj.simulate(g, car, 110.0, solver=SOLVER)
    tries = []

    def needs_values(*args):
        tries.append(1)
        raise jax.errors.JAXTypeError("the model reads a number")

    # a fresh record of the structures that fell back, around a program that stops as such a model does
    monkeypatch.setattr(adaptive, "_compiled_run", compile_by_structure(needs_values, adaptive._run))
    scale = float(np.max(np.abs(np.asarray(want.deflection))))
    for _ in range(2):
        r = mj.simulate(g, car, 110.0, solver=SOLVER)
        # operation by operation: the same run within rounding (6e-18 m measured)
        np.testing.assert_allclose(r.deflection, want.deflection, rtol=0, atol=1e-12 * scale)
    assert len(tries) == 1 and len(adaptive._compiled_run.needs_values) == 1


def test_a_failed_crossing_still_raises():
    g, car = mj.paper_guideway(2, 4), mj.paper_car()
    with pytest.raises(mj.SolverError):
        mj.simulate(g, car, 100.0, solver=mj.SolverConfig(max_steps=5))
