"""Time integration of the coupled vehicle-guideway system with ``solve_ivp``.

The state ``[q, q', Y, Y']`` (modal coordinates of the beam and vehicle DOFs)
starts at zero.  Because the slope of the mode shapes jumps where a contact
enters or leaves the guideway, the total derivative of the beam deflection
under a contact is discontinuous there; the time axis is therefore split at
those instants and each piece is integrated separately, restarting from the
previous final state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
import scipy.integrate

from .beam import ReferenceBeam, beam_reference
from .vehicle import vehicle_model

__all__ = ["simulate_reference"]


@dataclass
class _Guideway:
    """The guideway of one simulation: spans and, unless rigid, its modal model."""

    spans: np.ndarray
    total_length: float
    beam: Optional[ReferenceBeam]
    n: int
    omega: np.ndarray
    Mk: np.ndarray
    xi: float


def _simulation_options(sim):
    """Speed ``V``, tail time and whether the gap rate is the total derivative."""
    V = float(sim["speed"])
    tail = float(sim.get("tail_s", 0.5))
    gap_rate = sim.get("gap_rate", "total")
    if gap_rate not in ("total", "partial"):
        raise ValueError(f"simulation.gap_rate must be 'total' or 'partial', got {gap_rate!r}")
    convective = gap_rate == "total"
    if V <= 0:
        raise ValueError("speed must be positive")
    return V, tail, convective


def _span_lengths(gw):
    """Span lengths from ``span_lengths`` or ``span_length`` x ``n_spans``."""
    if gw.get("span_lengths") is not None:
        spans = np.atleast_1d(np.asarray(gw["span_lengths"], dtype=float))
    elif gw.get("span_length") is not None:
        sl = np.atleast_1d(np.asarray(gw["span_length"], dtype=float))
        ns = int(gw.get("n_spans", len(sl)) or len(sl))
        spans = np.broadcast_to(sl, (ns,)).copy() if len(sl) == 1 else sl
    else:
        spans = np.zeros(0)
    return spans


def _guideway_model(gw, beam_method, elements_per_span) -> _Guideway:
    """Spans, modal model, frequencies, generalised masses and damping ratio."""
    spans = _span_lengths(gw)
    Ltot = float(spans.sum())
    n_modes = int(gw.get("n_modes", 0) or 0)
    rigid = bool(gw.get("rigid", False)) or n_modes == 0
    if rigid:
        return _Guideway(spans, Ltot, None, 0, np.zeros(0), np.zeros(0), 0.0)
    EI = float(gw["elastic_modulus"]) * float(gw["second_moment"])
    beam = beam_reference(spans, n_modes, EI, float(gw["mass_per_length"]),
                          method=beam_method,
                          elements_per_span=elements_per_span)
    return _Guideway(spans, Ltot, beam, beam.n_modes, beam.omega, beam.Mk,
                     float(gw.get("damping_ratio", 0.0)))


def _time_grid(t_end, t_eval, n_eval):
    """Output times and the end of the integration window."""
    if t_eval is None:
        t_eval = np.linspace(0.0, t_end, int(n_eval))
    t_eval = np.atleast_1d(np.asarray(t_eval, dtype=float))
    if np.any(np.diff(t_eval) < 0) or (len(t_eval) and t_eval[0] < 0):
        raise ValueError("t_eval must be non-negative and increasing")
    t_final = max(t_end, float(t_eval[-1]) if len(t_eval) else 0.0)
    return t_eval, t_final


def _probe_positions(probes, sim, spans):
    """Deflection probes: the argument, else ``simulation["probes"]``, else midspans."""
    if probes is None:
        probes = sim.get("probes", None)
    if probes is None:
        probes = (np.concatenate([[0.0], np.cumsum(spans)[:-1]]) + 0.5 * spans
                  if len(spans) else np.zeros(0))
    return np.atleast_1d(np.asarray(probes, dtype=float))


def _segment_bounds(d, V, Ltot, t_final, flexible):
    """Segment boundaries: ``0``, the contact entry / exit instants, ``t_final``."""
    jumps = np.concatenate([d / V, (Ltot + d) / V]) if flexible else np.zeros(0)
    jumps = np.sort(jumps[(jumps > 0.0) & (jumps < t_final)])
    if len(jumps):
        keep = np.concatenate([[True], np.diff(jumps) > 1e-12 * t_final])
        jumps = jumps[keep]
        jumps = jumps[(jumps > 1e-12 * t_final) & (jumps < t_final * (1 - 1e-12))]
    return np.concatenate([[0.0], jumps, [t_final]])


def _irregularity_function(irregularity, V):
    """``x -> (s, s')``: irregularity under the contacts and its time derivative ``V dh/dx``."""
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


class _RightHandSide:
    """Right-hand side on one segment, with a fixed set of contacts on the guideway."""

    def __init__(self, gwm: _Guideway, vm: dict, V, convective, irr, on):
        self.beam = gwm.beam
        self.n = gwm.n
        self.Mk = gwm.Mk
        self.twoxiw = 2.0 * gwm.xi * gwm.omega
        self.w2 = gwm.omega**2
        self.d, self.W, self.kc, self.cc = vm["d"], vm["W"], vm["kc"], vm["cc"]
        self.Minv, self.Kv, self.Gv, self.E = vm["Minv"], vm["K"], vm["G"], vm["E"]
        self.Et = self.E.T
        self.nd = len(self.Minv)
        self.V = V
        self.convective = convective
        self.irr = irr
        self.onf = on.astype(float)[:, None]

    def batch(self, t, Z):
        """t (k,), Z (k, N) -> (Zdot (k, N), extras)."""
        n, nd, V, d = self.n, self.nd, self.V, self.d
        q = Z[:, :n]
        qd = Z[:, n:2 * n]
        Y = Z[:, 2 * n:2 * n + nd]
        Yd = Z[:, 2 * n + nd:]
        x = V * t[:, None] - d[None, :]
        if n:
            phi, dphi = self.beam._shapes_on(x)          # (k, nc, n)
            phi = phi * self.onf
            dphi = dphi * self.onf
            y = (phi @ q[:, :, None])[..., 0]
            yd = (phi @ qd[:, :, None])[..., 0]
            if self.convective:  # total derivative (MODEL.md section 4); "partial": the paper's literal dy/dt
                yd = yd + V * (dphi @ q[:, :, None])[..., 0]
        else:
            y = np.zeros_like(x)
            yd = np.zeros_like(x)
        s, sd = self.irr(x)
        kc, cc, E = self.kc, self.cc, self.E
        z = Y @ E
        zd = Yd @ E
        F = kc * (z - y - s) + cc * (zd - yd - sd)
        P = self.W + F
        Ydd = (-(Y @ self.Kv.T) - Yd @ self.Gv.T + (kc * (y + s) + cc * (yd + sd)) @ self.Et) * self.Minv
        if n:
            Q = (P[:, None, :] @ phi)[:, 0, :] / self.Mk
            qdd = Q - self.twoxiw * qd - self.w2 * q
        else:
            qdd = np.zeros_like(q)
        Zdot = np.concatenate([qd, qdd, Yd, Ydd], axis=1)
        return Zdot, dict(x=x, P=P, gap=z - y - s, Ydd=Ydd)

    def single(self, t, z):
        """The ``solve_ivp`` right-hand side: one time, one state."""
        return self.batch(np.array([t]), z[None, :])[0][0]


def _integrate_segments(gwm: _Guideway, vm, V, convective, irr, bounds, t_eval, solver):
    """Integrate segment after segment; states, accelerations, forces and gaps at ``t_eval``."""
    method, rtol, atol = solver
    d = vm["d"]
    nd = len(vm["Minv"])
    ncon = len(d)
    nseg = len(bounds) - 1
    N = 2 * gwm.n + 2 * nd
    z0 = np.zeros(N)
    nt = len(t_eval)
    Zout = np.zeros((nt, N))
    Ydd = np.zeros((nt, nd))
    Pout = np.zeros((nt, ncon))
    gap = np.zeros((nt, ncon))
    seg_of = np.clip(np.searchsorted(bounds, t_eval, side="right") - 1, 0, nseg - 1)
    nfev = 0
    for k in range(nseg):
        a, b = bounds[k], bounds[k + 1]
        tm = 0.5 * (a + b)
        xm = V * tm - d
        on = (xm > 0.0) & (xm < gwm.total_length) if gwm.beam is not None else np.zeros(ncon, bool)
        rhs = _RightHandSide(gwm, vm, V, convective, irr, on)
        sol = scipy.integrate.solve_ivp(rhs.single, (a, b), z0, method=method, rtol=rtol,
                                        atol=atol, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{a}, {b}]: {sol.message}")
        nfev += sol.nfev
        idx = np.nonzero(seg_of == k)[0]
        if len(idx):
            ts = t_eval[idx]
            Zs = sol.sol(ts).T
            Zout[idx] = Zs
            Zdot, ex = rhs.batch(ts, Zs)
            Ydd[idx] = ex["Ydd"]
            Pout[idx] = ex["P"]
            gap[idx] = ex["gap"]
        z0 = sol.y[:, -1].copy()
    return Zout, Ydd, Pout, gap, nfev


def _outputs(gwm: _Guideway, vm, vtype, V, t_eval, t_end, t_final, probes, results):
    """The result dict of :func:`simulate_reference`."""
    Zout, Ydd, Pout, gap, nfev = results
    n = gwm.n
    nd = len(vm["Minv"])
    d = vm["d"]
    nt = len(t_eval)
    Ltot = gwm.total_length
    q = Zout[:, :n]
    qd = Zout[:, n:2 * n]
    Y = Zout[:, 2 * n:2 * n + nd]
    Yd = Zout[:, 2 * n + nd:]
    if gwm.beam is not None:
        deflection = gwm.beam.deflection(probes, q)
    else:
        deflection = np.zeros((nt, len(probes)))
    all_jumps = (np.sort(np.concatenate([d / V, (Ltot + d) / V]))
                 if gwm.beam is not None else np.zeros(0))
    out = {
        "t": t_eval,
        "q": q,
        "qd": qd,
        "Y": Y,
        "Yd": Yd,
        "Ydd": Ydd,
        "deflection": deflection,
        "probes": probes,
        "contact_x": V * t_eval[:, None] - d[None, :],
        "contact_force": Pout,
        "t_end": t_end,
        "jump_times": all_jumps[(all_jumps > 0) & (all_jumps < t_final)],
        "nfev": int(nfev),
        "omega": np.array(gwm.omega),
        "Mk": np.array(gwm.Mk),
    }
    if nd:
        out["air_gap"] = gap
    if vtype == "maglev-car":
        nc = vm["n_cars"]
        car = Ydd.reshape(nt, nc, 6)
        out["car_body_accel"] = car[:, :, 4]
        out["pitch_accel"] = car[:, :, 5]
        out["frame_accel"] = car[:, :, :4].reshape(nt, 4 * nc)
    elif vtype == "sprung-mass":
        out["car_body_accel"] = Ydd[:, :1]
    return out


def simulate_reference(config: dict, t_eval=None, probes=None,
                       irregularity: Optional[Callable] = None, rtol=1e-10,
                       atol=1e-14, method="DOP853", n_eval=2001,
                       beam_method="auto", elements_per_span=40) -> dict:
    """Simulate the coupled vehicle-guideway system with ``solve_ivp``.

    State ``[q, q', Y, Y']`` (modal coordinates of the beam and vehicle DOFs),
    all zero at ``t = 0``.  Modal equations
    ``q''_k + 2 xi omega_k q'_k + omega_k^2 q_k = (1/M_k) sum_i P_i phi_k(x_i)``
    with ``P_i = W_i + F_i`` (``P_i`` for moving forces) and the primary force
    ``F_i = kp_i (z_i - y_i - s_i) + cp_i (z'_i - y'_i - s'_i)``, where
    ``y'_i = sum phi_k(x_i) q'_k + V sum phi'_k(x_i) q_k`` is the total
    derivative (``simulation["gap_rate"] = "partial"`` drops its second term,
    the paper's literal notation).  The time axis is split at the instants where a contact enters
    (``x_i = 0``) or leaves (``x_i = total length``) the guideway and each
    piece is integrated separately, restarting from the previous final state.

    Arguments:
        config: configuration dict with sections ``"guideway"``,
            ``"vehicle"``, ``"suspension"`` (maglev-car only) and
            ``"simulation"`` (see the package documentation).  The spans
            are ``guideway["span_lengths"]`` (or ``span_length`` repeated
            ``n_spans`` times); ``simulation["probes"]``, when present and
            not ``None``, is used if ``probes`` is not given.
        t_eval: increasing output times (s); default
            ``linspace(0, t_end, n_eval)``.  Times beyond ``t_end`` extend the
            integration.
        probes: positions (m) where the deflection is reported; default: the
            midspan of every span.
        irregularity: optional vectorised callable ``h(x) -> (h, dh_dx)`` giving
            the guideway irregularity (m, positive down) and its slope at
            positions ``x`` (any shape); default zero.
        rtol, atol: tolerances passed to ``solve_ivp``.
        method: ``solve_ivp`` method.
        n_eval: number of default output times.
        beam_method, elements_per_span: passed to :func:`beam_reference`
            (``"fe"`` forces the finite-element guideway model).

    Returns:
        dict of NumPy arrays: ``"t"`` (nt,), ``"q"``, ``"qd"`` (nt, n_modes),
        ``"Y"``, ``"Yd"``, ``"Ydd"`` (nt, n_dof; accelerations from the
        right-hand side), ``"deflection"`` (nt, n_probes), ``"probes"``,
        ``"contact_x"`` (nt, n_contacts), ``"contact_force"`` (nt, n_contacts;
        ``W_i + F_i``, or ``P_i`` for moving forces, whether or not the contact
        is on the guideway), ``"air_gap"`` (nt, n_contacts;
        ``z - y - s``, vehicles with DOFs only), ``"t_end"``, ``"jump_times"``
        (entry/exit instants inside the window), ``"nfev"`` (total
        right-hand-side evaluations), ``"omega"``, ``"Mk"``; for maglev cars
        also ``"car_body_accel"``, ``"pitch_accel"`` (nt, n_cars) and
        ``"frame_accel"`` (nt, 4 n_cars); for the sprung mass
        ``"car_body_accel"`` (nt, 1).
    """
    gw = config["guideway"]
    veh = config["vehicle"]
    sus = config.get("suspension", {}) or {}
    sim = config["simulation"]
    V, tail, convective = _simulation_options(sim)
    gwm = _guideway_model(gw, beam_method, elements_per_span)
    vm = vehicle_model(veh, sus)
    d = vm["d"]
    t_end = (gwm.total_length + (d.max() if len(d) else 0.0)) / V + tail
    t_eval, t_final = _time_grid(t_end, t_eval, n_eval)
    probes = _probe_positions(probes, sim, gwm.spans)
    bounds = _segment_bounds(d, V, gwm.total_length, t_final, gwm.beam is not None)
    irr = _irregularity_function(irregularity, V)
    results = _integrate_segments(gwm, vm, V, convective, irr, bounds, t_eval, (method, rtol, atol))
    return _outputs(gwm, vm, veh["type"], V, t_eval, t_end, t_final, probes, results)
