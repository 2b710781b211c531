"""End-to-end reproduction (maglev_jax.paper.reproduce): every figure and the report are
written, and the report's numbers are those the individual CLI commands give."""

import contextlib
import io
import json
import warnings

import numpy as np
import pytest

from maglev_jax.cli import main
from maglev_jax.solvers.resolution import ResolutionWarning
from maglev_jax.paper.reproduce import FIGURES, QUICK, ReproduceSettings, reproduce

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("paper_test_reproduce")

# a reduced study: 4 modes, few speeds and realizations (the numbers are compared
# with CLI runs of the same reduced case, not with the paper)
SMALL = ReproduceSettings(n_modes=4, smooth_speeds=(50.0, 150.0), sweep_speeds=(50.0, 100.0, 150.0),
                          mc_speeds=(150.0,), mc_realizations=2, mc_chunk=2, psd_realizations=2, psd_length=200.0,
                          opt_methods=("gradient",), opt_realizations=2, opt_max_iterations=2)
PARAMS = "[guideway]\nn_modes = 4\n"


def _cli_json(*argv):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(list(argv)) == 0
    return json.loads(buf.getvalue())


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rep = reproduce(out, settings=SMALL, progress=False)
    params = out / "params.toml"
    params.write_text(PARAMS)
    return out, rep, params, caught


def test_the_study_runs_without_resolution_warnings(study):
    """The defaults (saved instants from the roughness band) pass the project's own
    resolution checks in every run of the reproduction, smooth and rough."""
    caught = study[3]
    assert not [w for w in caught if issubclass(w.category, ResolutionWarning)], [str(w.message) for w in caught]


def test_frames_with_both_gap_rates_are_reported(study):
    _, rep, _, _ = study
    f = rep["claims"]["frame_peak_g"]
    assert f["model"] == pytest.approx(rep["smooth"]["2"]["150"]["frame_accel_peak_g"], rel=1e-12)
    assert f["partial_derivative"] < f["model"] and f["partial_derivative_front_frame"] <= f["partial_derivative"]
    md = (study[0] / "report.md").read_text()
    assert f"front frame {f['partial_derivative_front_frame']:.3f} g" in md and "gap_rate" in md


def test_table5_uses_the_rough_objective_with_the_smooth_one_beside(study):
    _, rep, _, _ = study
    t5 = rep["claims"]["table5"]
    assert t5["objective"] == "rough" and t5["realizations"] == SMALL.opt_realizations
    assert "smooth_objective" in t5 and "tail" in t5["window"]
    opt = rep["optimisation"]
    assert opt["methods"]["gradient"]["objective"] == "rough" and opt["smooth"]["objective"] == "smooth"
    su = rep["suspension"]
    # the rough objective's initial value is the mean over the same K profiles as the report's rough_mean
    assert su["initial"]["rough_mean"]["ride_index"] == pytest.approx(
        opt["methods"]["gradient"]["objective_initial"], rel=1e-9)
    assert su["model_optimum"]["rough_mean"]["ride_index"] == pytest.approx(
        opt["methods"]["gradient"]["objective_final"], rel=1e-9)
    assert {"model_optimum", "model_optimum_smooth"} <= set(su)
    md = (study[0] / "report.md").read_text()
    assert f"averaged over {SMALL.opt_realizations} rough profiles" in md and "crossing only" in md


def test_every_figure_and_the_report_are_written(study):
    out, rep, _, _ = study
    try:
        import maglev_jax.studies.optimize  # noqa: F401
        has_opt = True
    except ImportError:
        has_opt = False
    for key, (name, _cap) in FIGURES.items():
        if key == "fig20" and not (has_opt and SMALL.optimise):
            assert name in rep["figures_missing"]
            continue
        path = out / name
        assert path.is_file(), name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000, name
        assert name in rep["figures"]
    md = (out / "report.md").read_text()
    on_disk = json.loads((out / "report.json").read_text())
    assert on_disk["claims"]["car_body_peak_g"]["model"] == rep["claims"]["car_body_peak_g"]["model"]
    for fig in rep["figures"]:
        assert fig in md
    # the report quotes the model's values it computed
    assert f"{rep['claims']['car_body_peak_g']['model']:.4f} g" in md
    assert f"{100 * rep['claims']['rise_50_150']['model_span_1']:.1f} %" in md
    assert "Wall time" in md and rep["wall_s"] > 0


