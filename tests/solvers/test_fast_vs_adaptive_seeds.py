"""The fast step-map engine against the adaptive diffrax solver on several rough
profiles, metric by metric, and the rigid-track frequency-domain check through the
fast engine (maglev_jax/solvers/fast, maglev_jax/solvers/frequency.py).

Set-up (paper case, MODEL.md sections 2-5): two spans of Table 1 with 4 modes, the
paper car, V = 150 m/s, a free-vibration tail of 0.1 s, the default roughness of a
parameter file (power law A = 4.032e-7, w = 2, wavelengths 0.5-100 m, Gaussian
amplitudes) as periodic profiles of PRNG keys 0, 1, 2. The fast engine runs the Monte
Carlo runner's step, ``default_dx(..., wavelength_min=0.5)`` = lambda_min/10, on the
uniform plan, so its nodes are the instants ``k h / V`` of one grid (crossing and tail).

The adaptive runs (tsit5, rtol 1e-8, atol 1e-12) save ``REFINE = 4`` instants per fast
step: every REFINE-th saved instant *is* a fast node (checked), so each metric can be
compared twice:

* at the fast nodes (the adaptive samples at the same instants): the same numbers up to
  the two integrations' errors, 1e-6 relative;
* against the dense adaptive samples (the accurate value): deflections (both engines
  refine their peak inside a step) 1e-6, RMS values 2e-5 / 1e-4, and the peaks of
  accelerations and air gap, which the fast engine reads at its step nodes, within the
  bound the node spacing allows (``node_sampling_bound``).

Runtime: one fast map build and one adaptive compilation shared by the three seeds
(module fixtures); about 35 s of CPU time for the file.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.model.irregularity import periodic_profile
from maglev_jax.outputs.metrics import ALIASES, METRICS
from maglev_jax.solvers import fast
from maglev_jax.solvers.fast.inputs import fft_ready
from maglev_jax.solvers.resolution import wavelength_step
from maglev_jax.studies.engines import periodic_layout

# the module fixtures are computed once: the whole module runs on one pytest-xdist worker
pytestmark = pytest.mark.xdist_group("solvers_test_fast_vs_adaptive_seeds")

V = 150.0
N_MODES = 4
TAIL = 0.1
SEEDS = (0, 1, 2)
REFINE = 4  # adaptive saved instants per fast step
N_FFT = 4096  # period of the profiles: N_FFT steps, 204.5 m, longer than the 83 m a run sees

DEFLECTION_KEYS = ("max_deflection_m", "static_deflection_m", "daf")
RMS_KEYS = ("ride_index", "car_body_accel_rms_m_s2", "car_end_accel_rms_m_s2", "pitch_accel_rms_rad_s2",
            "frame_accel_rms_m_s2")
PEAK_KEYS = ("car_body_accel_peak_m_s2", "car_body_accel_peak_g", "car_end_accel_peak_m_s2",
             "car_end_accel_peak_g", "frame_accel_peak_m_s2", "frame_accel_peak_g", "air_gap_variation_peak_m")


# --- the runs --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def runs():
    g, car = mj.paper_guideway(n_spans=2, n_modes=N_MODES), mj.paper_car()
    psd = mj.Config.from_dict({}).psd()
    dx = fast.default_dx(g, V, wavelength_min=float(psd.wavelength_min))
    plan = fast.step_plan(g, car, dx, tail_s=TAIL, max_speed=V)
    assert plan.uniform_h is not None
    h = plan.uniform_h
    keys = jnp.stack([jax.random.PRNGKey(s) for s in SEEDS])
    profiles = jax.jit(jax.vmap(lambda k: periodic_profile(k, psd, N_FFT * h)))(keys)
    with fast.lapack_threads(1):  # the maps' many small solves: one BLAS thread (as the studies do)
        maps = jax.block_until_ready(jax.jit(lambda: fast.build_maps(g, car, V, tail_s=TAIL, plan=plan))())
    out = jax.device_get(jax.jit(fast.run_batch)(maps, profiles))
    tail = plan.tail_duration(V, TAIL)
    n_nodes = plan.n_steps + 1
    solver = mj.SolverConfig(rtol=1e-8, atol=1e-12, n_save=REFINE * (n_nodes - 1) + 1)
    sim = jax.jit(lambda p: mj.simulate(g, car, V, irregularity=p, tail_s=tail, solver=solver))
    refs = []
    for i in range(len(SEEDS)):
        r = jax.device_get(sim(jax.tree_util.tree_map(lambda a: a[i], profiles)))
        assert bool(r.success)
        refs.append(r)
    # the instants of the uniform plan: k h / V, crossing and tail alike
    jumps = np.sort(np.concatenate([plan.offsets, plan.total_length + plan.offsets])) / V
    return {"fast": out, "refs": refs, "h": h, "dt_node": h / V, "n_nodes": n_nodes, "jumps": jumps}


def at_nodes(r):
    """The adaptive response at the fast engine's nodes (every REFINE-th saved instant)."""
    return r.__class__(**{**vars(r), **{k: np.asarray(getattr(r, k))[::REFINE] for k in (
        "t", "deflection", "car_body_accel", "pitch_accel", "car_end_accel", "frame_accel", "air_gap")}})


