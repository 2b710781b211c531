"""Extending the model from outside the package (docs/architecture.md walk-through):
a toy levitation law and a toy guideway, defined here, run through the public
solvers without touching maglev_jax.

Tolerances: a law that is the paper's spring–damper written out by hand gives
the paper law's response to 1e-12 (relative, same arithmetic up to rounding); the
same law declared nonlinear takes the general path (``−B F``) and agrees to 1e-7
(two adaptive integrations at rtol 1e-10). The one-mode toy beam agrees with the
package's single-span beam kept at one mode to 1e-7.
"""

from __future__ import annotations

from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.solvers.fast import run_fast

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("test_extension")

SOLVER = mj.SolverConfig(rtol=1e-10, atol=1e-14, n_save=401)


class HandWrittenSpring(mj.AbstractLevitation):
    """The paper's law written out here: ``F = k e + c ė`` (linear)."""

    k: jax.Array
    c: jax.Array
    is_linear: ClassVar[bool] = True

    def force(self, gap, gap_rate, velocity):
        return self.k * gap + self.c * gap_rate

    def linear_coefficients(self):
        return self.k, self.c


class CubicSpring(mj.AbstractLevitation):
    """A hardening magnet: ``F = k e + c ė + k₃ e³`` (nonlinear)."""

    k: jax.Array
    c: jax.Array
    k3: jax.Array
    is_linear: ClassVar[bool] = False

    def force(self, gap, gap_rate, velocity):
        return self.k * gap + self.c * gap_rate + self.k3 * gap**3


class OneModeBeam(mj.AbstractGuideway):
    """A simply supported span with its first mode only: ``φ = sin(π x / L)``,
    ``ω = (π/L)² √(EI/μ)``, ``M = μ L / 2``."""

    length: jax.Array
    EI: jax.Array
    mu: jax.Array
    zeta: jax.Array
    n_modes: ClassVar[int] = 1  # static: a class constant here (or an eqx.field(static=True))
    n_spans: ClassVar[int] = 1

    def span_lengths(self):
        return jnp.reshape(self.length, (1,))

    def frequencies(self):
        return jnp.reshape((jnp.pi / self.length) ** 2 * jnp.sqrt(self.EI / self.mu), (1,))

    def modal_masses(self):
        return jnp.reshape(self.mu * self.length / 2.0, (1,))

    def damping_ratios(self):
        return jnp.reshape(self.zeta, (1,))

    def wavenumbers(self):
        return jnp.reshape(jnp.pi / self.length, (1,))

    def mode_shapes(self, x, on=None):
        x = jnp.asarray(x, float)
        on = (x > 0) & (x < self.length) if on is None else on
        a = jnp.pi / self.length
        phi = jnp.where(on, jnp.sin(a * x), 0.0)[..., None]
        dphi = jnp.where(on, a * jnp.cos(a * x), 0.0)[..., None]
        return phi, dphi

    def static_deflection(self, x, positions, loads):
        x = jnp.asarray(x, float)[..., None]
        return jnp.sum(mj.simple_beam_influence(x, jnp.asarray(positions), self.length, self.EI) * loads, -1)


def _car(levitation=None):
    """The paper's car (Table 2, Table 5 initial suspension) with ``levitation`` as its law."""
    return mj.MaglevCar(suspension=mj.paper_suspension(), levitation=levitation, **mj.TABLE2_VEHICLE)


def _paper_frames():
    s = mj.paper_suspension()
    return np.full(4, float(np.asarray(s.kp))), np.full(4, float(np.asarray(s.cp)))


def _rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module")
def paper_run():
    g = mj.paper_guideway(n_spans=2, n_modes=4)
    car = mj.paper_car()
    return g, car, mj.simulate(g, car, 120.0, solver=SOLVER, tail_s=0.2)


def test_hand_written_linear_law_equals_the_paper_law(paper_run):
    g, _, ref = paper_run
    kp, cp = _paper_frames()
    car = _car(HandWrittenSpring(jnp.asarray(kp), jnp.asarray(cp)))
    assert mj.VehicleSystem.is_linear.fget(car.assemble())
    r = mj.simulate(g, car, 120.0, solver=SOLVER, tail_s=0.2)
    assert _rel(r.deflection, ref.deflection) < 1e-12
    assert _rel(r.car_body_accel, ref.car_body_accel) < 1e-12
    # a linear law from outside also runs in the fast engine and the frequency domain
    # each run compiled as one program (operation by operation the fast engine takes about three times the CPU)
    fast = jax.jit(lambda: run_fast(g, car, 120.0, tail_s=0.2))()
    paper = mj.paper_car()  # built outside the trace: its geometry stays concrete
    fast_ref = jax.jit(lambda: run_fast(g, paper, 120.0, tail_s=0.2))()
    np.testing.assert_allclose(fast["max_deflection_m"], fast_ref["max_deflection_m"], rtol=1e-12)
    w = jnp.linspace(1.0, 80.0, 16)
    np.testing.assert_allclose(mj.body_accel_transfer(car, w, 120.0), mj.body_accel_transfer(mj.paper_car(), w, 120.0),
                               rtol=1e-12)


def test_nonlinear_law_takes_the_general_path(paper_run):
    """Declared nonlinear with k₃ = 0 it is the paper's law again, integrated through
    ``M Ÿ + C Ẏ + K Y = −B F`` instead of the rigid-track matrices."""
    g, _, ref = paper_run
    kp, cp = _paper_frames()
    law = CubicSpring(jnp.asarray(kp), jnp.asarray(cp), jnp.zeros(4))
    car = _car(law)
    assert not car.assemble().is_linear
    r = mj.simulate(g, car, 120.0, solver=SOLVER, tail_s=0.2)
    assert bool(r.success)
    assert _rel(r.deflection, ref.deflection) < 1e-7
    assert _rel(r.car_body_accel, ref.car_body_accel) < 1e-7


