"""The EMS car against the paper's linear car: the small-signal limit (MODEL.md section 8)
and the cause of the difference at full amplitude."""

import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.model.irregularity import CosineSum
from maglev_jax.paper.ems import ems_car, ems_linear_comparison


def test_default_ems_car_is_the_small_signal_equal_of_the_paper_car():
    lin = ems_car().assemble().linearized().levitation
    np.testing.assert_allclose(lin.stiffness, 2.95e7, rtol=1e-12)
    np.testing.assert_allclose(lin.damping, 537500.0, rtol=1e-12)


def test_ems_converges_to_the_linear_model_as_the_excitation_vanishes():
    """Gap-rate feedback, ideal loop, equivalent gains, rigid guideway with a 20 m cosine
    of amplitude a: the relative difference of the gap histories falls in proportion to a
    (measured 1.04e-2, 9.96e-4 at a = 1 mm, 0.1 mm: rate 1.02 per decade)."""
    g = mj.RigidGuideway(24.768, 2)
    d = []
    for a in (1e-3, 1e-4):
        prof = CosineSum(np.array([a]), np.array([2 * np.pi / 20.0]), np.array([0.0]))
        d.append(ems_linear_comparison(150.0, irregularity=prof, guideway=g, tail_s=0.2)["gap_history_difference"])
    rate = np.log10(d[0] / d[1])
    assert 0.9 < rate < 1.1
    assert d[1] < 2e-3


@pytest.mark.filterwarnings("ignore::maglev_jax.ResolutionWarning")
def test_full_amplitude_difference_comes_from_the_deflection_amplitude():
    """The paper's case at 150 m/s (smooth two-span guideway): the gap histories differ by
    5.9 % at full amplitude. The cause is the magnet law's second-order terms in the gap
    variation, whose amplitude is set by the beam's deflection: a guideway ten times
    stiffer (deflection / 10) cuts the difference by more than ten (0.31 % measured)."""
    full = ems_linear_comparison(150.0, n_modes=6, tail_s=0.2)
    stiff = ems_linear_comparison(150.0, tail_s=0.2,
                                  guideway=mj.paper_guideway(n_modes=6, elastic_modulus=35.6841e10))
    assert 0.03 < full["gap_history_difference"] < 0.1
    assert stiff["gap_history_difference"] < full["gap_history_difference"] / 10
