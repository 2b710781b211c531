r"""Electromagnetic levitation (EMS, MODEL.md section 8) and the stability of the frozen system.

Frame ``i`` hangs on an electromagnet.  With the air-gap variation
``e = z_f - y - s`` of the coupling (``y`` the deflection under the contact, its
rate the total derivative as for the linear law) the absolute gap is
``delta = delta0 + e``, its rate ``delta' = e'``, and

* magnet force ``F_m = C_e i^2 / delta_eff^2`` with ``C_e = mu0 N^2 A_p / 4``,
  ``delta_eff = max(delta, max(gap_min, 0.05 delta0))``; the law returns
  ``dF = F_m - W`` (``W`` the frame's static load): the frame feels ``-dF``, the
  guideway ``W + dF``, exactly where the linear law has ``F``;
* gap controller ``i_ref = i0 + k_P e + k_D sigma`` with ``sigma = z_f'``
  (``"absolute"``) or ``delta'`` (``"gap"``), clipped to ``[0, current_max]``
  when a limit is given; ``i0 = delta0 sqrt(W / C_e)``;
* coil: an ideal loop sets ``i = i_ref``; a finite loop of gain ``k_I`` has one
  state per frame, stored as ``w = i - i0`` (zero at equilibrium), with
  ``di/dt = (k_I / L_e) (i_ref - i) + (i / delta_eff) delta'``,
  ``L_e = 2 C_e / delta_eff`` (the gap held at its floor as in the force).

:func:`stability_reference` freezes the vehicle at a position (speed 0), finds
the static equilibrium by Newton's method, and takes the eigenvalues of the
right-hand side's Jacobian by central finite differences.
"""

from __future__ import annotations

import math

import numpy as np

from .coupled import RightHandSide, guideway_model, irregularity_function
from .vehicle import vehicle_model

__all__ = ["MU0", "EMSLaw", "levitation_law", "stability_reference"]

#: Vacuum permeability (H/m).
MU0 = 4.0e-7 * math.pi

#: The force and the coil use ``max(delta, max(gap_min, GAP_FLOOR_FRACTION * delta0))``.
GAP_FLOOR_FRACTION = 0.05

_NEWTON_STEPS = 30
_FD_STEP = 1e-5


class EMSLaw:
    """The electromagnet, coil and PD gap controller of every contact.

    Arguments:
        lev: the ``config["levitation"]`` dict: ``turns``, ``pole_area``,
            ``nominal_gap``, ``gap_gain`` (``k_P``, A/m), ``velocity_gain``
            (``k_D``, A s/m), ``derivative`` (``"absolute"`` or ``"gap"``),
            ``current_gain`` (``k_I`` in V/A, or ``"ideal"`` / ``None``), optional
            ``gap_min`` (m, default 0) and ``current_max`` (A, default ``None``: no
            limit).  Each a scalar or one value per contact.
        W: static load of each contact (N), ``(n_c,)``.

    Attributes:
        Ce: ``mu0 N^2 A_p / 4`` per contact; ``i0``: equilibrium currents (A);
        n_states: ``0`` (ideal loop) or ``n_c``.
    """

    def __init__(self, lev, W):
        W = np.atleast_1d(np.asarray(W, dtype=float))
        nc = len(W)

        def per(key, default=None):
            v = lev.get(key, default)
            return np.broadcast_to(np.asarray(v, dtype=float), (nc,)).copy()

        self.W = W
        self.Ce = MU0 * per("turns") ** 2 * per("pole_area") / 4.0
        self.d0 = per("nominal_gap")
        self.kP = per("gap_gain")
        self.kD = per("velocity_gain")
        self.floor = np.maximum(per("gap_min", 0.0), GAP_FLOOR_FRACTION * self.d0)
        imax = lev.get("current_max", None)
        self.imax = None if imax is None else per("current_max")
        self.derivative = lev.get("derivative", "absolute")
        if self.derivative not in ("absolute", "gap"):
            raise ValueError(f"levitation.derivative must be 'absolute' or 'gap', got {self.derivative!r}")
        kI = lev.get("current_gain", "ideal")
        self.ideal = kI is None or (isinstance(kI, str) and kI == "ideal")
        self.kI = None if self.ideal else per("current_gain")
        self.i0 = self.d0 * np.sqrt(W / self.Ce)
        self.n_states = 0 if self.ideal else nc

    def reference_current(self, e, ed, zd):
        """``i_ref = i0 + k_P e + k_D sigma`` (clipped to ``[0, current_max]`` if limited), A."""
        sigma = zd if self.derivative == "absolute" else ed
        i_ref = self.i0 + self.kP * e + self.kD * sigma
        if self.imax is not None:
            i_ref = np.clip(i_ref, 0.0, self.imax)
        return i_ref

    def evaluate(self, e, ed, zd, w):
        """Force, state rate and outputs at each contact.

        Arguments:
            e, ed: air-gap variation ``z - y - s`` (m) and its rate (m/s), ``(k, n_c)``.
            zd: the frame's absolute velocity (m/s), ``(k, n_c)``.
            w: current deviations ``i - i0`` (A), ``(k, n_states)``.

        Returns:
            ``(dF, w', i, delta)``: force over the static load (N), the rate of ``w``
            (A/s), the coil current (A) and the absolute gap ``delta0 + e`` (m).
        """
        i_ref = self.reference_current(e, ed, zd)
        delta = self.d0 + e
        deff = np.maximum(delta, self.floor)
        if self.ideal:
            i = i_ref
            wd = np.zeros_like(w)
        else:
            i = self.i0 + w
            wd = self.kI * deff / (2.0 * self.Ce) * (i_ref - i) + i / deff * ed
        return self.Ce * i**2 / deff**2 - self.W, wd, i, delta


