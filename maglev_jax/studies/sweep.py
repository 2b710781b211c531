"""Speed sweeps: deflection, static deflection and DAF per probe over a grid of
speeds, vmapped over speeds (MODEL.md section 6, paper section 5.3).

A sweep may be split into chunks of ``chunk_size`` speeds, each one batched
call of the same compiled function. With ``out_dir`` every finished chunk is
written at once (write-then-rename), so an interrupted sweep (Ctrl-C, SIGKILL)
resumes with ``resume=True`` without recomputing finished chunks and ends with
exactly the numbers of an uninterrupted sweep with the same ``chunk_size``.
A speed at which the solver fails is flagged (``success = False``) and its
metrics are NaN, never a number that looks right.
"""

from __future__ import annotations

import concurrent.futures
import math
import os

import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_int, check_positive
from ..io.files import run_metadata
from ..solvers.adaptive import _check_inputs, _check_types
from ..solvers.resolution import check_resolution
from .speeds import check_speeds, parse_speeds
from .engines import pick_engine
from .store import ChunkStore, pad_to
from ..outputs.metrics import peak_abs
from ..solvers.adaptive import SolverConfig, simulate
from ..model.vehicle import G, assemble
from ..solvers.fast import build_maps, default_dx, fast_jit, lapack_threads, run_maps, step_plan
from ..outputs.levitation import levitation_metrics

# parse_speeds is re-exported from .speeds
__all__ = ["speed_sweep", "speed_sweeps", "parse_speeds", "sweep_table", "fast_plan", "ENGINES"]

_FIELDS = ("max_deflection_m", "static_deflection_m", "car_body_accel_peak_g", "success")
_MAGNET_FIELDS = ("air_gap_min_m", "current_peak_a", "contact", "contact_time_s")
"""What a sweep adds per speed for a levitation law with a magnet
(:func:`~maglev_jax.outputs.levitation.levitation_metrics`)."""
FORMAT_VERSION = 1


@jax.jit
def _batch(guideway, vehicle, speeds, tail_s, probes, irregularity, solver):
    """One vmapped call over ``speeds``; module-level so that every chunk of a sweep
    (and every sweep of the same structure) reuses one compiled function."""

    def one(V):
        r = simulate(guideway, vehicle, V, irregularity=irregularity, tail_s=tail_s, probes=probes, solver=solver)
        peak = peak_abs(r.car_body_accel) / G if r.car_body_accel.shape[-1] else jnp.nan
        lev = levitation_metrics(r, assemble(vehicle).levitation.gap_min) if "gap" in r.levitation else {}
        return r.max_deflection(), r.static_deflection, peak, r.success, r.probes, \
            {k: lev[k] for k in _MAGNET_FIELDS if k in lev}

    return jax.vmap(one)(speeds)


@fast_jit(static_argnames=("plan", "tail_s", "method"))
def _fast_batch(guideway, vehicle, speeds, probes, irregularity, plan, tail_s, method):
    """The fast engine over ``speeds``: one step plan in position shared by every speed
    (:func:`~maglev_jax.solvers.fast.step_plan` up to the fastest) and one compiled
    program; the speeds run one after the other inside it (``lax.map``), each building
    its step maps and consuming them, so memory holds one speed's maps. (A ``vmap`` over
    the map build was no faster on CPU, and XLA's CPU runtime hung on it from four speeds
    on; see docs/dev/log.md.)"""

    def one(V):
        o = run_maps(build_maps(guideway, vehicle, V, tail_s=tail_s, probes=probes, plan=plan, method=method),
                     irregularity)
        peak = o.get("car_body_accel_peak_g", jnp.nan)
        pr = guideway.midspans() if probes is None else probes
        return o["max_deflection_m"], o["static_deflection_m"], peak, o["success"], pr, {}

    return jax.lax.map(one, speeds)


SWEEP_REFINE = 2
"""The fast sweep's crossing step is :func:`~maglev_jax.solvers.fast.default_dx` over
this: the peak deflection (the DAF) is read from the step ends and their rates, and at
the default step it is 8.5e-6 (relative) off a tight adaptive solution at 35 m/s on
the paper's two spans, 2.0e-6 at half of it (measured; docs/performance.md)."""


