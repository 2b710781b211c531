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
run. A chunk is split over all local devices (``jax.shard_map``); with several
hosts, start every process with ``jax.distributed.initialize()`` first: the
devices of all hosts then form the mesh.

Two engines integrate the runs:

* ``"fast"`` (default): :mod:`maglev_jax.solvers.engine` — fixed sixth-order Gauss–Legendre
  steps in position (A-stable; ``method="rk6"`` for the explicit Runge–Kutta method),
  the step maps built once per speed and shared by the whole
  chunk, the metrics accumulated during the run. Where the geometry has a common
  step (the paper's car and guideway) the profiles are
  :func:`~maglev_jax.model.irregularity.periodic_profile` realizations on the
  harmonics of a period of a whole number of steps, sampled exactly by FFT; the
  free-vibration tail is then rounded to a whole number of steps (≤ half a step).
  Otherwise each profile is the generator's, evaluated at the step nodes.
* ``"diffrax"``: :func:`~maglev_jax.solvers.adaptive.simulate` per run (adaptive steps,
  the generator's Hermite-sampled spectral profiles), needed for ``histories``
  at several speeds.

Failed runs (solver failure, non-finite results) are counted per speed and left
out of the statistics, never averaged in.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_int, check_positive
from ..io.files import atomic_savez, atomic_write_text
from ..model.profiles import ProfileGenerator, realization_keys
from ..outputs.metrics import ride_metrics
from ..solvers.adaptive import SolverConfig, simulate
from ..model.spectra import FilterPSD
from ..model.vehicle import G

__all__ = ["ProfileGenerator", "run_metrics", "MonteCarloResult", "run_study", "summarize", "METRICS", "ENGINES",
           "fast_chunk_runner"]

ENGINES = ("fast", "diffrax")

METRICS = ("max_deflection_m", "car_body_accel_rms_m_s2", "car_body_accel_peak_g", "ride_index")
FORMAT_VERSION = 1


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
    out = {"max_deflection_m": r.max_deflection(), "success": r.success}
    if r.car_body_accel.shape[-1]:
        m = ride_metrics(r)
        out.update(car_body_accel_rms_m_s2=m["car_body_accel_rms"], car_body_accel_peak_g=m["car_body_accel_peak"] / G,
                   ride_index=m["ride_index"])
    else:  # moving forces: no body
        out.update(car_body_accel_rms_m_s2=jnp.nan, car_body_accel_peak_g=jnp.nan, ride_index=jnp.nan)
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
                      dx: float | None = None, n_dev: int = 1, histories: bool = False, method: str = "gl6"):
    """The fast engine's chunk function at one speed: ``keys -> metrics``.

    Builds the step plan and maps once (:mod:`maglev_jax.solvers.engine`) and returns a
    jitted function of a batch of keys (split over ``n_dev`` devices, the maps
    replicated), with the metrics of :func:`run_metrics`.

    Arguments:
        guideway, vehicle, speed, tail_s, probes: the run (concrete).
        generator: the roughness generator (its PSD sets the spectrum, its
            ``amplitudes`` the amplitude rule; with a uniform plan the profiles
            are periodic spectral realizations sampled by FFT, otherwise the
            generator's own).
        dx: position step (m); default ``min(default_dx, λ_min/10)`` (see
            :func:`~maglev_jax.solvers.engine.default_dx`; with the explicit ``rk6``
            ``0.35 V/ω_max``, with ``gl6`` 40 steps per wavelength of the highest
            mode shape).
        method: the engine's integration method, ``"gl6"`` (default, A-stable)
            or ``"rk6"``/``"rk4"`` (explicit; the highest mode limits the step).

    Returns:
        ``(run, info)``: the function and a dict with ``dx``, ``n_steps``,
        ``tail_s`` (the tail actually integrated) and ``profile`` (its kind and
        amplitude rule, e.g. ``"periodic spectral, gaussian amplitudes, period
        204.5 m, FFT 4096"`` for the paper case at 150 m/s).
    """
    from ..solvers.engine import build_maps, default_dx, run_batch, step_plan
    from ..model.irregularity import periodic_profile

    V = float(speed)
    if dx is None:
        dx = default_dx(guideway, V, theta=0.35, method=method)
        if generator.psd is not None:
            dx = min(dx, float(generator.psd.wavelength_min) / 10.0)
    plan = step_plan(guideway, vehicle, dx, tail_s=tail_s, max_speed=V if tail_s > 0 else None)
    maps = jax.jit(lambda: build_maps(guideway, vehicle, V, tail_s=tail_s, probes=probes, plan=plan,
                                      method=method))()
    psd = generator.psd
    if psd is None:
        kind = "smooth"
        profile_of = None
    elif plan.uniform_h is not None and not isinstance(psd, FilterPSD):
        k_max = int(round(float(np.max(plan.offsets)) / plan.uniform_h))
        n_fft = 1 << int(math.ceil(math.log2(plan.n_steps + k_max + 2)))
        period = n_fft * plan.uniform_h
        kind = f"periodic spectral, {generator.amplitudes} amplitudes, period {period:.4g} m, FFT {n_fft}"
        profile_of = lambda k: periodic_profile(k, psd, period, amplitudes=generator.amplitudes)  # noqa: E731
    elif isinstance(psd, FilterPSD):
        kind = "generator, filter (exact Gaussian AR(1) path)"
        profile_of = generator
    else:
        kind = f"generator, spectral, {generator.amplitudes} amplitudes"
        profile_of = generator

    def run(maps, keys):
        B = keys.shape[0]
        if profile_of is None:
            from ..solvers.engine import _integrate

            o = jax.tree_util.tree_map(lambda a: jnp.moveaxis(a, -1, 0),
                                       _integrate(maps, _smooth_source(maps, B), histories))
        else:
            o = run_batch(maps, jax.vmap(profile_of)(keys), histories=histories)
        out = {"max_deflection_m": o["max_deflection_m"], "success": o["success"]}
        if "ride_index" in o:
            out.update(car_body_accel_rms_m_s2=o["car_body_accel_rms_m_s2"],
                       car_body_accel_peak_g=o["car_body_accel_peak_m_s2"] / G, ride_index=o["ride_index"])
        else:
            nan = jnp.full((B,), jnp.nan)
            out.update(car_body_accel_rms_m_s2=nan, car_body_accel_peak_g=nan, ride_index=nan)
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
            "tail_s": float(plan.tail_duration(V, tail_s)), "profile": kind}
    return (lambda keys: fn(maps, keys)), info