def test_smooth_and_rough_runs_equal_simulate_cli(study):
    _, rep, params, _ = study
    got = rep["smooth"]["2"]["150"]
    cli = _cli_json("simulate", "--params", str(params), "--spans", "2", "--speed", "150", "--json")
    for key in ("max_deflection_m", "static_deflection_m", "daf"):
        for k, v in cli[key].items():
            assert got[key][k] == pytest.approx(v, rel=1e-12), (key, k)
    for key in ("car_body_accel_peak_g", "car_end_accel_peak_g", "frame_accel_peak_g", "ride_index"):
        assert got[key] == pytest.approx(cli[key], rel=1e-12), key
    # the claims are built from these runs
    s2 = rep["smooth"]["2"]
    rise = s2["150"]["max_deflection_m"]["span_1"] / s2["50"]["max_deflection_m"]["span_1"] - 1
    assert rep["claims"]["rise_50_150"]["model_span_1"] == pytest.approx(rise, rel=1e-12)
    red = 1 - s2["150"]["max_deflection_m"]["span_1"] / rep["smooth"]["1"]["150"]["max_deflection_m"]["span_1"]
    assert rep["claims"]["two_span_reduction"]["model_span_1"] == pytest.approx(red, rel=1e-12)
    rough = params.with_name("rough.toml")
    rough.write_text(PARAMS + '[roughness]\nmodel = "power-law"\n')
    cli = _cli_json("simulate", "--params", str(rough), "--spans", "2", "--speed", "150", "--json")
    assert rep["rough_150"]["max_deflection_m"]["span_1"] == pytest.approx(cli["max_deflection_m"]["span_1"],
                                                                          rel=1e-12)
    assert rep["rough_150"]["car_body_accel_peak_g"] == pytest.approx(cli["car_body_accel_peak_g"], rel=1e-12)
    assert rep["suspension"]["initial"]["rough"]["ride_index"] == pytest.approx(cli["ride_index"], rel=1e-12)


def test_suspension_cases_and_claims_follow_from_the_runs(study):
    _, rep, _, _ = study
    su = rep["suspension"]
    for key in ("ride_index", "car_end_accel_peak_g", "car_body_accel_peak_g"):  # the same run, twice
        assert su["initial"]["smooth"][key] == pytest.approx(rep["smooth"]["2"]["150"][key], rel=1e-12)
    assert su["paper_table5"]["params"]["kp"] == pytest.approx(22577056.6)
    red = 1 - su["paper_table5"]["smooth"]["car_end_accel_peak_g"] / su["initial"]["smooth"]["car_end_accel_peak_g"]
    assert rep["claims"]["car_accel_reduction"]["paper_table5_in_model_smooth"] == pytest.approx(red, rel=1e-12)
    # softer suspension: lower car-body accelerations, the deflection within a few per cent
    assert 0 < red < 1
    assert abs(rep["claims"]["deflection_reduction"]["paper_table5_in_model_smooth_span_1"]) < 0.05
    t5 = rep["claims"]["table5"]["paper_percent_change"]
    assert t5["cp"] == pytest.approx(-23.84, abs=0.01) and t5["cs"] == pytest.approx(-24.98, abs=0.01)


def test_sweep_and_montecarlo_equal_their_cli_commands(study):
    _, rep, params, _ = study
    cli = _cli_json("sweep", "--params", str(params), "--spans", "1,2", "--speeds", "50,100,150", "--json")
    for n in ("1", "2"):
        for key in ("max_deflection_m", "daf"):
            for k, v in cli["per_spans"][n][key].items():
                np.testing.assert_allclose(rep["sweep"]["per_spans"][n][key][k], v, rtol=1e-12)
    row = {r["speed_m_s"]: r for r in rep["claims"]["table3"]}
    assert sorted(row) == [50.0, 100.0]  # the Table 3 speeds of this sweep
    assert rep["smooth"]["1"]["150"]["max_deflection_m"]["span_1"] == pytest.approx(
        cli["per_spans"]["1"]["max_deflection_m"]["span_1"][2], rel=1e-12)
    assert row[100.0]["model_single"] == pytest.approx(cli["per_spans"]["1"]["daf"]["span_1"][1], rel=1e-12)
    assert row[100.0]["model_two_span_2"] == pytest.approx(cli["per_spans"]["2"]["daf"]["span_2"][1], rel=1e-12)
    mc = _cli_json("montecarlo", "--params", str(params), "--speeds", "150", "--realizations", "2",
                   "--chunk-size", "2", "--json")
    a, b = rep["montecarlo"]["per_speed"][0], mc["per_speed"][0]
    assert a["n_failed"] == b["n_failed"] == 0
    for key in ("car_body_accel_peak_g", "ride_index"):
        assert a[key]["mean"] == pytest.approx(b[key]["mean"], rel=1e-12)
    assert a["max_deflection_m"]["span_1"]["mean"] == pytest.approx(b["max_deflection_m"]["span_1"]["mean"], rel=1e-12)


def test_settings_must_contain_the_paper_case(tmp_path):
    bad = ReproduceSettings(smooth_speeds=(50.0, 100.0))
    with pytest.raises(ValueError, match="smooth_speeds must include 150"):
        reproduce(tmp_path, settings=bad, progress=False)
    assert QUICK.n_modes == 10 and 150.0 in QUICK.sweep_speeds


def test_cli_reproduce_reports_a_bad_output_directory(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    for out in (blocker, blocker / "sub"):
        assert main(["reproduce", "--quick", "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("maglev-jax: error: ") and "--out" in err[0], err
