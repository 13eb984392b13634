"""The wall pass of the DEM time step (:mod:`.step`): per ball of an index range, its pair
forces from the pair buffer (threads only), its wall contacts (shell, lifters, end walls:
forces, history, the running event record, the records of the load and exact-angle
channels), the half kick and the checks."""

from __future__ import annotations

import math

import numba
import numpy as np

from .._numba import njit_opts
from . import step_layout as L
from .contact import model_force
from .geometry import end_wall_gap, lab_angle, lifter_gap, shell_gap
from .rolling import cdt_torque


@numba.njit(**njit_opts)
def _wrap(a):
    """``a`` modulo 2 pi, in [0, 2 pi) (floor instead of fmod)."""
    return a - L.TWO_PI * math.floor(a / L.TWO_PI)


@numba.njit(**njit_opts)
def wall_pass(lo, hi, e_w0, tm, balls, lift_sc, pairs, hw, rec, armb, P, IP, model, direct):
    """Per ball ``i = lo .. hi - 1``: its pair forces (unless ``direct``), its wall
    contacts, the half kick and the checks; the wall slots rewritten in place.

    ``direct`` (a literal, as in :func:`pair_pass`): the pair forces are already on the
    balls; otherwise ``i``'s are added from the pair buffer ``pf``, ``pc`` in the order
    the direct pass adds them: the pairs ``(i', i)``, ``i' < i``, in ascending ``i'`` (the
    reverse list ``rv_list[rv_start[i]:rv_start[i + 1]]`` holds their entries ``q``), then
    its own pairs in list order. Each wall contact of a recorded step (``row >= 0``) is
    written to a record (``wr_f``, ``wr_i``), each ended wall contact with its event record
    to ``er``, ``erf`` (both from row ``e_w0``, at most ``REC_PER_BALL (hi - lo) + REC_PAD``
    rows), for :func:`apply_records`; ``armb[i]``: the ball's term of the torque arm.
    ``tm``: the step's record row, its time, the rotation angle ``phi`` and its cosine
    and sine; other arguments (``balls``, ``pairs``, ``hw``, ``rec``: groups of arrays) as
    :func:`~.step.advance`.

    Returns
    -------
    n_wall, n_ended, overflows, error, error_ball : int
        Wall-contact records and ended contacts written, history overflows, the first
        error (:data:`ERR_NONE` if none) and its ball.
    """
    row, t, phi, cphi, sphi = tm
    pos, vel, angvel, frc, trq, radius, mass, inv_mass, inv_inertia = balls
    nbr_start, nbr_list, rv_start, rv_list, pf, pc = pairs
    hw_id, hw_xi, hw_ev, hw_n = hw
    wr_f, wr_i, er, erf = rec

    dt = P[L.DT]
    R = P[L.RADIUS]
    length = P[L.LENGTH]
    om = P[L.OMEGA]
    dims = IP[L.DIMS]
    n_lift = IP[L.N_LIFT]
    n_bins = IP[L.N_BINS]
    n_ord = IP[L.N_ORD]
    coll_win = P[L.COLL_WIN]
    lift_cos, lift_sin = P[L.LIFT_COS], P[L.LIFT_SIN]
    pitch = L.TWO_PI / n_lift if n_lift > 0 else 0.0
    reach = R - P[L.LIFT_H] - 2.0 * P[L.LIFT_W]  # balls beyond rho > reach - r may touch a lifter
    SW = hw_id.shape[0]
    swid = np.empty(SW, np.int64)  # the ball's wall slots before this step (see the module)
    swxi = np.empty((SW, 3))
    sev = np.empty((SW, L.N_EV))
    gx, gy = P[L.GX], P[L.GY]
    mu = P[L.MU]
    wc0, wc1, wc2, wc3 = P[L.WC0], P[L.WC1], P[L.WC2], P[L.WC3]
    mu_roll = P[L.MU_ROLL]
    clamp = P[L.CLAMP] > 0.5
    bin_scale = n_bins / L.TWO_PI
    lift_reach = P[L.LIFT_REACH]
    lift_off = P[L.LIFT_OFFSET]
    ovf = 0
    e_w = e_w0
    e_w1 = e_w0 + L.REC_PER_BALL * (hi - lo) + L.REC_PAD
    e_r = e_w0
    bad_c = L.ERR_NONE
    badi_c = -1
    WB = 16
    wb = np.empty((WB, 7))  # wall contacts of the current ball: gap, normal, point
    wid_b = np.empty(WB, np.int64)
    for i in range(lo, hi):
        w_old = hw_n[i]
        for s_ in range(w_old):
            swid[s_] = hw_id[s_, i]
            swxi[s_, 0] = hw_xi[s_, i, 0]
            swxi[s_, 1] = hw_xi[s_, i, 1]
            swxi[s_, 2] = hw_xi[s_, i, 2]
            for f in range(L.N_EV):
                sev[s_, f] = hw_ev[i, s_, f]
        hw_n[i] = 0
        xi_ = pos[i, 0]
        yi_ = pos[i, 1]
        zi_ = pos[i, 2]
        ri = radius[i]
        mi = mass[i]
        if not direct:  # the pair forces from the buffer, in the direct pass's order
            # pairs (i', i), i' < i, in ascending i' (the direct pass adds these first)
            for r_ in range(rv_start[i], rv_start[i + 1]):
                q = rv_list[r_]
                if pc[q] == 0:
                    continue
                frc[i, 0] -= pf[q, L.PF_F]
                frc[i, 1] -= pf[q, L.PF_F + 1]
                frc[i, 2] -= pf[q, L.PF_F + 2]
                trq[i, 0] -= ri * pf[q, L.PF_C]
                trq[i, 1] -= ri * pf[q, L.PF_C + 1]
                trq[i, 2] -= ri * pf[q, L.PF_C + 2]
                if mu_roll > 0.0:
                    trq[i, 0] -= pf[q, L.PF_M]
                    trq[i, 1] -= pf[q, L.PF_M + 1]
                    trq[i, 2] -= pf[q, L.PF_M + 2]
            # own pairs (i, j), j > i, in list order
            for q in range(nbr_start[i], nbr_start[i + 1]):
                if pc[q] == 0:
                    continue
                frc[i, 0] += pf[q, L.PF_F]
                frc[i, 1] += pf[q, L.PF_F + 1]
                frc[i, 2] += pf[q, L.PF_F + 2]
                trq[i, 0] -= ri * pf[q, L.PF_C]
                trq[i, 1] -= ri * pf[q, L.PF_C + 1]
                trq[i, 2] -= ri * pf[q, L.PF_C + 2]
                if mu_roll > 0.0:
                    trq[i, 0] += pf[q, L.PF_M]
                    trq[i, 1] += pf[q, L.PF_M + 1]
                    trq[i, 2] += pf[q, L.PF_M + 2]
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
            wid_b[nw] = L.WALL_SHELL
            nw += 1
        # -- lifters near the ball's mill-frame angle
        if n_lift > 0 and xi_ * xi_ + yi_ * yi_ > (reach - ri) * (reach - ri):
            xm = xi_ * cphi + yi_ * sphi
            ym = -xi_ * sphi + yi_ * cphi
            th = lab_angle(xm, ym)
            u = (th - lift_off) / pitch
            k0 = int(math.floor(u + 0.5))
            k_lo, k_hi = (k0 - 1, k0 + 2) if n_lift > 3 else (0, n_lift)
            for kk in range(k_lo, k_hi):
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
                    P[L.LIFT_COS],
                    P[L.LIFT_SIN],
                    P[L.LIFT_H],
                    P[L.LIFT_W],
                    P[L.LIFT_PROFILE],
                    P[L.LIFT_TOP_R],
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
                        wid_b[nw] = L.WALL_LIFTER0 - k
                        nw += 1
        # -- end walls (3D)
        if dims == 3:
            for which in range(2):
                gap, n2, c2 = end_wall_gap(zi_, ri, length, which)
                if gap < 0.0:
                    wb[nw, 0] = gap
                    wb[nw, 1] = 0.0
                    wb[nw, 2] = 0.0
                    wb[nw, 3] = n2
                    wb[nw, 4] = xi_
                    wb[nw, 5] = yi_
                    wb[nw, 6] = c2
                    wid_b[nw] = L.WALL_END0 - which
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
            if wid <= L.WALL_LIFTER0:
                k = L.WALL_LIFTER0 - wid
                sf = lift_sc[k, 0] * cphi + lift_sc[k, 1] * sphi  # sin and cos of the
                cf = lift_sc[k, 1] * cphi - lift_sc[k, 0] * sphi  # foot's lab angle
                fr_k = -F0 * sf + F1 * cf  # force on the lifter . outward radial
                ff_k = -(lift_cos * fr_k + lift_sin * (-F0 * cf - F1 * sf))  # . face normal
            ph = L.PH_COMPRESS  # phase of this contact (a slot overflow counts as collision)
            sn = hw_n[i]
            if sn < SW:
                hw_id[sn, i] = wid
                hw_xi[sn, i, 0] = x0
                hw_xi[sn, i, 1] = x1
                hw_xi[sn, i, 2] = x2
                vn = -(v0 * n0 + v1 * n1 + v2 * n2)  # approach speed
                if so >= 0:
                    for f in range(L.N_EV):
                        hw_ev[i, sn, f] = sev[so, f]
                    # the collision ends when the rebound (vn <= 0) turns back to approach
                    ph = hw_ev[i, sn, L.EV_PHASE]
                    if ph == L.PH_COMPRESS and vn <= 0.0:
                        ph = L.PH_REBOUND
                    elif ph == L.PH_REBOUND and vn > 0.0:
                        ph = L.PH_SUSTAINED
                    # a ball pressed on slowly by the charge never rebounds: its
                    # collision ends after a window of about one contact time
                    if t - hw_ev[i, sn, L.EV_T_START] > coll_win * math.sqrt(mi):
                        ph = L.PH_SUSTAINED
                    hw_ev[i, sn, L.EV_PHASE] = ph
                else:
                    hw_ev[i, sn, L.EV_T_START] = t
                    hw_ev[i, sn, L.EV_IMPULSE] = 0.0
                    hw_ev[i, sn, L.EV_PEAK] = -1.0
                    hw_ev[i, sn, L.EV_VN0] = vn
                    hw_ev[i, sn, L.EV_PHASE] = L.PH_COMPRESS
                    hw_ev[i, sn, L.EV_C_IMP] = 0.0
                    hw_ev[i, sn, L.EV_C_TMOM] = 0.0
                    hw_ev[i, sn, L.EV_C_PEAK] = -1.0
                    hw_ev[i, sn, L.EV_LIFTER] = (
                        L.WALL_LIFTER0 - wid if wid <= L.WALL_LIFTER0 else -1
                    )
                    hw_ev[i, sn, L.EV_C_JR] = 0.0
                    hw_ev[i, sn, L.EV_C_JF] = 0.0
                hw_ev[i, sn, L.EV_T_LAST] = t
                hw_ev[i, sn, L.EV_IMPULSE] += fn * dt
                if fn > hw_ev[i, sn, L.EV_PEAK]:
                    theta = _wrap(lab_angle(c0, c1) - phi)
                    hw_ev[i, sn, L.EV_PEAK] = fn
                    hw_ev[i, sn, L.EV_T_PEAK] = t
                    hw_ev[i, sn, L.EV_THETA] = theta
                if ph != L.PH_SUSTAINED:
                    hw_ev[i, sn, L.EV_C_IMP] += fn * dt
                    hw_ev[i, sn, L.EV_C_TMOM] += fn * dt * t
                    hw_ev[i, sn, L.EV_C_END] = t
                    hw_ev[i, sn, L.EV_C_JR] += fr_k * dt
                    hw_ev[i, sn, L.EV_C_JF] += ff_k * dt
                    if fn > hw_ev[i, sn, L.EV_C_PEAK]:
                        if theta < 0.0:
                            theta = _wrap(lab_angle(c0, c1) - phi)
                        hw_ev[i, sn, L.EV_C_PEAK] = fn
                        hw_ev[i, sn, L.EV_C_THETA] = theta
                hw_n[i] = sn + 1
            else:
                ovf += 1  # slot overflow: no history for this contact
            if row >= 0:
                if e_w < e_w1:
                    wr_i[e_w, L.WI_WID] = wid
                    # resisting torque of the charge: (c x F_ball)_z
                    wr_f[e_w, L.WR_TQ] = c0 * F1 - c1 * F0
                    wr_i[e_w, L.WI_BIN] = -1
                    if wid == L.WALL_SHELL or wid <= L.WALL_LIFTER0:
                        if theta < 0.0:
                            theta = _wrap(lab_angle(c0, c1) - phi)
                        fr = -(F0 * c0 + F1 * c1) / math.sqrt(c0 * c0 + c1 * c1)
                        b = int(theta * bin_scale)
                        if b >= n_bins:
                            b = n_bins - 1
                        wr_f[e_w, L.WR_FR] = fr
                        wr_i[e_w, L.WI_BIN] = b
                    if n_ord > 0:
                        pi_ = 1 if ph == L.PH_SUSTAINED else 0
                        wr_i[e_w, L.WI_PH] = pi_
                        if wid == L.WALL_SHELL:
                            rc = math.sqrt(c0 * c0 + c1 * c1)
                            sa = c0 / rc
                            ca = -c1 / rc
                            wr_f[e_w, L.WR_A] = ca * cphi + sa * sphi
                            wr_f[e_w, L.WR_B] = sa * cphi - ca * sphi
                            wr_f[e_w, L.WR_C] = fn
                            wr_f[e_w, L.WR_D] = pi_
                        elif wid <= L.WALL_LIFTER0:
                            wr_i[e_w, L.WI_K] = k
                            wr_f[e_w, L.WR_A] = fr_k
                            wr_f[e_w, L.WR_B] = ff_k
                            wr_f[e_w, L.WR_C] = (c1 + R * cf) * F0 - (c0 - R * sf) * F1
                        else:
                            if theta < 0.0:
                                theta = _wrap(lab_angle(c0, c1) - phi)
                            b = int(theta * bin_scale)
                            if b >= n_bins:
                                b = n_bins - 1
                            wr_i[e_w, L.WI_K] = b
                            wr_f[e_w, L.WR_C] = fn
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
                for f in range(L.N_EV):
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
        bad = L.ERR_NONE
        if not (math.isfinite(rho2) and math.isfinite(vel[i, 0] + vel[i, 1] + vel[i, 2])):
            bad = L.ERR_NAN
        elif rho2 > R * R or (dims == 3 and (pos[i, 2] < 0.0 or pos[i, 2] > length)):
            bad = L.ERR_ESCAPED
        if bad != L.ERR_NONE and bad_c == L.ERR_NONE:
            bad_c = bad
            badi_c = i
    return e_w - e_w0, e_r - e_w0, ovf, bad_c, badi_c
