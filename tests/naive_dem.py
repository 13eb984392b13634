"""A plain-numpy twin of one DEM step (millacoustic.dem.step.advance), obviously correct
and slow: all pairs, every lifter, contact history in a dict keyed by (ball, partner)."""

from __future__ import annotations

import numpy as np


def _rot(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _lifter_closest(p_m, R, theta_k, angle_deg, h, w):
    """Closest point (mill frame) of lifter k to the point p_m and whether p_m is inside."""
    er = np.array([np.sin(theta_k), -np.cos(theta_k)])
    tan = np.array([np.cos(theta_k), np.sin(theta_k)])
    a = np.cos(np.radians(angle_deg)) * tan - np.sin(np.radians(angle_deg)) * er
    q = np.array([-a[1], a[0]])
    b = R * er
    d = p_m[:2] - b
    s_top = h / np.sin(np.radians(angle_deg))
    s, u = d @ a, d @ q
    sc, uc = np.clip(s, -w, s_top), np.clip(u, -w / 2, w / 2)
    return b + sc * a + uc * q, (sc == s and uc == u)


def walls(scene, p, t):
    """All wall contacts of a ball centre p (lab): list of (id, gap, normal, point)."""
    R, r = scene.R, None
    out = []
    rho = np.hypot(p[0], p[1])
    e = np.array([p[0], p[1], 0.0]) / rho
    out.append((-1, R - rho, -e, np.array([R * e[0], R * e[1], p[2]])))
    count, h, w, ang, off = scene.lifters
    rot = _rot(scene.omega * t)
    pm = rot.T @ p
    for k in range(count):
        th = np.radians(off) + 2 * np.pi * k / count
        c, inside = _lifter_closest(pm, R, th, ang, h, w)
        assert not inside
        d = pm[:2] - c
        dist = np.hypot(*d)
        n = rot @ np.array([d[0] / dist, d[1] / dist, 0.0])
        cl = rot @ np.array([c[0], c[1], 0.0])
        cl[2] = p[2]
        out.append((-10 - k, dist, n, cl))
    if scene.dims == 3:
        out.append((-2, p[2], np.array([0.0, 0.0, 1.0]), np.array([p[0], p[1], 0.0])))
        out.append(
            (
                -3,
                scene.length - p[2],
                np.array([0.0, 0.0, -1.0]),
                np.array([p[0], p[1], scene.length]),
            )
        )
    del r
    return out


def contact(sc, delta, n, v, xi, m_eff, dt, r_eff=1.0, wall=False):
    """The contact laws, written with vectors (same rules as millacoustic.dem.contact_*)."""
    vn = v @ n
    if sc.model == "hertz_mindlin":
        e_star, g_star, g_n, g_t = sc.coeffs_wall if wall else sc.coeffs_pair
        a = np.sqrt(r_eff * delta)
        fn = 4 / 3 * e_star * a * delta - g_n * np.sqrt(2 * e_star * a * m_eff) * vn
        k_t = 8 * g_star * a
        ct = g_t * np.sqrt(k_t * m_eff)
    else:
        c = 2 * sc.zeta_n * np.sqrt(sc.k_n * m_eff)
        wgt = min(1.0, delta / (abs(vn) * dt) + 0.5) if vn != 0 else 1.0
        fn = sc.k_n * delta - wgt * c * vn
        k_t = sc.k_t
        ct = 2 * sc.zeta_t * np.sqrt(sc.k_t * m_eff)
    if sc.clamp:
        fn = max(fn, 0.0)
    if k_t <= 0 or sc.mu <= 0:
        return fn, np.zeros(3), np.zeros(3)
    vt = v - vn * n
    x = xi - (xi @ n) * n
    if np.linalg.norm(x) > 0:
        x = x * np.linalg.norm(xi) / np.linalg.norm(x)
    x = x + vt * dt
    ft = -k_t * x - ct * vt
    if np.linalg.norm(ft) > sc.mu * abs(fn):
        ft = ft * sc.mu * abs(fn) / np.linalg.norm(ft)
        x = -(ft + ct * vt) / k_t
    return fn, ft, x


def rolling(sc, w_rel, n, fn, r_eff):
    """Constant directional rolling torque on the ball (millacoustic.dem.rolling)."""
    wr = w_rel - (w_rel @ n) * n
    if sc.mu_roll <= 0 or not np.any(wr):
        return np.zeros(3)
    return -sc.mu_roll * r_eff * abs(fn) * wr / np.linalg.norm(wr)


def step(scene, pos, vel, w, frc, trq, hist, g):
    """One step from the state at step g; returns new (pos, vel, w, frc, trq, hist)."""
    dt = scene.dt
    m = scene.mass[:, None]
    inertia = (0.4 * scene.mass * scene.radius**2)[:, None]
    r = scene.radius
    vel = vel + 0.5 * dt * frc / m
    w = w + 0.5 * dt * trq / inertia
    pos = pos + dt * vel
    t = (g + 1) * dt
    frc = m * np.asarray(scene.gravity)[None, :] + np.zeros_like(pos)
    trq = np.zeros_like(pos)
    new = {}
    n_b = len(r)
    for i in range(n_b):
        for j in range(i + 1, n_b):
            d = pos[i] - pos[j]
            dist = np.linalg.norm(d)
            if dist >= r[i] + r[j]:
                continue
            n = d / dist
            v = vel[i] + np.cross(w[i], -r[i] * n) - vel[j] - np.cross(w[j], r[j] * n)
            m_eff = scene.mass[i] * scene.mass[j] / (scene.mass[i] + scene.mass[j])
            r_eff = r[i] * r[j] / (r[i] + r[j])
            fn, ft, x = contact(
                scene, r[i] + r[j] - dist, n, v, hist.get((i, j), np.zeros(3)), m_eff, dt, r_eff
            )
            if scene.history:
                new[(i, j)] = x
            tr = rolling(scene, w[i] - w[j], n, fn, r_eff)
            trq[i] += tr
            trq[j] -= tr
            F = fn * n + ft
            frc[i] += F
            frc[j] -= F
            trq[i] += np.cross(-r[i] * n, ft)
            trq[j] += np.cross(-r[j] * n, ft)
        for wid, gap, n, c in walls(scene, pos[i], t):
            if gap - r[i] >= 0:
                continue
            vw = scene.omega * np.array([-c[1], c[0], 0.0])
            v = vel[i] + np.cross(w[i], -r[i] * n) - vw
            fn, ft, x = contact(
                scene,
                r[i] - gap,
                n,
                v,
                hist.get((i, wid), np.zeros(3)),
                scene.mass[i],
                dt,
                r[i],
                wall=True,
            )
            new[(i, wid)] = x
            trq[i] += rolling(scene, w[i] - np.array([0.0, 0.0, scene.omega]), n, fn, r[i])
            frc[i] += fn * n + ft
            trq[i] += np.cross(-r[i] * n, ft)
    vel = vel + 0.5 * dt * frc / m
    w = w + 0.5 * dt * trq / inertia
    return pos, vel, w, frc, trq, new
