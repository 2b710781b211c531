"""Monte Carlo roughness studies: speeds × realizations, chunked, resumable, sharded.

Each run draws one guideway profile from a PSD (MODEL.md section 5) with a key
:func:`~maglev_jax.model.profiles.realization_key` ``(seed, r)`` for realization ``r`` (the same profile at every
speed: common random numbers), simulates the crossing and keeps only per-run
metrics. The profiles are samples of the Gaussian process of the PSD by default
(complex Gaussian Fourier coefficients: Rayleigh amplitudes, uniform phases;
the filter model's exact Gaussian AR(1) path), so the scatter, percentiles and
exceedances over realizations are the Gaussian process's;
``ProfileGenerator(amplitudes="fixed")`` (``roughness.amplitudes = "fixed"``)
keeps each bin's exact power with random phases only, the former rule, which
understates the scatter.

Runs are grouped in chunks of one speed; each finished chunk is written
to disk at once (write-then-rename), so an interrupted study (Ctrl-C, SIGKILL)
resumes without recomputing them and ends with the results of an uninterrupted
run. A chunk is split over all devices (``jax.shard_map``); with several
processes or hosts, start every process with
:func:`maglev_jax.studies.distributed.initialize` first: the devices of all
processes then form the mesh, every process gets every chunk's metrics and ends
with the same results, and process 0 alone reads and writes ``out_dir``
(:mod:`maglev_jax.studies.distributed`).

Three engines integrate the runs (``engine=None``, the default, picks ``"fast"`` for a
linear vehicle and ``"fixed-step"`` for a nonlinear one, e.g. the electromagnet of
MODEL.md section 8):

* ``"fast"`` (default): :mod:`maglev_jax.solvers.fast` — fixed sixth-order Gauss–Legendre
  steps in position (A-stable; ``method="rk6"`` for the explicit Runge–Kutta method),
  the step maps built once per speed and shared by the whole
  chunk, the metrics accumulated during the run. Where the geometry has a common
  step (the paper's car and guideway) the profiles are
  :func:`~maglev_jax.model.irregularity.periodic_profile` realizations on the
  harmonics of a period of a whole number of steps, sampled exactly by FFT; the
  free-vibration tail is then rounded to a whole number of steps (≤ half a step).
  Otherwise each profile is the generator's, evaluated at the step nodes.
* ``"fixed-step"``: :mod:`maglev_jax.solvers.fast.nonlinear` — classic RK4 steps of the
  full vector field (any levitation law) on the same step plan and with the same
  profile sampling as ``"fast"``; its metrics come from the run's histories by the
  adaptive solver's formulas. The linear ``"fast"`` engine refuses a nonlinear vehicle.
* ``"diffrax"``: :func:`~maglev_jax.solvers.adaptive.simulate` per run (adaptive steps,
  the generator's Hermite-sampled spectral profiles), needed for ``histories``
  at several speeds.

For a vehicle whose levitation law has a magnet (``EMSLevitation``) every run also
keeps ``contact`` (the gap reached ``δ_min``), ``contact_time_s``, ``air_gap_min_m`` and
``current_peak_a``; the statistics count the runs with a contact per speed
(``n_contact``, ``contact_fraction``, ``contact_realizations``) and leave them out of
the metric statistics (a run's histories after a contact are not physical).

Failed runs (solver failure, non-finite results) are counted per speed and left
out of the statistics, never averaged in.
"""

from __future__ import annotations

import dataclasses
import math
import time

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from .._checks import check_int, check_positive
from .._version import __version__
from ..io.files import run_metadata
from ..model.profiles import ProfileGenerator, realization_keys
from .speeds import check_speeds
from .store import ChunkStore, pad_to
from .distributed import broadcast_arrays, check_same, is_leader, run_on_leader, to_host
from ..outputs.metrics import ride_metrics, select_metrics
from ..solvers.adaptive import SolverConfig, simulate
from ..model.vehicle import assemble
from .engines import pick_engine as _pick_engine, profile_source
from ..outputs.levitation import levitation_metrics
from ..solvers.fast import build_maps, default_dx, lapack_threads, run_batch, run_smooth, step_plan
from ..solvers.fast.nonlinear import fixed_step_plan, run_fixed_step
from ..model.spectra import FilterPSD
from ..solvers.resolution import check_resolution

__all__ = ["ProfileGenerator", "run_metrics", "MonteCarloResult", "run_study", "summarize", "METRICS", "ENGINES",
           "fast_chunk_runner", "fixed_step_chunk_runner", "pick_engine"]

