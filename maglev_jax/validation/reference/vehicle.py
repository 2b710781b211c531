"""Vehicle models: the paper's 6-DOF car matrices, the per-frame assembly of
several cars, and the generic linear description (contacts, static loads,
primary suspension, vehicle matrices) used by the right-hand side."""

from __future__ import annotations

import numpy as np

__all__ = ["G", "matrices_6dof", "assemble_maglev_cars", "vehicle_model"]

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
    nc = int(n_cars)
    nf = 4 * nc
    nd = 6 * nc
    kp, cp, ks, cs = (np.broadcast_to(np.asarray(v, dtype=float), (nf,)).copy()
                      for v in (kp, cp, ks, cs))
    ell = np.tile(np.array([3.0, 1.0, -1.0, -3.0]) / 8.0 * L_v, nc)
    car = np.repeat(np.arange(nc), 4)
    fidx = 6 * car + np.tile(np.arange(4), nc)
    E = np.zeros((nd, nf))
    E[fidx, np.arange(nf)] = 1.0
    B = np.zeros((nf, nd))  # r = B Y
    B[np.arange(nf), 6 * car + 4] = 1.0
    B[np.arange(nf), 6 * car + 5] = ell
    B[np.arange(nf), fidx] = -1.0
    A = E.T
    K = A.T @ (kp[:, None] * A) + B.T @ (ks[:, None] * B)
    Gm = A.T @ (cp[:, None] * A) + B.T @ (cs[:, None] * B)
    mdiag = np.tile(np.array([m_f, m_f, m_f, m_f, m_v, I_v], dtype=float), nc)
    return np.diag(mdiag), Gm, K, E


def vehicle_model(veh, sus):
    """Generic linear vehicle description used by the right-hand side."""
    vtype = veh["type"]
    if vtype == "moving-force":
        P = np.atleast_1d(np.asarray(veh["loads"], dtype=float))
        d = np.atleast_1d(np.asarray(veh.get("offsets", np.zeros_like(P)), dtype=float))
        if d.shape != P.shape:
            raise ValueError("loads and offsets must have the same length")
        nc = len(P)
        return dict(d=d, W=P, kc=np.zeros(nc), cc=np.zeros(nc),
                    Minv=np.zeros(0), K=np.zeros((0, 0)), G=np.zeros((0, 0)),
                    E=np.zeros((0, nc)), n_cars=0)
    if vtype == "sprung-mass":
        mass = float(veh["mass"])
        k = float(veh["stiffness"])
        c = float(veh.get("damping", 0.0))
        return dict(d=np.zeros(1), W=np.array([mass * G]), kc=np.array([k]),
                    cc=np.array([c]), Minv=np.array([1.0 / mass]),
                    K=np.array([[k]]), G=np.array([[c]]), E=np.ones((1, 1)),
                    n_cars=1)
    if vtype == "maglev-car":
        nc = int(veh.get("n_cars", 1))
        L_v = float(veh["length"])
        spacing = veh.get("car_spacing", None)
        spacing = L_v if spacing is None else float(spacing)
        m_v = float(veh["car_mass"])
        I_v = float(veh["pitch_inertia"])
        mft = float(veh["frame_mass_total"])
        m_f = mft / 4.0
        nf = 4 * nc
        kp, cp, ks, cs = (np.broadcast_to(np.asarray(sus[key], dtype=float), (nf,)).copy()
                          for key in ("kp", "cp", "ks", "cs"))
        M, Gm, K, E = assemble_maglev_cars(nc, m_v, I_v, m_f, L_v, kp, cp, ks, cs)
        d = (np.repeat(np.arange(nc), 4) * spacing
             + np.tile(np.arange(4), nc) * L_v / 4.0)
        W = np.full(nf, (m_v + mft) * G / 4.0)
        return dict(d=d, W=W, kc=kp, cc=cp, Minv=1.0 / np.diag(M), K=K, G=Gm,
                    E=E, n_cars=nc)
    raise ValueError(f"unknown vehicle type {vtype!r}")
