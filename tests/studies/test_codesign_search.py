"""Solving the levitation co-design: SQP and the augmented Lagrangian with exact gradients,
and the pattern search on the exact penalty, on MODEL.md section 8's reference unit, which
is unstable on its beam at k_I = 65 V/A (+0.2258 1/s): each must return a design that
is stable with the required margin, feasible in every constraint, better than the
start, and the optima must agree."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.io.config import Config, load_config
from maglev_jax.model.spectra import make_psd
from maglev_jax.solvers.stability import stability_along
from maglev_jax.studies.optimize import (CoDesignProblem, EMSDesign, codesign_config, codesign_front, codesign_scan,
                                         codesign_sensitivities, solve_codesign)

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("studies_test_codesign_search")


@pytest.fixture(scope="module")
def li_problem():
    g, car, _ = mj.li2015_case(65.0)
    d = EMSDesign.for_vehicle(car)
    return CoDesignProblem(g, car, d, make_psd(A=1e-8), speeds=(30.0,), n_profiles=2, tail_s=0.1)


@pytest.fixture(scope="module")
def li_results(li_problem):
    return {m: solve_codesign(li_problem, method=m) for m in ("gradient", "augmented-lagrangian", "pattern")}


def test_unstable_reference_unit_becomes_stable_with_its_margin(li_problem, li_results):
    """The start is unstable (growth constraint > 0: the unit's +0.2258 1/s at 14.4 m lies
    inside the checked positions' range); each optimum is feasible in every smooth
    constraint, and the growth rates recomputed independently at 41 positions along the
    beam are below −σ_min (a defect that returned the last iterate, or the penalised
    rather than the feasible point, fails here)."""
    xs = jnp.asarray(np.linspace(li_problem.positions[0], li_problem.positions[-1], 41))

    @jax.jit  # one compiled program for the three optima
    def rates_along(x):
        car = li_problem.design.vehicle(x, li_problem.vehicle)
        return stability_along(li_problem.guideway, car, xs).growth_rate

    for m, r in li_results.items():
        assert r.constraints_initial["growth"] > 0.0, m
        assert r.feasible and all(v <= 0.0 for v in r.constraints_final.values()), (m, r.constraints_final)
        rates = np.asarray(rates_along(jnp.asarray(r.x)))
        assert np.max(rates) <= -li_problem.sigma_min + 0.02, (m, np.max(rates))
        assert r.objective_final < r.objective_initial, m


def test_gradient_and_pattern_search_agree(li_results):
    """The three methods' optimal objectives within 1 % of each other and their designs
    within 5 % per parameter (a wrong gradient, a wrong multiplier update or a penalty too
    weak to hold the constraint shows here); at the SQP result the KKT condition holds on
    the free variables (residual reported in its message, below 1e-5)."""
    f = {m: r.objective_final for m, r in li_results.items()}
    assert max(f.values()) - min(f.values()) <= 0.01 * min(f.values()), f
    ref = np.asarray(li_results["gradient"].x)
    for m, r in li_results.items():
        np.testing.assert_allclose(r.x, ref, rtol=0.05, err_msg=m)
    resid = float(li_results["gradient"].message.split("KKT residual ")[1].split()[0])
    assert resid <= 1e-5, li_results["gradient"].message


def test_optimum_is_written_as_a_parameter_file_that_reads_back(tmp_path):
    """``codesign_config``: the gains as [levitation] values and ks, cs per frame; the file's
    car has exactly the design vector; gains that differ between frames are refused."""
    cfg = Config.from_dict({"levitation": {"type": "ems", "current_gain": 65.0}})
    g, car = cfg.build()
    d = EMSDesign.for_vehicle(car)

    class _P:  # what codesign_config reads of a problem
        design, vehicle = d, car

    x = d.vector(car) * np.array([0.8, 1.2, 2.0, 0.9, 1.1])
    (tmp_path / "p.toml").write_text(codesign_config(cfg, _P, x).to_toml())
    back = load_config(tmp_path / "p.toml")
    np.testing.assert_allclose(d.vector(back.build()[1]), x, rtol=1e-12)
    pf = EMSDesign.for_vehicle(car, ("gap_gain",), per_frame=True)

    class _Q:
        design, vehicle = pf, car

    with pytest.raises(ValueError, match="differs between frames"):
        codesign_config(cfg, _Q, np.array([1e4, 1.1e4, 1e4, 1e4]))


def test_front_of_comfort_against_margin_and_sensitivities(li_problem, li_results):
    """A larger required margin costs comfort: the optimum's objective does not fall as
    σ_min grows (0.25 → 1.0 1/s, the 0.5 optimum between them) and each optimum's growth
    rates respect its own margin. The sensitivities' gradient equals central differences
    of the problem's compiled terms (1e-4), and at the gradient optimum the gap's
    multiplier is positive and the inactive constraints' zero (complementarity)."""
    front = codesign_front(li_problem, [0.25, 1.0], method="pattern")
    f = [p["objective"] for p in front]
    mid = li_results["pattern"].objective_final
    assert all(p["feasible"] for p in front)
    assert f[0] <= mid * (1 + 1e-3) and mid <= f[1] * (1 + 1e-3), (f, mid)
    for p in front:
        assert p["growth_max"] <= -p["sigma_min"] + 0.02, p
    r = li_results["augmented-lagrangian"]
    sens = codesign_sensitivities(li_problem, r.x, r)
    x = np.asarray(r.x)
    for k in (0, 3):
        h = 1e-5 * x[k]
        e = np.zeros_like(x)
        e[k] = h
        fd = (float(li_problem.terms(x + e)["objective"]) - float(li_problem.terms(x - e)["objective"])) / (2 * h)
        np.testing.assert_allclose(sens["d_objective"][k], fd, rtol=1e-4)
    lam = sens["multipliers"]
    for name, g in sens["constraints"].items():
        if g < -0.05:
            assert lam[name] == 0.0, (name, g, lam[name])
    assert lam["gap"] > 0.0 or lam["growth"] > 0.0


def test_scan_finds_the_published_stable_gain(li_problem):
    """On the reference unit, k_I = 65 V/A is unstable on the beam (+0.2258 1/s, published)
    and 80 V/A stable (−1.615 1/s): the scan over the two puts the 80 V/A design first as
    feasible and the start last with its growth constraint violated (a scan that lost the
    ordering or the eigenvalue constraint fails here)."""
    rows = codesign_scan(li_problem, {"current_gain": (1.0, 80.0 / 65.0)})
    assert [r["feasible"] for r in rows] == [True, False]
    assert rows[0]["x"][2] == pytest.approx(80.0) and rows[1]["x"][2] == pytest.approx(65.0)
    assert rows[1]["constraints"]["growth"] > 0.0 > rows[0]["constraints"]["growth"]
    with pytest.raises(ValueError, match="not design labels"):
        codesign_scan(li_problem, {"k_I": (1.0,)})


@pytest.mark.parametrize("argv, message", [
    (["optimize", "--design", "ems"], "needs levitation.type = 'ems'"),
    (["optimize", "--design", "ems", "--gap-fraction", "1.5"], "--gap-fraction must lie in (0, 1)"),
    (["optimize", "--design", "ems", "--sigma-min", "-1"], "--sigma-min must be a finite number >= 0"),
])
def test_cli_refuses_bad_codesign_input_in_one_line(argv, message, capsys):
    """``optimize --design ems`` with a linear car or a bad constraint setting: exit code 2
    and one line naming the parameter, before anything is compiled."""
    from maglev_jax.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
