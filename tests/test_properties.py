"""Property-based tests (hypothesis) and physical invariants.

* random valid inputs never crash and give finite results; random invalid
  inputs always raise the documented ``ValueError``/``TypeError`` naming the
  parameter;
* zero damping and no load conserve the energy of the free vibration;
* multiplying every mass and stiffness (and damping coefficient) by the same
  factor leaves the frequencies, and the whole response, unchanged;
* mirror symmetry of two-span results: a vehicle crossing right to left is the
  mirror image of one crossing left to right.

Models are tiny (2 modes, short windows, 101 saved instants) and the jitted
functions live at module level, so each model structure compiles once.
"""

from __future__ import annotations

import math

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import maglev_jax as mj
from maglev_jax.model.coupling import CoupledSystem
from maglev_jax.model.guideway import AbstractGuideway
from maglev_jax.model.profiles import ProfileGenerator
from maglev_jax.studies.optimize import pattern_search

SETTINGS = settings(max_examples=8, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SOLVER = mj.SolverConfig(rtol=1e-6, atol=1e-10, n_save=101)

pos = lambda lo, hi: st.floats(lo, hi, allow_nan=False, allow_infinity=False)  # noqa: E731


# ---------------------------------------------------------------------------
# random valid inputs: no crash, finite results
# ---------------------------------------------------------------------------
@jax.jit
def _metrics(guideway, vehicle, speed, tail_s, profile):
    r = mj.simulate(guideway, vehicle, speed, irregularity=profile, tail_s=tail_s, solver=SOLVER)
    body = r.car_body_accel if r.car_body_accel.shape[-1] else jnp.zeros((1, 1))
    return {"success": r.success, "max_deflection": r.max_deflection(), "daf": r.daf(),
            "body_peak": jnp.max(jnp.abs(body)), "force": r.contact_force, "q": r.q}


@st.composite
def valid_case(draw):
    n_spans = draw(st.sampled_from([1, 2]))
    span = draw(pos(15.0, 40.0))
    g = mj.make_guideway(n_spans=n_spans, span_length=span, elastic_modulus=draw(pos(1e10, 5e10)),
                         second_moment=draw(pos(0.2, 1.0)), mass_per_length=draw(pos(1500.0, 6000.0)),
                         damping_ratio=draw(pos(0.0, 0.05)), n_modes=2)
    kind = draw(st.sampled_from(["forces", "sprung", "car"]))
    f = lambda: draw(pos(0.5, 2.0))  # noqa: E731
    if kind == "forces":
        v = mj.MovingForces([1e5 * f(), 1e5 * f()], [0.0, draw(pos(0.0, 20.0))])
    elif kind == "sprung":
        v = mj.SprungMass(5750.0 * f(), 1.6e6 * f(), 1e4 * draw(pos(0.0, 2.0)))
    else:
        sus = mj.paper_suspension(kp=2.95e7 * f(), cp=5.375e5 * f(), ks=1.703e5 * f(), cs=2.115e4 * f())
        v = mj.paper_car(suspension=sus)
    amps = jnp.asarray([draw(pos(0.0, 2e-3)) for _ in range(3)])
    waves = jnp.asarray([2 * math.pi / draw(pos(2.0, 50.0)) for _ in range(3)])
    phases = jnp.asarray([draw(pos(0.0, 2 * math.pi)) for _ in range(3)])
    speed = draw(pos(10.0, 150.0))
    return g, v, speed, draw(pos(0.0, 0.2)), mj.CosineSum(amps, waves, phases)


@SETTINGS
@given(case=valid_case())
def test_random_valid_inputs_give_finite_results(case):
    g, v, speed, tail, profile = case
    out = jax.device_get(_metrics(g, v, speed, tail, profile))
    assert bool(out["success"])
    for k, x in out.items():
        assert np.all(np.isfinite(x)), k
    assert np.all(out["max_deflection"] > 0)
    assert np.all(out["daf"] > 0.2) and np.all(out["daf"] < 20.0)


# ---------------------------------------------------------------------------
# random invalid inputs: the documented error, naming the parameter
# ---------------------------------------------------------------------------
BEAM_ARGS = dict(span_length=24.0, elastic_modulus=3e10, second_moment=0.5, mass_per_length=3000.0)
SUS = dict(kp=2.95e7, cp=5.375e5, ks=1.703e5, cs=2.115e4)
CAR = dict(length=24.768, car_mass=29200.0, pitch_inertia=1.75e6, frame_mass_total=32000.0)
PSD_ARGS = dict(wavelength_min=1.0, wavelength_max=50.0, A=1e-6, w=2.0)

# (parameter name in the message, builder taking the bad value, zero allowed)
POSITIVE = [
    ("guideway.span_length", lambda b: mj.single_span(**{**BEAM_ARGS, "span_length": b}), False),
    ("guideway.elastic_modulus", lambda b: mj.two_span(**{**BEAM_ARGS, "elastic_modulus": b}), False),
    ("guideway.second_moment", lambda b: mj.single_span(**{**BEAM_ARGS, "second_moment": b}), False),
    ("guideway.mass_per_length", lambda b: mj.make_guideway(mass_per_length=b, n_modes=2), False),
    ("vehicle.loads", lambda b: mj.MovingForces([1e5, b], [0.0, 1.0]), False),
    ("vehicle.offsets", lambda b: mj.MovingForces([1e5, 1e5], [0.0, b]), True),
    ("vehicle.mass", lambda b: mj.SprungMass(b, 1e6, 0.0), False),
    ("vehicle.stiffness", lambda b: mj.SprungMass(1e3, b, 0.0), False),
    ("vehicle.damping", lambda b: mj.SprungMass(1e3, 1e6, b), True),
    ("suspension.kp", lambda b: mj.Suspension(**{**SUS, "kp": b}), False),
    ("suspension.cs", lambda b: mj.Suspension(**{**SUS, "cs": b}), True),
    ("vehicle.car_mass", lambda b: mj.MaglevCar(**{**CAR, "car_mass": b}, suspension=mj.paper_suspension()), False),
    ("vehicle.length", lambda b: mj.MaglevCar(**{**CAR, "length": b}, suspension=mj.paper_suspension()), False),
    ("roughness.A", lambda b: mj.PowerLaw(**{**PSD_ARGS, "A": b}), False),
    ("roughness.wavelength_min", lambda b: mj.PowerLaw(**{**PSD_ARGS, "wavelength_min": b}), False),
    ("irregularity.dx", lambda b: mj.HermiteProfile(0.0, b, jnp.ones(3), jnp.ones(3)), False),
    ("solver.atol", lambda b: mj.SolverConfig(atol=b), False),
    ("simulation.speed", lambda b: mj.simulate(mj.paper_guideway(1, 1), mj.MovingForces([1e5]), b), False),
    ("tail_s", lambda b: ProfileGenerator.covering(None, mj.paper_guideway(1, 1), mj.MovingForces([1e5]), 10.0, b),
     True),
    ("speeds", lambda b: mj.speed_sweep(mj.paper_guideway(1, 1), mj.MovingForces([1e5]), [10.0, b]), False),
]

bad_numbers = st.one_of(st.floats(max_value=-1e-300, allow_infinity=True, allow_nan=False),
                        st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0]))