def levitation_law(lev, vm, sus=None):
    """The levitation law of a configuration: ``None`` for the linear primary.

    Arguments:
        lev: ``config.get("levitation")``: ``None`` or ``{"type": "linear"}`` (the
            suspension's ``kp``, ``cp``), or ``{"type": "ems", ...}`` (:class:`EMSLaw`).
            A ``gap_gain`` or ``velocity_gain`` of ``None`` (a parameter file's default)
            is the gain whose small-signal magnet equals the suspension's linear primary:
            with ``F_i = 2W/i0``, ``F_delta = 2W/delta0``, ``k_P = (kp + F_delta)/F_i``,
            ``k_D = cp/F_i`` (the suspension's ``kp``, ``cp``, default Table 5's).
        vm: :func:`~.vehicle.vehicle_model` dict (static loads ``W``).
        sus: the configuration's ``"suspension"`` section (for the default gains).

    Returns:
        ``None`` or an :class:`EMSLaw`.
    """
    kind = "linear" if lev is None else lev.get("type", "linear")
    if kind == "linear":
        return None
    if kind != "ems":
        raise ValueError(f"levitation.type must be 'linear' or 'ems', got {kind!r}")
    if len(vm["Minv"]) == 0:
        raise ValueError("the EMS law needs a vehicle with DOFs (a sprung mass or a maglev car)")
    lev = dict(lev)
    if lev.get("gap_gain") is None or lev.get("velocity_gain") is None:
        sus = sus or {}
        W = np.asarray(vm["W"], float)
        Ce = MU0 * float(lev.get("turns", 270.0)) ** 2 * float(lev.get("pole_area", 0.115)) / 4.0
        d0 = float(lev.get("nominal_gap", 0.010))
        i0 = d0 * np.sqrt(W / Ce)
        Fi, Fd = 2.0 * W / i0, 2.0 * W / d0
        kp, cp = float(sus.get("kp", 2.95e7)), float(sus.get("cp", 537500.0))
        if lev.get("gap_gain") is None:
            lev["gap_gain"] = (kp + Fd) / Fi
        if lev.get("velocity_gain") is None:
            lev["velocity_gain"] = cp / Fi
    return EMSLaw(lev, vm["W"])


def _state_scales(rhs, law):
    """Typical magnitudes of ``[q, q', Y, Y', w]`` that set the finite-difference steps."""
    disp = float(np.min(law.d0)) if law is not None else 1e-2
    cur = [float(np.mean(law.i0))] * rhs.nw if law is not None else []
    return np.concatenate([np.full(rhs.n, disp), np.full(rhs.n, 0.1), np.full(rhs.nd, disp),
                           np.full(rhs.nd, 0.1), np.asarray(cur, dtype=float)])