def test_nonlinear_law_changes_the_response_and_is_refused_by_linear_tools(paper_run):
    g, _, ref = paper_run
    kp, cp = _paper_frames()
    # k₃ e³ comparable to k e at a 2 mm gap variation
    car = _car(CubicSpring(jnp.asarray(kp), jnp.asarray(cp), jnp.full(4, kp[0] / 2e-3**2)))
    prof = mj.load_config(None).profile_generator(120.0)(mj.realization_key(0, 0))
    rough_lin = mj.simulate(g, mj.paper_car(), 120.0, irregularity=prof, solver=SOLVER, tail_s=0.2)
    rough_nl = mj.simulate(g, car, 120.0, irregularity=prof, solver=SOLVER, tail_s=0.2)
    assert bool(rough_nl.success) and np.all(np.isfinite(np.asarray(rough_nl.car_body_accel)))
    assert _rel(rough_nl.car_body_accel, rough_lin.car_body_accel) > 1e-3
    with pytest.raises(mj.NonlinearVehicleError, match="adaptive solver"):
        run_fast(g, car, 120.0)
    with pytest.raises(mj.NonlinearVehicleError, match="adaptive solver"):
        mj.body_accel_transfer(car, jnp.linspace(1.0, 10.0, 4), 120.0)
    # its small-signal law at equilibrium is the linear part
    k, c, c_abs = car.assemble().levitation.small_signal(4)
    np.testing.assert_allclose(k, kp, rtol=1e-12)
    np.testing.assert_allclose(c, cp, rtol=1e-12)
    np.testing.assert_allclose(c_abs, 0.0, atol=0.0)


def test_toy_guideway_equals_the_one_mode_single_span():
    L, E, I, mu, zeta = 24.768, 35.6841e9, 0.5432, 3470.9, 0.006
    toy = OneModeBeam(jnp.asarray(L), jnp.asarray(E * I), jnp.asarray(mu), jnp.asarray(zeta))
    beam = mj.single_span(L, E, I, mu, zeta, n_modes=1)
    np.testing.assert_allclose(toy.frequencies(), beam.frequencies(), rtol=1e-9)
    for vehicle in (mj.MovingForces([2e5, 2e5], [0.0, 6.0]), mj.paper_car()):
        a = mj.simulate(toy, vehicle, 100.0, solver=SOLVER, tail_s=0.2)
        b = mj.simulate(beam, vehicle, 100.0, solver=SOLVER, tail_s=0.2)
        assert _rel(a.deflection, b.deflection) < 1e-7
        np.testing.assert_allclose(a.static_deflection, b.static_deflection, rtol=1e-9)
        np.testing.assert_allclose(a.daf(), b.daf(), rtol=1e-7)
    # the fast engine takes the toy guideway too
    paper = mj.paper_car()  # built outside the trace: its geometry stays concrete
    fa = jax.jit(lambda: run_fast(toy, paper, 100.0, tail_s=0.2))()  # each one compiled program
    fb = jax.jit(lambda: run_fast(beam, paper, 100.0, tail_s=0.2))()
    np.testing.assert_allclose(fa["max_deflection_m"], fb["max_deflection_m"], rtol=1e-7)


def test_incomplete_guideway_is_refused_at_construction():
    class NoShapes(mj.AbstractGuideway):
        n_modes: ClassVar[int] = 0
        n_spans: ClassVar[int] = 1

        def span_lengths(self):
            return jnp.ones(1)

    with pytest.raises(TypeError, match="abstract"):
        NoShapes()


def test_registered_guideway_and_vehicle_types_are_selectable_from_a_parameter_file(monkeypatch):
    """``register_guideway`` / ``register_vehicle`` make a type nameable in ``[guideway]`` /
    ``[vehicle]``."""
    from maglev_jax.io import registry

    # the names are removed again after the test (monkeypatch restores the absent keys)
    monkeypatch.setitem(registry.GUIDEWAY_TYPES, "one-mode", None)
    monkeypatch.setitem(registry.VEHICLE_TYPES, "cubic-car", None)
    registry.register_guideway("one-mode", lambda gw: OneModeBeam(
        jnp.asarray(float(gw["span_length"])), jnp.asarray(gw["elastic_modulus"] * gw["second_moment"]),
        jnp.asarray(gw["mass_per_length"]), jnp.asarray(gw["damping_ratio"])))
    registry.register_vehicle("cubic-car", {"length", "car_mass", "pitch_inertia", "frame_mass_total"},
                              lambda v, suspension, gap_rate: mj.MaglevCar(
                                  length=v["length"], car_mass=v["car_mass"], pitch_inertia=v["pitch_inertia"],
                                  frame_mass_total=v["frame_mass_total"], suspension=suspension(),
                                  levitation=CubicSpring(jnp.full(4, 2.95e7), jnp.full(4, 5.375e5), jnp.zeros(4))),
                              uses_suspension=True)
    cfg = mj.Config.from_dict({"guideway": {"type": "one-mode", "n_spans": 1},
                               "vehicle": {"type": "cubic-car", "car_mass": 30000.0}})
    g, v = cfg.build()
    assert isinstance(g, OneModeBeam) and float(g.length) == 24.768
    assert isinstance(v.levitation, CubicSpring) and float(v.car_mass) == 30000.0
    with pytest.raises(ValueError, match="guideway.type must be one of .*one-mode"):
        mj.Config.from_dict({"guideway": {"type": "nope"}})
    with pytest.raises(ValueError, match="vehicle.mass does not apply to vehicle.type = 'cubic-car'"):
        mj.Config.from_dict({"vehicle": {"type": "cubic-car", "mass": 1.0}})