bad_types = st.sampled_from(["1.0", "abc", None, True, b"1", {"v": 1}])


@settings(max_examples=60, deadline=None, derandomize=True)
@given(spec=st.sampled_from(POSITIVE), bad=st.one_of(bad_numbers, bad_types))
def test_random_invalid_values_raise_naming_the_parameter(spec, bad):
    name, build, zero_ok = spec
    if zero_ok and isinstance(bad, float) and bad == 0.0:
        build(bad)  # zero is allowed here
        return
    numeric = isinstance(bad, float)
    with pytest.raises(ValueError if numeric else TypeError) as info:
        build(bad)
    assert name in str(info.value)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(n=st.integers(1, 4), data=st.data())
def test_random_bad_pattern_search_bounds_are_refused(n, data):
    lower = np.asarray(data.draw(st.lists(pos(-10, 10), min_size=n, max_size=n)))
    width = np.asarray(data.draw(st.lists(pos(0.1, 5), min_size=n, max_size=n)))
    upper = lower + width
    x0 = lower + 0.5 * width
    case = data.draw(st.sampled_from(["swap", "outside", "length"]))
    i = data.draw(st.integers(0, n - 1))
    if case == "swap":
        lower[i], upper[i] = upper[i], lower[i] - data.draw(pos(0.0, 1.0))
        needle = f"lower[{i}]"
    elif case == "outside":
        x0[i] = upper[i] + data.draw(pos(1e-6, 10.0)) if data.draw(st.booleans()) else \
            lower[i] - data.draw(pos(1e-6, 10.0))
        needle = f"x0[{i}]"
    else:
        x0 = np.append(x0, 0.0)
        needle = "x0 must have the same shape"
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        pattern_search(lambda x: float(np.sum(x**2)), x0, lower, upper)