def _fd_jacobian(f, z, scale):
    """Central finite-difference Jacobian of the vectorised ``f`` ``(k, N) -> (k, M)`` at ``z``."""
    h = _FD_STEP * np.maximum(np.abs(z), scale)
    P = np.diag(h)
    Fp = f(z[None, :] + P)
    Fm = f(z[None, :] - P)
    return ((Fp - Fm) / (2.0 * h[:, None])).T


def _equilibrium(f, rhs, scale):
    """Static equilibrium: Newton on the accelerations and current rates over
    ``(q, Y, w)`` with zero velocities.  Returns ``(z*, max |f(z*)|)``."""
    n, nd, nw = rhs.n, rhs.nd, rhs.nw
    idx = np.concatenate([np.arange(n), 2 * n + np.arange(nd), 2 * n + 2 * nd + np.arange(nw)]).astype(int)
    rows = np.concatenate([n + np.arange(n), 2 * n + nd + np.arange(nd),
                           2 * n + 2 * nd + np.arange(nw)]).astype(int)
    z = np.zeros(rhs.size)

    def residual(U):
        Z = np.zeros((U.shape[0], rhs.size))
        Z[:, idx] = U
        return f(Z)[:, rows]

    u = np.zeros(len(idx))
    for _ in range(_NEWTON_STEPS if len(idx) else 0):
        du = np.linalg.solve(_fd_jacobian(residual, u, scale[idx]), -residual(u[None, :])[0])
        u = u + du
        if np.max(np.abs(du) / scale[idx]) < 1e-14:
            break
    z[idx] = u
    return z, float(np.max(np.abs(f(z[None, :])[0]))) if rhs.size else 0.0


def stability_reference(config, position, rigid=False, beam_method="auto", elements_per_span=40) -> dict:
    """Eigenvalues of the coupled system linearised at its static equilibrium, vehicle frozen.

    The vehicle stands with its front contact at ``position`` (contacts at
    ``position - d_i``; speed 0, so no convective term); the static equilibrium
    (beam deflected, frames following, currents settled, velocities zero) is found
    by Newton's method, the Jacobian of the right-hand side there by central finite
    differences, and its eigenvalues by :func:`scipy.linalg.eigvals`.

    Arguments:
        config: configuration dict as for :func:`~.integrate.simulate_reference`
            (``"simulation"`` is not used).
        position: front contact position (m).
        rigid: analyse on a rigid guideway (no beam modes).
        beam_method, elements_per_span: passed to :func:`~.beam.beam_reference`.

    Returns:
        dict: ``growth_rate`` (``max Re lambda``, 1/s), ``frequency_hz``
        (``|Im lambda| / 2 pi`` of that eigenvalue), ``eigenvalues`` (sorted by real
        part, descending), ``equilibrium`` (state ``[q, q', Y, Y', w]``),
        ``residual`` (``max |f|`` there) and ``jacobian``.
    """
    gw = dict(config["guideway"])
    if rigid:
        gw["rigid"] = True
    gwm = guideway_model(gw, beam_method, elements_per_span)
    lev = config.get("levitation", None)
    linear = lev is None or lev.get("type", "linear") == "linear"
    vm = vehicle_model(config["vehicle"], config.get("suspension", {}) or {}, primary=linear)
    law = levitation_law(lev, vm, config.get("suspension", {}) or {})
    x = float(position) - vm["d"]
    on = ((x > 0.0) & (x < gwm.total_length)) if gwm.beam is not None else np.zeros(len(x), bool)
    rhs = RightHandSide(gwm, vm, 0.0, True, irregularity_function(None, 0.0), on, law)

    def f(Z):
        return rhs.batch_at(np.broadcast_to(x, (Z.shape[0], len(x))), Z)[0]

    scale = _state_scales(rhs, law)
    z_eq, res = _equilibrium(f, rhs, scale)
    J = _fd_jacobian(f, z_eq, scale)
    import scipy.linalg  # on first use: the command line's start-up does not need it
    lam = scipy.linalg.eigvals(J)
    lam = lam[np.argsort(-lam.real, kind="stable")]
    top = lam[0]
    return dict(growth_rate=float(top.real), frequency_hz=float(abs(top.imag) / (2.0 * math.pi)),
                eigenvalues=lam, equilibrium=z_eq, residual=res, jacobian=J)
