"""What every study of the paper reproduction shares: the progress log, the runner
of single crossings (exactly as ``maglev-jax simulate``), the context the studies
write their figures through, and small numeric helpers (relative changes, PSDs and
comfort figures of a run)."""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..io.summary import simulation_summary
from ..model.profiles import realization_key
from ..model.vehicle import G
from ..outputs.comfort import iso2631_comfort_class, sperling_wz, weighted_rms, welch_psd
from ..outputs.metrics import rms
from ..solvers.adaptive import ensure_success, simulate
from ..solvers.frequency import body_accel_psd
from ..solvers.resolution import check_resolution
from .settings import FIGURES, ReproduceSettings

__all__ = ["Progress", "Runner", "Context", "as_np", "rel", "float_params", "suspension_overrides", "accel_psd",
           "comfort_numbers", "stationary_psd"]


class Progress:
    """One line per step of the reproduction on stderr, and the wall time of each step.

    Arguments:
        enabled: print the lines (the timings are kept either way).
        n_steps: the number of steps announced.
    """

    def __init__(self, enabled: bool, n_steps: int):
        self.enabled, self.n, self.k, self.t0 = enabled, n_steps, 0, time.perf_counter()
        self.timings, self.key, self.t_step = {}, None, self.t0

    def finish(self):
        """End the last step.

        Returns:
            The wall time of each step (s, rounded to 0.01 s), by step key.
        """
        self.timings[self.key] = time.perf_counter() - self.t_step
        return {k: round(v, 2) for k, v in self.timings.items()}

    def step(self, what: str, key: str):
        """Start a step, ending the one before.

        Arguments:
            what: the line announcing it.
            key: its key in the timings.

        Returns:
            ``None``.
        """
        now = time.perf_counter()
        if self.k:
            self.timings[self.key] = now - self.t_step
        self.k, self.key, self.t_step = self.k + 1, key, now
        if self.enabled:
            print(f"[{time.perf_counter() - self.t0:7.1f} s] {self.k}/{self.n} {what}", file=sys.stderr, flush=True)

    def info(self, what: str):
        """One indented line within the current step.

        Arguments:
            what: the line.

        Returns:
            ``None``.
        """
        if self.enabled:
            print(f"[{time.perf_counter() - self.t0:7.1f} s]     {what}", file=sys.stderr, flush=True)


class Runner:
    """One smooth or rough crossing exactly as ``maglev-jax simulate`` runs it.

    Arguments:
        base_cfg: the configuration every run starts from.
    """

    def __init__(self, base_cfg):
        self.base = base_cfg
        self._jit, self._profiles = {}, {}

    def cfg(self, **overrides):
        """The base configuration with overrides.

        Arguments:
            **overrides: ``section__key=value``.

        Returns:
            The configuration.
        """
        return self.base.with_overrides(**overrides)

    def run(self, cfg, rough: bool = False):
        """One crossing.

        Arguments:
            cfg: the configuration of the run.
            rough: run on realization 0 of ``roughness.seed``, the profile
                ``simulate`` uses when the file sets ``roughness.model``.

        Returns:
            ``(response, summary, guideway)``.
        """
        guideway, vehicle = cfg.build()
        solver = cfg.solver()
        profile = None
        if rough:
            gen = cfg.profile_generator()
            seed = cfg.data["roughness"]["seed"]
            ident = (repr(gen.psd), gen.x0, gen.length, gen.dx, gen.n_components, seed)
            if ident not in self._profiles:  # the same profile for every suspension: draw it once
                self._profiles[ident] = gen(realization_key(seed, 0))
            profile = self._profiles[ident]
        check_resolution(guideway, vehicle, cfg.speed, solver=solver, tail_s=cfg.tail_s, irregularity=profile)
        if solver not in self._jit:
            self._jit[solver] = jax.jit(lambda g, v, V, tail, prof: simulate(
                g, v, V, tail_s=tail, probes=None, solver=solver, irregularity=prof))
        resp = ensure_success(jax.block_until_ready(self._jit[solver](guideway, vehicle, cfg.speed, cfg.tail_s,
                                                                      profile)), solver)
        summary = simulation_summary(resp, guideway, cfg.data["vehicle"]["type"], True)
        summary["ride_index"] = float(summary["ride_index"])
        return resp, summary, guideway


