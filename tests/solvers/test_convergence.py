"""Convergence of the paper-case peak deflection with mode count and solver tolerance."""

import functools
import warnings

import jax
import numpy as np
import pytest

import maglev_jax as mj

# the module fixture is computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("solvers_test_convergence")


def _solver(**fields):
    """A SolverConfig whose tolerances or step are the compiled program's inputs: the
    solver reads them as numbers only (diffrax's step-size controller), so one program
    serves every tolerance (step) of a method and mode count, with the results of the
    program compiled for each value (equal to the last bit, measured). The fields are
    static ones: equinox warns of an array there."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "A JAX array is being set as static")
        return mj.SolverConfig(**fields)


@functools.partial(jax.jit, static_argnames=("method", "speed"))
def _peak(g, rtol, method, speed):
    solver = _solver(method=method, rtol=rtol, atol=rtol * 1e-5)
    return mj.simulate(g, mj.paper_car(), speed, solver=solver).max_deflection()


@functools.partial(jax.jit, static_argnames="speed")
def _fixed_step_peak(g, dt, speed):
    return mj.simulate(g, mj.paper_car(), speed, solver=_solver(dt=dt)).max_deflection()


def peak(n_modes=10, rtol=1e-10, method="dopri8", speed=150.0):
    return np.asarray(_peak(mj.paper_guideway(2, n_modes), rtol, method, speed))


@pytest.fixture(scope="module")
def tight():
    """The tight solution (10 modes, dopri8 at rtol 1e-12) the tolerance, fixed-step and
    float32 tests compare with: computed once."""
    return peak(10, rtol=1e-12)


def test_convergence_with_mode_count():
    """Errors against 32 modes shrink as modes are added; 10 modes (the paper) is
    within 0.1 % of converged (measured 4e-4) for the midspan peaks."""
    ref = peak(32)
    errs = [np.max(np.abs(peak(n) - ref) / ref) for n in (2, 4, 8, 16)]
    assert errs == sorted(errs, reverse=True), errs
    assert errs[-1] < 2e-4  # measured: 8 modes 4.8e-4, 16 modes 1.4e-4
    assert np.max(np.abs(peak(10) - ref) / ref) < 1e-3


def test_convergence_with_solver_tolerance(tight):
    ref = tight
    errs = [np.max(np.abs(peak(10, rtol=r, method="tsit5") - ref) / ref) for r in (1e-4, 1e-6, 1e-8, 1e-10)]
    assert errs[-1] < 1e-8
    assert errs[-2] < 1e-6
    assert all(b < a for a, b in zip(errs, errs[1:])), errs


def test_fixed_step_convergence_order(tight):
    """Fixed-step Tsit5 (5th order): halving dt cuts the peak-deflection error by ≳ 2⁴."""
    ref = tight
    errs = []
    for dt in (2e-3, 1e-3, 5e-4):
        g = mj.paper_guideway(2, 10)
        errs.append(np.max(np.abs(np.asarray(_fixed_step_peak(g, dt, 150.0)) - ref) / ref))
    orders = np.log2(np.asarray(errs[:-1]) / np.asarray(errs[1:]))
    assert np.all(orders > 3.5), (errs, orders)
    assert errs[-1] < 1e-6


def test_float32_mode_accuracy(tight):
    """MAGLEV_JAX_X64=0 runs everything in float32; the peak deflection stays within 1e-5."""
    import os
    import subprocess
    import sys

    code = ("import jax, maglev_jax as mj; g = mj.paper_guideway(2, 10); "
            "r = jax.jit(lambda: mj.simulate(g, mj.paper_car(), 150.0, "
            "solver=mj.SolverConfig(rtol=1e-5, atol=1e-9)).max_deflection())(); "
            "print(r.dtype, *[float(v) for v in r])")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, MAGLEV_JAX_X64="0"))
    assert p.returncode == 0, p.stderr[-1000:]
    dtype, *vals = p.stdout.split()
    assert dtype == "float32"
    np.testing.assert_allclose(np.asarray(vals, float), tight, rtol=1e-5)
