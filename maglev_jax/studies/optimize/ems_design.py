"""Design variables of the levitation co-design: the EMS controller's gains with the
secondary suspension (MODEL.md section 8).

The design vector ``x`` lists, for each free parameter in order, one value (every
frame alike) or one value per frame (``per_frame=True``). The parameters are the
gap controller's ``gap_gain`` (``k_P``, A/m) and ``velocity_gain`` (``k_D``, A s/m),
the current loop's ``current_gain`` (``k_I``, V/A; free only for a finite loop) and
the secondary suspension's ``ks`` (N/m) and ``cs`` (N s/m) of
:class:`~maglev_jax.model.vehicle.Suspension`.

Default box: ``[x₀/GAIN_SPAN, x₀·GAIN_SPAN]`` around the vehicle's own value ``x₀`` of
every gain (the loop's stability bounds the useful gains far more tightly than any
fixed table could), and Table 4's box for ``ks`` and ``cs`` where the vehicle's value
lies in it, else ``[x₀/GAIN_SPAN, x₀·GAIN_SPAN]`` as well.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ...model.ems import EMSLevitation
from ...model.presets import TABLE4_BOUNDS
from ...model.vehicle import MaglevCar
from .design import BoxLayout

__all__ = ["EMS_PARAMETERS", "GAIN_SPAN", "EMSDesign"]

EMS_PARAMETERS = ("gap_gain", "velocity_gain", "current_gain", "ks", "cs")
"""Names of the co-design's parameters, in design-vector order."""

GAIN_SPAN = 4.0
"""Default box of a parameter without a table entry: ``[x₀/4, 4 x₀]``."""

_GAINS = ("gap_gain", "velocity_gain", "current_gain")


def _values(vehicle: MaglevCar, name: str, n_frames: int) -> np.ndarray:
    """Per-frame values of ``name`` on ``vehicle`` (concrete)."""
    if name in _GAINS:
        return np.broadcast_to(np.asarray(getattr(vehicle.levitation, name), float), (n_frames,)).copy()
    per = dict(zip(("kp", "cp", "ks", "cs"), vehicle.suspension.per_frame(n_frames)))
    return np.asarray(per[name], float)


