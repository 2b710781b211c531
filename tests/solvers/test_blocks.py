"""The fast engine's step maps in blocks (maglev_jax/solvers/fast/blocks.py): the memory
rule, blocked runs equal to whole-map runs (the paper's case and an 8-car train),
gradients through blocks, batches in parts, the tail's split map."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import maglev_jax as mj
from maglev_jax.model.irregularity import CosineSum, periodic_profile
from maglev_jax.model.profiles import ProfileGenerator, realization_keys
from maglev_jax.solvers import fast
from maglev_jax.solvers.fast import blocks
from maglev_jax.studies.montecarlo import fast_chunk_runner

V = 150.0
COS = CosineSum(jnp.array([1e-3, 4e-4]), jnp.array([0.31, 1.7]), jnp.array([0.2, 1.1]))


def _worst(a, b):
    """Largest relative difference over every metric key (integers and flags: equal)."""
    assert set(a) == set(b)
    worst = 0.0
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.dtype.kind != "f":
            assert np.array_equal(x, y), k
            continue
        assert np.array_equal(np.isnan(x), np.isnan(y)), k
        ok = ~np.isnan(x)
        worst = max(worst, float(np.max(np.abs(x[ok] - y[ok]) / np.maximum(np.abs(x[ok]), 1e-300), initial=0.0)))
    return worst


def test_block_rule():
    """Whole maps when they fit the budget; otherwise nearly equal blocks whose build
    fits it (8-car train at the default step: 4836 steps of 232 x 436, 3.9 GB whole)."""
    s = 232 * 436 * 8
    assert blocks.block_plan(1364, 50, 72) == (False, 1364)  # the paper's car: 39 MB, one build block
    blocked, Kb = blocks.block_plan(4836, 232, 436)
    nb = -(-4836 // Kb)
    assert blocked and Kb * blocks.BUILD_FACTOR * s <= blocks.MAP_BUDGET_BYTES
    assert 0 <= nb * Kb - 4836 < nb and (nb, Kb) == (22, 220)
    assert blocks.block_plan(4836, 232, 436, blocks="whole")[0] is False  # 3.6 GiB: allowed, under the refusal limit
    with pytest.raises(ValueError, match="limit 4 GiB"):
        blocks.block_plan(6000, 232, 436, blocks="whole")
    assert blocks.block_plan(100, 50, 72, budget=1.0) == (True, 1)
    assert blocks.block_plan(100, 50, 72, blocks=30) == (True, 25)  # 4 blocks of 25
    with pytest.raises(ValueError, match="blocks must be"):
        blocks.block_plan(100, 50, 72, blocks="some")
    assert blocks.batch_split(256, 1e6, budget=2.6e8) == 256
    assert blocks.batch_split(1024, 786432.0, budget=128 * 2**20) == 147  # 7 parts of at most 170 runs
    assert blocks.batch_split(1000, 786432.0) == 167 and blocks.batch_split(64, 786432.0) == 64


def test_blocked_maps_equal_whole_maps_on_the_paper_case():
    """The paper's case (2 spans, 10 modes, 6-DOF car, 150 m/s, default step): maps in
    5 blocks (the last padded), the batch of FFT-sampled periodic profiles in parts of
    one run, against whole maps and one part: every metric within 1e-12 (measured
    4e-15). With every contact off the beam the tail map's beam-vehicle blocks are
    zero, which the tail's split scan relies on."""
    g, car = mj.paper_guideway(n_spans=2, n_modes=10), mj.paper_car()
    plan = fast.step_plan(g, car, 0.05, tail_s=0.5, max_speed=V)
    psd = mj.Config.from_dict({}).psd()
    keys = jax.random.split(jax.random.PRNGKey(3), 2)
    profs = jax.jit(jax.vmap(lambda k: periodic_profile(k, psd, 4096 * plan.uniform_h)))(keys)
    whole = jax.jit(lambda: fast.build_maps(g, car, V, plan=plan))()
    inb = jax.jit(lambda: fast.build_maps(g, car, V, plan=plan, blocks=300))()
    assert not whole.blocked and whole.M.shape == (1364, 50, 72) and whole.n_tail == 1502
    assert inb.blocked and inb.blocks[2].shape == (5, 273)  # 5 x 273 = 1365: one padded step
    ow = jax.jit(fast.run_batch)(whole, profs)
    ob = jax.jit(lambda m, p: fast.run_batch(m, p, input_budget=1.0))(inb, profs)  # two parts of one run
    assert bool(np.all(ow["success"])) and 0.05 < float(ow["ride_index"][0]) < 0.2
    assert _worst(ow, ob) <= 1e-12
    M, n2, N, n_p = np.asarray(whole.M_tail), 2 * whole.n_modes, 32, whole.sizes[0]
    beam_rows = np.r_[0:n2, N:N + 2 * n_p]
    veh_rows = np.setdiff1d(np.arange(M.shape[0]), beam_rows)
    assert np.all(M[beam_rows][:, n2:] == 0.0) and np.all(M[veh_rows][:, :n2] == 0.0)
    assert np.any(M[beam_rows][:, :n2] != 0.0) and np.any(M[veh_rows][:, N:] != 0.0)