def _smooth_source(maps, B):
    nn = maps.xnodes.shape[-1]
    nc = maps.sizes[-1]
    return ("nodes", jnp.zeros((maps.dts.shape[0], nc * nn * 2, B)))


def summarize(runs: dict, speeds, probe_names):
    """Mean, std, 5/50/95th percentiles per speed over the successful runs, the
    number of failed runs (solver failure or a non-finite metric) and their
    realization indices (``failed_realizations``). A statistic with no successful
    run is ``None``: no NaN or inf reaches the statistics."""
    out = []
    ok_all = runs["success"].astype(bool)
    for s, V in enumerate(np.asarray(speeds)):
        finite = np.all(np.isfinite(runs["max_deflection_m"][s]), axis=-1)
        for m in METRICS[1:]:
            v = runs[m][s]
            finite &= np.isfinite(v) | np.all(np.isnan(v))  # all-NaN: the vehicle has no body
        ok = ok_all[s] & finite
        entry = {"speed_m_s": float(V), "n_runs": int(ok.size), "n_failed": int(np.sum(~ok)),
                 "failed_realizations": [int(r) for r in np.flatnonzero(~ok)]}

        def stat(v):
            v = np.asarray(v)[ok]
            if v.size == 0 or np.all(np.isnan(v)):
                return None
            return {"mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)) if v.size > 1 else 0.0,
                    "p5": float(np.percentile(v, 5)), "p50": float(np.percentile(v, 50)),
                    "p95": float(np.percentile(v, 95))}

        entry["max_deflection_m"] = {n: stat(runs["max_deflection_m"][s][:, k]) for k, n in enumerate(probe_names)}
        for m in METRICS[1:]:
            entry[m] = stat(runs[m][s])
        out.append(entry)
    return out


def _check_speeds(speeds, name="speeds"):
    """Speeds as a 1-D float array, each finite and > 0, at least one."""
    arr = np.atleast_1d(np.asarray(check_positive(name, speeds), float))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name} must list at least one speed (m/s) in a 1-D list, got shape {arr.shape}")
    return arr