# ---------------------------------------------------------------------------
# zero damping, no load: energy is conserved
# ---------------------------------------------------------------------------
def energy(sys, state):
    """``½ Σ M_k (q̇_k² + ω_k² q_k²) + ½ Ẏᵀ M Ẏ + ½ Yᵀ K Y`` (the primary springs,
    on the frame diagonal of ``K``, act against fixed ground when the contacts are
    off the beam)."""
    q, qd, Y, Yd, _ = state
    g, v = sys.guideway, sys.vehicle
    beam = 0.5 * jnp.sum(g.modal_masses() * (qd**2 + g.frequencies() ** 2 * q**2))
    M, _, K = v.rigid_track_matrices()
    return beam + 0.5 * Yd @ M @ Yd + 0.5 * Y @ K @ Y


@jax.jit
def _free_vibration(sys, state0):
    """Integrate the coupled vector field with every contact off the beam (no load
    reaches it, ``φ = 0`` at the contacts) and return the energy at 201 instants."""
    off = jnp.zeros(sys.vehicle.n_contacts, bool)
    ts = jnp.linspace(0.0, 1.0, 201)
    sol = diffrax.diffeqsolve(diffrax.ODETerm(sys.vector_field), diffrax.Dopri8(), 0.0, 1.0, None, state0, args=off,
                              saveat=diffrax.SaveAt(ts=ts), max_steps=100_000,
                              stepsize_controller=diffrax.PIDController(rtol=1e-12, atol=1e-15))
    return jax.vmap(lambda *s: energy(sys, s))(*sol.ys)


@settings(max_examples=6, deadline=None, derandomize=True)
@given(E=pos(1e10, 5e10), m=pos(1500.0, 6000.0), kp=pos(1e7, 5e7), ks=pos(5e4, 5e5), seed=st.integers(0, 10**6))
def test_zero_damping_no_load_conserves_energy(E, m, kp, ks, seed):
    g = mj.two_span(24.768, E, 0.5432, m, 0.0, 3)
    car = mj.paper_car(suspension=mj.paper_suspension(kp=kp, cp=0.0, ks=ks, cs=0.0))
    sys = CoupledSystem(g, car, 100.0)
    rng = np.random.default_rng(seed)
    n, nv = g.n_modes, sys.vehicle.n_dof
    sizes = ((n, 1e-3), (n, 1e-2), (nv, 1e-3), (nv, 1e-2))
    state0 = tuple(jnp.asarray(rng.normal(size=k) * s) for k, s in sizes) + (jnp.zeros(0),)
    e = np.asarray(_free_vibration(sys, state0))
    assert e[0] > 0
    assert np.max(np.abs(e / e[0] - 1.0)) < 1e-8
    # damping removes energy: the same start with the beam damped loses some
    damped = CoupledSystem(mj.two_span(24.768, E, 0.5432, m, 0.02, 3), car, 100.0)
    ed = np.asarray(_free_vibration(damped, state0))
    assert ed[-1] < 0.99 * ed[0]


# ---------------------------------------------------------------------------
# scaling every mass and stiffness leaves the frequencies and the response alone
# ---------------------------------------------------------------------------
def scaled_models(c, n_modes=2):
    g = mj.two_span(24.768, 35.6841e9 * c, 0.5432, 3470.9 * c, 0.006, n_modes)
    t = mj.TABLE2_VEHICLE
    sus = mj.paper_suspension(kp=2.95e7 * c, cp=5.375e5 * c, ks=1.703e5 * c, cs=2.115e4 * c)
    car = mj.MaglevCar(t["length"], t["car_mass"] * c, t["pitch_inertia"] * c, t["frame_mass_total"] * c, sus)
    return g, car


@settings(max_examples=20, deadline=None, derandomize=True)
@given(c=pos(0.01, 100.0))
def test_scaling_masses_and_stiffnesses_keeps_frequencies(c):
    g1, car1 = scaled_models(1.0, 10)
    gc, carc = scaled_models(c, 10)
    np.testing.assert_allclose(gc.frequencies(), g1.frequencies(), rtol=1e-13)
    def same_spectrum(a, b, rtol):
        ea, eb = (np.linalg.eigvals(np.asarray(mj.state_space(v)[0])) for v in (a, b))
        scale = np.max(np.abs(eb))
        for part in (np.abs, np.real, np.imag):  # order-free comparison of the two sets
            np.testing.assert_allclose(np.sort(part(ea)), np.sort(part(eb)), rtol=rtol, atol=rtol * scale)

    same_spectrum(carc, car1, 1e-9)
    same_spectrum(mj.SprungMass(5750.0 * c, 1.595e6 * c, 1e4 * c), mj.SprungMass(5750.0, 1.595e6, 1e4), 1e-12)