ENGINES = ("fast", "fixed-step", "diffrax")

METRICS = ("max_deflection_m", "car_body_accel_rms_m_s2", "car_body_accel_peak_g", "ride_index")
"""The metrics a study keeps per run (names of :data:`maglev_jax.outputs.metrics.METRICS`)."""
LEVITATION_STATS = ("air_gap_min_m", "current_peak_a")
"""The magnet's per-run values whose statistics a study reports (runs without contact)."""
FORMAT_VERSION = 1
_DIFFER = "parameters, speeds, realizations, seed or chunk size differ"


def run_metrics(guideway, vehicle, speed, key, generator: ProfileGenerator, *, tail_s=0.5,
                probes=None, solver: SolverConfig | None = None, histories: bool = False):
    """Simulate one realization and reduce it to the study's metrics.

    Arguments:
        histories: also return the time histories ``t``, ``deflection`` and
            ``car_body_accel`` (off by default: a study keeps only the metrics).

    Returns:
        Dict: ``max_deflection_m`` ``(n_p,)``; ``car_body_accel_rms_m_s2``
        (RMS over the window at the centre of gravity, largest over the cars),
        ``car_body_accel_peak_g``, ``ride_index`` (eq. 30) and ``success``.
    """
    r = simulate(guideway, vehicle, speed, irregularity=generator(key), tail_s=tail_s, probes=probes,
                 solver=solver)
    return _response_metrics(r, vehicle, histories)


def _response_metrics(r, vehicle, histories):
    """The study's metrics of one run's :class:`~maglev_jax.outputs.response.Response`
    (with the magnet's gap, current and contact for a law that has them)."""
    out = {"max_deflection_m": r.max_deflection(), "success": r.success}
    m = ride_metrics(r) if r.car_body_accel.shape[-1] else {}  # moving forces: no body, NaN
    out.update(select_metrics(m, METRICS[1:]))
    if "gap" in r.levitation:
        out.update(levitation_metrics(r, assemble(vehicle).levitation.gap_min))
    if histories:
        out.update(t=r.t, deflection=r.deflection, car_body_accel=r.car_body_accel)
    return out


@dataclasses.dataclass
class MonteCarloResult:
    """Per-run metrics, ``(n_speeds, n_realizations)`` arrays (deflection has a
    trailing probe axis), and the statistics over the successful runs."""

    speeds: np.ndarray
    runs: dict
    stats: dict
    wall_s: float
    n_computed_chunks: int


def _batched(fn, n_dev):
    """``vmap`` of ``fn`` over (speed, key); split over ``n_dev`` devices when > 1."""
    vf = jax.vmap(fn)
    if n_dev <= 1:
        return jax.jit(vf)
    mesh = jax.sharding.Mesh(np.asarray(jax.devices()[:n_dev]), ("batch",))
    spec = jax.sharding.PartitionSpec("batch")
    # diffrax mixes per-device and replicated values in its control flow: skip the
    # varying-axes type check (every output is per-device along the batch)
    return jax.jit(jax.shard_map(vf, mesh=mesh, in_specs=(spec, spec), out_specs=spec, check_vma=False))


