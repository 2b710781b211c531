"""Vehicle models: the paper's 6-DOF car matrices, the per-frame assembly of
several cars (any frame layout, body with or without pitch), their static loads,
and the generic description (contacts, static loads, primary suspension, vehicle
matrices with and without the primary) used by the right-hand side."""

from __future__ import annotations

import numpy as np

__all__ = ["G", "matrices_6dof", "assemble_maglev_cars", "assemble_cars", "car_geometry",
           "static_loads", "vehicle_model"]

#: Gravitational acceleration (m/s^2).
G = 9.81


def matrices_6dof(m_v, I_v, m_f, L_v, kp, cp, ks, cs):
    """Mass, damping and stiffness matrices of one car, eqs. (32)-(34).

    Written out literally as in the paper's appendix, for the state
    ``Y = [z_f1, z_f2, z_f3, z_f4, z_v, theta_v]``.

    Arguments:
        m_v: car-body mass (kg).
        I_v: car-body pitch inertia (kg m^2).
        m_f: mass of one levitation frame (kg).
        L_v: car length (m).
        kp, cp: primary (magnet) stiffness (N/m) and damping (N s/m) per frame.
        ks, cs: secondary stiffness (N/m) and damping (N s/m) per frame.

    Returns:
        ``(M, G, K)``, each a ``(6, 6)`` array.
    """
    a, b = 3.0 / 8.0 * L_v, 1.0 / 8.0 * L_v
    r = 5.0 / 16.0 * L_v**2
    M = np.diag([m_f, m_f, m_f, m_f, m_v, I_v]).astype(float)
    Gm = np.array([
        [cs + cp, 0, 0, 0, -cs, -a * cs],
        [0, cs + cp, 0, 0, -cs, -b * cs],
        [0, 0, cs + cp, 0, -cs, b * cs],
        [0, 0, 0, cs + cp, -cs, a * cs],
        [-cs, -cs, -cs, -cs, 4 * cs, 0],
        [-a * cs, -b * cs, b * cs, a * cs, 0, r * cs],
    ], dtype=float)
    K = np.array([
        [ks + kp, 0, 0, 0, -ks, -a * ks],
        [0, ks + kp, 0, 0, -ks, -b * ks],
        [0, 0, ks + kp, 0, -ks, b * ks],
        [0, 0, 0, ks + kp, -ks, a * ks],
        [-ks, -ks, -ks, -ks, 4 * ks, 0],
        [-a * ks, -b * ks, b * ks, a * ks, 0, r * ks],
    ], dtype=float)
    return M, Gm, K


def assemble_cars(n_cars, m_v, I_v, m_f, ell, pitch, ks, cs):
    """Mass matrix and secondary suspension of ``n_cars`` independent cars, any frame layout.

    DOFs per car ``[z_f1, ..., z_fn, z_v, theta_v]`` (no ``theta_v`` without pitch).
    The secondary element of frame ``i`` joins the frame to the body point
    ``z_v + l_i theta_v``: with the stretch ``r_i = z_v + l_i theta_v - z_fi``
    (``r = B Y``) it adds ``ks_i B_i^T B_i`` to ``K`` and ``cs_i B_i^T B_i`` to ``G``.
    Frame ``i`` feels ``+S_i`` (``S_i = ks_i r_i + cs_i r'_i``), the body ``-S_i`` at
    ``l_i``.

    Arguments:
        n_cars: number of cars.
        m_v, I_v: car-body mass (kg) and pitch inertia (kg m^2, unused without pitch).
        m_f: mass of each frame of one car (kg), ``(n,)``.
        ell: lever arm ``l_i`` of each frame of one car (m, positive ahead of the
            centre of gravity), ``(n,)``.
        pitch: whether the body has a pitch DOF.
        ks, cs: secondary stiffness (N/m) and damping (N s/m), scalars or one per
            frame of the train (``n n_cars``).

    Returns:
        ``(M, G0, K0, E)``: ``M``, ``G0``, ``K0`` of shape ``(nd, nd)`` with
        ``nd = (n + 1 + pitch) n_cars`` (no primary in ``G0``, ``K0``) and the
        frame-selection matrix ``E`` ``(nd, n n_cars)``.
    """
    nc = int(n_cars)
    m_f = np.atleast_1d(np.asarray(m_f, dtype=float))
    ell = np.atleast_1d(np.asarray(ell, dtype=float))
    n = len(ell)
    nf = n * nc
    npc = n + (2 if pitch else 1)
    nd = npc * nc
    ks, cs = (np.broadcast_to(np.asarray(v, dtype=float), (nf,)).copy() for v in (ks, cs))
    car = np.repeat(np.arange(nc), n)
    fidx = npc * car + np.tile(np.arange(n), nc)
    E = np.zeros((nd, nf))
    E[fidx, np.arange(nf)] = 1.0
    B = np.zeros((nf, nd))  # r = B Y
    B[np.arange(nf), npc * car + n] = 1.0
    if pitch:
        B[np.arange(nf), npc * car + n + 1] = np.tile(ell, nc)
    B[np.arange(nf), fidx] = -1.0
    K0 = B.T @ (ks[:, None] * B)
    G0 = B.T @ (cs[:, None] * B)
    body = [m_v, I_v] if pitch else [m_v]
    mdiag = np.tile(np.concatenate([m_f, np.asarray(body, dtype=float)]), nc)
    return np.diag(mdiag), G0, K0, E