@jax.jit
def _response(g, car):
    r = mj.simulate(g, car, 120.0, tail_s=0.1, solver=mj.SolverConfig(rtol=1e-9, atol=1e-13, n_save=101))
    return r.deflection, r.car_body_accel, r.frame_accel, r.air_gap


def test_doubling_masses_and_stiffnesses_leaves_the_response_unchanged():
    """Doubling every mass, stiffness and damping coefficient doubles the weights too
    (W = m g), so the static and the dynamic deflections, the accelerations and the
    air gaps are unchanged."""
    base = jax.device_get(_response(*scaled_models(1.0)))
    double = jax.device_get(_response(*scaled_models(2.0)))
    for a, b in zip(base, double):
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12 * np.max(np.abs(a)))
    # a genuine change is seen: stiffer beam alone
    g, car = scaled_models(1.0)
    stiff = jax.device_get(_response(eqx.tree_at(lambda m: m.elastic_modulus, g, 2 * g.elastic_modulus), car))
    assert np.max(np.abs(stiff[0])) < 0.7 * np.max(np.abs(base[0]))


# ---------------------------------------------------------------------------
# mirror symmetry
# ---------------------------------------------------------------------------
class Mirrored(AbstractGuideway):
    """The guideway seen from its far end: ``x → X_total − x``. A vehicle moving in
    +x over ``Mirrored(g)`` crosses ``g`` from right to left."""

    inner: AbstractGuideway
    n_modes: int = eqx.field(static=True)
    n_spans: int = eqx.field(static=True)

    def __init__(self, inner):
        self.inner, self.n_modes, self.n_spans = inner, inner.n_modes, inner.n_spans

    def span_lengths(self):
        return self.inner.span_lengths()[::-1]

    def frequencies(self):
        return self.inner.frequencies()

    def modal_masses(self):
        return self.inner.modal_masses()

    def damping_ratios(self):
        return self.inner.damping_ratios()

    def mode_shapes(self, x, on=None):
        total = self.inner.total_length()
        x = jnp.asarray(x)
        on = ((x >= 0) & (x <= total)) if on is None else on
        phi, dphi = self.inner.mode_shapes(total - x, on)
        return phi, -dphi

    def static_deflection(self, x, positions, loads):
        total = self.inner.total_length()
        return self.inner.static_deflection(total - jnp.asarray(x), total - jnp.asarray(positions), loads)


MIRROR_SOLVER = mj.SolverConfig(rtol=1e-10, atol=1e-14, n_save=201)


@jax.jit
def _mirror_run(g, vehicle, probes):
    r = mj.simulate(g, vehicle, 110.0, tail_s=0.1, probes=probes, solver=MIRROR_SOLVER)
    return r.deflection, r.static_deflection, r.car_body_accel


def _close(a, b, rtol):
    for x, y in zip(a, b):
        assert x.shape == y.shape
        if y.size:
            np.testing.assert_allclose(x, y, rtol=rtol, atol=rtol * np.max(np.abs(y)))


def test_equal_two_spans_are_mirror_symmetric():
    """Symmetric beam, a moving force pair: crossing left→right, the deflection at
    0.5 L equals the deflection at 1.5 L of the crossing right→left (and vice versa),
    at every instant."""
    L = 24.768
    g = mj.two_span(L, 35.6841e9, 0.5432, 3470.9, 0.006, 4)
    forces = mj.MovingForces([1.5e5, 1e5], [0.0, 8.0])
    ltr = jax.device_get(_mirror_run(g, forces, jnp.array([0.5 * L, 1.5 * L])))
    # on Mirrored(g), the probe x' = 0.5 L is x = 2L − x' = 1.5 L of the original beam
    rtl = jax.device_get(_mirror_run(Mirrored(g), forces, jnp.array([0.5 * L, 1.5 * L])))
    _close(rtl, ltr, 1e-8)
    # not trivially so: the two probes differ at a given instant
    assert np.max(np.abs(ltr[0][:, 0] - ltr[0][:, 1])) > 0.1 * np.max(np.abs(ltr[0]))


def test_unequal_two_spans_mirror_onto_the_swapped_beam():
    """A car crossing spans (20 m, 30 m) from right to left is a car crossing spans
    (30 m, 20 m) from left to right: two independently computed mode tables."""
    a = mj.multi_span([20.0, 30.0], 35.6841e9, 0.5432, 3470.9, 0.006, 4)
    b = mj.multi_span([30.0, 20.0], 35.6841e9, 0.5432, 3470.9, 0.006, 4)
    car = mj.paper_car()
    probes = jnp.array([10.0, 15.0, 35.0])
    _close(jax.device_get(_mirror_run(Mirrored(a), car, probes)), jax.device_get(_mirror_run(b, car, probes)), 1e-6)