def fast_plan(guideway, vehicle, speeds, tail_s, irregularity=None, dx=None, method="gl6"):
    """The step plan a fast sweep shares over ``speeds``.

    Not uniform: the crossing in steps of at most ``dx`` (default
    ``default_dx / SWEEP_REFINE`` at the slowest speed), the tail (``tail_s`` at every
    speed) in the steps of ``default_dx`` at the fastest speed; in time, every speed's
    tail steps are ``tail_s / n_tail``.

    Arguments:
        guideway, vehicle: the system (concrete geometry).
        speeds: the sweep's speeds (m/s).
        tail_s: free-vibration tail (s).
        irregularity: the profile (its sample spacing bounds the step), or ``None``.
        dx: the crossing's largest step (m), or ``None`` for the default.
        method: the integration method.

    Returns:
        A :class:`~maglev_jax.solvers.fast.StepPlan`.
    """
    v_min, v_max = float(np.min(speeds)), float(np.max(speeds))
    d0 = default_dx(guideway, v_min, irregularity, method=method)
    dx = d0 / SWEEP_REFINE if dx is None else dx
    return step_plan(guideway, vehicle, dx, tail_s=tail_s, max_speed=v_max if tail_s > 0 else None, uniform=False,
                     tail_dx=max(d0, dx))


def _chunk_args(guideway, vehicle, speeds, size, tail_s, probes, irregularity, fast):
    """The arguments of one fast chunk's program (the speeds padded to ``size``)."""
    pad = pad_to(speeds, size)
    probes_a = None if probes is None else jnp.atleast_1d(jnp.asarray(probes, float))
    return (guideway, vehicle, jnp.asarray(pad), probes_a, irregularity), \
        {"plan": fast[0], "tail_s": float(tail_s), "method": fast[1]}


def _run_chunk(guideway, vehicle, speeds, size, tail_s, probes, irregularity, solver, fast=None, program=None):
    """Metrics at ``speeds`` computed in one batch of ``size`` (padded with the last speed);
    ``fast = (plan, method)`` for the fast engine, ``program`` its compiled chunk
    program (else :func:`_fast_batch`)."""
    if fast is not None:  # the maps' small LAPACK solves with one OpenBLAS thread (solvers/fast/threads.py)
        args, static = _chunk_args(guideway, vehicle, speeds, size, tail_s, probes, irregularity, fast)
        with lapack_threads(1):
            out = jax.device_get(program(*args) if program is not None else _fast_batch(*args, **static))
    else:
        probes_a = None if probes is None else jnp.atleast_1d(jnp.asarray(probes, float))
        out = jax.device_get(_batch(guideway, vehicle, jnp.asarray(pad_to(speeds, size)), jnp.asarray(float(tail_s)),
                                    probes_a, irregularity, solver))
    mx, st, peak, ok, pr = (np.asarray(v)[: speeds.size] for v in out[:5])
    return {"speeds": speeds, "max_deflection_m": mx, "static_deflection_m": st,
            "car_body_accel_peak_g": peak, "success": ok, "probes": pr[0],
            **{k: np.asarray(v)[: speeds.size] for k, v in out[5].items()}}