def assemble_maglev_cars(n_cars, m_v, I_v, m_f, L_v, kp, cp, ks, cs):
    """General per-frame assembly of ``n_cars`` independent 6-DOF cars.

    DOFs ``[car 0: z_f1..z_f4, z_v, theta_v, car 1: ...]``; frame ``i`` of a
    car sits at ``l_i = (3/8, 1/8, -1/8, -3/8) L_v`` from the car's centre of
    gravity.  With ``r_i = z_v + l_i theta_v - z_fi`` (secondary stretch) the
    equations ``m_f z''_fi = -F_i + S_i``, ``m_v z''_v = -sum S_i``,
    ``I_v theta''_v = -sum l_i S_i`` become ``M Y'' + G Y' + K Y = E u`` with
    ``u_i = kp_i (y_i + s_i) + cp_i (y'_i + s'_i)`` (eq. 35).

    Arguments:
        n_cars: number of cars.
        m_v, I_v: car-body mass (kg) and pitch inertia (kg m^2).
        m_f: mass of one frame (kg).
        L_v: car length (m).
        kp, cp, ks, cs: per-frame primary/secondary stiffness and damping;
            scalars or arrays of length ``4 n_cars`` (car 0 frames 0..3,
            car 1 frames 0..3, ...).

    Returns:
        ``(M, G, K, E)``: ``M, G, K`` of shape ``(6 n_cars, 6 n_cars)`` and the
        frame-selection matrix ``E`` of shape ``(6 n_cars, 4 n_cars)``.
    """
    nf = 4 * int(n_cars)
    kp, cp = (np.broadcast_to(np.asarray(v, dtype=float), (nf,)) for v in (kp, cp))
    ell = np.array([3.0, 1.0, -1.0, -3.0]) / 8.0 * L_v
    M, G0, K0, E = assemble_cars(n_cars, m_v, I_v, np.full(4, float(m_f)), ell, True, ks, cs)
    return M, G0 + (E * cp) @ E.T, K0 + (E * kp) @ E.T, E


def car_geometry(veh):
    """Frames of one ``"maglev-car"``: masses, offsets, lever arms, pitch, paper geometry.

    Optional keys of ``veh``: ``frame_masses`` (kg, one per frame; default
    ``frame_mass_total`` split equally over 4 frames), ``frame_offsets`` (m behind
    the front frame, from 0, increasing; default ``0, L/4, L/2, 3L/4``),
    ``cg_offset`` (m behind the front frame; default the mean of the offsets) and
    ``pitch`` (default ``True``).

    Arguments:
        veh: the ``config["vehicle"]`` dict.

    Returns:
        dict with ``m_f`` (kg, ``(n,)``), ``d`` (m, ``(n,)``), ``ell`` (``l_i = cg - d_i``,
        m, ``(n,)``), ``pitch`` (bool), ``paper`` (the paper's default geometry: no
        ``frame_masses``, ``frame_offsets`` or ``cg_offset``) and ``m_f_total`` (kg).
    """
    L_v = float(veh["length"])
    fm, fo, cg = veh.get("frame_masses"), veh.get("frame_offsets"), veh.get("cg_offset")
    pitch = bool(veh.get("pitch", True))
    d = np.arange(4) * L_v / 4.0 if fo is None else np.atleast_1d(np.asarray(fo, dtype=float))
    n = len(d)
    if fm is None:
        m_f = np.full(n, float(veh["frame_mass_total"]) / n)
    else:
        m_f = np.atleast_1d(np.asarray(fm, dtype=float))
        if len(m_f) != n:
            raise ValueError("frame_masses and frame_offsets must have one entry per frame "
                             "(4 frames when frame_offsets is not given)")
    if d[0] != 0.0 or np.any(np.diff(d) <= 0.0):
        raise ValueError("frame_offsets must start at 0 and increase")
    if n < (2 if pitch else 1):
        raise ValueError("a pitching body needs at least two frames")
    if fo is None and cg is None:
        ell = np.array([3.0, 1.0, -1.0, -3.0]) / 8.0 * L_v
    else:
        ell = (np.mean(d) if cg is None else float(cg)) - d
    paper = fm is None and fo is None and cg is None
    return dict(m_f=m_f, d=d, ell=ell, pitch=pitch, paper=paper, m_f_total=float(m_f.sum()))


