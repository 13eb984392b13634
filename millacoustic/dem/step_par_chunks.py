"""The chunk passes of the parallel time-step kernel (:mod:`.step_par`).

Each function does one pass of a step for the balls ``lo .. hi - 1`` of one chunk, and is
called by :func:`~.step_par.advance_par` once per chunk and step, on the chunk's thread:
:func:`~.step.drift` (half kick and drift, shared with the serial kernel), :func:`chunk_pairs` (the ball pairs of the
chunk's lower balls into the pair buffer) and :func:`chunk_balls` (per ball the pair sums
in the serial kernel's order, the wall contacts and the half kick). Their bodies are those
of :func:`~.step.advance`, so that every sum is formed as there; the layout of the
buffers they share with :mod:`.step_par` is defined here.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .._numba import njit_opts
from .contact import model_force
from .geometry import end_wall_gap, lab_angle, lifter_gap, shell_gap
from .rolling import cdt_torque
from .step import (
    CLAMP,
    COLL_WIN,
    DIMS,
    DT,
    ERR_ESCAPED,
    ERR_NAN,
    ERR_NONE,
    EV_C_END,
    EV_C_IMP,
    EV_C_JF,
    EV_C_JR,
    EV_C_PEAK,
    EV_C_THETA,
    EV_C_TMOM,
    EV_IMPULSE,
    EV_LIFTER,
    EV_PEAK,
    EV_PHASE,
    EV_T_LAST,
    EV_T_PEAK,
    EV_T_START,
    EV_THETA,
    EV_VN0,
    GX,
    GY,
    HISTORY,
    LENGTH,
    LIFT_COS,
    LIFT_H,
    LIFT_OFFSET,
    LIFT_PROFILE,
    LIFT_REACH,
    LIFT_SIN,
    LIFT_TOP_R,
    LIFT_W,
    MU,
    MU_ROLL,
    N_BINS,
    N_EV,
    N_LIFT,
    N_ORD,
    OMEGA,
    PC0,
    PC1,
    PC2,
    PC3,
    PH_COMPRESS,
    PH_REBOUND,
    PH_SUSTAINED,
    PK_M,
    PK_R,
    PK_V,
    PK_W,
    PK_X,
    RADIUS,
    TWO_PI,
    WALL_END0,
    WALL_LIFTER0,
    WALL_SHELL,
    WC0,
    WC1,
    WC2,
    WC3,
    _wrap,
)

#: rows of the wall-contact and event records per ball, and per chunk on top
REC_PER_BALL, REC_PAD = 6, 16
#: columns of pf: force on the lower ball i, n x f_t, rolling torque on i
PF_F, PF_C, PF_M = 0, 3, 6
N_PF = 9
#: columns of wr_f: contact torque term, radial load term, then per wall kind: shell
#: (cos, sin, fn, sustained), lifter (radial, face, moment), end wall (fn)
WR_TQ, WR_FR, WR_A, WR_B, WR_C, WR_D = range(6)
N_WR = 6
#: columns of wr_i: wall id, load bin (-1: none), lifter k or end-wall bin, phase index
WI_WID, WI_BIN, WI_K, WI_PH = range(4)
N_WI = 4


@numba.njit(**njit_opts)
def chunk_pairs(
    lo,
    hi,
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
):
    """Ball pairs of the lower balls ``lo .. hi - 1``: their history and ``pf``, ``pc``;
    returns the history slots that overflowed. ``model``: the contact model, a literal
    (:func:`~.step_par.advance_par`)."""
    dt = P[DT]
    history = IP[HISTORY] > 0
    SP = hp_id.shape[0]
    sid = np.empty(SP, np.int64)  # the ball's pair slots before this step (see step.py)
    sxi = np.empty((SP, 3))
    mu = P[MU]
    pc0, pc1, pc2, pc3 = P[PC0], P[PC1], P[PC2], P[PC3]
    mu_roll = P[MU_ROLL]
    clamp = P[CLAMP] > 0.5
    ovf = 0
    for i in range(lo, hi):
        m_old = hp_n[i]
        for s_ in range(m_old):
            sid[s_] = hp_id[s_, i]
            sxi[s_, 0] = hp_xi[s_, i, 0]
            sxi[s_, 1] = hp_xi[s_, i, 1]
            sxi[s_, 2] = hp_xi[s_, i, 2]
        hp_n[i] = 0
        xi_ = pos[i, 0]
        yi_ = pos[i, 1]
        zi_ = pos[i, 2]
        ri = radius[i]
        mi = mass[i]
        for q in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_list[q]
            d0 = xi_ - pk[j, PK_X]  # the partner's data from its one packed row
            d1 = yi_ - pk[j, PK_X + 1]
            d2 = zi_ - pk[j, PK_X + 2]
            dist2 = d0 * d0 + d1 * d1 + d2 * d2
            rs = ri + pk[j, PK_R]
            if dist2 >= rs * rs:
                pc[q] = 0
                continue
            pc[q] = 1
            dist = math.sqrt(dist2)
            n0 = d0 / dist
            n1 = d1 / dist
            n2 = d2 / dist
            rj = pk[j, PK_R]
            wi0, wi1, wi2 = angvel[i, 0], angvel[i, 1], angvel[i, 2]
            wj0, wj1, wj2 = pk[j, PK_W], pk[j, PK_W + 1], pk[j, PK_W + 2]
            a0 = ri * wi0 + rj * wj0
            a1 = ri * wi1 + rj * wj1
            a2 = ri * wi2 + rj * wj2
            v0 = vel[i, 0] - pk[j, PK_V] - (a1 * n2 - a2 * n1)
            v1 = vel[i, 1] - pk[j, PK_V + 1] - (a2 * n0 - a0 * n2)
            v2 = vel[i, 2] - pk[j, PK_V + 2] - (a0 * n1 - a1 * n0)
            so = -1
            if history:
                for s_ in range(m_old):
                    if sid[s_] == j:
                        so = s_
                        break
            if so >= 0:
                xs0, xs1, xs2 = sxi[so, 0], sxi[so, 1], sxi[so, 2]
            else:
                xs0 = xs1 = xs2 = 0.0
            mj = pk[j, PK_M]
            fn, f0, f1, f2, x0, x1, x2 = model_force(
                model,
                rs - dist,
                n0,
                n1,
                n2,
                v0,
                v1,
                v2,
                xs0,
                xs1,
                xs2,
                pc0,
                pc1,
                pc2,
                pc3,
                mu,
                mi * mj / (mi + mj),
                ri * rj / rs,
                clamp,
                dt,
            )
            pf[q, PF_F] = fn * n0 + f0
            pf[q, PF_F + 1] = fn * n1 + f1
            pf[q, PF_F + 2] = fn * n2 + f2
            pf[q, PF_C] = n1 * f2 - n2 * f1
            pf[q, PF_C + 1] = n2 * f0 - n0 * f2
            pf[q, PF_C + 2] = n0 * f1 - n1 * f0
            if mu_roll > 0.0:
                m0, m1, m2 = cdt_torque(
                    wi0 - wj0, wi1 - wj1, wi2 - wj2, n0, n1, n2, fn, mu_roll, ri * rj / rs
                )
                pf[q, PF_M] = m0
                pf[q, PF_M + 1] = m1
                pf[q, PF_M + 2] = m2
            if history:
                sn = hp_n[i]
                if sn < SP:
                    hp_id[sn, i] = j
                    hp_xi[sn, i, 0] = x0
                    hp_xi[sn, i, 1] = x1
                    hp_xi[sn, i, 2] = x2
                    hp_n[i] = sn + 1
                else:
                    ovf += 1
    return ovf


@numba.njit(**njit_opts)
def chunk_balls(
    lo,
    hi,
    e_w0,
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
):
    """Pass 3 for balls ``lo .. hi - 1`` (see the module), records from row ``e_w0``;
    ``model``: the contact model, a literal (:func:`~.step_par.advance_par`).

    Returns
    -------
    n_wall, n_ended, overflows, error, error_ball : int
        Wall-contact records and ended contacts written, history overflows, the first
        error (:data:`~.step.ERR_NONE` if none) and its ball.
    """
    dt = P[DT]
    R = P[RADIUS]
    L = P[LENGTH]
    om = P[OMEGA]
    dims = IP[DIMS]
    n_lift = IP[N_LIFT]
    n_bins = IP[N_BINS]
    n_ord = IP[N_ORD]
    coll_win = P[COLL_WIN]
    lift_cos, lift_sin = P[LIFT_COS], P[LIFT_SIN]
    pitch = TWO_PI / n_lift if n_lift > 0 else 0.0
    reach = R - P[LIFT_H] - 2.0 * P[LIFT_W]  # balls beyond rho > reach - r may touch a lifter
    SW = hw_id.shape[0]
    swid = np.empty(SW, np.int64)  # the ball's wall slots before this step (see step.py)
    swxi = np.empty((SW, 3))
    sev = np.empty((SW, N_EV))
    gx, gy = P[GX], P[GY]
    mu = P[MU]
    wc0, wc1, wc2, wc3 = P[WC0], P[WC1], P[WC2], P[WC3]
    mu_roll = P[MU_ROLL]
    clamp = P[CLAMP] > 0.5
    bin_scale = n_bins / TWO_PI
    lift_reach = P[LIFT_REACH]
    lift_off = P[LIFT_OFFSET]
    ovf = 0
    e_w = e_w0
    e_w1 = e_w0 + REC_PER_BALL * (hi - lo) + REC_PAD
    e_r = e_w0
    bad_c = ERR_NONE
    badi_c = -1
    wb = np.empty((16, 7))
    wid_b = np.empty(16, np.int64)
    WB = 16
    for i in range(lo, hi):
        w_old = hw_n[i]
        for s_ in range(w_old):
            swid[s_] = hw_id[s_, i]
            swxi[s_, 0] = hw_xi[s_, i, 0]
            swxi[s_, 1] = hw_xi[s_, i, 1]
            swxi[s_, 2] = hw_xi[s_, i, 2]
            for f in range(N_EV):
                sev[s_, f] = hw_ev[i, s_, f]
        hw_n[i] = 0
        xi_ = pos[i, 0]
        yi_ = pos[i, 1]
        zi_ = pos[i, 2]
        ri = radius[i]
        mi = mass[i]
        # pairs (i', i), i' < i, in ascending i' (the serial kernel adds these first)
        for r_ in range(rv_start[i], rv_start[i + 1]):
            q = rv_list[r_]
            if pc[q] == 0:
                continue
            frc[i, 0] -= pf[q, PF_F]
            frc[i, 1] -= pf[q, PF_F + 1]
            frc[i, 2] -= pf[q, PF_F + 2]
            trq[i, 0] -= ri * pf[q, PF_C]
            trq[i, 1] -= ri * pf[q, PF_C + 1]
            trq[i, 2] -= ri * pf[q, PF_C + 2]
            if mu_roll > 0.0:
                trq[i, 0] -= pf[q, PF_M]
                trq[i, 1] -= pf[q, PF_M + 1]
                trq[i, 2] -= pf[q, PF_M + 2]
        # own pairs (i, j), j > i, in list order
        for q in range(nbr_start[i], nbr_start[i + 1]):
            if pc[q] == 0:
                continue
            frc[i, 0] += pf[q, PF_F]
            frc[i, 1] += pf[q, PF_F + 1]
            frc[i, 2] += pf[q, PF_F + 2]
            trq[i, 0] -= ri * pf[q, PF_C]
            trq[i, 1] -= ri * pf[q, PF_C + 1]
            trq[i, 2] -= ri * pf[q, PF_C + 2]
            if mu_roll > 0.0:
                trq[i, 0] += pf[q, PF_M]
                trq[i, 1] += pf[q, PF_M + 1]
                trq[i, 2] += pf[q, PF_M + 2]
        nw = 0
        # -- shell
        # (the gap first, as in shell_gap: the normal only for the few balls in contact)
        if R - math.sqrt(xi_ * xi_ + yi_ * yi_) - ri < 0.0:
            gap, n0, n1, c0, c1 = shell_gap(xi_, yi_, ri, R)
            wb[nw, 0] = gap
            wb[nw, 1] = n0
            wb[nw, 2] = n1
            wb[nw, 3] = 0.0
            wb[nw, 4] = c0
            wb[nw, 5] = c1
            wb[nw, 6] = zi_
            wid_b[nw] = WALL_SHELL
            nw += 1
        # -- lifters near the ball's mill-frame angle
        if n_lift > 0 and xi_ * xi_ + yi_ * yi_ > (reach - ri) * (reach - ri):
            xm = xi_ * cphi + yi_ * sphi
            ym = -xi_ * sphi + yi_ * cphi
            th = lab_angle(xm, ym)
            u = (th - lift_off) / pitch
            k0 = int(math.floor(u + 0.5))
            lo, hi = (k0 - 1, k0 + 2) if n_lift > 3 else (0, n_lift)
            for kk in range(lo, hi):
                # skip lifters further (in angle) than any part of the bar can reach
                du = abs(u - kk)  # kk is within 1.5 of u: no wrap needed
                if n_lift > 3 and du * pitch > lift_reach + 1.25 * ri / max(reach - ri, 1e-9):
                    continue
                k = kk % n_lift
                gap, m0, m1, e0, e1 = lifter_gap(
                    xm,
                    ym,
                    ri,
                    R,
                    lift_sc[k, 0],
                    lift_sc[k, 1],
                    P[LIFT_COS],
                    P[LIFT_SIN],
                    P[LIFT_H],
                    P[LIFT_W],
                    P[LIFT_PROFILE],
                    P[LIFT_TOP_R],
                )
                if gap < 0.0:
                    n0 = m0 * cphi - m1 * sphi
                    n1 = m0 * sphi + m1 * cphi
                    c0 = e0 * cphi - e1 * sphi
                    c1 = e0 * sphi + e1 * cphi
                    if nw < WB:
                        wb[nw, 0] = gap
                        wb[nw, 1] = n0
                        wb[nw, 2] = n1
                        wb[nw, 3] = 0.0
                        wb[nw, 4] = c0
                        wb[nw, 5] = c1
                        wb[nw, 6] = zi_
                        wid_b[nw] = WALL_LIFTER0 - k
                        nw += 1
        # -- end walls (3D)
        if dims == 3:
            for which in range(2):
                gap, n2, c2 = end_wall_gap(zi_, ri, L, which)
                if gap < 0.0:
                    wb[nw, 0] = gap
                    wb[nw, 1] = 0.0
                    wb[nw, 2] = 0.0
                    wb[nw, 3] = n2
                    wb[nw, 4] = xi_
                    wb[nw, 5] = yi_
                    wb[nw, 6] = c2
                    wid_b[nw] = WALL_END0 - which
                    nw += 1
        # -- forces of the walls found above; history, events, load and torque
        for q in range(nw):
            wid = wid_b[q]
            gap, n0, n1, n2 = wb[q, 0], wb[q, 1], wb[q, 2], wb[q, 3]
            c0, c1 = wb[q, 4], wb[q, 5]
            # contact-point velocity of the ball relative to the wall (omega x c)
            w0, w1, w2 = angvel[i, 0], angvel[i, 1], angvel[i, 2]
            v0 = vel[i, 0] - ri * (w1 * n2 - w2 * n1) + om * c1
            v1 = vel[i, 1] - ri * (w2 * n0 - w0 * n2) - om * c0
            v2 = vel[i, 2] - ri * (w0 * n1 - w1 * n0)
            so = -1
            for s_ in range(w_old):
                if swid[s_] == wid:
                    so = s_
                    break
            if so >= 0:
                xs0, xs1, xs2 = swxi[so, 0], swxi[so, 1], swxi[so, 2]
            else:
                xs0 = xs1 = xs2 = 0.0
            fn, f0, f1, f2, x0, x1, x2 = model_force(
                model,
                -gap,
                n0,
                n1,
                n2,
                v0,
                v1,
                v2,
                xs0,
                xs1,
                xs2,
                wc0,
                wc1,
                wc2,
                wc3,
                mu,
                mi,
                ri,
                clamp,
                dt,
            )
            F0 = fn * n0 + f0
            F1 = fn * n1 + f1
            F2 = fn * n2 + f2
            frc[i, 0] += F0
            frc[i, 1] += F1
            frc[i, 2] += F2
            # torque (-r n) x f_t
            trq[i, 0] -= ri * (n1 * f2 - n2 * f1)
            trq[i, 1] -= ri * (n2 * f0 - n0 * f2)
            trq[i, 2] -= ri * (n0 * f1 - n1 * f0)
            if mu_roll > 0.0:  # the walls turn with the mill: w_wall = (0, 0, omega)
                m0, m1, m2 = cdt_torque(w0, w1, w2 - om, n0, n1, n2, fn, mu_roll, ri)
                trq[i, 0] += m0
                trq[i, 1] += m1
                trq[i, 2] += m2
            theta = -1.0  # mill-frame angle of the contact point, when needed
            fr_k = ff_k = 0.0  # lifter contacts: force on the lifter, radial and face
            sf = cf = 0.0
            if wid <= WALL_LIFTER0:
                k = WALL_LIFTER0 - wid
                sf = lift_sc[k, 0] * cphi + lift_sc[k, 1] * sphi  # sin and cos of the
                cf = lift_sc[k, 1] * cphi - lift_sc[k, 0] * sphi  # foot's lab angle
                fr_k = -F0 * sf + F1 * cf  # force on the lifter . outward radial
                ff_k = -(lift_cos * fr_k + lift_sin * (-F0 * cf - F1 * sf))  # . face normal
            ph = PH_COMPRESS  # phase of this contact (a slot overflow counts as collision)
            sn = hw_n[i]
            if sn < SW:
                hw_id[sn, i] = wid
                hw_xi[sn, i, 0] = x0
                hw_xi[sn, i, 1] = x1
                hw_xi[sn, i, 2] = x2
                vn = -(v0 * n0 + v1 * n1 + v2 * n2)  # approach speed
                if so >= 0:
                    for f in range(N_EV):
                        hw_ev[i, sn, f] = sev[so, f]
                    # the collision ends when the rebound (vn <= 0) turns back to approach
                    ph = hw_ev[i, sn, EV_PHASE]
                    if ph == PH_COMPRESS and vn <= 0.0:
                        ph = PH_REBOUND
                    elif ph == PH_REBOUND and vn > 0.0:
                        ph = PH_SUSTAINED
                    # a ball pressed on slowly by the charge never rebounds: its
                    # collision ends after a window of about one contact time
                    if t - hw_ev[i, sn, EV_T_START] > coll_win * math.sqrt(mi):
                        ph = PH_SUSTAINED
                    hw_ev[i, sn, EV_PHASE] = ph
                else:
                    hw_ev[i, sn, EV_T_START] = t
                    hw_ev[i, sn, EV_IMPULSE] = 0.0
                    hw_ev[i, sn, EV_PEAK] = -1.0
                    hw_ev[i, sn, EV_VN0] = vn
                    hw_ev[i, sn, EV_PHASE] = PH_COMPRESS
                    hw_ev[i, sn, EV_C_IMP] = 0.0
                    hw_ev[i, sn, EV_C_TMOM] = 0.0
                    hw_ev[i, sn, EV_C_PEAK] = -1.0
                    hw_ev[i, sn, EV_LIFTER] = WALL_LIFTER0 - wid if wid <= WALL_LIFTER0 else -1
                    hw_ev[i, sn, EV_C_JR] = 0.0
                    hw_ev[i, sn, EV_C_JF] = 0.0
                hw_ev[i, sn, EV_T_LAST] = t
                hw_ev[i, sn, EV_IMPULSE] += fn * dt
                if fn > hw_ev[i, sn, EV_PEAK]:
                    theta = _wrap(lab_angle(c0, c1) - phi)
                    hw_ev[i, sn, EV_PEAK] = fn
                    hw_ev[i, sn, EV_T_PEAK] = t
                    hw_ev[i, sn, EV_THETA] = theta
                if ph != PH_SUSTAINED:
                    hw_ev[i, sn, EV_C_IMP] += fn * dt
                    hw_ev[i, sn, EV_C_TMOM] += fn * dt * t
                    hw_ev[i, sn, EV_C_END] = t
                    hw_ev[i, sn, EV_C_JR] += fr_k * dt
                    hw_ev[i, sn, EV_C_JF] += ff_k * dt
                    if fn > hw_ev[i, sn, EV_C_PEAK]:
                        if theta < 0.0:
                            theta = _wrap(lab_angle(c0, c1) - phi)
                        hw_ev[i, sn, EV_C_PEAK] = fn
                        hw_ev[i, sn, EV_C_THETA] = theta
                hw_n[i] = sn + 1
            else:
                ovf += 1  # slot overflow: no history for this contact
            if row >= 0:
                if e_w < e_w1:
                    wr_i[e_w, WI_WID] = wid
                    # resisting torque of the charge: (c x F_ball)_z
                    wr_f[e_w, WR_TQ] = c0 * F1 - c1 * F0
                    wr_i[e_w, WI_BIN] = -1
                    if wid == WALL_SHELL or wid <= WALL_LIFTER0:
                        if theta < 0.0:
                            theta = _wrap(lab_angle(c0, c1) - phi)
                        fr = -(F0 * c0 + F1 * c1) / math.sqrt(c0 * c0 + c1 * c1)
                        b = int(theta * bin_scale)
                        if b >= n_bins:
                            b = n_bins - 1
                        wr_f[e_w, WR_FR] = fr
                        wr_i[e_w, WI_BIN] = b
                    if n_ord > 0:
                        pi_ = 1 if ph == PH_SUSTAINED else 0
                        wr_i[e_w, WI_PH] = pi_
                        if wid == WALL_SHELL:
                            rc = math.sqrt(c0 * c0 + c1 * c1)
                            sa = c0 / rc
                            ca = -c1 / rc
                            wr_f[e_w, WR_A] = ca * cphi + sa * sphi
                            wr_f[e_w, WR_B] = sa * cphi - ca * sphi
                            wr_f[e_w, WR_C] = fn
                            wr_f[e_w, WR_D] = pi_
                        elif wid <= WALL_LIFTER0:
                            wr_i[e_w, WI_K] = k
                            wr_f[e_w, WR_A] = fr_k
                            wr_f[e_w, WR_B] = ff_k
                            wr_f[e_w, WR_C] = (c1 + R * cf) * F0 - (c0 - R * sf) * F1
                        else:
                            if theta < 0.0:
                                theta = _wrap(lab_angle(c0, c1) - phi)
                            b = int(theta * bin_scale)
                            if b >= n_bins:
                                b = n_bins - 1
                            wr_i[e_w, WI_K] = b
                            wr_f[e_w, WR_C] = fn
                    e_w += 1
                else:
                    ovf += 1
        # -- wall contacts of ball i that ended this step: recorded for the events
        for so in range(w_old):
            wid = swid[so]
            found = False
            for s_ in range(hw_n[i]):
                if hw_id[s_, i] == wid:
                    found = True
                    break
            if found:
                continue
            if e_r < e_w1:
                er[e_r, 0] = i
                er[e_r, 1] = wid
                for f in range(N_EV):
                    erf[e_r, f] = sev[so, f]
                e_r += 1
            else:
                ovf += 1
        # -- half kick and checks of ball i
        im = 0.5 * dt * inv_mass[i]
        iI = 0.5 * dt * inv_inertia[i]
        for d in range(3):
            vel[i, d] += frc[i, d] * im
            angvel[i, d] += trq[i, d] * iI
        armb[i] = mass[i] * (pos[i, 0] * gy - pos[i, 1] * gx)
        rho2 = pos[i, 0] * pos[i, 0] + pos[i, 1] * pos[i, 1]
        bad = ERR_NONE
        if not (math.isfinite(rho2) and math.isfinite(vel[i, 0] + vel[i, 1] + vel[i, 2])):
            bad = ERR_NAN
        elif rho2 > R * R or (dims == 3 and (pos[i, 2] < 0.0 or pos[i, 2] > L)):
            bad = ERR_ESCAPED
        if bad != ERR_NONE and bad_c == ERR_NONE:
            bad_c = bad
            badi_c = i
    return e_w - e_w0, e_r - e_w0, ovf, bad_c, badi_c