def fast_chunk_runner(guideway, vehicle, speed, generator: ProfileGenerator, *, tail_s=0.5, probes=None,
                      dx: float | None = None, n_dev: int = 1, histories: bool = False, method: str = "gl6",
                      map_budget: float | None = None):
    """The fast engine's chunk function at one speed: ``keys -> metrics``.

    Builds the step plan and maps once (:mod:`maglev_jax.solvers.fast`) and returns a
    jitted function of a batch of keys (split over ``n_dev`` devices, the maps
    replicated), with the metrics of :func:`run_metrics`. Maps that do not fit
    ``map_budget`` (long trains) are built block by block inside every call instead
    (:mod:`maglev_jax.solvers.fast.blocks`); the builds run with one OpenBLAS thread
    (:func:`~maglev_jax.solvers.fast.lapack_threads`).

    Arguments:
        guideway, vehicle, speed, tail_s, probes: the run (concrete).
        generator: the roughness generator (its PSD sets the spectrum, its
            ``amplitudes`` the amplitude rule; with a uniform plan the profiles
            are periodic spectral realizations sampled by FFT, otherwise the
            generator's own).
        dx: position step (m); default ``min(default_dx, λ_min/10)`` (see
            :func:`~maglev_jax.solvers.fast.default_dx`; with the explicit ``rk6``
            ``0.35 V/ω_max``, with ``gl6`` 40 steps per wavelength of the highest
            mode shape).
        method: the engine's integration method, ``"gl6"`` (default, A-stable)
            or ``"rk6"``/``"rk4"`` (explicit; the highest mode limits the step).
        map_budget: the step maps' memory budget in bytes (default
            :data:`~maglev_jax.solvers.fast.MAP_BUDGET_BYTES`).

    Returns:
        ``(run, info)``: the function and a dict with ``dx``, ``n_steps``,
        ``tail_s`` (the tail actually integrated), ``profile`` (its kind and
        amplitude rule, e.g. ``"periodic spectral, gaussian amplitudes, period
        204.5 m, FFT 4096"`` for the paper case at 150 m/s) and ``maps``
        (``"whole"`` or ``"n blocks of k steps"``).
    """
    V = float(speed)
    if dx is None:
        lam = None if generator.psd is None else generator.psd.wavelength_min
        dx = default_dx(guideway, V, theta=0.35, method=method, wavelength_min=lam)
    plan = step_plan(guideway, vehicle, dx, tail_s=tail_s, max_speed=V if tail_s > 0 else None)
    with lapack_threads(1):
        maps = jax.block_until_ready(jax.jit(lambda: build_maps(guideway, vehicle, V, tail_s=tail_s, probes=probes,
                                                                plan=plan, method=method, budget=map_budget))())
    kind, profile_of, _ = profile_source(generator, plan)

    def run(maps, keys):
        B = keys.shape[0]
        if profile_of is None:
            o = run_smooth(maps, B, histories=histories)
        else:
            o = run_batch(maps, jax.vmap(profile_of)(keys), histories=histories)
        out = {"max_deflection_m": o["max_deflection_m"], "success": o["success"]}
        out.update(select_metrics(o, METRICS[1:], (B,)))  # a vehicle without a body: NaN
        if histories:
            out.update(t=o["t"], deflection=o["deflection"], car_body_accel=o.get("car_body_accel"))
        return out

    if n_dev <= 1:
        fn = jax.jit(run)
    else:
        mesh = jax.sharding.Mesh(np.asarray(jax.devices()[:n_dev]), ("batch",))
        spec = jax.sharding.PartitionSpec("batch")
        fn = jax.jit(jax.shard_map(run, mesh=mesh, in_specs=(jax.sharding.PartitionSpec(), spec), out_specs=spec,
                                   check_vma=False))
    info = {"dx_m": float(plan.uniform_h or dx), "n_steps": int(plan.n_steps),
            "tail_s": float(plan.tail_duration(V, tail_s)), "profile": kind,
            "maps": (f"{maps.blocks[2].shape[0]} blocks of {maps.blocks[2].shape[1]} steps" if maps.blocked
                     else "whole")}
    if not maps.blocked:
        return (lambda keys: fn(maps, keys)), info

    def run_blocks(keys):  # the maps are built inside every call
        with lapack_threads(1):
            return jax.block_until_ready(fn(maps, keys))

    return run_blocks, info


def fixed_step_chunk_runner(guideway, vehicle, speed, generator: ProfileGenerator, *, tail_s=0.5, probes=None,
                            dx: float | None = None, n_dev: int = 1, histories: bool = False):
    """The fixed-step engine's chunk function at one speed (any levitation law): ``keys -> metrics``.

    Arguments: as :func:`fast_chunk_runner` (``dx`` default: ``ω_max Δt = 0.35`` and
    ``≤ λ_min/10``, :func:`~maglev_jax.solvers.fast.nonlinear.fixed_step_plan`).

    Returns:
        ``(run, info)`` as :func:`fast_chunk_runner`; the metrics of :func:`run_metrics`.
    """
    V = float(speed)
    lam = None if generator.psd is None else generator.psd.wavelength_min
    plan = fixed_step_plan(guideway, vehicle, V, tail_s=tail_s, dx=dx, wavelength_min=lam)
    kind, profile_of, _ = profile_source(generator, plan)

    def one(key):
        prof = None if profile_of is None else profile_of(key)
        r = run_fixed_step(guideway, vehicle, V, prof, plan=plan, tail_s=tail_s, probes=probes)
        return _response_metrics(r, vehicle, histories)

    fn = _batched_keys(jax.vmap(one), n_dev)
    info = {"dx_m": float(plan.uniform_h or np.max(np.diff(plan.x))), "n_steps": int(plan.n_steps),
            "tail_s": float(plan.tail_duration(V, tail_s)), "profile": kind}
    return fn, info


