"""Renumbering the balls by cell (dem/reorder.py) changes only the order of the sums."""

from __future__ import annotations

import numpy as np
from dem_helpers import turning_drum
from numpy.testing import assert_allclose, assert_array_equal

from millacoustic.dem import reorder as RO
from millacoustic.dem.engine import Engine
from millacoustic.dem.placement import random_positions


def _events(eng):
    f, i = eng.take_events()
    o = np.lexsort((f[:, 0], i[:, 0]))  # by ball, then start time: order-free
    return f[o], i[o]


def test_sorted_run_matches_the_unsorted_one(rng, monkeypatch):
    monkeypatch.setattr(RO, "SORT_EVERY_REBUILDS", 2)  # reorder often during the run
    n = 150
    sc = turning_drum(n, length=0.3)
    pos = random_positions(sc.radius, sc.R, sc.length, 3, sc.R - 0.07, rng)
    vel = rng.normal(0, 0.5, (n, 3))
    out = []
    for sort in (False, True):
        eng = Engine(sc, pos, vel=vel, sort=sort)
        eng.steps_per_call = 25
        monkeypatch.setattr(eng, "_adapt", lambda done, wall: None)
        eng.step(400)
        rows = np.repeat(np.arange(4), 50)
        load, tq, arm, cnt = eng.record(rows, 4)
        out.append((eng, tq, load, _events(eng)))
    (a, tq_a, load_a, (fa, ia)), (b, tq_b, load_b, (fb, ib)) = out
    assert b.sort and not a.sort
    assert not np.array_equal(b.order, np.arange(n))  # renumbered
    assert b.reorders >= 3 and a.reorders == 0
    # pair contacts with tangential history were carried through the renumbering
    assert np.count_nonzero(b.hp_id >= 0) > 10
    assert_allclose(b.in_ball_order(b.pos), a.pos, rtol=0, atol=1e-9)
    assert_allclose(b.in_ball_order(b.angvel), a.angvel, rtol=1e-7, atol=1e-7)
    assert_allclose(tq_b, tq_a, rtol=1e-9)
    assert_allclose(load_b, load_a, rtol=1e-9, atol=1e-9)
    assert fa.shape[0] > 5
    assert_array_equal(ib, ia)
    assert_allclose(fb, fa, rtol=1e-8, atol=1e-12)
    assert_allclose(b.kinetic_energy(), a.kinetic_energy(), rtol=1e-9)


def test_cell_order_sorts_by_cell():
    pos = np.array([[0.25, 0.0, 0.5], [-0.25, 0.0, 0.1], [0.25, -0.25, 0.1], [-0.25, -0.25, 0.1]])
    p = RO.cell_order(pos, 0.5, 1.0, 3, 0.2)
    assert_array_equal(p, [3, 2, 1, 0])
