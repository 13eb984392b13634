"""The parallel time-step kernel: :func:`~.step.advance` on ``T`` threads, bit for bit.

The balls are split into ``T`` contiguous chunks by index (``bounds``); each step runs three
parallel loops over the chunks (numba ``prange``, one chunk per thread; the passes of one
chunk are in :mod:`.step_par_chunks`) and two short serial passes:

1. half kick and drift of each chunk's balls, and whether one has moved more than
   ``skin / 2`` (then the neighbour list is rebuilt on the chunks,
   :func:`~.cells_par.build_neighbours_par`, the same list as the serial build's, and its
   reverse list, :func:`build_reverse`);
2. ball pairs: the half neighbour list of ball ``i`` (partners ``j > i``) is walked by the
   chunk of ``i``, which rewrites ``i``'s pair slots in place and writes the pair's result into
   ``pf[q]`` (force on ``i``, tangential-force cross product, rolling torque) and
   ``pc[q]`` (1: in contact) for list entry ``q``, and touches no other ball;
3. per ball ``i`` of each chunk: gravity, then the pairs ``(i', i)``, ``i' < i``, in
   ascending ``i'`` (the reverse list ``rv_list[rv_start[i]:rv_start[i + 1]]`` holds their
   ``q``), then its own pairs in list order, then its wall contacts, as the serial kernel
   does them; its wall slots rewritten in place, and per chunk a record of each wall
   contact of a recorded step (``wr_f``, ``wr_i``) and of each ended wall contact with its
   event record (``er``, ``erf``); then the half kick and the checks of ``i``;
4. (serial) the chunks' records in chunk order, which is ball order: the accumulators,
   the exact-angle buffer and the events receive the same terms in the same order as in
   the serial kernel; the torque arm is summed over the balls in index order.

Every floating-point sum is thus formed in the serial kernel's order, whatever ``T``: the
results are bit-identical to :func:`~.step.advance` and across thread counts (tested in
``tests/test_dem_threads.py``). The price is the pair buffer (``pf``: 9 floats per
neighbour-list entry) and the reverse list, built at each neighbour-list rebuild.

Chunk regions of the record buffers: chunk ``c`` writes rows from
``REC_PER_BALL * bounds[c] + REC_PAD * c``, at most ``REC_PER_BALL * (its balls) +
REC_PAD`` of them (a ball touches at most the shell, three lifters and two end walls).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import literally, prange

from .._numba import njit_opts, njit_par
from .cells_par import build_neighbours_par
from .step import (
    C_CONTACTS,
    C_ERR_BALL,
    C_ERR_STEP,
    C_ERROR,
    C_EVENTS,
    C_NBR,
    C_OVERFLOW,
    C_REBUILDS,
    CB_COS,
    CB_F,
    CB_SIN,
    CB_SUST,
    CELL,
    DIMS,
    DT,
    ERR_NEIGHBOURS,
    ERR_NONE,
    LENGTH,
    LF_FACE,
    LF_MOMENT,
    LF_RADIAL,
    N_ORD,
    OMEGA,
    RADIUS,
    SKIN,
    WALL_LIFTER0,
    WALL_SHELL,
    drift,
    emit_event,
)
from .step_par_chunks import (
    N_PF,
    N_WI,
    N_WR,
    REC_PAD,
    REC_PER_BALL,
    WI_BIN,
    WI_K,
    WI_PH,
    WI_WID,
    WR_A,
    WR_B,
    WR_C,
    WR_D,
    WR_FR,
    WR_TQ,
    chunk_balls,
    chunk_pairs,
)

__all__ = ["N_PF", "N_WI", "N_WR", "REC_PAD", "REC_PER_BALL", "advance_par", "build_reverse"]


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
    bounds,
    pf,
    pc,
    rv_start,
    rv_list,
    wr_f,
    wr_i,
    er,
    erf,
    armb,
    model,
):
    """:func:`~.step.advance` on ``len(bounds) - 1`` chunks in parallel (see the module);
    ``model`` the contact model, a literal as in :func:`~.step.advance`.

    Parameters
    ----------
    pos ... pk
        As :func:`~.step.advance`.
    bounds : (T + 1,) int64 array
        Chunk ``c`` holds balls ``bounds[c] .. bounds[c + 1] - 1``; ``bounds[0] = 0``,
        ``bounds[T] = n``.
    pf : (len(nbr_list), N_PF) float64; pc : (len(nbr_list),) int8
        Scratch: pair results per neighbour-list entry.
    rv_start, rv_list : int64 arrays
        Reverse lists of the current neighbour list (:func:`build_reverse`), rebuilt here
        with it.
    wr_f : (REC_PER_BALL n + REC_PAD T, N_WR) float64; wr_i : (same, N_WI) int64
    er : (REC_PER_BALL n + REC_PAD T, 2) int64; erf : (same, N_EV) float64
        Scratch: wall-contact records and ended contacts (ball, wall id; their event
        records).
    armb : (n,) float64
        Scratch: each ball's term of the torque-arm estimate.

    Returns
    -------
    int
        As :func:`~.step.advance`.
    """
    literally(model)  # one compiled kernel per contact model
    n = pos.shape[0]
    T = bounds.shape[0] - 1
    dt = P[DT]
    R = P[RADIUS]
    L = P[LENGTH]
    om = P[OMEGA]
    dims = IP[DIMS]
    n_ord = IP[N_ORD]
    cap = ev_f.shape[0]
    moved_c = np.zeros(T, np.bool_)
    ovf_c = np.zeros(T, np.int64)
    res = np.zeros((T, 5), np.int64)  # per chunk: the returns of _balls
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
        moved = False
        for c in range(T):
            moved |= moved_c[c]
        if moved:
            m = build_neighbours_par(
                pos, radius, R, L, dims, P[CELL], P[SKIN], nbr_start, nbr_list, bounds
            )
            C[C_REBUILDS] += 1
            C[C_NBR] = m
            if m < 0:
                C[C_ERROR] = ERR_NEIGHBOURS
                C[C_ERR_STEP] = g
                C[C_ERR_BALL] = -m
                return step
            build_reverse(nbr_start, nbr_list, n, rv_start, rv_list, bounds)
            for i in range(n):
                for d in range(3):
                    pos_ref[i, d] = pos[i, d]
        # ---- 2. ball pairs, on the chunk of the lower ball
        for c in prange(T):
            ovf_c[c] = chunk_pairs(
                bounds[c],
                bounds[c + 1],
                pos,
                vel,
                angvel,
                radius,
                mass,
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
            )
        # ---- 3. per ball: the pair sums in serial order, walls, half kick, checks
        for c in prange(T):
            nw_, ne_, ov_, bad_, badi_ = chunk_balls(
                bounds[c],
                bounds[c + 1],
                REC_PER_BALL * bounds[c] + REC_PAD * c,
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
            )
            res[c, 0] = nw_
            res[c, 1] = ne_
            res[c, 2] = ov_ + ovf_c[c]
            res[c, 3] = bad_
            res[c, 4] = badi_
        # ---- 4. the chunks' records in chunk (= ball) order
        for c in range(T):
            C[C_OVERFLOW] += res[c, 2]
            base = REC_PER_BALL * bounds[c] + REC_PAD * c
            for e_ in range(base, base + res[c, 0]):
                wid = wr_i[e_, WI_WID]
                tq_acc[row] += wr_f[e_, WR_TQ]
                b = wr_i[e_, WI_BIN]
                if b >= 0:
                    load_acc[row, b] += wr_f[e_, WR_FR]
                if n_ord > 0:
                    pi_ = wr_i[e_, WI_PH]
                    if wid == WALL_SHELL:
                        e = C[C_CONTACTS]
                        cb_r[e] = row
                        cb_f[e, CB_COS] = wr_f[e_, WR_A]
                        cb_f[e, CB_SIN] = wr_f[e_, WR_B]
                        cb_f[e, CB_F] = wr_f[e_, WR_C]
                        cb_f[e, CB_SUST] = wr_f[e_, WR_D]
                        C[C_CONTACTS] = e + 1
                    elif wid <= WALL_LIFTER0:
                        k = wr_i[e_, WI_K]
                        lift_acc[row, pi_, k, LF_RADIAL] += wr_f[e_, WR_A]
                        lift_acc[row, pi_, k, LF_FACE] += wr_f[e_, WR_B]
                        lift_acc[row, pi_, k, LF_MOMENT] += wr_f[e_, WR_C]
                    else:
                        end_acc[row, pi_, wr_i[e_, WI_K]] += wr_f[e_, WR_C]
            for e_ in range(base, base + res[c, 1]):
                emit_event(ev_f, ev_i, C, erf[e_], er[e_, 0], er[e_, 1], dt)
        for c in range(T):
            if res[c, 3] != ERR_NONE:
                C[C_ERROR] = res[c, 3]
                C[C_ERR_STEP] = g
                C[C_ERR_BALL] = res[c, 4]
                return step + 1
        if row >= 0:
            arm = 0.0
            for i in range(n):
                arm -= armb[i]
            arm_acc[row] += arm
            cnt[row] += 1
        if C[C_EVENTS] > cap - 4 * n - 16:
            return step + 1
        if n_ord > 0 and row >= 0 and C[C_CONTACTS] > cb_r.shape[0] - n:
            return step + 1
    return n_steps
