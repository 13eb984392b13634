"""The parallel time-step kernel: :func:`~.step.advance` on ``T`` threads, bit for bit.

The balls are split into ``T`` contiguous ranges by index (``bounds``, about equal work);
each step calls the passes of :mod:`.step` per range inside ``prange`` (one range per
thread), as :func:`~.cells_par.build_neighbours_par` calls the serial neighbour scan:

1. :func:`~.step.drift` of each range, and whether a ball has moved more than
   ``skin / 2`` (then the neighbour list is rebuilt on the ranges,
   :func:`~.cells_par.build_neighbours_par`, the same list as the serial build's, and its
   reverse list, :func:`build_reverse`);
2. :func:`~.step_pairs.pair_pass` of each range into the pair buffer (``pf``, ``pc``: the
   pair ``(i, j)`` is handled by the range of ``i``, which touches no other ball);
3. :func:`~.step_walls.wall_pass` of each range: per ball the pair forces from the buffer
   in the serial pass's order, its wall contacts, the half kick and the checks; records
   of the wall contacts and of the ended ones in the range's region of the record buffers
   (range ``c`` from row ``REC_PER_BALL * bounds[c] + REC_PAD * c``);
4. (serial) :func:`~.step_records.apply_records` of the ranges in range order, which is
   ball order, and :func:`~.step_records.close_step`: the accumulators, the exact-angle
   buffer and the events receive the same terms in the same order as serially.

Every floating-point sum is thus formed in the serial kernel's order, whatever ``T``: the
results are bit-identical to :func:`~.step.advance` and across thread counts (tested in
``tests/test_dem_threads.py``). The price is the pair buffer (``pf``: 9 floats per
neighbour-list entry) and the reverse list, built at each neighbour-list rebuild.
"""

from __future__ import annotations

import math
import sys

import numba
import numpy as np
from numba import literally, prange

from .._numba import cache_on_sources, njit_opts, njit_par
from . import cells_par
from . import step_layout as L
from .cells_par import build_neighbours_par
from .step import KERNEL_FILES, apply_records, close_step, drift, pair_pass, wall_pass

__all__ = ["advance_par", "build_reverse"]


@numba.njit(**njit_opts)
def build_reverse(nbr_start, nbr_list, n, rv_start, rv_list, bounds):
    """Reverse of a half neighbour list: for each ball ``j`` the entries ``q`` with
    ``nbr_list[q] == j``, ascending (so ascending in the lower ball ``i``).

    Parameters
    ----------
    nbr_start, nbr_list : int64 arrays
        The half list (:func:`~.cells.build_neighbours`).
    n : int
        Balls.
    rv_start : (n + 1,) int64 array
        Output: entries of ``j`` are ``rv_list[rv_start[j]:rv_start[j + 1]]``.
    rv_list : int64 array, at least ``nbr_start[n]`` long
        Output.
    bounds : (T + 1,) int64 array
        Output: chunk bounds of about equal work (a ball and each of its pairs, both
        sides, count one); any bounds give the same results, these the same speed.
    """
    m = nbr_start[n]
    for j in range(n + 1):
        rv_start[j] = 0
    for q in range(m):
        rv_start[nbr_list[q] + 1] += 1
    for j in range(n):
        rv_start[j + 1] += rv_start[j]
    fill = rv_start[:n].copy()
    for q in range(m):
        j = nbr_list[q]
        rv_list[fill[j]] = q
        fill[j] += 1
    T = bounds.shape[0] - 1
    total = n + 2 * m
    c = 1
    w = 0
    bounds[0] = 0
    for i in range(n):
        w += 1 + (nbr_start[i + 1] - nbr_start[i]) + (rv_start[i + 1] - rv_start[i])
        while c < T and w * T >= c * total:
            bounds[c] = i + 1
            c += 1
    while c < T:
        bounds[c] = n
        c += 1
    bounds[T] = n