def _batched_keys(fn, n_dev):
    """``fn`` of a batch of keys, jitted, split over ``n_dev`` devices when > 1."""
    if n_dev <= 1:
        return jax.jit(fn)
    mesh = jax.sharding.Mesh(np.asarray(jax.devices()[:n_dev]), ("batch",))
    spec = jax.sharding.PartitionSpec("batch")
    return jax.jit(jax.shard_map(fn, mesh=mesh, in_specs=(spec,), out_specs=spec, check_vma=False))


def summarize(runs: dict, speeds, probe_names):
    """Mean, std, 5/50/95th percentiles per speed over the successful runs, the
    number of failed runs (solver failure or a non-finite metric) and their
    realization indices (``failed_realizations``); for a magnet law, the runs with a
    contact (``n_contact``, ``contact_fraction`` of the runs that did not fail,
    ``contact_realizations``), left out of the statistics and not counted as failed.
    A statistic with no successful run is ``None``: no NaN or inf reaches the statistics."""
    out = []
    ok_all = runs["success"].astype(bool)
    for s, V in enumerate(np.asarray(speeds)):
        finite = np.all(np.isfinite(runs["max_deflection_m"][s]), axis=-1)
        for m in METRICS[1:]:
            v = runs[m][s]
            finite &= np.isfinite(v) | np.all(np.isnan(v))  # all-NaN: the vehicle has no body
        ok = ok_all[s] & finite
        # a magnet law: a run whose gap reached δ_min is a contact (its later histories, possibly
        # non-finite, are not physical): counted, not averaged and not a solver failure
        hit = runs["contact"][s].astype(bool) if "contact" in runs else np.zeros(ok.shape, bool)
        failed = ~ok & ~hit
        ok = ok & ~hit
        entry = {"speed_m_s": float(V), "n_runs": int(ok.size), "n_failed": int(np.sum(failed)),
                 "failed_realizations": [int(r) for r in np.flatnonzero(failed)]}
        if "contact" in runs:
            entry.update(n_contact=int(hit.sum()), contact_fraction=float(hit.sum() / max(int((~failed).sum()), 1)),
                         contact_realizations=[int(r) for r in np.flatnonzero(hit)])

        def stat(v):
            v = np.asarray(v)[ok]
            if v.size == 0 or np.all(np.isnan(v)):
                return None
            return {"mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)) if v.size > 1 else 0.0,
                    "p5": float(np.percentile(v, 5)), "p50": float(np.percentile(v, 50)),
                    "p95": float(np.percentile(v, 95))}

        entry["max_deflection_m"] = {n: stat(runs["max_deflection_m"][s][:, k]) for k, n in enumerate(probe_names)}
        for m in METRICS[1:] + LEVITATION_STATS:
            if m in runs:
                entry[m] = stat(runs[m][s])
        out.append(entry)
    return out


def _warn_resolution(guideway, vehicle, speeds, generator, tail_s, solver):
    """:func:`~maglev_jax.solvers.resolution.check_resolution` at the fastest speed, with the
    shortest wavelength the generator produces."""
    lam = None
    if generator.psd is not None:
        lam = 2 * float(generator.dx) if isinstance(generator.psd, FilterPSD) else \
            max(float(np.asarray(generator.psd.wavelength_min)), 2 * float(generator.dx))
    check_resolution(guideway, vehicle, float(np.max(speeds)), solver=solver, tail_s=tail_s, wavelength_min=lam,
                     stacklevel=3)


