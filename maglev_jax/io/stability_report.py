"""``maglev-jax stability``: the positions of the command line, the analysis at each of them
(:func:`~maglev_jax.solvers.stability.stability_along` on the guideway and on rigid track,
one compiled call) as JSON-ready rows, and their text table."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from ..model.vehicle import assemble
from ..solvers.stability import stability_along

__all__ = ["parse_positions", "stability_rows", "stability_table", "STABILITY_KEYS"]

STABILITY_KEYS = ("growth_rate_s", "frequency_hz", "stable", "rigid_growth_rate_s", "rigid_frequency_hz",
                  "position_m", "eigenvalues")
"""The keys of one row of :func:`stability_rows`."""


def parse_positions(text: str, name: str = "--positions"):
    """``"9:15:0.5"`` (start:stop:step, stop included) or ``"9.6,14.4"`` → list of positions (m).

    Raises:
        ValueError: naming ``name`` for anything else or a non-finite position.
    """
    try:
        if ":" in text:
            a, b, h = (float(v) for v in text.split(":"))
            if not (h > 0 and b >= a and math.isfinite(b - a)):
                raise ValueError
            positions = [a + k * h for k in range(int(math.floor((b - a) / h + 1e-9)) + 1)]
        else:
            positions = [float(v) for v in text.split(",") if v.strip()]
        if not positions or not all(math.isfinite(x) for x in positions):
            raise ValueError
    except ValueError:
        raise ValueError(f"{name} must be start:stop:step or a comma-separated list of finite positions in m, "
                         f"got {text!r}") from None
    return positions


def _beam(guideway, vehicle, positions):
    return stability_along(guideway, vehicle, positions), None


def _beam_and_rigid(guideway, vehicle, positions):
    return stability_along(guideway, vehicle, positions), stability_along(guideway, vehicle, positions, rigid=True)


def _run(guideway, vehicle, positions, rigid: bool):
    """Both analyses compiled as one function. The systems are small, so compilation is
    nearly all the time: on CPU without XLA's backend optimisation (half the compile time,
    the same eigenvalues to rounding)."""
    xs = jnp.asarray(positions, float)
    lowered = jax.jit(_beam_and_rigid if rigid else _beam).lower(guideway, vehicle, xs)
    options = {"xla_backend_optimization_level": 0} if jax.default_backend() == "cpu" else None
    return jax.block_until_ready(lowered.compile(compiler_options=options)(guideway, vehicle, xs))


def stability_rows(guideway, vehicle, positions) -> list[dict]:
    """The stability of the vehicle standing with its front contact at each of ``positions``.

    Arguments:
        guideway, vehicle: the models (positions already checked to lie on the guideway).
        positions: front contact positions (m), a list.

    Returns:
        One dict per position with :data:`STABILITY_KEYS`: ``growth_rate_s`` (1/s, > 0:
        unstable), ``frequency_hz``, ``stable``, the same on rigid track
        ``rigid_growth_rate_s``, ``rigid_frequency_hz`` (``None`` for a vehicle without
        DOFs), ``position_m`` and ``eigenvalues`` (``[[re, im], ...]``, largest real part first).
    """
    rigid_too = assemble(vehicle).has_dofs
    beam, rigid = _run(guideway, vehicle, positions, rigid_too)
    rows = []
    for k, x in enumerate(beam.position.tolist()):
        rows.append({
            "growth_rate_s": float(beam.growth_rate[k]),
            "frequency_hz": float(beam.frequency_hz[k]),
            "stable": bool(beam.growth_rate[k] < 0.0),
            "rigid_growth_rate_s": None if rigid is None else float(rigid.growth_rate[k]),
            "rigid_frequency_hz": None if rigid is None else float(rigid.frequency_hz[k]),
            "position_m": float(x),
            "eigenvalues": [[z.real, z.imag] for z in map(complex, beam.eigenvalues[k].tolist())],
        })
    return rows


def stability_table(rows: list[dict], title: str) -> str:
    """The rows as a text table under ``title``."""
    lines = [f"{title}; {len(rows[0]['eigenvalues'])} eigenvalues per position (--json lists them); "
             "growth rate in 1/s, > 0: unstable",
             f"{'position_m':>10}  {'growth_rate':>12}  {'frequency_hz':>12}  {'stable':>6}  "
             f"{'rigid_growth_rate':>17}  {'rigid_frequency_hz':>18}"]
    for r in rows:
        rg = "-" if r["rigid_growth_rate_s"] is None else f"{r['rigid_growth_rate_s']:+.6g}"
        rf = "-" if r["rigid_frequency_hz"] is None else f"{r['rigid_frequency_hz']:.6g}"
        lines.append(f"{r['position_m']:>10.6g}  {r['growth_rate_s']:>+12.6g}  {r['frequency_hz']:>12.6g}  "
                     f"{'yes' if r['stable'] else 'no':>6}  {rg:>17}  {rf:>18}")
    return "\n".join(lines) + "\n"