class EMSDesign(BoxLayout, eqx.Module):
    """Which controller gains and suspension parameters are free, and their box
    (static configuration).

    Fields (all static):
        names: free parameters, a subset of :data:`EMS_PARAMETERS` in its order.
        per_frame: one variable per frame instead of one per parameter.
        n_frames: levitation frames of the vehicle.
        bounds: ``((lo, hi), ...)`` per name.
    """

    names: tuple[str, ...] = eqx.field(static=True)
    per_frame: bool = eqx.field(static=True)
    n_frames: int = eqx.field(static=True)
    bounds: tuple[tuple[float, float], ...] = eqx.field(static=True)

    def __init__(self, names, bounds, per_frame: bool = False, n_frames: int = 4):
        names = self._checked_layout(names, EMS_PARAMETERS, n_frames)
        out = []
        for n in names:
            if n not in bounds:
                raise ValueError(f"design bounds: no entry for {n}")
            lo, hi = (float(v) for v in bounds[n])
            if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo < hi):
                raise ValueError(f"design bounds of {n} must satisfy 0 < lower < upper, got ({lo}, {hi})")
            out.append((lo, hi))
        self.names = tuple(n for n in EMS_PARAMETERS if n in names)
        order = {n: b for n, b in zip(names, out)}
        self.bounds = tuple(order[n] for n in self.names)
        self.per_frame = bool(per_frame)
        self.n_frames = int(n_frames)

    @classmethod
    def for_vehicle(cls, vehicle: MaglevCar, names=None, *, per_frame: bool = False, bounds: dict | None = None):
        """The design of ``vehicle`` (a car with an :class:`~maglev_jax.model.ems.EMSLevitation`).

        Arguments:
            vehicle: the car (concrete parameters).
            names: free parameters (default: every gain, ``current_gain`` only for a
                finite loop, and ``ks``, ``cs``).
            per_frame: one variable per frame.
            bounds: ``{name: (lo, hi)}`` overriding the default box (module docstring).

        Returns:
            The :class:`EMSDesign`.

        Raises:
            TypeError: a vehicle without an EMS levitation law.
            ValueError: ``current_gain`` free for an ideal loop, or the vehicle's value
                of a parameter outside its box.
        """
        lev = getattr(vehicle, "levitation", None)
        if not isinstance(lev, EMSLevitation):
            raise TypeError("the EMS co-design needs a MaglevCar with levitation = EMSLevitation(...) "
                            "(levitation.type = \"ems\" in a parameter file)")
        if names is None:
            names = tuple(n for n in EMS_PARAMETERS if not (n == "current_gain" and lev.ideal))
        if "current_gain" in names and lev.ideal:
            raise ValueError("design: current_gain is not a free parameter of an ideal current loop "
                             "(levitation.ideal = true)")
        nf = vehicle.n_frames
        box = {}
        for n in names:
            v = _values(vehicle, n, nf)
            if np.any(v <= 0):
                raise ValueError(f"design: the vehicle's {n} must be > 0 to set its default box, got {v}")
            lo, hi = float(np.min(v)) / GAIN_SPAN, float(np.max(v)) * GAIN_SPAN
            if n in TABLE4_BOUNDS and TABLE4_BOUNDS[n][0] <= np.min(v) and np.max(v) <= TABLE4_BOUNDS[n][1]:
                lo, hi = (float(b) for b in TABLE4_BOUNDS[n])
            box[n] = (lo, hi)
        box.update(bounds or {})
        design = cls(names, box, per_frame=per_frame, n_frames=nf)
        x0, lo, hi = design.vector(vehicle), design.lower(), design.upper()
        if np.any(x0 < lo) or np.any(x0 > hi):
            k = int(np.argmax((x0 < lo) | (x0 > hi)))
            raise ValueError(f"design: the vehicle's {design.labels()[k]} = {x0[k]:.6g} lies outside its box "
                             f"[{lo[k]:.6g}, {hi[k]:.6g}]")
        return design

    def vector(self, vehicle: MaglevCar) -> np.ndarray:
        """The design vector of ``vehicle`` (concrete values).

        Raises:
            ValueError: a free parameter that differs between frames while
                ``per_frame`` is false.
        """
        return self._vector({n: _values(vehicle, n, self.n_frames) for n in self.names}, "use a per-frame design")

    def vehicle(self, x, base: MaglevCar) -> MaglevCar:
        """``base`` with the free parameters taken from ``x`` (traceable: ``x`` may be
        a JAX tracer, so gradients reach every variable)."""
        x = jnp.asarray(x, float)
        per = {n: x[k * self.width:(k + 1) * self.width] for k, n in enumerate(self.names)}
        full = {n: jnp.broadcast_to(v, (self.n_frames,)) for n, v in per.items()}
        car = base
        gains = [n for n in self.names if n in _GAINS]
        if gains:
            vals = tuple(full[n] if self.per_frame else per[n][0] for n in gains)
            car = eqx.tree_at(lambda c: tuple(getattr(c.levitation, n) for n in gains), car, vals)
        sus = [n for n in self.names if n not in _GAINS]
        if sus:
            car = eqx.tree_at(lambda c: tuple(getattr(c.suspension, n) for n in sus), car,
                              tuple(full[n] for n in sus))
        return car

    def as_dict(self, x, base: MaglevCar) -> dict:
        """Every co-design parameter of ``vehicle(x, base)`` per frame, as floats."""
        car = self.vehicle(np.asarray(x, float), base)
        return {n: [float(v) for v in _values(car, n, self.n_frames)] for n in EMS_PARAMETERS
                if not (n == "current_gain" and car.levitation.ideal)}