@dataclasses.dataclass
class Context:
    """What the studies share.

    Attributes:
        settings: the sizes of the studies.
        runner: the :class:`Runner` of single crossings (its base configuration: the
            defaults with ``settings.n_modes`` modes).
        out: the output directory.
        log: the :class:`Progress` log.
        written: figure key → path of each figure written so far.
    """

    settings: ReproduceSettings
    runner: Runner
    out: Path
    log: Progress
    written: dict = dataclasses.field(default_factory=dict)

    def fig(self, key: str) -> Path:
        """The path of a figure.

        Arguments:
            key: the figure's key in :data:`~maglev_jax.paper.settings.FIGURES`.

        Returns:
            Its path in the output directory.
        """
        return self.out / FIGURES[key][0]


def as_np(x):
    """A NumPy view of an array.

    Arguments:
        x: a JAX or NumPy array.

    Returns:
        ``np.asarray(x)``.
    """
    return np.asarray(x)


def rel(a, b):
    """The relative change of ``a`` against ``b``.

    Arguments:
        a, b: numbers.

    Returns:
        ``a/b - 1`` as a float.
    """
    return float(a) / float(b) - 1.0


def float_params(values: dict) -> dict:
    """Suspension parameters as Python numbers.

    Arguments:
        values: parameter name → value (a number or one per frame).

    Returns:
        The same with floats (lists of floats for per-frame values).
    """
    return {k: (list(map(float, v)) if np.ndim(v) else float(v)) for k, v in values.items()}


def suspension_overrides(values: dict) -> dict:
    """Configuration overrides setting suspension parameters.

    Arguments:
        values: parameter name → value (a number or one per frame).

    Returns:
        ``{"suspension__name": value}`` for :meth:`Runner.cfg`.
    """
    return {f"suspension__{k}": v for k, v in float_params(values).items()}


def accel_psd(resp, nperseg: int = 1024):
    """Welch PSD of the car-body CG acceleration of one run.

    Arguments:
        resp: the response.
        nperseg: Welch segment length (at most the record's length).

    Returns:
        ``(f, psd)``: frequencies (Hz) and PSD (g²/Hz).
    """
    t = as_np(resp.t)
    a = as_np(resp.car_body_accel[:, 0]) / G
    f, p = welch_psd(a, float(t[1] - t[0]), nperseg=min(nperseg, a.size))
    return as_np(f), as_np(p)


def comfort_numbers(resp) -> dict:
    """Comfort figures of the car-body CG acceleration of one run.

    Arguments:
        resp: the response.

    Returns:
        Dict with ``iso2631_wk_rms_m_s2``, ``iso2631_class``, ``sperling_wz``, ``rms_m_s2``.
    """
    t = as_np(resp.t)
    dt = float(t[1] - t[0])
    a = resp.car_body_accel[:, 0]
    aw = float(weighted_rms(a, dt))
    return {"iso2631_wk_rms_m_s2": aw, "iso2631_class": iso2631_comfort_class(aw),
            "sperling_wz": float(sperling_wz(a, dt)), "rms_m_s2": float(rms(a, resp.t))}


def stationary_psd(vehicle, psd, speed, f):
    """Car-body CG acceleration PSD on rigid rough track, ``|H|² S(ω/V)/V``
    (:func:`maglev_jax.solvers.frequency.body_accel_psd`), per Hz: ``S_f = 2π S_ω``.

    Arguments:
        vehicle: the car; psd: the track PSD; speed: m/s; f: frequencies (Hz).

    Returns:
        The PSD (g²/Hz) at ``f``.
    """
    return 2 * np.pi * as_np(_body_accel_psd_jit(vehicle, psd, 2 * np.pi * jnp.asarray(f), float(speed))) / G**2


@eqx.filter_jit
def _body_accel_psd_jit(vehicle, psd, omega, speed):
    return body_accel_psd(vehicle, psd, omega, speed)
