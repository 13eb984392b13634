"""The numba step agrees with the plain-numpy twin (tests/naive_dem.py)."""

from __future__ import annotations

import pytest
from dem_helpers import scene, turning_drum
from naive_dem import step as naive_step
from numpy.testing import assert_allclose

from millacoustic.dem.engine import Engine
from millacoustic.dem.placement import random_positions
from millacoustic.dem.step import WALL_LIFTER0


def _history(eng):
    h = {}
    for i in range(eng.scene.n):
        for s in range(eng.hp_n[i]):
            h[(i, int(eng.hp_id[s, i]))] = eng.hp_xi[s, i].copy()
        for s in range(eng.hw_n[i]):
            h[(i, int(eng.hw_id[s, i]))] = eng.hw_xi[s, i].copy()
    return h


def _shaken(sc, n, dims, rng):
    """An engine of ``n`` balls of scene ``sc``: a loose bed in the bottom of the drum,
    shaken, and left to collide for 8000 steps; with its contact history."""
    pos = random_positions(sc.radius, sc.R, sc.length, dims, sc.R - 0.04 - 0.03, rng)
    vel = rng.normal(0, 0.3, (n, 3))
    if dims == 2:
        vel[:, 2] = 0
    eng = Engine(sc, pos, vel=vel)
    eng.step(8000)
    return eng, _history(eng)


def _assert_steps_match_twin(eng, sc, hist, steps=3):
    """``steps`` more kernel steps of ``eng`` equal those of the numpy twin from its state."""
    state = [a.copy() for a in (eng.pos, eng.vel, eng.angvel, eng.frc, eng.trq)]
    g = eng.g
    for _ in range(steps):
        state = list(naive_step(sc, *state, hist, g))
        hist = state.pop()
        g += 1
    eng.step(steps)
    for got, want in zip((eng.pos, eng.vel, eng.angvel, eng.frc, eng.trq), state, strict=True):
        assert_allclose(got, want, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    "dims, clamp, lifters",
    [
        (2, True, (8, 0.04, 0.012, 75.0, 10.0)),
        (2, False, (8, 0.04, 0.012, 75.0, 10.0)),
        (3, True, (8, 0.04, 0.012, 75.0, 10.0)),
        (3, False, (8, 0.04, 0.012, 75.0, 10.0)),
        (2, True, (3, 0.06, 0.02, 120.0, 0.0)),  # few lifters: every bar is tested
    ],
)
def test_numba_step_matches_numpy_twin(rng, dims, clamp, lifters):
    n = 40
    sc = scene(
        n,
        dt=5e-5,
        mu=0.5,
        dims=dims,
        clamp=clamp,
        omega=2.5,
        gravity=(0.0, -9.81, 0.0),
        R=0.3,
        length=0.15,
        lifters=lifters,
    )
    # a loose bed in the bottom of the drum, shaken, and left to collide for a while
    eng, hist = _shaken(sc, n, dims, rng)
    # pair, shell and lifter contacts with history are all exercised
    assert any(k[1] >= 0 for k in hist) and any(k[1] == -1 for k in hist)
    assert any(k[1] <= WALL_LIFTER0 for k in hist) or dims == 3
    _assert_steps_match_twin(eng, sc, hist)


@pytest.mark.parametrize("dims", [2, 3])
def test_hertz_mindlin_and_rolling_step_matches_numpy_twin(rng, dims):
    from dataclasses import replace

    from millacoustic.dem.contact_hertz import effective_moduli

    n = 40
    pair = (*effective_moduli(5e6, 0.3, 5e6, 0.3), 0.4, 0.4)
    wall = (*effective_moduli(5e6, 0.3, 2e7, 0.29), 0.4, 0.4)
    sc = turning_drum(n, dims=dims, dt=2e-5)
    sc = replace(sc, model="hertz_mindlin", coeffs_pair=pair, coeffs_wall=wall, mu_roll=0.05)
    eng, hist = _shaken(sc, n, dims, rng)
    assert any(k[1] >= 0 for k in hist) and any(k[1] == -1 for k in hist)
    _assert_steps_match_twin(eng, sc, hist)