class _Sweep:
    """One prepared sweep: its inputs checked, its engine and step plan chosen, its
    chunk store opened (what :func:`speed_sweep` does before computing)."""

    def __init__(self, guideway, vehicle, speeds, *, tail_s=0.5, probes=None, solver=None, irregularity=None,
                 chunk_size=None, out_dir=None, resume=False, identity=None, prefix="sweep", max_chunks=None,
                 engine=None, dx=None, method="gl6"):
        if engine is None and solver is not None:
            engine = "diffrax"  # a solver given is a solver asked for
        solver = SolverConfig() if solver is None else solver
        speeds = check_speeds(speeds)
        check_positive("tail_s", tail_s, allow_zero=True)
        n_v = speeds.size
        size = n_v if chunk_size is None else min(check_int("chunk_size", chunk_size, 1), n_v)
        if max_chunks is not None:
            max_chunks = check_int("max_chunks", max_chunks, 0)
        # the checks of simulate, on concrete values, before anything is traced
        _check_types(guideway, vehicle, irregularity, solver)
        _check_inputs(float(np.max(speeds)), tail_s, probes, guideway)
        check_resolution(guideway, vehicle, float(np.max(speeds)), solver=solver, tail_s=tail_s,
                         irregularity=irregularity, stacklevel=3)
        self.engine = pick_engine(vehicle, engine, ENGINES, "diffrax")
        self.fast = None
        if self.engine == "fast":
            self.fast = (fast_plan(guideway, vehicle, speeds, tail_s, irregularity, dx, method), method)
        ident = {"format": FORMAT_VERSION, "speeds_m_s": [float(v) for v in speeds], "chunk_size": size,
                 **({"engine": "fast", "method": method, "dx_m": float(np.max(np.diff(self.fast[0].x)))}
                    if self.fast else {}),
                 **(identity or {})}
        self.store = ChunkStore(out_dir, ident, meta_file=f"{prefix}_progress.json", resume=resume, what="sweep",
                                differ="parameters, speeds or chunk size differ",
                                header={"metadata": run_metadata(command="speed_sweep")} if out_dir is not None
                                else None)
        self.system = (guideway, vehicle)
        self.speeds, self.size, self.tail_s, self.probes = speeds, size, tail_s, probes
        self.irregularity, self.solver, self.prefix, self.max_chunks = irregularity, solver, prefix, max_chunks

    def _chunks(self):
        for k, r0 in enumerate(range(0, self.speeds.size, self.size)):
            yield self.speeds[r0:r0 + self.size], f"{self.prefix}_c{k:04d}"

    def cost(self) -> int:
        """Steps of the fast sweep (speeds × plan steps; 0 on the adaptive engine)."""
        return 0 if self.fast is None else int(self.speeds.size * self.fast[0].n_steps)

    def lowered(self):
        """The fast chunk program lowered for this sweep's shapes, or ``None`` (the
        adaptive engine, or every chunk already on disk)."""
        if self.fast is None or all(self.store.load(name) is not None for _, name in self._chunks()):
            return None
        part, _ = next(self._chunks())
        args, static = _chunk_args(*self.system, part, self.size, self.tail_s, self.probes, self.irregularity,
                                   self.fast)
        return _fast_batch.lower(*args, **static)

    def run(self, program=None):
        """Compute (or load) every chunk; ``program``: the compiled fast chunk program."""
        guideway, vehicle = self.system
        chunks, n_done = [], 0
        for part, name in self._chunks():
            res = self.store.load(name)
            if res is not None:
                if not np.array_equal(res["speeds"], part):
                    raise ValueError(f"chunk file {str(self.store.path(name))!r} holds other speeds; "
                                     "choose another directory")
            elif self.max_chunks is None or n_done < self.max_chunks:
                res = _run_chunk(guideway, vehicle, part, self.size, self.tail_s, self.probes, self.irregularity,
                                 self.solver, self.fast, program)
                n_done += 1
                self.store.save(name, res)
            chunks.append((part, res))
        out = _assemble(chunks, guideway, n_done)
        out["engine"] = self.engine
        out["chunk_size"] = self.size
        return out


