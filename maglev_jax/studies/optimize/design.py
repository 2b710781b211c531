"""Design variables of the suspension optimisation: which parameters of the
levitation frames are free, and their box (Table 4 of the paper by default).

The design vector ``x`` lists, for each free parameter in order, one value
(``design="paper"``: every frame alike) or one value per frame
(``design="per-frame"``: 16 variables per car, 48 for a train of 3).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ...model.presets import TABLE4_BOUNDS
from ...model.vehicle import Suspension

__all__ = ["SUSPENSION_PARAMETERS", "DESIGNS", "BoxLayout", "SuspensionDesign"]

SUSPENSION_PARAMETERS = ("kp", "cp", "ks", "cs")
"""Names of the four suspension parameters of a frame, in design-vector order."""

DESIGNS = ("paper", "per-frame")


class BoxLayout:
    """The layout of a design vector over a box, shared by the designs: for each name
    of ``names`` one value (every frame alike) or ``n_frames`` values (``per_frame``),
    and its bounds ``bounds`` per name (attributes of the design)."""

    @property
    def width(self) -> int:
        """Variables per name: ``n_frames`` or 1."""
        return self.n_frames if self.per_frame else 1

    @property
    def n_variables(self) -> int:
        return len(self.names) * self.width

    def lower(self) -> np.ndarray:
        return np.repeat([b[0] for b in self.bounds], self.width).astype(float)

    def upper(self) -> np.ndarray:
        return np.repeat([b[1] for b in self.bounds], self.width).astype(float)

    def labels(self) -> list[str]:
        """One label per variable, e.g. ``"kp"`` or ``"kp[3]"`` (frame 3)."""
        if not self.per_frame:
            return list(self.names)
        return [f"{n}[{i + 1}]" for n in self.names for i in range(self.n_frames)]

    @staticmethod
    def _checked_layout(names, allowed, n_frames) -> tuple:
        """``names`` as a tuple after the tests every design makes: distinct entries of
        ``allowed``, and ``n_frames`` an integer >= 1.

        Raises:
            ValueError: naming what is wrong.
        """
        names = tuple(names)
        bad = [n for n in names if n not in allowed]
        if not names or bad or len(set(names)) != len(names):
            raise ValueError(f"design names must be distinct entries of {allowed}, got {names}")
        if isinstance(n_frames, bool) or int(n_frames) != n_frames or n_frames < 1:
            raise ValueError(f"n_frames must be an integer >= 1, got {n_frames}")
        return names

    def _vector(self, per_frame_values, hint: str) -> np.ndarray:
        """The design vector from ``{name: values per frame}`` (concrete).

        Raises:
            ValueError: if a free parameter differs between frames while
                ``per_frame`` is false (``hint`` names the remedy).
        """
        out = []
        for n in self.names:
            v = np.asarray(per_frame_values[n], float)
            if not self.per_frame:
                if not np.allclose(v, v[0], rtol=1e-12, atol=0.0):
                    raise ValueError(f"{n} differs between frames; {hint}")
                v = v[:1]
            out.append(v)
        return np.concatenate(out)


class SuspensionDesign(BoxLayout, eqx.Module):
    """Which suspension parameters are free, and their box; static configuration.

    The design vector ``x`` lists, for each name of ``names`` in order, one value
    (``per_frame=False``: every frame alike) or ``n_frames`` values (frame 1 of
    car 1 first). Parameters not in ``names`` keep the base suspension's values.

    Fields (all static):
        names: free parameters, a subset of ``("kp", "cp", "ks", "cs")``.
        per_frame: one variable per frame instead of one per parameter.
        n_frames: levitation frames of the vehicle (``4 × n_cars``).
        lower, upper: bounds per name, ``((lo, hi), ...)`` (default: Table 4).
    """

    names: tuple[str, ...] = eqx.field(static=True)
    per_frame: bool = eqx.field(static=True)
    n_frames: int = eqx.field(static=True)
    bounds: tuple[tuple[float, float], ...] = eqx.field(static=True)

    def __init__(self, names=SUSPENSION_PARAMETERS, per_frame=False, n_frames=4, bounds=None):
        names = self._checked_layout(names, SUSPENSION_PARAMETERS, n_frames)
        table = {**TABLE4_BOUNDS, **(bounds or {})}
        bnds = []
        for n in names:
            lo, hi = (float(v) for v in table[n])
            if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo < hi):
                raise ValueError(f"bounds of {n} must satisfy 0 < lower < upper, got ({lo}, {hi})")
            bnds.append((lo, hi))
        self.names = names
        self.per_frame = bool(per_frame)
        self.n_frames = int(n_frames)
        self.bounds = tuple(bnds)

    def vector(self, suspension: Suspension) -> np.ndarray:
        """The design vector of ``suspension`` (concrete values).

        Raises:
            ValueError: if a free parameter differs between frames while
                ``per_frame`` is false.
        """
        per = dict(zip(SUSPENSION_PARAMETERS, suspension.per_frame(self.n_frames)))
        return self._vector({n: per[n] for n in self.names}, "use design='per-frame'")

    def suspension(self, x, base: Suspension) -> Suspension:
        """``base`` with the free parameters taken from the design vector ``x``
        (traceable: ``x`` may be a JAX tracer)."""
        x = jnp.asarray(x, float)
        per = dict(zip(SUSPENSION_PARAMETERS, base.per_frame(self.n_frames)))
        for k, n in enumerate(self.names):
            v = x[k * self.width:(k + 1) * self.width]
            per[n] = jnp.broadcast_to(v, (self.n_frames,))
        return Suspension(**per)

    def as_dict(self, x, base: Suspension) -> dict:
        """``{"kp": [...], "cp": [...], "ks": [...], "cs": [...]}``, per frame (floats)."""
        s = self.suspension(np.asarray(x, float), base)
        return {n: [float(v) for v in np.asarray(getattr(s, n))] for n in SUSPENSION_PARAMETERS}