def fast_metric(runs, k, i):
    return np.asarray(runs["fast"][k][i], float)


def rel(a, b):
    return np.max(np.abs(np.asarray(a, float) / np.asarray(b, float) - 1.0))


def test_the_adaptive_saves_include_every_fast_node(runs):
    """Every REFINE-th saved instant is a fast node ``k h / V`` (to rounding): the node
    comparisons below compare values at the same instants. Would catch a plan whose tail
    steps are not ``h`` (so the windows differ) or a window of another length."""
    t = np.asarray(runs["refs"][0].t)
    assert t.size == REFINE * (runs["n_nodes"] - 1) + 1
    np.testing.assert_allclose(t[::REFINE], np.arange(runs["n_nodes"]) * runs["dt_node"], rtol=1e-12, atol=1e-15)


def test_every_shared_metric_is_compared(runs):
    """The metrics the two engines share are exactly the ones this module compares:
    a metric added to the registry (or a fast-engine key renamed) fails here until it
    gets a comparison."""
    shared = (set(runs["fast"]) & (set(mj.ride_metrics(runs["refs"][0])) | set(DEFLECTION_KEYS))) - set(ALIASES)
    assert shared == set(METRICS)
    assert set(METRICS) == set(DEFLECTION_KEYS) | set(RMS_KEYS) | set(PEAK_KEYS)


# --- deflection and DAF -------------------------------------------------------------------------


@pytest.mark.parametrize("i", range(len(SEEDS)), ids=[f"key{s}" for s in SEEDS])
def test_deflection_and_daf_match_the_dense_adaptive_run(runs, i):
    """Max deflection per midspan and DAF (eq. 31) within 1e-6 of the adaptive run (the
    two integrations agree to ~1e-7 here; both refine the peak inside a step: the fast
    engine by the cubic Hermite interpolant, the adaptive by a parabola through its
    densest samples); the static deflection, exact in both, to 1e-9.

    Would catch the deflection peak read only at step ends (it is then ~1e-5 low at this
    step: the beam's ~6 Hz motion sampled every 3.3e-4 s), a DAF normalised by another
    static deflection, or the probes swapped."""
    r = runs["refs"][i]
    assert rel(fast_metric(runs, "max_deflection_m", i), r.max_deflection()) < 1e-6
    assert rel(fast_metric(runs, "static_deflection_m", i), r.static_deflection) < 1e-9
    assert rel(fast_metric(runs, "daf", i), r.daf()) < 1e-6


# --- RMS values and the ride index -------------------------------------------------------------


@pytest.mark.parametrize("i", range(len(SEEDS)), ids=[f"key{s}" for s in SEEDS])
def test_rms_and_ride_index_match_the_adaptive_run(runs, i):
    """RMS values over the window (trapezoidal rule) and the ride index (eq. 30).

    At the fast nodes: the same trapezoid on the same instants, 1e-6 (the integrations'
    errors), except the frame RMS, for which the fast engine uses the one-sided limits
    at the 8 instants a contact enters or leaves the beam (the frame acceleration jumps
    there) where the adaptive sample has the right-hand value only.

    Against the dense run: 2e-5 for the body, end and pitch channels (the node
    trapezoid's O(dt^2) error, measured <= 7e-6 on these seeds) and 1e-4 for the frames
    (the dense trapezoid straddles the 8 jumps, an O(dt |jump| |a|) error, measured
    <= 2e-5).

    Would catch a wrong window length T in sqrt(int a^2 dt / T) (a missed or doubled
    tail step is ~1e-4), a wrong lever arm in eq. (30) in one engine, the pitch left out
    of the car ends, or a wrong frame channel."""
    r = runs["refs"][i]
    dense, nodes = mj.ride_metrics(r), mj.ride_metrics(at_nodes(r))
    for k in RMS_KEYS:
        f = fast_metric(runs, k, i)
        if k != "frame_accel_rms_m_s2":
            assert rel(f, nodes[k]) < 1e-6, (k, f, float(nodes[k]))
        tol = 1e-4 if k == "frame_accel_rms_m_s2" else 2e-5
        assert rel(f, dense[k]) < tol, (k, f, float(dense[k]))


