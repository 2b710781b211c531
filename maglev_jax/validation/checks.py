"""Closed-form and cross-implementation checks, as a table of measured errors.

Each check compares this package with an exact result (MODEL.md section 2's
reference facts) or with the independent numpy/scipy implementation in
:mod:`maglev_jax.validation.reference`. The test suite asserts the same checks with
tolerances; this module reports the figures (``scripts/validate.py``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..model import presets

from . import reference
from ..io.config import Config
from ..model.guideway import multi_span, single_span, two_span
from ..outputs.response import grid_max
from ..solvers.adaptive import SolverConfig, simulate
from ..model.vehicle import MovingForces

__all__ = ["validation_rows"]

_FRYBA = [(0.1, 1.0965), (0.3, 1.4105), (0.617, 1.7317), (1.0, 1.5481)]
_TWO_SPAN = [(0.1, 1.033), (0.3, 1.238), (0.6, 1.526), (1.0, 1.431)]
_TIGHT = SolverConfig(method="dopri8", rtol=1e-10, atol=1e-15, n_save=4001)


def _daf_rows(beam, table, normaliser, label):
    P = 1.0e5
    run = jax.jit(lambda V: simulate(beam, MovingForces([P]), V, tail_s=0.0, solver=_TIGHT).max_deflection()[0])
    f1 = float(beam.frequencies()[0]) / (2 * np.pi)
    L = float(beam.span_length)
    rows = []
    for alpha, exact in table:
        got = float(run(alpha * 2 * f1 * L)) / (normaliser * P)
        rows.append((f"{label}, α = {alpha}", exact, got, abs(got - exact) / exact))
    return rows


def validation_rows():
    """Run every check.

    Returns:
        List of ``(case, expected, obtained, relative error)``.
    """
    g = presets.TABLE1_GUIDEWAY
    L, E, I, m = g["span_length"], g["elastic_modulus"], g["second_moment"], g["mass_per_length"]
    EI = E * I
    rows = []
    b1 = single_span(L, E, I, m, 0.0, 12)
    rows += _daf_rows(b1, _FRYBA, L**3 / (48 * EI), "Frýba midspan DAF, 1 span, 12 modes")
    b2 = two_span(L, E, I, m, 0.0, 20)
    rows += _daf_rows(b2, _TWO_SPAN, 23 * L**3 / (1536 * EI), "moving force DAF, 2 spans, 20 modes")
    w = np.asarray(two_span(L, E, I, m, 0.0, 4).frequencies())
    for k, exact in zip(range(1, 4), (1.5622, 4.000, 5.0625)):
        rows.append((f"two-span ω{k + 1}/ω1", exact, w[k] / w[0], abs(w[k] / w[0] - exact) / exact))
    P = 1.0
    y = float(b2.static_deflection(L / 2, jnp.array([L / 2]), jnp.array([P])))
    exact = 23 * P * L**3 / (1536 * EI)
    rows.append(("two-span static 23PL³/1536EI", exact, y, abs(y - exact) / exact))
    for spans in ([L] * 3, [20.0, 30.0, 25.0], [15.0, 30.0, 30.0, 15.0]):
        mine = np.asarray(multi_span(spans, E, I, m, 0.0, 6).frequencies())
        fe = reference.fe_frequencies(spans, EI, m, 6, elements_per_span=80)
        err = float(np.max(np.abs(mine - fe) / fe))
        rows.append((f"N-span ω1..ω6 vs FE (80 el/span), spans {spans}", fe[5], mine[5], err))
    for speed in (50.0, 150.0):
        cfg = Config.from_dict({"simulation": {"speed": speed}})
        gw, car = cfg.build()
        r = jax.jit(lambda V: simulate(gw, car, V, solver=SolverConfig(method="dopri8", rtol=1e-10,
                                                                        atol=1e-15)))(speed)
        o = reference.simulate_reference(cfg.data, t_eval=np.asarray(r.t), rtol=1e-10, atol=1e-14)
        ref_peak = np.asarray(grid_max(jnp.asarray(o["deflection"])))
        mine = np.asarray(r.max_deflection())
        err = float(np.max(np.abs(mine - ref_peak) / ref_peak))
        rows.append((f"paper car, 2 spans, {speed:g} m/s: peak deflection vs scipy DOP853", ref_peak[0],
                     mine[0], err))
    return rows
