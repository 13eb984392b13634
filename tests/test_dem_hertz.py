"""Hertz-Mindlin contacts against their closed forms, rolling resistance, the time step
that follows the contact model, and the contact section of the config."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml
from dem_helpers import M_BALL, R_BALL
from dem_probe import hertz_head_on_collision, scene
from numpy.testing import assert_allclose

from millacoustic.config import from_dict
from millacoustic.dem.analytic import hertz_collision
from millacoustic.dem.contact import HERTZ_MINDLIN, LINEAR, contact_force, model_force
from millacoustic.dem.contact_hertz import (
    damping_factor,
    damping_for_restitution,
    effective_moduli,
    restitution_of_damping,
)
from millacoustic.dem.engine import Engine
from millacoustic.dem.scene import build, max_impact_speed
from millacoustic.dem.timestep import (
    choose_dt,
    contact_scales,
    hertz_contact_time,
    hertz_max_overlap,
    hertz_scales,
)
from millacoustic.errors import ConfigError

E_BIRCH, NU = 12e9, 0.3
E_STAR, G_STAR = effective_moduli(E_BIRCH, NU, E_BIRCH, NU)
SPEEDS = (0.5, 2.0, 8.0)


def _meff(kind):
    return (M_BALL, R_BALL) if kind == "wall" else (0.5 * M_BALL, 0.5 * R_BALL)


def test_effective_moduli_closed_forms():
    assert_allclose(E_STAR, E_BIRCH / (2 * (1 - NU**2)))
    assert_allclose(G_STAR, E_BIRCH / (4 * (2 - NU) * (1 + NU)))
    # the unclamped Tsuji map and its inverse
    for e in (0.1, 0.5, 0.9):
        assert_allclose(restitution_of_damping(damping_factor(e)), e)
    assert damping_factor(1.0) == 0.0


@pytest.mark.parametrize("kind", ["wall", "pair"])
def test_elastic_hertz_contact_time_against_impact_speed(kind):
    # t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5): shorter at higher speed as v^(-1/5)
    m, r = _meff(kind)
    for v in SPEEDS:
        e, tc, _ = hertz_head_on_collision(kind, v=v, restitution=1.0, clamp=True)
        assert_allclose(e, 1.0, atol=1e-4)
        assert_allclose(tc, hertz_contact_time(m, r, E_STAR, v), rtol=0.01, err_msg=f"v={v}")
    # the oracle itself: the dimensionless elastic contact time is 2.9432 d / v
    assert_allclose(hertz_collision(0.0, False)[1], 2.9432, rtol=1e-4)


@pytest.mark.parametrize("kind", ["wall", "pair"])
@pytest.mark.parametrize("clamp", [True, False])
def test_damped_hertz_restitution_does_not_depend_on_speed(kind, clamp):
    m, r = _meff(kind)
    g = damping_for_restitution(0.5, clamp)
    e0, tau = hertz_collision(g, clamp)
    assert_allclose(e0, 0.5, rtol=1e-6)  # the damping is solved for the asked e
    for v in SPEEDS:
        e, tc, _ = hertz_head_on_collision(kind, v=v, restitution=0.5, clamp=clamp)
        assert_allclose(e, 0.5, rtol=0.01, err_msg=f"v={v}")
        assert_allclose(tc, tau * hertz_max_overlap(m, r, E_STAR, v) / v, rtol=0.01)


def test_clamp_changes_the_damping_needed():
    # with the clamp the ball leaves while the force vanishes: less damping gives e = 0.5
    # under the plain Tsuji map it would leave at 0.55
    g0 = damping_factor(0.5)
    assert_allclose(hertz_collision(g0, True)[0], 0.5503, atol=2e-3)
    assert damping_for_restitution(0.5, True) > g0


def _hm(delta, v, xi, mu=0.5, r=R_BALL, m=M_BALL):
    return np.array(
        model_force(
            HERTZ_MINDLIN,
            delta,
            0.0,
            1.0,
            0.0,
            *v,
            *xi,
            E_STAR,
            G_STAR,
            0.0,
            0.0,
            mu,
            m,
            r,
            True,
            1e-6,
        )
    )


def test_hertz_normal_force_and_mindlin_tangential_stiffness():
    delta = 1e-5
    out = _hm(delta, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert_allclose(out[0], 4.0 / 3.0 * E_STAR * math.sqrt(R_BALL) * delta**1.5)
    # a small tangential spring, no slip velocity: f_t = -8 G* sqrt(R* delta) xi
    xi = 1e-8
    out = _hm(delta, (0.0, 0.0, 0.0), (xi, 0.0, 0.0))
    assert_allclose(out[1], -8.0 * G_STAR * math.sqrt(R_BALL * delta) * xi)
    assert abs(out[1]) < 0.5 * out[0]  # sticking
    # the Coulomb limit: a large spring slides at |f_t| = mu f_n, the spring truncated
    out = _hm(delta, (0.0, 0.0, 0.0), (1e-5, 0.0, 0.0))
    assert_allclose(np.linalg.norm(out[1:4]), 0.5 * out[0])
    k_t = 8.0 * G_STAR * math.sqrt(R_BALL * delta)
    assert_allclose(out[4], 0.5 * out[0] / k_t)


def test_linear_model_through_the_interface_is_the_linear_law():
    args = (1e-4, 0.0, 1.0, 0.0, 0.3, -0.2, 0.1, 1e-6, 0.0, 2e-6)
    lin = contact_force(*args, 1e4, 2e4, 0.3, 0.4, 0.5, 0.03, True, 1e-5)
    via = model_force(LINEAR, *args, 1e4, 2e4, 0.3, 0.4, 0.5, 0.03, R_BALL, True, 1e-5)
    assert lin == via


@pytest.mark.parametrize("model", ["linear", "hertz_mindlin"])
def test_rolling_ball_stops_where_the_cdt_model_says(model):
    # a ball rolling without slip on the end wall z = 0 (gravity -z): the constant torque
    # mu_r r m g decelerates it at 5/7 mu_r g; it stops after 7 v0^2 / (10 mu_r g)
    v0, mu_r, g = 0.5, 0.05, 9.81
    if model == "linear":
        dt = choose_dt(contact_scales(1e4, 2e4, 0.3, 0.4, M_BALL), "auto", 0.01)
        extra = {}
        z0 = R_BALL - M_BALL * g / 1e4
    else:
        co = (E_STAR, G_STAR, 0.3, 0.3)
        dt = choose_dt(hertz_scales(co, co, M_BALL, R_BALL, 1.0), "auto", 0.01)
        extra = {"coeffs_pair": co, "coeffs_wall": co}
        z0 = R_BALL - (3 * M_BALL * g / (4 * E_STAR * math.sqrt(R_BALL))) ** (2 / 3)
    sc = scene(
        dt=dt,
        mu=0.5,
        dims=3,
        gravity=(0.0, 0.0, -g),
        length=0.5,
        model=model,
        mu_roll=mu_r,
        **extra,
    )
    x0 = -0.3
    eng = Engine(sc, [[x0, 0.0, z0]], vel=[[v0, 0.0, 0.0]], angvel=[[0.0, v0 / R_BALL, 0.0]])
    t_stop = v0 / (5.0 / 7.0 * mu_r * g)
    eng.step(int(0.5 * t_stop / dt))
    assert_allclose(eng.vel[0, 0], 0.5 * v0, rtol=0.02)  # constant deceleration
    eng.step(int(0.7 * t_stop / dt))
    assert abs(eng.vel[0, 0]) < 1e-3 * v0  # stopped, and stays
    assert_allclose(eng.pos[0, 0] - x0, 7 * v0**2 / (10 * mu_r * g), rtol=0.01)


@pytest.fixture
def paper():
    with open("configs/hosseini2011.yaml") as f:
        return yaml.safe_load(f)


def _hertz(paper, **kw):
    d = copy.deepcopy(paper)
    c = d["contact"]
    for k in (
        "normal_stiffness_n_m",
        "tangential_stiffness_n_m",
        "normal_damping_ratio",
        "tangential_damping_ratio",
    ):
        del c[k]
    c.update(model="hertz_mindlin", youngs_modulus_pa=12e9, poisson_ratio=0.3, restitution=0.5)
    c.update(kw)
    return d


def test_config_contact_models(paper):
    cfg = from_dict(paper)
    assert cfg.contact.model == "linear" and cfg.contact.rolling_friction == 0.0
    hz = from_dict(_hertz(paper))
    assert hz.contact.model == "hertz_mindlin" and hz.contact.normal_stiffness_n_m is None
    with pytest.raises(ConfigError, match="required key 'contact.restitution' is missing"):
        d = _hertz(paper)
        del d["contact"]["restitution"]
        from_dict(d)
    with pytest.raises(ConfigError, match="'contact.normal_stiffness_n_m' is missing"):
        d = copy.deepcopy(paper)
        del d["contact"]["normal_stiffness_n_m"]
        from_dict(d)
    with pytest.raises(ConfigError, match="allowed values"):
        d = copy.deepcopy(paper)
        d["contact"]["model"] = "hertz"
        from_dict(d)
    with pytest.raises(ConfigError, match="contact.restitution = 1.5"):
        from_dict(_hertz(paper, restitution=1.5))


def test_auto_dt_follows_the_contact_model(paper):
    rng = np.random.default_rng(0)
    lin = build(from_dict(paper), rng)
    hz = build(from_dict(_hertz(paper)), np.random.default_rng(0))
    assert hz.scene.model == "hertz_mindlin" and lin.scene.model == "linear"
    # the paper's mill: tip speed 1.92 m/s, v_max = 1.92 + sqrt(1.92^2 + 2 g D) = 7.7 m/s
    v = max_impact_speed(from_dict(paper))
    assert_allclose(v, 7.70, atol=0.01)
    t_c = hertz_contact_time(0.5 * M_BALL, 0.5 * R_BALL, E_STAR, v)
    assert_allclose(hz.scales.contact_time_s, t_c, rtol=1e-9)
    # about 1/64 of the Hertz contact time (the tangential modes are faster still)
    assert 40 < t_c / hz.scene.dt < 200
    assert hz.scene.dt < 0.2 * hz.scales.rayleigh_time_s + 1e-15
    assert lin.scene.dt > 5 * hz.scene.dt  # soft linear springs: 3.06e-5 s
    # a stiffer wall (steel) shortens the ball-wall contact
    st = build(from_dict(_hertz(paper, wall_youngs_modulus_pa=200e9)), np.random.default_rng(0))
    assert st.scene.coeffs_wall[0] > 1.8 * hz.scene.coeffs_wall[0]
    assert st.scene.dt < hz.scene.dt