# --- peaks ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("i", range(len(SEEDS)), ids=[f"key{s}" for s in SEEDS])
def test_peaks_equal_the_adaptive_peaks_at_the_same_instants(runs, i):
    """The fast engine reads every acceleration and air-gap peak at its step nodes: there
    it equals the peak of the adaptive samples at the same instants to 1e-6. For the
    frames the fast engine also sees the left-hand limits at the jumps, so its peak may
    only be larger (and not beyond the dense run's, next test). The peaks in g are the
    ones in m/s^2 over g = 9.81 (MODEL.md section 1) in both engines.

    Would catch a signed maximum instead of max |a|, a peak that misses the initial node,
    the tail or every other node, the car ends taken as z'' +- L_v theta'' (not L_v/2),
    or a wrong g."""
    nodes = mj.ride_metrics(at_nodes(runs["refs"][i]))
    for k in PEAK_KEYS:
        f = fast_metric(runs, k, i)
        if k.startswith("frame_"):
            assert f >= float(nodes[k]) * (1 - 1e-6), (k, f, float(nodes[k]))
        else:
            assert rel(f, nodes[k]) < 1e-6, (k, f, float(nodes[k]))
    for k in ("car_body_accel", "car_end_accel", "frame_accel"):
        assert rel(fast_metric(runs, f"{k}_peak_g", i) * 9.81, fast_metric(runs, f"{k}_peak_m_s2", i)) < 1e-14


def node_sampling_bound(t, x, jumps, dt):
    """How far a peak read every ``dt`` can fall below the sup of the sampled channels
    ``x`` ``(nt, n_channels)``: at the sup ``t*`` of a smooth stretch ``x' = 0``, the
    nearest node lies within ``dt/2``, so ``|x(t_k)| >= |x(t*)| - sup|x''| (dt/2)^2 / 2``
    (Taylor); a sup at a jump or kink is a node of the fast engine and is read exactly.
    ``sup|x''|`` is estimated by second differences of the dense samples, leaving out
    the stencils across the jump instants."""
    dtd = t[1] - t[0]
    d2 = np.abs(x[2:] - 2 * x[1:-1] + x[:-2]) / dtd**2
    near = np.min(np.abs(t[1:-1, None] - jumps[None, :]), axis=1) <= 1.01 * dtd
    return 0.5 * float(np.max(d2[~near])) * (dt / 2) ** 2


CHANNELS = {"car_body_accel_peak_m_s2": "car_body_accel", "car_end_accel_peak_m_s2": "car_end_accel",
            "frame_accel_peak_m_s2": "frame_accel", "air_gap_variation_peak_m": "air_gap"}


@pytest.mark.parametrize("i", range(len(SEEDS)), ids=[f"key{s}" for s in SEEDS])
def test_peaks_are_within_the_node_sampling_bound_of_the_dense_peak(runs, i):
    """The fast engine's node peaks against the dense adaptive peak (4 samples per fast
    step): never above it by more than the dense samples' own sampling error (bound of
    ``node_sampling_bound`` at the dense spacing, x1.25 for the second-difference
    estimate of sup|x''|, + 1e-6 for the integrations), and never below it by more than
    the bound at the node spacing (x1.25). The g values follow by the previous test.

    On these seeds the frame-acceleration peak read at the nodes is 0.8-1.2 % below the
    dense peak (the frames carry the roughness up to V/lambda_min = 300 Hz, 10 steps per
    period), the car-end peak up to 0.22 %, the air gap up to 0.16 %, the car body up to
    0.06 %: what a node-only peak costs at the Monte Carlo runner's default step; that
    is up to 0.6 of the bound below.

    Would catch a peak read at fewer instants than the steps (e.g. only at the ends of
    map blocks, or of every other step) and a peak larger than the physical one (e.g.
    the frame acceleration of a contact off the beam counted with the wrong rows)."""
    r = runs["refs"][i]
    t = np.asarray(r.t)
    dense = mj.ride_metrics(r)
    for k, name in CHANNELS.items():
        x = np.asarray(getattr(r, name)).reshape(t.size, -1)
        f, d = fast_metric(runs, k, i), float(dense[k])
        below = 1.25 * node_sampling_bound(t, x, runs["jumps"], runs["dt_node"])
        above = 1.25 * node_sampling_bound(t, x, runs["jumps"], t[1] - t[0]) + 1e-6 * d
        assert d - below <= f <= d + above, (k, f, d, below, above)