def _warn_resolution(guideway, vehicle, speeds, generator, tail_s, solver):
    """:func:`~maglev_jax.solvers.resolution.check_resolution` at the fastest speed, with the
    shortest wavelength the generator produces."""
    from ..solvers.resolution import check_resolution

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
              histories: bool = False, engine: str = "fast", dx: float | None = None,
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
        n_devices: devices to split each chunk over (default: all local devices).
        histories: keep each run's ``t``, ``deflection`` and ``car_body_accel``
            histories too (in the chunk files and ``runs``); with the fast engine,
            at its step nodes and for one speed only.
        engine: ``"fast"`` (default) or ``"diffrax"`` (see the module docstring).
        dx: the fast engine's position step (m); default as
            :func:`fast_chunk_runner`.
        method: the fast engine's integration method (``"gl6"``, ``"rk6"``, ``"rk4"``).

    Returns:
        :class:`MonteCarloResult`; ``stats`` is ``None`` if the study is not complete.
    """
    from tqdm import tqdm

    from .._version import __version__

    speeds = _check_speeds(speeds)
    n_realizations = check_int("realizations", n_realizations, 1)
    chunk_size = check_int("chunk_size", chunk_size, 1)
    seed = check_int("seed", seed, 0)
    if not isinstance(generator, ProfileGenerator):
        raise TypeError(f"generator must be a ProfileGenerator, got {type(generator).__name__}")
    n_dev = len(jax.devices()) if n_devices is None else check_int("n_devices", n_devices, 1, len(jax.devices()))
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {list(ENGINES)}, got {engine!r}")
    if dx is not None:
        check_positive("dx", dx)
    if engine == "fast" and histories and np.size(speeds) > 1:
        raise ValueError("histories with the fast engine need a single speed (their length depends on the speed); "
                         "use engine='diffrax'")
    _warn_resolution(guideway, vehicle, speeds, generator, tail_s, solver)
    chunk_size = int(math.ceil(chunk_size / n_dev) * n_dev)
    ident = {"format": FORMAT_VERSION, "speeds_m_s": [float(v) for v in speeds],
             "n_realizations": int(n_realizations), "seed": int(seed), "chunk_size": chunk_size,
             "histories": bool(histories), "engine": engine, **({"dx_m": float(dx)} if dx is not None else {}),
             **({"method": method} if engine == "fast" else {}),
             **(identity or {})}
    out = None
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        meta_path = out / "study.json"
        if meta_path.exists():
            if not resume:
                raise ValueError(f"--out {str(out)!r} already holds a study; pass --resume to continue it "
                                 "or choose another directory")
            stored = json.loads(meta_path.read_text())
            if stored.get("identity") != json.loads(json.dumps(ident)):
                raise ValueError(f"--out {str(out)!r} holds a different study (parameters, speeds, realizations, "
                                 "seed or chunk size differ); choose another directory")
        else:
            from ..io.files import run_metadata

            meta = run_metadata(seed=seed, command="run_study")
            atomic_write_text(meta_path, json.dumps({
                "identity": ident, "maglev_jax_version": __version__, "jax_version": jax.__version__,
                "diffrax_version": meta["diffrax_version"], "created": meta["created"], "metadata": meta},
                indent=2))
    elif resume:
        raise ValueError("resume needs an output directory (--out DIR)")

    fn = lambda V, k: run_metrics(guideway, vehicle, V, k, generator, tail_s=tail_s, probes=probes,  # noqa: E731
                                  solver=solver, histories=histories)
    batched = _batched(fn, n_dev) if engine == "diffrax" else None
    fast_runners: dict[int, object] = {}

    chunks = [(s, r0) for s in range(speeds.size) for r0 in range(0, n_realizations, chunk_size)]
    results: dict[tuple[int, int], dict] = {}
    todo = []
    for s, r0 in chunks:
        path = out / f"chunk_s{s:03d}_r{r0:07d}.npz" if out is not None else None
        if path is not None and path.exists():
            with np.load(path) as z:
                results[(s, r0)] = {k: z[k] for k in z.files}
        else:
            todo.append((s, r0, path))

    t0 = time.perf_counter()
    n_done = 0
    bar = tqdm(total=len(chunks), initial=len(chunks) - len(todo), unit="chunk", disable=not progress,
               desc=f"Monte Carlo ({n_realizations} realizations x {speeds.size} speeds)", leave=True)
    try:
        for s, r0, path in todo:
            if max_chunks is not None and n_done >= max_chunks:
                break
            idx = np.arange(r0, min(r0 + chunk_size, n_realizations))
            pad = np.concatenate([idx, np.full(chunk_size - idx.size, idx[-1])])
            keys = realization_keys(seed, pad)
            if engine == "fast":
                if s not in fast_runners:
                    fast_runners[s] = fast_chunk_runner(guideway, vehicle, float(speeds[s]), generator, tail_s=tail_s,
                                                        probes=probes, dx=dx, n_dev=n_dev, histories=histories,
                                                        method=method)[0]
                res = jax.device_get(fast_runners[s](keys))
            else:
                V = jnp.full((chunk_size,), speeds[s])
                res = jax.device_get(batched(V, keys))
            res = {k: np.asarray(v)[: idx.size] for k, v in res.items()}
            if path is not None:
                atomic_savez(path, **res)
            results[(s, r0)] = res
            n_done += 1
            bar.update(1)
    finally:
        bar.close()
    wall = time.perf_counter() - t0

    complete = len(results) == len(chunks)
    runs = None
    stats = None
    if complete:
        runs = {}
        for k in results[chunks[0]]:
            per_speed = []
            for s in range(speeds.size):
                per_speed.append(np.concatenate([results[(s, r0)][k] for ss, r0 in chunks if ss == s]))
            runs[k] = np.stack(per_speed)
        n_p = runs["max_deflection_m"].shape[-1]
        stats = summarize(runs, speeds, [f"probe_{k + 1}" for k in range(n_p)])
    return MonteCarloResult(speeds=speeds, runs=runs, stats=stats, wall_s=wall, n_computed_chunks=n_done)
