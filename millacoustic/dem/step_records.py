"""The records of a DEM step (:mod:`.step`): a wall pass's records into the accumulators,
the exact-angle buffer and the events, in ball order; the end of a step."""

from __future__ import annotations

import numba

from .._numba import njit_opts
from . import step_layout as L


@numba.njit(**njit_opts)
def wall_kind(wid):
    """Event kind (1 shell, 2 lifter, 3 end wall) of a wall id."""
    if wid == L.WALL_SHELL:
        return 1
    if wid <= L.WALL_LIFTER0:
        return 2
    return 3


@numba.njit(**njit_opts)
def emit_event(ev_f, ev_i, C, rec, ball, wid, dt):
    """Append the ended wall contact of ``ball`` with wall ``wid`` to the event buffer
    (``ev_f``, ``ev_i`` from ``C[C_EVENTS]``), if there is room: its running record ``rec``
    (``N_EV``), the last touch and the collision's end made durations. (Called only for a
    contact that ended, so the array arguments cost nothing in the ball loop.)"""
    e = C[L.C_EVENTS]
    if e < ev_f.shape[0]:
        for q in range(L.N_EV):
            ev_f[e, q] = rec[q]
        ev_f[e, L.EV_T_LAST] = rec[L.EV_T_LAST] - rec[L.EV_T_START] + dt
        ev_f[e, L.EV_C_END] = rec[L.EV_C_END] - rec[L.EV_T_START] + dt
        ev_i[e, 0] = ball
        ev_i[e, 1] = wall_kind(wid)
        C[L.C_EVENTS] = e + 1


@numba.njit(**njit_opts)
def apply_records(e0, n_wall, n_ended, row, rec, acc, C, IP, dt):
    """The records of one :func:`ball_pass` (from row ``e0``: ``n_wall`` wall contacts,
    ``n_ended`` ended contacts), in their order, into the accumulators of ``row``, the
    exact-angle buffer and the events (``rec``, ``acc``: groups of arrays as
    :func:`~.step.advance`)."""
    wr_f, wr_i, er, erf = rec
    load_acc, tq_acc, cb_r, cb_f, lift_acc, end_acc, ev_f, ev_i = acc

    n_ord = IP[L.N_ORD]
    for e_ in range(e0, e0 + n_wall):
        wid = wr_i[e_, L.WI_WID]
        tq_acc[row] += wr_f[e_, L.WR_TQ]
        b = wr_i[e_, L.WI_BIN]
        if b >= 0:
            load_acc[row, b] += wr_f[e_, L.WR_FR]
        if n_ord > 0:
            pi_ = wr_i[e_, L.WI_PH]
            if wid == L.WALL_SHELL:
                e = C[L.C_CONTACTS]
                cb_r[e] = row
                cb_f[e, L.CB_COS] = wr_f[e_, L.WR_A]
                cb_f[e, L.CB_SIN] = wr_f[e_, L.WR_B]
                cb_f[e, L.CB_F] = wr_f[e_, L.WR_C]
                cb_f[e, L.CB_SUST] = wr_f[e_, L.WR_D]
                C[L.C_CONTACTS] = e + 1
            elif wid <= L.WALL_LIFTER0:
                k = wr_i[e_, L.WI_K]
                lift_acc[row, pi_, k, L.LF_RADIAL] += wr_f[e_, L.WR_A]
                lift_acc[row, pi_, k, L.LF_FACE] += wr_f[e_, L.WR_B]
                lift_acc[row, pi_, k, L.LF_MOMENT] += wr_f[e_, L.WR_C]
            else:
                end_acc[row, pi_, wr_i[e_, L.WI_K]] += wr_f[e_, L.WR_C]
    for e_ in range(e0, e0 + n_ended):
        emit_event(ev_f, ev_i, C, erf[e_], er[e_, 0], er[e_, 1], dt)


@numba.njit(**njit_opts)
def close_step(row, armb, arm_acc, cnt, C, IP, ev_cap, cb_cap):
    """End of a step: the torque arm (summed in ball order) and the step count of ``row``;
    is a buffer nearly full (the call must return)?"""
    n = armb.shape[0]
    if row >= 0:
        arm = 0.0
        for i in range(n):
            arm -= armb[i]
        arm_acc[row] += arm
        cnt[row] += 1
    if C[L.C_EVENTS] > ev_cap - 4 * n - 16:
        return True
    return IP[L.N_ORD] > 0 and row >= 0 and C[L.C_CONTACTS] > cb_cap - n