def speed_sweep(guideway, vehicle, speeds, *, tail_s=0.5, probes=None, solver: SolverConfig | None = None,
                irregularity=None, chunk_size: int | None = None, out_dir=None, resume: bool = False,
                identity: dict | None = None, prefix: str = "sweep", max_chunks: int | None = None,
                engine: str | None = None, dx: float | None = None, method: str = "gl6"):
    """Simulate every speed of ``speeds``, vmapped over speeds.

    Arguments:
        guideway, vehicle, tail_s, probes, solver, irregularity: as
            :func:`~maglev_jax.solvers.adaptive.simulate`.
        speeds: speeds (m/s), each finite and > 0.
        chunk_size: speeds per batched call (default: all in one). Results do not
            depend on it beyond the last bits of vectorised arithmetic (see the
            determinism tests); a resumed sweep must use the same value.
        out_dir: write each finished chunk to ``out_dir/<prefix>_c<k>.npz``
            atomically, with ``out_dir/<prefix>_progress.json`` describing the sweep.
        resume: continue a sweep found in ``out_dir`` (same identity), loading
            its finished chunks instead of recomputing them.
        identity: JSON-able description (parameters, ...) stored in the progress
            file and compared on resume, besides the speeds and chunk size.
        prefix: file-name prefix in ``out_dir`` (one per sweep sharing a directory).
        max_chunks: compute at most this many chunks (the rest is left for a
            later ``resume``; the result then has ``complete = False``).
        engine: ``"fast"`` (the step maps of :mod:`maglev_jax.solvers.fast`, one plan
            shared by the speeds, :func:`fast_plan`), ``"diffrax"`` (the adaptive
            solver, ``solver``) or ``None`` (default): ``"diffrax"`` when ``solver`` is
            given or the vehicle is nonlinear (which the fast engine refuses), else
            ``"fast"``.
        dx, method: the fast engine's crossing step (m; default :func:`fast_plan`'s)
            and integration method.

    Returns:
        Dict of numpy arrays: ``speeds`` ``(n_v,)``; ``max_deflection_m``,
        ``static_deflection_m``, ``daf`` ``(n_v, n_p)``; ``car_body_accel_peak_g``
        ``(n_v,)`` (NaN for moving forces); ``success`` ``(n_v,)``; ``probes``; for a
        levitation law with a magnet (EMS) also ``air_gap_min_m``, ``current_peak_a``,
        ``contact`` and ``contact_time_s`` ``(n_v,)``;
        and ``n_computed_chunks`` (chunks computed in this call), ``complete``.
        Metrics of a speed whose run failed (``success`` false) are NaN.

    Raises:
        ValueError, TypeError: bad speeds, chunk size, or an ``out_dir`` holding
            another sweep (or one to resume without ``resume``).

    Warns:
        ResolutionWarning: at the fastest speed (see :mod:`maglev_jax.solvers.resolution`).
    """
    return _Sweep(guideway, vehicle, speeds, tail_s=tail_s, probes=probes, solver=solver, irregularity=irregularity,
                  chunk_size=chunk_size, out_dir=out_dir, resume=resume, identity=identity, prefix=prefix,
                  max_chunks=max_chunks, engine=engine, dx=dx, method=method).run()


def speed_sweeps(cases: dict, speeds, **common) -> dict:
    """:func:`speed_sweep` of several systems (span counts, vehicles) over the same
    speeds, their fast-engine programs compiled while the next case is prepared.

    Every case is checked and planned first. Then, the most steps first, each
    case's program is traced and compiled in a background thread (XLA releases
    Python while it compiles), so that a compilation overlaps the tracing of the
    next case and the run of the previous one. The sweeps themselves run one after
    the other (two runs at once are not used: see docs/dev/log.md, entry 20). The
    results equal those of :func:`speed_sweep` per case.

    Arguments:
        cases: ``{name: dict}``, each dict the ``guideway``, ``vehicle`` and any
            keyword arguments of :func:`speed_sweep` for that case.
        speeds: the speeds (m/s) of every case.
        **common: keyword arguments of :func:`speed_sweep` shared by the cases
            (a case's own entries take precedence).

    Returns:
        ``{name: result}`` in the order of ``cases``, each as :func:`speed_sweep`'s.

    Raises:
        ValueError, TypeError: as :func:`speed_sweep`; every case is checked
            before any case runs.
    """
    sweeps = {}
    for name, case in cases.items():
        kw = {**common, **case}
        g, v = kw.pop("guideway"), kw.pop("vehicle")
        sweeps[name] = _Sweep(g, v, speeds, **kw)
    # the longest first: its compilation overlaps the tracing of the others, theirs its run
    order = sorted(sweeps, key=lambda name: -sweeps[name].cost())
    programs, results = {}, {}
    with concurrent.futures.ThreadPoolExecutor(max(1, min(len(cases), os.cpu_count() or 1))) as pool:
        for name in order:
            lowered = sweeps[name].lowered()
            if lowered is not None:
                programs[name] = pool.submit(lowered.compile)
        for name in order:
            results[name] = sweeps[name].run(programs[name].result() if name in programs else None)
    return {name: results[name] for name in cases}


