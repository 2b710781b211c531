"""jax.grad through the solver against central finite differences."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("solvers_test_gradients")

SOLVER = mj.SolverConfig(method="dopri8", rtol=1e-10, atol=1e-15)
P0 = np.array([1.0, 170300.0, 150.0])  # EI scale, k_s (N/m), speed (m/s)


def outputs(p):
    ei_scale, ks, speed = p[0], p[1], p[2]
    g = mj.paper_guideway(2, 10)
    g = eqx.tree_at(lambda b: b.elastic_modulus, g, g.elastic_modulus * ei_scale)
    car = mj.paper_car(suspension=mj.paper_suspension(ks=ks))
    r = mj.simulate(g, car, speed, solver=SOLVER)
    return r.max_deflection()[0], mj.ride_index(r)


@pytest.fixture(scope="module")
def grads():
    # both outputs' gradients from one reverse-mode program (jacrev: one backward pass per
    # output, compiled once) rather than two programs compiled for one output each
    jac = jax.jit(jax.jacrev(lambda p: jnp.stack(outputs(p))))(jnp.asarray(P0))
    return np.asarray(jac[0]), np.asarray(jac[1])


@pytest.fixture(scope="module")
def forward():
    return jax.jit(outputs)


@pytest.mark.parametrize("which", [0, 1], ids=["peak_deflection", "ride_index"])
@pytest.mark.parametrize("i", [0, 1, 2], ids=["EI", "k_s", "speed"])
def test_grad_against_central_differences(grads, forward, which, i):
    h = 1e-4 * P0[i]
    e = np.zeros(3)
    e[i] = h
    fd = (float(forward(jnp.asarray(P0 + e))[which]) - float(forward(jnp.asarray(P0 - e))[which])) / (2 * h)
    g = grads[which][i]
    assert g == pytest.approx(fd, rel=1e-5), (g, fd)
    assert abs(g) > 0


def test_grad_of_daf_wrt_span_length_and_damping():
    """Grad reaches the geometry (uniform span scaling) and the damping ratio too."""
    def daf(p):
        g = mj.make_guideway(2, p[0], damping_ratio=p[1], n_modes=6)
        return mj.simulate(g, mj.paper_car(), 140.0, solver=SOLVER).daf()[0]

    p = jnp.array([24.768, 0.006])
    g = jax.jit(jax.grad(daf))(p)
    f = jax.jit(daf)
    for i, h in enumerate([1e-3, 1e-6]):
        e = jnp.zeros(2).at[i].set(h)
        fd = (f(p + e) - f(p - e)) / (2 * h)
        assert float(g[i]) == pytest.approx(float(fd), rel=1e-4)
