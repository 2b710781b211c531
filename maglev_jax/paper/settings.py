"""Sizes of the paper reproduction (:class:`ReproduceSettings`, :data:`FULL`,
:data:`QUICK`) and its figures (:data:`FIGURES`: file name and caption of each of
the paper's Figs. 8–24 that has data behind it)."""

from __future__ import annotations

import dataclasses

__all__ = ["ReproduceSettings", "FULL", "QUICK", "FIGURES", "SWEEP_CHUNK", "check_settings", "settings_mode"]

FIGURES = {
    "fig08": ("fig08_deflection_0.5L.png",
              "Fig. 8: two-span guideway deflection at x = 0.5L (midspan 1) for 50, 100 and 150 m/s, smooth guideway"),
    "fig09": ("fig09_deflection_1.5L.png",
              "Fig. 9: two-span guideway deflection at x = 1.5L (midspan 2) for 50, 100 and 150 m/s, smooth guideway"),
    "fig10": ("fig10_max_deflection_vs_speed.png",
              "Fig. 10: maximum midspan deflection (span 1) against speed, single span and two spans"),
    "fig11": ("fig11_car_body_accel.png",
              "Fig. 11: car-body vertical acceleration at the centre of gravity, 50/100/150 m/s, two spans"),
    "fig12": ("fig12_car_body_pitch_accel.png",
              "Fig. 12: car-body angular (pitch) acceleration, 50/100/150 m/s, two spans"),
    "fig13": ("fig13_frame1_accel.png",
              "Fig. 13: vertical acceleration of the first (front) levitation frame, 50/100/150 m/s, two spans"),
    "fig14": ("fig14_roughness_profile.png",
              "Fig. 14: guideway irregularity profile (realization 0 of the default power-law PSD)"),
    "fig15": ("fig15_roughness_psd.png",
              "Fig. 15: Welch PSD of generated profiles against the target PSD"),
    "fig16": ("fig16_smooth_vs_rough_deflection.png",
              "Fig. 16: deflection at x = 0.5L at 150 m/s, smooth against rough guideway"),
    "fig17": ("fig17_smooth_vs_rough_car_body_accel.png",
              "Fig. 17: car-body vertical acceleration at 150 m/s, smooth against rough guideway"),
    "fig18": ("fig18_smooth_vs_rough_pitch_accel.png",
              "Fig. 18: car-body pitch acceleration at 150 m/s, smooth against rough guideway"),
    "fig19": ("fig19_daf_vs_speed.png",
              "Fig. 19: DAF of the midspan-1 deflection against speed, with the paper's Table 3 and the guideline"),
    "fig20": ("fig20_optimization_history.png",
              "Fig. 20: objective (ride index, eq. 30; mean over the rough profiles, and the smooth objective beside "
              "it) at each iteration of this model's optimisation"),
    "fig21": ("fig21_car_end_accel_optimized.png",
              "Fig. 21: car-body front-end vertical acceleration, initial against optimised suspensions, 150 m/s, "
              "rough guideway (realization 0; the optimisation's guideway)"),
    "fig22": ("fig22_deflection_optimized.png",
              "Fig. 22: guideway deflection at both midspans, initial against optimised suspensions, 150 m/s, "
              "rough guideway (realization 0)"),
    "fig23": ("fig23_accel_psd_initial.png",
              "Fig. 23: PSD of the car-body vertical acceleration, initial (Table 5) suspension, rough guideway"),
    "fig24": ("fig24_accel_psd_optimized.png",
              "Fig. 24: PSD of the car-body vertical acceleration, optimised suspension, rough guideway"),
}
"""Figure key → (file name, caption)."""


@dataclasses.dataclass(frozen=True)
class ReproduceSettings:
    """Sizes of the reproduction's studies.

    Attributes:
        n_modes: beam modes of every guideway (the paper's case: 10).
        smooth_speeds: speeds of the smooth runs of Figs. 8–13 (m/s).
        sweep_speeds: speeds of the sweep of Figs. 10, 19 (m/s); must include Table 3's.
        mc_speeds: speeds of the Monte Carlo study (m/s).
        mc_realizations: rough profiles per speed.
        mc_chunk: runs per vmapped chunk.
        psd_realizations, psd_length: profiles (of this length, m) behind Fig. 15.
        optimise: run this model's suspension optimisation (needs :mod:`maglev_jax.studies.optimize`).
        opt_methods: optimisation methods run (``"pattern"``: the paper's pattern
            search; ``"gradient"``: exact gradients through the solver).
        opt_objective, opt_realizations, opt_max_iterations: passed to
            ``optimize_suspension``. The default objective is the ride index averaged
            over ``opt_realizations`` rough profiles (common random numbers), the
            guideway the paper's comfort assessment implies.
        opt_smooth_beside: also optimise the smooth-guideway objective (exact
            gradients) and show its optimum beside the rough one.
    """

    n_modes: int = 10
    smooth_speeds: tuple = (50.0, 100.0, 150.0)
    sweep_speeds: tuple = tuple(float(v) for v in range(25, 151, 5))
    mc_speeds: tuple = (50.0, 100.0, 150.0)
    mc_realizations: int = 100
    mc_chunk: int = 25
    psd_realizations: int = 8
    psd_length: float = 1000.0
    optimise: bool = True
    opt_methods: tuple = ("pattern", "gradient")
    opt_objective: str = "rough"
    opt_realizations: int = 8
    opt_max_iterations: int | None = None
    opt_smooth_beside: bool = True


FULL = ReproduceSettings()
"""The full study: 26-speed sweep (25–150 m/s every 5 m/s), 100 rough realizations
at each of 50, 100, 150 m/s, pattern search to convergence."""

QUICK = ReproduceSettings(sweep_speeds=(25.0, 50.0, 80.0, 100.0, 125.0, 140.0, 150.0), mc_speeds=(150.0,),
                          mc_realizations=8, mc_chunk=8, psd_realizations=4, opt_methods=("gradient",))
"""``--quick``: 7 sweep speeds (Table 3's five, 80 and 150 m/s), 8 rough
realizations at 150 m/s only, 4 profiles behind Fig. 15, and the optimisation by
exact gradients only (the full run adds the paper's pattern search on the same
objective); the same 10 modes, solver and 8 rough profiles in the objective."""

SWEEP_CHUNK = 8  # speeds per vmapped call on the adaptive solver, as ``maglev-jax sweep --engine diffrax``


def check_settings(settings: ReproduceSettings) -> None:
    """Check that ``settings`` contain the paper's case.

    Arguments:
        settings: the sizes of the studies.

    Returns:
        ``None``.

    Raises:
        ValueError: ``smooth_speeds`` or ``sweep_speeds`` lack 150 m/s.
    """
    for name in ("smooth_speeds", "sweep_speeds"):
        speeds = getattr(settings, name)
        if 150.0 not in [float(v) for v in speeds]:
            raise ValueError(f"settings.{name} must include 150 m/s (the paper's case), got {speeds}")


def settings_mode(settings: ReproduceSettings) -> str:
    """The name of a set of sizes.

    Arguments:
        settings: the sizes of the studies.

    Returns:
        ``"quick"`` (:data:`QUICK`), ``"full"`` (:data:`FULL`) or ``"custom"``.
    """
    return "quick" if settings == QUICK else ("full" if settings == FULL else "custom")
