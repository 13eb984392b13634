"""Measurement harness on small scenes: a head-on collision, as in the contact tests and
the dt benchmark (restitution and contact time against :mod:`millacoustic.dem.analytic`)."""

from __future__ import annotations

import math

import numpy as np

from millacoustic.dem.engine import Engine, Scene

#: the paper's birch ball: radius (m) and mass (kg)
R_BALL = 0.0253
M_BALL = 490.0 * 4.0 / 3.0 * math.pi * R_BALL**3


def scene(
    n=1,
    *,
    dt,
    zeta=0.3,
    clamp=True,
    k_n=1e4,
    k_t=2e4,
    zeta_t=0.4,
    mu=0.0,
    dims=2,
    omega=0.0,
    gravity=(0.0, 0.0, 0.0),
    R=0.762,
    length=0.3,
    lifters=None,
    radius=R_BALL,
    mass=M_BALL,
    n_bins=72,
    **more,
) -> Scene:
    """A scene of ``n`` equal balls (the paper's by default) in the paper's drum; ``more``:
    further :class:`~millacoustic.dem.engine.Scene` fields (``model``, ``shell_orders``...)."""
    return Scene(
        radius=np.full(n, radius),
        mass=np.full(n, mass),
        R=R,
        length=length,
        dims=dims,
        omega=omega,
        gravity=gravity,
        k_n=k_n,
        k_t=k_t,
        zeta_n=zeta,
        zeta_t=zeta_t,
        mu=mu,
        clamp=clamp,
        dt=dt,
        lifters=lifters or (0, 0.05, 0.012, 90.0, 0.0),
        n_bins=n_bins,
        **more,
    )


def _cross(t, f):
    """Linear interpolation of the first sign change of f (from >= 0 to < 0) after index 0."""
    for k in range(1, len(f)):
        if f[k - 1] >= 0 > f[k]:
            return t[k - 1] + (t[k] - t[k - 1]) * f[k - 1] / (f[k - 1] - f[k])
    return math.nan


def head_on_collision(
    kind: str,
    *,
    dt: float,
    zeta: float,
    clamp: bool,
    phase: float,
    v: float = 1.0,
    k_n: float = 1e4,
):
    """Head-on collision with the shell (``kind="wall"``) or of two balls (``"pair"``).

    ``phase`` (0..1) sets where between two steps the first touch falls. Returns
    ``(e, t_c)``: the restitution coefficient and the contact time, the latter from the
    interpolated zero crossings of the overlap (first touch; unclamped release) or of the
    unclamped spring-dashpot force ``k delta - c v_n`` (clamped release).
    """
    sc = scene(2 if kind == "pair" else 1, dt=dt, zeta=zeta, clamp=clamp, k_n=k_n)
    if kind == "wall":
        gap0 = phase * dt * v
        y0 = -(sc.R - R_BALL) + gap0
        eng = Engine(sc, [[0.0, y0]], vel=[[0.0, -v]])
        m_eff = M_BALL

        def delta_vn(e):  # overlap and normal (separating) velocity
            return -(sc.R - R_BALL + e.pos[0, 1]), e.vel[0, 1]
    else:
        gap0 = phase * dt * v
        x = R_BALL + 0.5 * gap0
        eng = Engine(sc, [[-x, 0.0], [x, 0.0]], vel=[[0.5 * v, 0.0], [-0.5 * v, 0.0]])
        m_eff = 0.5 * M_BALL

        def delta_vn(e):
            return 2 * R_BALL - (e.pos[1, 0] - e.pos[0, 0]), e.vel[1, 0] - e.vel[0, 0]

    c = 2 * zeta * math.sqrt(k_n * m_eff)
    ts, ds, fs = [0.0], [-gap0], [0.0]
    for _ in range(int(0.2 / dt)):
        eng.step(1)
        d, vn = delta_vn(eng)
        ts.append(eng.t)
        ds.append(d)
        fs.append(k_n * d - c * vn if d > 0 else -1.0)
        if d < -0.002:
            break
    ts, ds, fs = np.array(ts), np.array(ds), np.array(fs)
    t_on = _cross(ts, -ds)  # overlap becomes positive
    # speed after, relative to before
    _, vn = delta_vn(eng)
    e = vn / v
    if clamp:
        k_on = int(np.searchsorted(ts, t_on))
        t_off = _cross(ts[k_on:], fs[k_on:])
    else:
        k_on = int(np.searchsorted(ts, t_on))
        t_off = _cross(ts[k_on:], ds[k_on:])
    return e, t_off - t_on


def hertz_head_on_collision(
    kind: str,
    *,
    v: float,
    restitution: float,
    clamp: bool,
    youngs: float = 12e9,
    poisson: float = 0.3,
    dt_fraction: float = 0.01,
    phase: float = 0.5,
):
    """Head-on Hertz-Mindlin collision of the paper's ball with the shell (``"wall"``) or
    with another ball (``"pair"``) at ``v`` m/s.

    Returns
    -------
    e, t_c, dt : float
        Restitution, contact time (s; from the interpolated crossings of the overlap and,
        clamped, of the unclamped Hertz force) and the auto time step used.
    """
    from millacoustic.dem.contact_hertz import damping_for_restitution, effective_moduli
    from millacoustic.dem.timestep import choose_dt, hertz_scales

    e_star, g_star = effective_moduli(youngs, poisson, youngs, poisson)
    g = damping_for_restitution(restitution, clamp)
    co = (e_star, g_star, g, g)
    dt = choose_dt(hertz_scales(co, co, M_BALL, R_BALL, v, friction=0.0), "auto", dt_fraction)
    n = 2 if kind == "pair" else 1
    sc = scene(
        n,
        dt=dt,
        zeta=0.0,
        clamp=clamp,
        k_n=0.0,
        k_t=0.0,
        zeta_t=0.0,
        model="hertz_mindlin",
        coeffs_pair=co,
        coeffs_wall=co,
    )
    gap0 = phase * dt * v
    if kind == "wall":
        eng = Engine(sc, [[0.0, -(sc.R - R_BALL) + gap0]], vel=[[0.0, -v]])
        m_eff, r_eff = M_BALL, R_BALL

        def delta_vn(e):
            return -(sc.R - R_BALL + e.pos[0, 1]), e.vel[0, 1]
    else:
        x = R_BALL + 0.5 * gap0
        eng = Engine(sc, [[-x, 0.0], [x, 0.0]], vel=[[0.5 * v, 0.0], [-0.5 * v, 0.0]])
        m_eff, r_eff = 0.5 * M_BALL, 0.5 * R_BALL

        def delta_vn(e):
            return 2 * R_BALL - (e.pos[1, 0] - e.pos[0, 0]), e.vel[1, 0] - e.vel[0, 0]

    ts, ds, fs = [0.0], [-gap0], [0.0]
    for _ in range(100000):
        eng.step(1)
        d, vn = delta_vn(eng)
        ts.append(eng.t)
        ds.append(d)
        if d > 0:
            s_n = 2.0 * e_star * math.sqrt(r_eff * d)
            fs.append(s_n * d / 1.5 - g * math.sqrt(s_n * m_eff) * vn)
        else:
            fs.append(-1.0)
        if d < -0.1 * R_BALL:
            break
    ts, ds, fs = np.array(ts), np.array(ds), np.array(fs)
    t_on = _cross(ts, -ds)
    k_on = int(np.searchsorted(ts, t_on))
    t_off = _cross(ts[k_on:], fs[k_on:] if clamp else ds[k_on:])
    _, vn = delta_vn(eng)
    return vn / v, t_off - t_on, dt