def test_eight_car_train_through_the_fast_engine_in_blocks():
    """An 8-car train (32 frames, 104 states, maps of 220 x 424 per step) at a coarse
    step (2.064 m, 117 crossing steps): the Monte Carlo chunk function with a budget
    that forces 30 blocks of 4 steps equals the one over whole maps (every metric within
    1e-12, measured 1e-15)."""
    cfg = mj.Config.from_dict({"guideway": {"n_modes": 4}, "vehicle": {"n_cars": 8},
                               "roughness": {"wavelength_min": 10.0}, "simulation": {"tail_s": 0.1}})
    g, car = cfg.build()
    gen = ProfileGenerator.covering(cfg.psd(), g, car, V, cfg.tail_s)
    keys = realization_keys(0, 3)
    run_w, info_w = fast_chunk_runner(g, car, V, gen, tail_s=cfg.tail_s, dx=2.4)
    run_b, info_b = fast_chunk_runner(g, car, V, gen, tail_s=cfg.tail_s, dx=2.4, map_budget=20e6)
    assert info_w["maps"] == "whole" and info_b["maps"] == "30 blocks of 4 steps"
    assert info_b["profile"].startswith("periodic spectral") and info_b["n_steps"] == 124
    ow, ob = run_w(keys), run_b(keys)
    assert bool(np.all(ob["success"])) and np.all(np.asarray(ob["ride_index"]) > 0)
    assert np.all(np.asarray(ob["max_deflection_m"]) > 1e-3)
    assert _worst(ow, ob) <= 1e-12


def test_gradient_and_histories_through_blocks():
    """Reverse-mode gradient of the ride index (2-car train, a profile evaluated at the
    nodes) with respect to the secondary stiffness and damping and the speed, through
    maps in blocks: equal to the one through whole maps within 1e-10 (whole maps match
    finite differences in test_engine.py), and the deflection histories equal within
    1e-12."""
    g = mj.paper_guideway(n_spans=2, n_modes=4)
    plan = fast.step_plan(g, mj.paper_car(n_cars=2), 0.4, tail_s=0.1, max_speed=V)

    def ride(p, how):
        car = mj.paper_car(n_cars=2, suspension=mj.paper_suspension(ks=p[0], cs=p[1]))
        o = fast.run_fast(g, car, p[2], COS, tail_s=0.1, plan=plan, blocks=how, histories=True)
        return o["ride_index"], o["deflection"]

    p0 = jnp.array([170300.0, 21150.0, 140.0])
    # compiled as the library compiles the fast engine's programs (fast_jit's options, whatever the
    # session's XLA flags): the 1e-12 below is the rounding of the two block structures under them
    opts = fast.compiler_options()
    gw, hw = jax.jit(jax.grad(lambda p: ride(p, "whole"), has_aux=True), compiler_options=opts)(p0)
    gb, hb = jax.jit(jax.grad(lambda p: ride(p, 37), has_aux=True), compiler_options=opts)(p0)
    assert np.all(np.abs(np.asarray(gb) / np.asarray(gw) - 1) < 1e-10), (gw, gb)
    assert np.all(np.isfinite(np.asarray(gw))) and np.all(np.asarray(gw) != 0)
    assert hb.shape == (plan.n_steps + 1, 2) and _worst({"h": hw}, {"h": hb}) <= 1e-12


def test_lapack_threads_restores_the_count():
    """The build's OpenBLAS threads are set inside the block and restored after it."""
    libs = fast.threads._openblas_libraries()
    before = [int(get()) for get, _ in libs]
    try:
        for _, put in libs:  # a count other than 1 (the suite runs with one thread)
            put(2)
        with fast.lapack_threads(1) as n:
            assert n == len(libs)
            assert all(int(get()) == 1 for get, _ in libs)
        assert [int(get()) for get, _ in libs] == [2] * len(libs)
    finally:
        for (_, put), k in zip(libs, before):
            put(k)


def test_profiles_evaluated_at_the_nodes_count_their_harmonics():
    """A periodic profile that the FFT path cannot sample (its period shorter than the
    run) is summed at every node: the part size must count its harmonics' temporaries,
    else a batch of 32 such profiles on 991 m of track asked for 83 GB in one part. Its
    batch in parts equals the runs one by one."""
    from maglev_jax.solvers.fast.run import _input_bytes

    psd = mj.spectra.PowerLaw(A=4.032e-7, w=2.0, wavelength_min=2.0, wavelength_max=100.0)
    g, car = mj.make_guideway(4, 24.768, rigid=True), mj.paper_car()
    plan = fast.step_plan(g, car, 0.2, tail_s=0.0)
    maps = jax.jit(lambda: fast.build_maps(g, car, 100.0, tail_s=0.0, plan=plan))()
    keys = jax.random.split(jax.random.PRNGKey(11), 3)
    profs = jax.jit(jax.vmap(lambda k: periodic_profile(k, psd, 256 * plan.uniform_h)))(keys)  # 51 m < the 118 m run
    n_h = int(profs.coef_re.shape[-1])
    points = maps.dts.shape[0] * maps.sizes[-1] * maps.xnodes.shape[-1]
    assert n_h > 10 and _input_bytes(maps, profs) >= 4 * n_h * points * 8
    budget = 1.5 * _input_bytes(maps, profs)  # one run per part
    parts = jax.jit(lambda m, p: fast.run_batch(m, p, input_budget=budget))(maps, profs)
    for i in range(3):
        one = jax.jit(fast.run_maps)(maps, jax.tree_util.tree_map(lambda a: a[i], profs))
        assert abs(float(parts["ride_index"][i]) / float(one["ride_index"]) - 1) < 1e-12
