"""Time integration of the coupled vehicle-guideway system with ``solve_ivp``.

The state ``[q, q', Y, Y', w]`` (modal coordinates of the beam, vehicle DOFs and
the levitation law's internal states, e.g. the coil currents of the EMS law of
:mod:`.ems`) starts at zero (static equilibrium on rigid ground).  Because the
slope of the mode shapes jumps where a contact enters or leaves the guideway,
the total derivative of the beam deflection under a contact is discontinuous there; the time axis is therefore split at
those instants and each piece is integrated separately, restarting from the
previous final state.
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from .coupled import GuidewayModel, RightHandSide, guideway_model, irregularity_function
from .ems import levitation_law
from .vehicle import vehicle_model

__all__ = ["simulate_reference"]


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


def _integrate_segments(gwm: GuidewayModel, vm, law, V, convective, irr, bounds, t_eval, solver):
    """Integrate segment after segment; states and right-hand-side extras at ``t_eval``."""
    import scipy.integrate  # on first use: the command line's start-up does not need it

    method, rtol, atol = solver
    d = vm["d"]
    ncon = len(d)
    nseg = len(bounds) - 1
    nt = len(t_eval)
    z0 = None
    Zout = None
    extras = {}
    seg_of = np.clip(np.searchsorted(bounds, t_eval, side="right") - 1, 0, nseg - 1)
    nfev = 0
    for k in range(nseg):
        a, b = bounds[k], bounds[k + 1]
        tm = 0.5 * (a + b)
        xm = V * tm - d
        on = (xm > 0.0) & (xm < gwm.total_length) if gwm.beam is not None else np.zeros(ncon, bool)
        rhs = RightHandSide(gwm, vm, V, convective, irr, on, law)
        if z0 is None:
            z0 = np.zeros(rhs.size)
            Zout = np.zeros((nt, rhs.size))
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
            _, ex = rhs.batch(ts, Zs)
            for key in ("Ydd", "P", "gap", "current", "abs_gap"):
                if key in ex:
                    extras.setdefault(key, np.zeros((nt, ex[key].shape[1])))[idx] = ex[key]
        z0 = sol.y[:, -1].copy()
    return Zout, extras, nfev


def _vehicle_outputs(out, vm, vtype, nt):
    """Body, pitch and frame accelerations of cars / the sprung mass, added to ``out``."""
    Ydd = out["Ydd"]
    if vtype == "maglev-car":
        nc, n, npc = vm["n_cars"], vm["frames_per_car"], vm["dofs_per_car"]
        car = Ydd.reshape(nt, nc, npc)
        out["car_body_accel"] = car[:, :, n]
        out["pitch_accel"] = car[:, :, n + 1] if vm["pitch"] else np.zeros((nt, nc))
        out["frame_accel"] = car[:, :, :n].reshape(nt, n * nc)
    elif vtype == "sprung-mass":
        out["car_body_accel"] = Ydd[:, :1]


def _outputs(gwm: GuidewayModel, vm, vtype, V, t_eval, t_end, t_final, probes, results):
    """The result dict of :func:`simulate_reference`."""
    Zout, extras, nfev = results
    n = gwm.n
    nd = len(vm["Minv"])
    d = vm["d"]
    nt = len(t_eval)
    ncon = len(d)
    Ltot = gwm.total_length
    q = Zout[:, :n]
    if gwm.beam is not None:
        deflection = gwm.beam.deflection(probes, q)
    else:
        deflection = np.zeros((nt, len(probes)))
    all_jumps = (np.sort(np.concatenate([d / V, (Ltot + d) / V]))
                 if gwm.beam is not None else np.zeros(0))
    out = {
        "t": t_eval,
        "q": q,
        "qd": Zout[:, n:2 * n],
        "Y": Zout[:, 2 * n:2 * n + nd],
        "Yd": Zout[:, 2 * n + nd:2 * n + 2 * nd],
        "Ydd": extras.get("Ydd", np.zeros((nt, nd))),
        "deflection": deflection,
        "probes": probes,
        "contact_x": V * t_eval[:, None] - d[None, :],
        "contact_force": extras.get("P", np.zeros((nt, ncon))),
        "t_end": t_end,
        "jump_times": all_jumps[(all_jumps > 0) & (all_jumps < t_final)],
        "nfev": int(nfev),
        "omega": np.array(gwm.omega),
        "Mk": np.array(gwm.Mk),
    }
    if nd:
        out["air_gap"] = extras.get("gap", np.zeros((nt, ncon)))
    if "current" in extras:
        out["w"] = Zout[:, 2 * n + 2 * nd:]
        out["current"] = extras["current"]
        out["gap"] = extras["abs_gap"]
    _vehicle_outputs(out, vm, vtype, nt)
    return out


def simulate_reference(config: dict, t_eval=None, probes=None,
                       irregularity: Optional[Callable] = None, rtol=1e-10,
                       atol=1e-14, method="DOP853", n_eval=2001,
                       beam_method="auto", elements_per_span=40) -> dict:
    """Simulate the coupled vehicle-guideway system with ``solve_ivp``.

    State ``[q, q', Y, Y', w]`` (modal coordinates of the beam, vehicle DOFs and
    the levitation law's internal states), all zero at ``t = 0``.  Modal equations
    ``q''_k + 2 xi omega_k q'_k + omega_k^2 q_k = (1/M_k) sum_i P_i phi_k(x_i)``
    with ``P_i = W_i + F_i`` (``P_i`` for moving forces) and the primary force
    ``F_i = kp_i (z_i - y_i - s_i) + cp_i (z'_i - y'_i - s'_i)``, where
    ``y'_i = sum phi_k(x_i) q'_k + V sum phi'_k(x_i) q_k`` is the total
    derivative (``simulation["gap_rate"] = "partial"`` drops its second term,
    the paper's literal notation).  With ``config["levitation"]["type"] == "ems"``
    the primary is the electromagnet of :mod:`.ems` (MODEL.md section 8): ``F_i``
    becomes its force over the static load ``dF_i`` and ``w`` the coil-current
    deviations ``i - i0`` of a finite current loop.  The time axis is split at the
    instants where a contact enters
    (``x_i = 0``) or leaves (``x_i = total length``) the guideway and each
    piece is integrated separately, restarting from the previous final state.

    Arguments:
        config: configuration dict with sections ``"guideway"``,
            ``"vehicle"``, ``"suspension"`` (maglev-car only),
            ``"simulation"`` and the optional ``"levitation"`` (absent or
            ``type = "linear"``: the linear primary; ``type = "ems"``: see
            :class:`~.ems.EMSLaw`).  The spans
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
        also ``"car_body_accel"``, ``"pitch_accel"`` (nt, n_cars; zero for a
        heave-only body) and ``"frame_accel"`` (nt, n_frames); for the sprung mass
        ``"car_body_accel"`` (nt, 1); with the EMS law also ``"gap"`` (absolute
        gap ``delta0 + z - y - s``), ``"current"`` (A), both (nt, n_contacts), and
        ``"w"`` (nt, n_states: ``i - i0`` of a finite loop, empty for an ideal one).
    """
    gw = config["guideway"]
    veh = config["vehicle"]
    sus = config.get("suspension", {}) or {}
    sim = config["simulation"]
    lev = config.get("levitation", None)
    V, tail, convective = _simulation_options(sim)
    gwm = guideway_model(gw, beam_method, elements_per_span)
    linear = lev is None or lev.get("type", "linear") == "linear"
    vm = vehicle_model(veh, sus, primary=linear)
    law = levitation_law(lev, vm, sus)
    d = vm["d"]
    t_end = (gwm.total_length + (d.max() if len(d) else 0.0)) / V + tail
    t_eval, t_final = _time_grid(t_end, t_eval, n_eval)
    probes = _probe_positions(probes, sim, gwm.spans)
    bounds = _segment_bounds(d, V, gwm.total_length, t_final, gwm.beam is not None)
    irr = irregularity_function(irregularity, V)
    results = _integrate_segments(gwm, vm, law, V, convective, irr, bounds, t_eval, (method, rtol, atol))
    return _outputs(gwm, vm, veh["type"], V, t_eval, t_end, t_final, probes, results)