@numba.njit(**njit_par)
def advance_par(
    pos,
    vel,
    angvel,
    frc,
    trq,
    radius,
    mass,
    inv_mass,
    inv_inertia,
    lift_sc,
    pos_ref,
    nbr_start,
    nbr_list,
    hp_id,
    hp_xi,
    hp_n,
    hw_id,
    hw_xi,
    hw_ev,
    hw_n,
    P,
    IP,
    C,
    g0,
    n_steps,
    rows,
    load_acc,
    tq_acc,
    arm_acc,
    cnt,
    ev_f,
    ev_i,
    cb_r,
    cb_f,
    lift_acc,
    end_acc,
    pk,
    wr_f,
    wr_i,
    er,
    erf,
    armb,
    bounds,
    pf,
    pc,
    rv_start,
    rv_list,
    model,
):
    """:func:`~.step.advance` on ``len(bounds) - 1`` ranges in parallel (see the module);
    ``model`` the contact model, a literal as in :func:`~.step.advance`.

    Parameters
    ----------
    pos ... armb
        As :func:`~.step.advance`; the record buffers need ``REC_PER_BALL n + REC_PAD T``
        rows.
    bounds : (T + 1,) int64 array
        Range ``c`` holds balls ``bounds[c] .. bounds[c + 1] - 1``; ``bounds[0] = 0``,
        ``bounds[T] = n``.
    pf : (len(nbr_list), N_PF) float64; pc : (len(nbr_list),) int8
        Scratch: pair results per neighbour-list entry.
    rv_start, rv_list : int64 arrays
        Reverse lists of the current neighbour list (:func:`build_reverse`), rebuilt here
        with it.

    Returns
    -------
    int
        As :func:`~.step.advance`.
    """
    literally(model)  # one compiled kernel per contact model
    n = pos.shape[0]
    T = bounds.shape[0] - 1
    dt = P[L.DT]
    om = P[L.OMEGA]
    moved_c = np.zeros(T, np.bool_)
    res = np.zeros((T, 5), np.int64)  # per range: n_wall, n_ended, overflows, error, ball
    for step in range(n_steps):
        g = g0 + step + 1
        t = g * dt
        phi = om * t
        cphi = math.cos(phi)
        sphi = math.sin(phi)
        row = rows[step] if rows.shape[0] > 0 else -1
        # ---- 1. half kick and drift
        for c in prange(T):
            moved_c[c] = drift(
                bounds[c],
                bounds[c + 1],
                pos,
                vel,
                angvel,
                frc,
                trq,
                radius,
                mass,
                inv_mass,
                inv_inertia,
                pos_ref,
                P,
                pk,
            )
        if np.any(moved_c):
            m = build_neighbours_par(
                pos,
                radius,
                P[L.RADIUS],
                P[L.LENGTH],
                IP[L.DIMS],
                P[L.CELL],
                P[L.SKIN],
                nbr_start,
                nbr_list,
                bounds,
            )
            C[L.C_REBUILDS] += 1
            C[L.C_NBR] = m
            if m < 0:
                C[L.C_ERROR] = L.ERR_NEIGHBOURS
                C[L.C_ERR_STEP] = g
                C[L.C_ERR_BALL] = -m
                return step
            build_reverse(nbr_start, nbr_list, n, rv_start, rv_list, bounds)
            for i in range(n):
                for d in range(3):
                    pos_ref[i, d] = pos[i, d]
        # ---- 2. ball pairs, on the range of the lower ball, into the pair buffer
        for c in prange(T):
            res[c, 2] = pair_pass(
                bounds[c],
                bounds[c + 1],
                pos,
                vel,
                angvel,
                frc,
                trq,
                radius,
                nbr_start,
                nbr_list,
                hp_id,
                hp_xi,
                hp_n,
                P,
                IP,
                pf,
                pc,
                pk,
                model,
                False,
            )
        # ---- 3. per ball: the pair sums in serial order, walls, half kick, checks
        for c in prange(T):
            nw_, ne_, ov_, bad_, badi_ = wall_pass(
                bounds[c],
                bounds[c + 1],
                L.REC_PER_BALL * bounds[c] + L.REC_PAD * c,
                row,
                t,
                phi,
                cphi,
                sphi,
                pos,
                vel,
                angvel,
                frc,
                trq,
                radius,
                mass,
                inv_mass,
                inv_inertia,
                lift_sc,
                nbr_start,
                rv_start,
                rv_list,
                pf,
                pc,
                hw_id,
                hw_xi,
                hw_ev,
                hw_n,
                P,
                IP,
                wr_f,
                wr_i,
                er,
                erf,
                armb,
                model,
                False,
            )
            res[c, 0] = nw_
            res[c, 1] = ne_
            res[c, 2] += ov_
            res[c, 3] = bad_
            res[c, 4] = badi_
        # ---- 4. the ranges' records in range (= ball) order
        for c in range(T):
            C[L.C_OVERFLOW] += res[c, 2]
            apply_records(
                L.REC_PER_BALL * bounds[c] + L.REC_PAD * c,
                res[c, 0],
                res[c, 1],
                row,
                wr_f,
                wr_i,
                er,
                erf,
                C,
                IP,
                dt,
                load_acc,
                tq_acc,
                cb_r,
                cb_f,
                lift_acc,
                end_acc,
                ev_f,
                ev_i,
            )
        for c in range(T):
            if res[c, 3] != L.ERR_NONE:
                C[L.C_ERROR] = res[c, 3]
                C[L.C_ERR_STEP] = g
                C[L.C_ERR_BALL] = res[c, 4]
                return step + 1
        if close_step(row, armb, arm_acc, cnt, C, IP, ev_f.shape[0], cb_r.shape[0]):
            return step + 1
    return n_steps


cache_on_sources((cells_par, sys.modules[__name__]), KERNEL_FILES)  # see step.KERNEL_MODULES
