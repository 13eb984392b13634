"""Single collisions against the closed forms (millacoustic.dem.analytic), and the kernel."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dem_helpers import M_BALL, collide
from numpy.testing import assert_allclose

from millacoustic.dem.analytic import contact_time, restitution
from millacoustic.dem.contact import contact_force
from millacoustic.dem.timestep import choose_dt, contact_scales

PHASES = (0.1, 0.5, 0.9)


def _auto_dt(zeta: float) -> float:
    return choose_dt(contact_scales(1e4, 2e4, zeta, 0.4, M_BALL), "auto", 0.01)


@pytest.mark.parametrize("kind", ["wall", "pair"])
@pytest.mark.parametrize("clamp", [True, False])
def test_restitution_and_contact_time_at_default_dt(kind, clamp):
    zeta = 0.3
    m_eff = M_BALL if kind == "wall" else 0.5 * M_BALL
    e0 = restitution(zeta, clamp)
    t0 = contact_time(zeta, math.sqrt(1e4 / m_eff), clamp)
    for phase in PHASES:
        e, tc = collide(kind, dt=_auto_dt(zeta), zeta=zeta, clamp=clamp, phase=phase)
        assert_allclose(e, e0, rtol=0.01, err_msg=f"{kind} clamp={clamp} phase={phase}")
        assert_allclose(tc, t0, rtol=0.01, err_msg=f"{kind} clamp={clamp} phase={phase}")


def test_closed_forms_known_values():
    # unclamped zeta = 0.3: e = exp(-0.3 pi / sqrt(0.91)); clamped is a little higher
    assert_allclose(restitution(0.3, False), math.exp(-0.3 * math.pi / math.sqrt(0.91)))
    assert restitution(0.3, True) > restitution(0.3, False)
    # elastic: both are 1 and last half a period
    assert_allclose(restitution(0.0, True), 1.0)
    assert_allclose(contact_time(0.0, 2.0, True), math.pi / 2.0)
    # critical damping is the common limit of both clamped branches: e = e^-2, t_c = 2 / w0
    for z in (1 - 1e-6, 1.0, 1 + 1e-6):
        assert_allclose(restitution(z, True), math.exp(-2.0), rtol=1e-4)
        assert_allclose(contact_time(z, 1.0, True), 2.0, rtol=1e-4)
    assert restitution(1.5, False) == 0.0


@pytest.mark.parametrize("clamp", [True, False])
def test_restitution_converges_as_dt_shrinks(clamp):
    e0 = restitution(0.3, clamp)
    dt = _auto_dt(0.3)
    err = {
        f: max(
            abs(collide("pair", dt=f * dt, zeta=0.3, clamp=clamp, phase=p)[0] / e0 - 1)
            for p in (0.1, 0.3, 0.5, 0.7, 0.9)
        )
        for f in (4.0, 0.25)
    }
    assert err[0.25] < 0.5 * err[4.0]
    assert err[0.25] < 0.003


@pytest.mark.parametrize("zeta", [1.0, 1.5])
def test_overdamped_clamped_contacts_work(zeta):
    e0 = restitution(zeta, True)
    dt = _auto_dt(zeta)
    e, tc = collide("wall", dt=dt, zeta=zeta, clamp=True, phase=0.5)
    assert_allclose(e, e0, rtol=0.03)
    assert_allclose(tc, contact_time(zeta, math.sqrt(1e4 / M_BALL), True), rtol=0.03)
    e4, _ = collide("wall", dt=0.25 * dt, zeta=zeta, clamp=True, phase=0.5)
    assert abs(e4 / e0 - 1) < abs(e / e0 - 1)


def test_overdamped_unclamped_ball_sticks():
    e, tc = collide("wall", dt=_auto_dt(1.5), zeta=1.5, clamp=False, phase=0.5)
    assert abs(e) < 1e-6 and math.isnan(tc)  # never separates: the overlap never returns to 0


def _cf(
    delta,
    n,
    v,
    xi=(0.0, 0.0, 0.0),
    k_n=1e4,
    k_t=2e4,
    zn=0.3,
    zt=0.4,
    mu=0.5,
    m=0.03,
    clamp=True,
    dt=1e-5,
):
    return np.array(contact_force(delta, *n, *v, *xi, k_n, k_t, zn, zt, mu, m, clamp, dt))


def test_contact_force_kernel_rules():
    n = (0.0, 1.0, 0.0)
    # resting overlap: pure spring
    assert_allclose(_cf(1e-4, n, (0.0, 0.0, 0.0))[0], 1.0)
    # separating fast: clamped gives 0, unclamped is attractive
    assert _cf(1e-4, n, (0.0, 2.0, 0.0))[0] == 0.0
    assert _cf(1e-4, n, (0.0, 2.0, 0.0), clamp=False)[0] < 0.0
    # sliding: |f_t| = mu f_n, opposing the slip, in the tangent plane
    out = _cf(1e-4, n, (3.0, 0.0, 0.0), xi=(1e-3, 0.0, 0.0))
    fn, ft = out[0], out[1:4]
    assert_allclose(np.linalg.norm(ft), 0.5 * fn)
    assert ft[0] < 0 and ft[1] == 0.0
    # sticking: spring force -k_t xi (no slip velocity), below the limit
    out = _cf(1e-4, n, (0.0, 0.0, 0.0), xi=(1e-5, 0.0, 0.0))
    assert_allclose(out[1], -2e4 * 1e-5)
    assert_allclose(out[4], 1e-5)
    # no friction: no tangential force, no spring
    out = _cf(1e-4, n, (3.0, 0.0, 0.0), mu=0.0)
    assert_allclose(out[1:], 0.0)
    # an old spring is rotated into the new tangent plane with its length kept
    out = _cf(1e-4, n, (0.0, 0.0, 0.0), xi=(3e-6, 4e-6, 0.0), dt=0.0)
    assert_allclose(out[5], 0.0, atol=1e-20)
    assert_allclose(np.hypot(out[4], out[6]), 5e-6)
