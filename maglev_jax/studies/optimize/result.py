"""The outcome of a suspension optimisation: the values, parameters and counts of
:func:`~maglev_jax.studies.optimize.optimize_suspension`, its history, and the
configuration with the optimised suspension for re-simulation."""

from __future__ import annotations

import dataclasses

import numpy as np

from ...model.vehicle import Suspension

__all__ = ["OptimizationResult"]


@dataclasses.dataclass
class OptimizationResult:
    """Outcome of :func:`optimize_suspension`.

    Attributes:
        method: ``"gradient"``, ``"pattern"`` or ``"pattern-vmap"``.
        objective_initial, objective_final: ``J`` at the start and the end (m/s²).
        params_initial, params_final: ``{"kp", "cp", "ks", "cs"}`` → per-frame lists.
        percent_change: ``100 (final − initial) / initial`` per parameter and frame.
        n_iterations: optimiser iterations.
        n_simulations: forward-simulation equivalents: objective evaluations ×
            realizations, a gradient evaluation counted as ``grad_cost_ratio``
            simulations (its measured wall-time cost).
        wall_s: wall time of the search (s), compilation excluded (``compile_s``).
        total_s: wall time of the whole call (s): set-up, compilation, the cost
            measurement, the search and the final terms.
        gradient_mode: ``"forward"`` or ``"reverse"`` (gradient method), else ``None``.
        history: one dict per iteration (0 = start): ``iteration``, ``objective``,
            ``params``, ``grad_norm`` (gradient method), ``n_simulations``, ``wall_s``.
        objective: ``"smooth"`` or ``"rough"``.
        design: ``"paper"`` or ``"per-frame"``.
        n_variables: number of design variables.
        realizations: rough profiles averaged by the objective.
        seed: the profiles' seed (``realization_key(seed, k)``).
        n_evaluations: objective or gradient calls.
        grad_cost_ratio: wall time of a value-and-gradient evaluation (of ``J``
            alone) over that of a forward run with every metric, measured
            (``None`` for pattern search).
        compile_s: compilation time (s).
        message: the optimiser's stop reason.
        terms_initial: ride index, air gap and deflection at the start.
        terms_final: the same at the end.
        config: the Config optimised.
        design_space: the SuspensionDesign searched.
        solver: the adaptive solver's configuration (the adaptive engine's, and
            the one :func:`~maglev_jax.studies.optimize.resimulate` uses).
        metric: what the objective minimised per run.
        tail_s: the free-vibration tail of the objective's window (s), as asked for.
        engine: the engine that evaluated the objective, ``"fast"`` or ``"diffrax"``.
        engine_info: with the fast engine, its step plan
            (:meth:`~maglev_jax.studies.optimize.engine.FastEngine.info`: ``method``,
            ``dx_m``, ``n_steps``, ``tail_s`` integrated, ``profiles``, ``period_m``);
            else ``None``.
    """

    method: str
    objective_initial: float
    objective_final: float
    params_initial: dict
    params_final: dict
    percent_change: dict
    n_iterations: int
    n_simulations: float
    wall_s: float
    history: list
    objective: str = "smooth"
    design: str = "paper"
    n_variables: int = 4
    realizations: int = 1
    seed: int | None = None
    n_evaluations: int = 0
    grad_cost_ratio: float | None = None
    compile_s: float = 0.0
    message: str = ""
    terms_initial: dict | None = None
    terms_final: dict | None = None
    config: object = None
    design_space: object = None
    solver: object = None
    gradient_mode: str | None = None
    total_s: float = 0.0
    metric: str = "ride_index"
    tail_s: float = 0.5
    engine: str = "diffrax"
    engine_info: dict | None = None

    @property
    def window(self) -> str:
        """The window the objective's RMS values and peaks run over, in words."""
        return ("the crossing alone (tail_s = 0)" if self.tail_s == 0 else
                f"the crossing plus a {self.tail_s:g} s free-vibration tail")

    def suspension_final(self) -> Suspension:
        """The final suspension (per-frame arrays), to re-simulate."""
        return Suspension(**{k: np.asarray(v, float) for k, v in self.params_final.items()})

    def suspension_initial(self) -> Suspension:
        return Suspension(**{k: np.asarray(v, float) for k, v in self.params_initial.items()})

    def config_final(self, which: str = "final"):
        """The optimised :class:`~maglev_jax.io.config.Config` with the final (or the
        initial) suspension, per-frame lists, such that ``maglev-jax simulate
        --params`` on its :meth:`~maglev_jax.io.config.Config.to_toml` text runs the
        objective's case: ``roughness.model = "smooth"`` for the smooth objective;
        for the rough one, ``roughness.seed`` = the objective's seed (``simulate``
        then runs realization 0 of the generator: with the adaptive engine the
        objective itself when ``realizations = 1``; the fast engine's rough
        objective samples its own periodic profiles of the same PSD and seed)."""
        params = self.params_final if which == "final" else self.params_initial
        extra = {"roughness__model": "smooth"} if self.objective == "smooth" else \
            {"roughness__model": self.config.data["roughness"]["model"], "roughness__seed": self.seed}
        return self.config.with_overrides(**{f"suspension__{k}": list(v) for k, v in params.items()}, **extra)

    def car_final(self):
        """The vehicle of the config with the final suspension."""
        return self.config_final().vehicle()

    def to_dict(self, history: bool = False) -> dict:
        """JSON-ready dict: the keys of the command-line output, then extras."""
        out = {
            "method": self.method,
            "objective_initial": self.objective_initial,
            "objective_final": self.objective_final,
            "params_initial": self.params_initial,
            "params_final": self.params_final,
            "percent_change": self.percent_change,
            "n_iterations": self.n_iterations,
            "n_simulations": self.n_simulations,
            "wall_s": self.wall_s,
            "objective": self.objective,
            "design": self.design,
            "n_variables": self.n_variables,
            "realizations": self.realizations,
            "seed": self.seed,
            "n_evaluations": self.n_evaluations,
            "grad_cost_ratio": self.grad_cost_ratio,
            "compile_s": self.compile_s,
            "total_s": self.total_s,
            "gradient_mode": self.gradient_mode,
            "metric": self.metric,
            "tail_s": self.tail_s,
            "window": self.window,
            "engine": self.engine,
            "engine_info": self.engine_info,
            "message": self.message,
            "terms_initial": self.terms_initial,
            "terms_final": self.terms_final,
        }
        if history:
            out["history"] = self.history
        return out