def static_loads(n_cars, m_v, geo, ks):
    """Static load ``W_i`` (N) of every frame of a train of identical cars.

    For the paper's default geometry ``(m_v + m_f,total) g / 4`` (eq. 28); otherwise
    ``m_f,i g + ks_i (z_v + l_i theta_v)``, where ``(z_v, theta_v)`` is the static
    displacement of the body on its secondary springs under ``m_v g`` with the frames
    held fixed (heave only: ``ks_i / sum ks`` of ``m_v g``).

    Arguments:
        n_cars: number of cars.
        m_v: car-body mass (kg).
        geo: :func:`car_geometry` of one car.
        ks: secondary stiffness per frame of the train (N/m), ``(n n_cars,)``.

    Returns:
        ``(n n_cars,)`` array of loads (N).
    """
    n = len(geo["d"])
    if geo["paper"]:
        return np.full(n * n_cars, (m_v + geo["m_f_total"]) * G / 4.0)
    a = np.stack([np.ones(n), geo["ell"]], axis=1) if geo["pitch"] else np.ones((n, 1))
    loads = []
    for j in range(n_cars):
        k = ks[n * j:n * (j + 1)]
        Kb = a.T @ (k[:, None] * a)
        rhs = np.zeros(a.shape[1])
        rhs[0] = m_v * G
        loads.append(geo["m_f"] * G + k * (a @ np.linalg.solve(Kb, rhs)))
    return np.concatenate(loads)


def _maglev_car_model(veh, sus, primary):
    """:func:`vehicle_model` of a ``"maglev-car"`` (one or more cars in a row)."""
    nc = int(veh.get("n_cars", 1))
    geo = car_geometry(veh)
    spacing = veh.get("car_spacing", None)
    spacing = float(veh["length"]) if spacing is None else float(spacing)
    m_v = float(veh["car_mass"])
    I_v = float(veh.get("pitch_inertia", 1.0)) if geo["pitch"] else 1.0
    n = len(geo["d"])
    nf = n * nc
    keys = ("kp", "cp", "ks", "cs") if primary else ("ks", "cs")
    par = {key: np.broadcast_to(np.asarray(sus[key], dtype=float), (nf,)).copy() for key in keys}
    kp = par.get("kp", np.zeros(nf))
    cp = par.get("cp", np.zeros(nf))
    M, G0, K0, E = assemble_cars(nc, m_v, I_v, geo["m_f"], geo["ell"], geo["pitch"], par["ks"], par["cs"])
    d = np.repeat(np.arange(nc), n) * spacing + np.tile(geo["d"], nc)
    W = static_loads(nc, m_v, geo, par["ks"])
    return dict(d=d, W=W, kc=kp, cc=cp, Minv=1.0 / np.diag(M), K=K0 + (E * kp) @ E.T,
                G=G0 + (E * cp) @ E.T, K0=K0, G0=G0, E=E, n_cars=nc, frames_per_car=n,
                dofs_per_car=n + (2 if geo["pitch"] else 1), pitch=geo["pitch"])


def vehicle_model(veh, sus, primary=True):
    """Generic vehicle description used by the right-hand side.

    Arguments:
        veh: the ``config["vehicle"]`` dict (``"moving-force"``, ``"sprung-mass"``
            or ``"maglev-car"``).
        sus: the ``config["suspension"]`` dict (maglev cars: ``kp``, ``cp``, ``ks``,
            ``cs``, scalars or one value per frame).
        primary: whether the contacts carry the linear primary ``(kp, cp)``;
            ``False`` (a nonlinear levitation law instead) sets ``kc = cc = 0`` and
            does not require ``kp``, ``cp``.

    Returns:
        dict: ``d`` (contact offsets, m), ``W`` (static loads, N), ``kc``, ``cc``
        (linear primary per contact), ``Minv`` (inverse diagonal mass), ``K``, ``G``
        (vehicle matrices with the primary), ``K0``, ``G0`` (without it), ``E``
        (frame selection), ``n_cars``; for cars also ``frames_per_car``,
        ``dofs_per_car`` and ``pitch``.
    """
    vtype = veh["type"]
    if vtype == "moving-force":
        P = np.atleast_1d(np.asarray(veh["loads"], dtype=float))
        d = np.atleast_1d(np.asarray(veh.get("offsets", np.zeros_like(P)), dtype=float))
        if d.shape != P.shape:
            raise ValueError("loads and offsets must have the same length")
        nc = len(P)
        z = np.zeros((0, 0))
        return dict(d=d, W=P, kc=np.zeros(nc), cc=np.zeros(nc), Minv=np.zeros(0), K=z, G=z, K0=z, G0=z,
                    E=np.zeros((0, nc)), n_cars=0)
    if vtype == "sprung-mass":
        mass = float(veh["mass"])
        k = float(veh["stiffness"]) if primary else 0.0
        c = float(veh.get("damping", 0.0)) if primary else 0.0
        z = np.zeros((1, 1))
        return dict(d=np.zeros(1), W=np.array([mass * G]), kc=np.array([k]),
                    cc=np.array([c]), Minv=np.array([1.0 / mass]),
                    K=np.array([[k]]), G=np.array([[c]]), K0=z, G0=z, E=np.ones((1, 1)),
                    n_cars=1)
    if vtype == "maglev-car":
        return _maglev_car_model(veh, sus, primary)
    raise ValueError(f"unknown vehicle type {vtype!r}")
