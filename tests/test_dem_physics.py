"""Physics of the DEM against known truth: free fall, energy, rolling, critical speed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dem_helpers import M_BALL, R_BALL, scene
from numpy.testing import assert_allclose

from millacoustic.config import critical_speed_rpm
from millacoustic.dem.engine import Engine
from millacoustic.dem.timestep import choose_dt, contact_scales
from millacoustic.errors import ParameterError, SimulationError

DT = choose_dt(contact_scales(1e4, 2e4, 0.3, 0.4, M_BALL), "auto", 0.01)


def test_free_fall_is_exact():
    sc = scene(dt=DT, gravity=(0.0, -9.81, 0.0))
    eng = Engine(sc, [[0.1, 0.5]], vel=[[0.2, 0.0]])
    eng.step(5000)
    t = eng.t
    assert_allclose(eng.pos[0, :2], [0.1 + 0.2 * t, 0.5 - 0.5 * 9.81 * t**2], rtol=1e-10)
    assert_allclose(eng.vel[0, :2], [0.2, -9.81 * t], rtol=1e-10)


def _random_pack(rng, n, R, r):
    pos = []
    while len(pos) < n:
        p = rng.uniform(-R + r, R - r, 2)
        if np.hypot(*p) < R - 1.2 * r and all(np.hypot(*(p - q)) > 2.2 * r for q in pos):
            pos.append(p)
    return np.array(pos)


@pytest.mark.parametrize("dims", [2, 3])
def test_elastic_runs_conserve_energy(rng, dims):
    # zeta = 0, mu = 0: the total energy (kinetic + gravity + springs) must neither grow
    # nor shrink; springs are counted through their overlap
    n = 30
    sc = scene(n, dt=DT, zeta=0.0, mu=0.0, dims=dims, gravity=(0.0, -9.81, 0.0), R=0.3, length=0.12)
    p = _random_pack(rng, n, sc.R, R_BALL)
    pos = np.zeros((n, 3))
    pos[:, :2] = p
    if dims == 3:
        pos[:, 2] = rng.uniform(R_BALL, sc.length - R_BALL, n)  # apart in (x, y) already
    vel = np.zeros((n, 3))
    vel[:, :2] = rng.normal(0, 0.5, (n, 2))
    if dims == 3:
        vel[:, 2] = rng.normal(0, 0.5, n)
    eng = Engine(sc, pos, vel=vel)

    def energy():
        e = eng.kinetic_energy() + eng.potential_energy()
        x = eng.pos
        d = np.linalg.norm(x[:, None] - x[None], axis=-1) + np.eye(n)
        ov = np.clip(2 * R_BALL - d, 0, None)
        e += 0.5 * sc.k_n * np.sum(np.triu(ov, 1) ** 2)
        shell = np.clip(np.hypot(x[:, 0], x[:, 1]) + R_BALL - sc.R, 0, None)
        e += 0.5 * sc.k_n * np.sum(shell**2)
        if dims == 3:
            e += 0.5 * sc.k_n * np.sum(np.clip(R_BALL - x[:, 2], 0, None) ** 2)
            e += 0.5 * sc.k_n * np.sum(np.clip(x[:, 2] + R_BALL - sc.length, 0, None) ** 2)
        return e

    e0 = energy()
    es = []
    for _ in range(40):
        eng.step(500)
        es.append(energy())
    assert_allclose(es, e0, rtol=2e-3)


def test_oblique_impacts_never_gain_energy(rng):
    # friction and damping on, random oblique impacts of a spinning ball on the shell
    for _ in range(20):
        sc = scene(
            dt=DT,
            mu=rng.uniform(0.1, 1.0),
            zeta=rng.uniform(0.0, 0.5),
            zeta_t=rng.uniform(0.0, 0.5),
        )
        a = rng.uniform(0.2, 1.4)  # angle of incidence from the normal
        v = rng.uniform(0.5, 3.0)
        vel = [[v * math.sin(a), -v * math.cos(a), 0.0]]
        w = [[0.0, 0.0, rng.normal(0, 50.0)]]
        eng = Engine(sc, [[0.0, -(sc.R - R_BALL) + 0.002]], vel=vel, angvel=w)
        e_before = eng.kinetic_energy()
        for _ in range(100):
            eng.step(100)
            if eng.pos[0, 1] > -(sc.R - R_BALL) + 0.003:
                break
        assert eng.kinetic_energy() <= e_before * (1 + 1e-9)


def test_sliding_sphere_ends_rolling_at_five_sevenths():
    # gravity onto the end wall z = 0 of a 3D drum; the ball slides at v0 with no spin
    v0 = 1.0
    sc = scene(dt=DT, mu=0.3, dims=3, gravity=(0.0, 0.0, -9.81), zeta=0.3, length=0.5)
    z0 = R_BALL - M_BALL * 9.81 / sc.k_n  # resting overlap
    eng = Engine(sc, [[-0.3, 0.0, z0]], vel=[[v0, 0.0, 0.0]])
    t_slide = 2 * v0 / (7 * 0.3 * 9.81)  # sliding phase of a solid sphere
    eng.step(int(2.0 * t_slide / DT))
    assert_allclose(eng.vel[0, 0], 5.0 / 7.0 * v0, rtol=5e-3)
    # rolling without slipping: v = omega x r  ->  v_x = w_y r
    assert_allclose(eng.angvel[0, 1] * R_BALL, eng.vel[0, 0], rtol=5e-3)


def _one_ball_in_mill(fraction, turns):
    R = 0.762
    n_c = critical_speed_rpm(2 * R, 2 * R_BALL)
    omega = fraction * n_c * 2 * math.pi / 60
    sc = scene(
        dt=DT,
        mu=0.5,
        omega=omega,
        gravity=(0.0, -9.81, 0.0),
        lifters=(12, 0.05, 0.012, 90.0, 0.0),
        R=R,
    )
    eng = Engine(sc, [[0.1, -(R - R_BALL) + 0.001]])
    steps = int(turns * 2 * math.pi / omega / DT)
    ys, rho, th = [], [], []
    for _ in range(200):
        eng.step(steps // 200)
        ys.append(eng.pos[0, 1])
        rho.append(np.hypot(*eng.pos[0, :2]))
        th.append(eng.mill_frame_theta_deg()[0])
    return np.array(ys), np.array(rho), np.array(th), R


def test_above_critical_speed_a_ball_is_pinned():
    ys, rho, th, R = _one_ball_in_mill(1.5, 3.0)
    late = slice(100, None)  # after the first turn and a half
    assert ys.max() > R - 3 * R_BALL  # carried over the top
    assert np.all(rho[late] > R - 1.2 * R_BALL)  # never leaves the shell
    assert np.ptp(th[late]) < 30.0  # rides with the shell, rocking against one lifter


def test_well_below_critical_speed_the_ball_tumbles():
    ys, rho, th, R = _one_ball_in_mill(0.3, 3.0)
    assert ys.max() < 0.5 * R  # lifted by a lifter at most to ~120 deg, never over the top
    assert np.ptp(th[50:]) > 90.0  # slips back relative to the shell


def test_stiff_contacts_with_auto_dt_stay_stable(rng):
    k = 1e7
    dt = choose_dt(contact_scales(k, 2 * k, 0.3, 0.4, M_BALL), "auto", 0.01)
    n = 12
    sc = scene(n, dt=dt, k_n=k, k_t=2 * k, mu=0.5, gravity=(0.0, -9.81, 0.0), R=0.2)
    eng = Engine(sc, _random_pack(rng, n, sc.R, R_BALL))
    e0 = eng.kinetic_energy() + eng.potential_energy()
    eng.step(int(0.3 / dt))
    assert np.all(np.isfinite(eng.pos))
    assert eng.kinetic_energy() + eng.potential_energy() < e0


def test_unstable_explicit_dt_is_refused_with_the_limit():
    sc = contact_scales(1e4, 2e4, 0.3, 0.4, M_BALL)
    lim = sc.stable_dt_s
    assert choose_dt(sc, 0.9 * lim, 0.01) == 0.9 * lim
    with pytest.raises(ParameterError, match=f"{lim:.4g}"):
        choose_dt(sc, 1.1 * lim, 0.01)


def test_stability_limit_is_real():
    # a ball resting on the shell: just below the limit it stays at rest, above it the
    # explicit step pumps energy into the contact until the ball bounces away
    w = math.sqrt(1e4 / M_BALL)  # the ball-wall normal mode
    lim = 2.0 / w * (math.sqrt(1 + 0.3**2) - 0.3)
    assert contact_scales(1e4, 0.0, 0.3, 0.0, M_BALL, friction=0.0).stable_dt_s < lim
    for f, ok in ((0.9, True), (1.3, False)):
        s = scene(dt=f * lim, mu=0.0, k_t=0.0, gravity=(0.0, -9.81, 0.0))
        eng = Engine(s, [[0.0, -(s.R - R_BALL) - 1e-5]])
        vmax = 0.0
        try:
            for _ in range(200):
                eng.step(10)
                vmax = max(vmax, float(np.abs(eng.vel).max()))
        except SimulationError as exc:  # the blow-up is caught and named
            assert "ball 0" in str(exc) and "step" in str(exc)
            vmax = math.inf
        assert (vmax < 0.05) == ok, (f, vmax)