# --- the frequency-domain check through the fast engine ---------------------------------------------


def test_rigid_track_body_rms_over_a_batch_matches_the_transfer_function():
    """Rigid track (MODEL.md section 3: no beam, irregularity only), 40 spans = 991 m at
    100 m/s (10 s), 128 Gaussian periodic profiles (period 1636 m, the Monte Carlo runner's
    FFT layout) of a power law with
    wavelengths 2-100 m, one ``run_batch`` of the fast engine: the mean square of the
    car-body acceleration over the realizations (its accumulated RMS, squared) against
    the frequency domain, ``body_accel_rms(car, psd, V)^2 = int |H|^2 S_t d omega``.

    Tolerance: 4 standard errors of the mean square (the sample standard deviation of
    the 128 per-run mean squares / sqrt(128): about 1.2 %; each run's mean square over
    10 s scatters by ~14 %) plus 1 % for the start-up transient inside the window (the
    states start at rest on a non-zero profile; measured about 0.3 %). The profiles sit
    on the harmonics of the period, whose expected power sum_m |H(V Omega_m)|^2 p_m
    equals the integral to 1e-3 (checked: a bin-power or delay error would show there).

    Would catch a wrong PSD convention (one- vs two-sided: a factor 2), the profile slope
    ``s' = V h'`` with a wrong speed factor, wrong delays ``d_i / V`` between the four
    frames, or a fast-engine RMS with a wrong window."""
    psd = mj.spectra.PowerLaw(A=4.032e-7, w=2.0, wavelength_min=2.0, wavelength_max=100.0)
    g = mj.make_guideway(40, 24.768, rigid=True)
    car = mj.paper_car()
    Vr, n_real = 100.0, 128
    # the resolution rule's step, lambda_min/10 (on rigid track the engine's default_dx is V * 1 ms)
    plan = fast.step_plan(g, car, wavelength_step(float(psd.wavelength_min)), tail_s=0.0)
    assert plan.uniform_h is not None
    period, _ = periodic_layout(plan)  # the Monte Carlo runner's period: the FFT sampling covers every node
    with fast.lapack_threads(1):
        maps = jax.block_until_ready(jax.jit(lambda: fast.build_maps(g, car, Vr, tail_s=0.0, plan=plan))())
    keys = jax.random.split(jax.random.PRNGKey(11), n_real)
    profiles = jax.jit(jax.vmap(lambda k: periodic_profile(k, psd, period)))(keys)
    assert fft_ready(maps, jax.tree_util.tree_map(lambda a: a[0], profiles))
    out = jax.device_get(jax.jit(fast.run_batch)(maps, profiles))
    assert np.all(out["success"])
    ms = np.asarray(out["car_body_accel_rms_m_s2"]) ** 2
    predicted = float(jax.jit(lambda: mj.body_accel_rms(car, psd, Vr))()) ** 2
    # the harmonics' expected power against the integral
    om = np.asarray(jax.tree_util.tree_map(lambda a: a[0], profiles).wavenumbers())
    lo, hi = (float(b) for b in psd.band())
    d_om = 2 * np.pi / period
    p_m = np.asarray(psd.band_integral(jnp.asarray(np.maximum(om - d_om / 2, lo)),
                                       jnp.asarray(np.minimum(om + d_om / 2, hi))))
    H = np.asarray(jax.jit(lambda w: mj.body_accel_transfer(car, w, Vr))(jnp.asarray(Vr * om)))
    assert abs(np.sum(np.abs(H) ** 2 * p_m) / predicted - 1) < 1e-3
    se = np.std(ms, ddof=1) / np.sqrt(n_real) / predicted
    ratio = np.mean(ms) / predicted
    print(f"rigid track, fast engine: mean square / |H|^2 S_t = {ratio:.4f} (standard error {se:.4f}); "
          f"RMS {np.sqrt(np.mean(ms)):.5f} vs {np.sqrt(predicted):.5f} m/s^2")
    assert se < 0.03  # the batch is large enough for the tolerance below to mean something
    assert abs(ratio - 1) < 4 * se + 0.01, (ratio, se)