def run_study(guideway, vehicle, speeds, n_realizations: int, generator: ProfileGenerator, *, seed: int = 0,
              tail_s=0.5, probes=None, solver: SolverConfig | None = None, chunk_size: int = 16,
              out_dir=None, resume: bool = False, identity: dict | None = None, progress: bool = True,
              max_chunks: int | None = None, n_devices: int | None = None,
              histories: bool = False, engine: str | None = None, dx: float | None = None,
              method: str = "gl6") -> MonteCarloResult:
    """Run (or resume) a Monte Carlo study over ``speeds × n_realizations``.

    Arguments:
        guideway, vehicle: the models.
        speeds: speeds (m/s).
        n_realizations: profiles per speed.
        generator: a :class:`ProfileGenerator` covering the fastest run.
        seed: realization ``r`` uses ``realization_key(seed, r)``.
        tail_s, probes, solver: as :func:`~maglev_jax.solvers.adaptive.simulate`.
        chunk_size: runs per chunk (one speed per chunk).
        out_dir: where chunks are written; required for ``resume``.
        resume: continue a study found in ``out_dir`` (its identity must match).
        identity: JSON-able description of the study (parameters, seed, ...)
            stored in ``out_dir/study.json`` and checked on resume.
        progress: show a progress bar on stderr.
        max_chunks: stop after computing this many chunks (the rest stays for a
            later ``resume``).
        n_devices: devices to split each chunk over (default: all devices, those of
            every process after :func:`~maglev_jax.studies.distributed.initialize`;
            with several processes it must be all of them).
        histories: keep each run's ``t``, ``deflection`` and ``car_body_accel``
            histories too (in the chunk files and ``runs``); with the fast engine,
            at its step nodes and for one speed only.
        engine: ``"fast"``, ``"fixed-step"`` or ``"diffrax"`` (see the module docstring);
            ``None`` (default): ``"fast"`` for a linear vehicle, ``"fixed-step"`` otherwise.
        dx: the fixed-step engines' position step (m); default as
            :func:`fast_chunk_runner` / :func:`fixed_step_chunk_runner`.
        method: the fast engine's integration method (``"gl6"``, ``"rk6"``, ``"rk4"``).

    Returns:
        :class:`MonteCarloResult`; ``stats`` is ``None`` if the study is not complete.
    """
    speeds = check_speeds(speeds)
    n_realizations = check_int("realizations", n_realizations, 1)
    chunk_size = check_int("chunk_size", chunk_size, 1)
    seed = check_int("seed", seed, 0)
    if not isinstance(generator, ProfileGenerator):
        raise TypeError(f"generator must be a ProfileGenerator, got {type(generator).__name__}")
    n_dev = len(jax.devices()) if n_devices is None else check_int("n_devices", n_devices, 1, len(jax.devices()))
    if jax.process_count() > 1 and n_dev != len(jax.devices()):
        raise ValueError(f"n_devices must be {len(jax.devices())} (every device of the {jax.process_count()} "
                         f"processes) in a study over several processes, got {n_dev}")
    engine = pick_engine(vehicle, engine)
    if dx is not None:
        check_positive("dx", dx)
    if engine != "diffrax" and histories and np.size(speeds) > 1:
        raise ValueError(f"histories with the {engine} engine need a single speed (their length depends on the "
                         "speed); use engine='diffrax'")
    _warn_resolution(guideway, vehicle, speeds, generator, tail_s, solver)
    chunk_size = int(math.ceil(chunk_size / n_dev) * n_dev)
    ident = {"format": FORMAT_VERSION, "speeds_m_s": [float(v) for v in speeds],
             "n_realizations": int(n_realizations), "seed": int(seed), "chunk_size": chunk_size,
             "histories": bool(histories), "engine": engine, **({"dx_m": float(dx)} if dx is not None else {}),
             **({"method": method} if engine == "fast" else {}),
             **(identity or {})}
    check_same(ident, _DIFFER)
    store = _open_store(out_dir, ident, resume, seed)
    if engine == "diffrax":
        fn = lambda V, k: run_metrics(guideway, vehicle, V, k, generator, tail_s=tail_s, probes=probes,  # noqa: E731
                                      solver=solver, histories=histories)
        batched = _batched(fn, n_dev)
        runner = lambda s: (lambda keys: batched(jnp.full((chunk_size,), speeds[s]), keys))  # noqa: E731
    elif engine == "fixed-step":
        runner = lambda s: fixed_step_chunk_runner(guideway, vehicle, float(speeds[s]), generator,  # noqa: E731
                                                   tail_s=tail_s, probes=probes, dx=dx, n_dev=n_dev,
                                                   histories=histories)[0]
    else:
        runner = lambda s: fast_chunk_runner(guideway, vehicle, float(speeds[s]), generator,  # noqa: E731
                                             tail_s=tail_s, probes=probes, dx=dx, n_dev=n_dev,
                                             histories=histories, method=method)[0]
    chunks = [(s, r0) for s in range(speeds.size) for r0 in range(0, n_realizations, chunk_size)]
    t0 = time.perf_counter()
    results, n_done = _run_chunks(store, chunks, runner, seed, n_realizations, chunk_size, max_chunks,
                                  progress and is_leader(),
                                  f"Monte Carlo ({n_realizations} realizations x {speeds.size} speeds)")
    wall = time.perf_counter() - t0
    runs = _gather(results, chunks, speeds.size) if len(results) == len(chunks) else None
    stats = None
    if runs is not None:
        n_p = runs["max_deflection_m"].shape[-1]
        stats = summarize(runs, speeds, [f"probe_{k + 1}" for k in range(n_p)])
    return MonteCarloResult(speeds=speeds, runs=runs, stats=stats, wall_s=wall, n_computed_chunks=n_done)


