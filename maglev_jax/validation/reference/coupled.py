"""The coupled right-hand side shared by the time integration and the stability analysis.

* :func:`guideway_model`: spans and, unless rigid, the modal model of the guideway;
* :func:`irregularity_function`: the profile and its time derivative under the contacts;
* :class:`RightHandSide`: ``d/dt [q, q', Y, Y', w]`` on one segment (a fixed set of
  contacts on the guideway), with the paper's linear primary or a nonlinear
  levitation law (``w`` its internal states, e.g. the coil currents of
  :class:`~.ems.EMSLaw`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .beam import ReferenceBeam, beam_reference

__all__ = ["GuidewayModel", "guideway_model", "span_lengths", "irregularity_function", "RightHandSide"]


@dataclass
class GuidewayModel:
    """The guideway of one simulation: spans and, unless rigid, its modal model."""

    spans: np.ndarray
    total_length: float
    beam: Optional[ReferenceBeam]
    n: int
    omega: np.ndarray
    Mk: np.ndarray
    xi: float


def span_lengths(gw):
    """Span lengths from ``span_lengths`` or ``span_length`` x ``n_spans``.

    Arguments:
        gw: the ``config["guideway"]`` dict.

    Returns:
        Array of span lengths (m), possibly empty.
    """
    if gw.get("span_lengths") is not None:
        spans = np.atleast_1d(np.asarray(gw["span_lengths"], dtype=float))
    elif gw.get("span_length") is not None:
        sl = np.atleast_1d(np.asarray(gw["span_length"], dtype=float))
        ns = int(gw.get("n_spans", len(sl)) or len(sl))
        spans = np.broadcast_to(sl, (ns,)).copy() if len(sl) == 1 else sl
    else:
        spans = np.zeros(0)
    return spans


def guideway_model(gw, beam_method="auto", elements_per_span=40) -> GuidewayModel:
    """Spans, modal model, frequencies, generalised masses and damping ratio.

    Arguments:
        gw: the ``config["guideway"]`` dict (``rigid`` or ``n_modes = 0``: no beam).
        beam_method, elements_per_span: passed to :func:`~.beam.beam_reference`.

    Returns:
        :class:`GuidewayModel`.
    """
    spans = span_lengths(gw)
    Ltot = float(spans.sum())
    n_modes = int(gw.get("n_modes", 0) or 0)
    rigid = bool(gw.get("rigid", False)) or n_modes == 0
    if rigid:
        return GuidewayModel(spans, Ltot, None, 0, np.zeros(0), np.zeros(0), 0.0)
    EI = float(gw["elastic_modulus"]) * float(gw["second_moment"])
    beam = beam_reference(spans, n_modes, EI, float(gw["mass_per_length"]),
                          method=beam_method,
                          elements_per_span=elements_per_span)
    return GuidewayModel(spans, Ltot, beam, beam.n_modes, beam.omega, beam.Mk,
                         float(gw.get("damping_ratio", 0.0)))


def irregularity_function(irregularity, V):
    """``x -> (s, s')``: irregularity under the contacts and its time derivative ``V dh/dx``.

    Arguments:
        irregularity: ``None`` (smooth) or a vectorised ``h(x) -> (h, dh_dx)``.
        V: speed (m/s).

    Returns:
        The callable.
    """
    if irregularity is None:
        def irr(x):
            z = np.zeros_like(x)
            return z, z
    else:
        def irr(x):
            h, dh = irregularity(x)
            return (np.broadcast_to(np.asarray(h, dtype=float), x.shape),
                    V * np.broadcast_to(np.asarray(dh, dtype=float), x.shape))
    return irr


class RightHandSide:
    """Right-hand side on one segment, with a fixed set of contacts on the guideway.

    State ``[q, q', Y, Y', w]``: modal coordinates, vehicle DOFs and the levitation
    law's internal states ``w`` (none for the linear primary).  With the linear
    primary (``law=None``) the vehicle obeys ``M Y'' + G Y' + K Y = E u``,
    ``u_i = kp_i (y_i + s_i) + cp_i (y'_i + s'_i)``; with a law,
    ``M Y'' + G0 Y' + K0 Y = -E dF`` (``dF`` the law's force over the static load).
    The beam carries ``W_i + F_i`` (``W_i + dF_i``) at ``x_i``.

    Arguments:
        gwm: :class:`GuidewayModel`.
        vm: :func:`~.vehicle.vehicle_model` dict.
        V: speed (m/s; 0 for a vehicle frozen in place).
        convective: whether ``y'_i`` carries ``V sum phi'_k(x_i) q_k``.
        irr: :func:`irregularity_function`.
        on: contacts on the guideway in this segment, bool ``(n_c,)``.
        law: ``None`` (linear primary) or an object with ``n_states`` and
            ``evaluate(e, e', z', w) -> (dF, w', current, gap)``.
    """

    def __init__(self, gwm: GuidewayModel, vm: dict, V, convective, irr, on, law=None):
        self.beam = gwm.beam
        self.n = gwm.n
        self.Mk = gwm.Mk
        self.twoxiw = 2.0 * gwm.xi * gwm.omega
        self.w2 = gwm.omega**2
        self.d, self.W, self.kc, self.cc = vm["d"], vm["W"], vm["kc"], vm["cc"]
        self.law = law
        self.nw = 0 if law is None else int(law.n_states)
        K, Gm = (vm["K"], vm["G"]) if law is None else (vm["K0"], vm["G0"])
        self.Minv, self.Kv, self.Gv, self.E = vm["Minv"], K, Gm, vm["E"]
        self.Et = self.E.T
        self.nd = len(self.Minv)
        self.V = V
        self.convective = convective
        self.irr = irr
        self.onf = on.astype(float)[:, None]

    @property
    def size(self) -> int:
        """Length of the state vector."""
        return 2 * self.n + 2 * self.nd + self.nw

    def _beam_at(self, x, q, qd):
        """Mode shapes (on-beam masked), deflection and its rate under the contacts."""
        n, V = self.n, self.V
        if not n:
            z = np.zeros_like(x)
            return None, z, z
        phi, dphi = self.beam._shapes_on(x)          # (k, nc, n)
        phi = phi * self.onf
        dphi = dphi * self.onf
        y = (phi @ q[:, :, None])[..., 0]
        yd = (phi @ qd[:, :, None])[..., 0]
        if self.convective:  # total derivative (MODEL.md section 4); "partial": the paper's literal dy/dt
            yd = yd + V * (dphi @ q[:, :, None])[..., 0]
        return phi, y, yd

    def batch(self, t, Z):
        """t (k,), Z (k, N) -> (Zdot (k, N), extras)."""
        return self.batch_at(self.V * t[:, None] - self.d[None, :], Z)

    def batch_at(self, x, Z):
        """Contacts at positions x (k, n_c), states Z (k, N) -> (Zdot (k, N), extras).

        ``extras``: ``x``, ``P`` (load on the guideway), ``gap`` (air-gap variation
        ``z - y - s``), ``Ydd``, and with a law ``current`` and ``abs_gap``.
        """
        n, nd = self.n, self.nd
        q = Z[:, :n]
        qd = Z[:, n:2 * n]
        Y = Z[:, 2 * n:2 * n + nd]
        Yd = Z[:, 2 * n + nd:2 * n + 2 * nd]
        w = Z[:, 2 * n + 2 * nd:]
        phi, y, yd = self._beam_at(x, q, qd)
        s, sd = self.irr(x)
        kc, cc, E = self.kc, self.cc, self.E
        z = Y @ E
        zd = Yd @ E
        extras = {}
        if self.law is None:
            F = kc * (z - y - s) + cc * (zd - yd - sd)
            u = (kc * (y + s) + cc * (yd + sd)) @ self.Et
            wd = np.zeros_like(w)
        else:
            F, wd, current, abs_gap = self.law.evaluate(z - y - s, zd - yd - sd, zd, w)
            u = -(F @ self.Et)
            extras = dict(current=current, abs_gap=abs_gap)
        P = self.W + F
        Ydd = (-(Y @ self.Kv.T) - Yd @ self.Gv.T + u) * self.Minv
        if n:
            Q = (P[:, None, :] @ phi)[:, 0, :] / self.Mk
            qdd = Q - self.twoxiw * qd - self.w2 * q
        else:
            qdd = np.zeros_like(q)
        Zdot = np.concatenate([qd, qdd, Yd, Ydd, wd], axis=1)
        return Zdot, dict(x=x, P=P, gap=z - y - s, Ydd=Ydd, **extras)

    def single(self, t, z):
        """The ``solve_ivp`` right-hand side: one time, one state."""
        return self.batch(np.array([t]), z[None, :])[0][0]