ENGINES = ("fast", "diffrax")


def _assemble(chunks, guideway, n_done):
    """Concatenate chunk results; speeds not computed (``max_chunks``) are NaN and
    ``success = False``; failed runs have NaN metrics."""
    done = [r for _, r in chunks if r is not None]
    n_p = done[0]["max_deflection_m"].shape[-1] if done else int(np.size(guideway.midspans()))
    parts = {f: [] for f in _FIELDS}
    for part, r in chunks:
        if r is None:
            r = {"max_deflection_m": np.full((part.size, n_p), np.nan),
                 "static_deflection_m": np.full((part.size, n_p), np.nan),
                 "car_body_accel_peak_g": np.full(part.size, np.nan), "success": np.zeros(part.size, bool)}
        for f in _FIELDS:
            parts[f].append(np.asarray(r[f]))
    out = {f: np.concatenate(v) for f, v in parts.items()}
    magnet = {f: np.concatenate([np.asarray(r[f]) if r is not None else np.full(p.size, np.nan) for p, r in chunks])
              for f in _MAGNET_FIELDS if done and f in done[0]}
    ok = out["success"].astype(bool)
    mx, st, peak = (np.array(out[f], float) for f in _FIELDS[:3])
    mx[~ok], st[~ok], peak[~ok] = np.nan, np.nan, np.nan
    rigid = guideway.n_modes == 0
    with np.errstate(invalid="ignore", divide="ignore"):
        daf = np.full_like(mx, np.nan) if rigid else mx / st
    return {
        "speeds": np.concatenate([p for p, _ in chunks]),
        "probes": np.asarray(done[0]["probes"]) if done else np.asarray(guideway.midspans()),
        "max_deflection_m": mx,
        "static_deflection_m": st,
        "daf": daf,
        "car_body_accel_peak_g": peak,
        "success": ok,
        **magnet,
        "n_computed_chunks": n_done,
        "complete": len(done) == len(chunks),
    }


def _cell(value) -> str:
    """A table entry with 4 decimals; empty for NaN/inf (a failed run, or no car body)."""
    v = float(value)
    return f"{v:.4f}" if math.isfinite(v) else ""


def sweep_table(results: dict, names, paper=None):
    """Markdown and CSV tables of a sweep per span count.

    Arguments:
        results: ``{n_spans: speed_sweep(...)}``.
        names: probe names per span count, ``{n_spans: ["span_1", ...]}``.
        paper: optional ``{speed: (single, two, guideline)}`` (Table 3) shown beside ours.

    Returns:
        ``(markdown, csv)`` strings; a non-finite entry (failed run, no car body)
        is left empty.
    """
    keys = sorted(results)
    speeds = results[keys[0]]["speeds"]
    head = ["speed_m_s"]
    for n in keys:
        for nm in names[n]:
            head += [f"{n}span_{nm}_max_deflection_mm", f"{n}span_{nm}_daf"]
        head.append(f"{n}span_car_body_accel_peak_g")
    if paper:
        head += ["paper_single_span_daf", "paper_two_span_daf", "german_guideline_daf"]
    rows = []
    for i, V in enumerate(speeds):
        row = [f"{V:g}"]
        for n in keys:
            r = results[n]
            for k in range(len(names[n])):
                row += [_cell(1e3 * r['max_deflection_m'][i, k]), _cell(r['daf'][i, k])]
            row.append(_cell(r['car_body_accel_peak_g'][i]))
        if paper:
            vals = paper.get(float(V))
            row += [f"{v:.2f}" for v in vals] if vals else ["", "", ""]
        rows.append(row)
    csv = "\n".join(",".join(r) for r in [head, *rows]) + "\n"
    md = "| " + " | ".join(head) + " |\n|" + "---|" * len(head) + "\n"
    md += "\n".join("| " + " | ".join(r) + " |" for r in rows) + "\n"
    return md, csv