def pick_engine(vehicle, engine: str | None) -> str:
    """The engine of a Monte Carlo study: ``engine`` checked, or for ``None`` ``"fast"``
    (linear vehicle) / ``"fixed-step"`` (nonlinear levitation law); the rule of every
    study, :func:`maglev_jax.studies.engines.pick_engine`.

    Raises:
        ValueError: an unknown engine.
        NonlinearVehicleError: ``"fast"`` asked for a nonlinear vehicle.
    """
    return _pick_engine(vehicle, engine, ENGINES, "fixed-step")


def _study_header(seed) -> dict:
    """The versions and provenance written beside a new study's identity."""
    meta = run_metadata(seed=seed, command="run_study")
    return {"maglev_jax_version": __version__, "jax_version": jax.__version__,
            "diffrax_version": meta["diffrax_version"], "created": meta["created"], "metadata": meta}


def _open_store(out_dir, ident, resume, seed) -> ChunkStore:
    """The study's chunk store; with several processes only process 0's keeps files
    (the others keep nothing), and its error (unusable ``out_dir``, another study
    there) is raised on every process."""
    store = run_on_leader(lambda: ChunkStore(out_dir, ident, meta_file="study.json", resume=resume, what="study",
                                             differ=_DIFFER,
                                             header=_study_header(seed) if out_dir is not None else None))
    return store if store is not None else ChunkStore(None, ident, meta_file="study.json", what="study")


def _load_finished(store: ChunkStore, chunks) -> dict:
    """The finished chunks found by process 0, ``(s, r0) -> arrays``, on every process."""
    found = {}
    if is_leader():
        for s, r0 in chunks:
            res = store.load(_chunk_name(s, r0))
            if res is not None:
                found.update({f"{_chunk_name(s, r0)}/{k}": v for k, v in res.items()})
    by_name = {_chunk_name(s, r0): (s, r0) for s, r0 in chunks}
    results: dict[tuple[int, int], dict] = {}
    for name_key, v in broadcast_arrays(found).items():
        name, k = name_key.split("/", 1)
        results.setdefault(by_name[name], {})[k] = v
    return results


def _chunk_name(s: int, r0: int) -> str:
    return f"chunk_s{s:03d}_r{r0:07d}"


def _run_chunks(store: ChunkStore, chunks, runner, seed, n_realizations, chunk_size, max_chunks, progress, desc):
    """Load the finished chunks, compute the others (at most ``max_chunks``), each
    saved at once; ``runner(s)`` gives the batch function of speed ``s`` (built once).

    Returns:
        ``(results, n_done)``: chunk ``(s, r0)`` → arrays, and the chunks computed here.
    """
    results = _load_finished(store, chunks)
    todo = [c for c in chunks if c not in results]
    runners: dict[int, object] = {}
    n_done = 0
    bar = tqdm(total=len(chunks), initial=len(chunks) - len(todo), unit="chunk", disable=not progress, desc=desc,
               leave=True)
    try:
        for s, r0 in todo:
            if max_chunks is not None and n_done >= max_chunks:
                break
            idx = np.arange(r0, min(r0 + chunk_size, n_realizations))
            if s not in runners:
                runners[s] = runner(s)
            res = to_host(runners[s](realization_keys(seed, pad_to(idx, chunk_size))))  # every process: all runs
            res = {k: np.asarray(v)[: idx.size] for k, v in res.items()}
            store.save(_chunk_name(s, r0), res)  # process 0 only: the others' stores keep nothing
            results[(s, r0)] = res
            n_done += 1
            bar.update(1)
    finally:
        bar.close()
    return results, n_done


def _gather(results, chunks, n_speeds) -> dict:
    """Every run's arrays, ``(n_speeds, n_realizations, ...)``, from the chunks."""
    runs = {}
    for k in results[chunks[0]]:
        runs[k] = np.stack([np.concatenate([results[(s, r0)][k] for ss, r0 in chunks if ss == s])
                            for s in range(n_speeds)])
    return runs
