"""The time-step kernel: many velocity-Verlet steps of the whole charge in one call.

Integrator (per step of ``dt``): half kick ``v += dt/2 F/m``, ``w += dt/2 T/I``; drift
``x += dt v``; forces at the new positions with the half-step velocities (dashpots and
tangential springs use them); half kick. Walls rotate at ``omega``: the shell and lifters
are evaluated at the rotation angle ``omega t`` of the new time, and the wall velocity at a
contact point ``c`` is ``omega x c``.

Contact history lives in slot arrays, one buffer, rewritten in place: a ball's pair
slots (``hp_id[s, i]``, ``hp_xi[s, i, :]``, ``hp_n[i]`` of them used) hold the partner
``j > i`` (a pair's history is stored on its lower index) and the tangential spring; its
wall slots (``hw_id[s, i]``, ``hw_xi[s, i, :]``, ``hw_ev[i, s, :]``, ``hw_n[i]`` used) the
wall (:data:`WALL_SHELL`, :data:`WALL_END0`, :data:`WALL_END1`, ``WALL_LIFTER0 - k`` for
lifter ``k``), the spring and the running event record (first touch, last touch, impulse,
peak force, its time and mill-frame angle, approach speed, ...). Pair history is kept only
when friction is on (``mu > 0`` and ``k_t > 0``); wall slots are always kept because they
carry the events. A ball's slots are read and written only while that ball is handled
(here, and in the threaded kernel's pair pass for the pair slots and its ball pass for the
wall slots), so its old slots are first copied to a small scratch row and the new ones
written over them: against reading one buffer and writing another, half the memory
traffic (a charge of 2e5 balls: 25 % less time a step). The ids and springs are stored
slot-major, slot ``s`` of all balls side by side: the kernels walk the balls in order and
most hold 1-4 slots, so each slot is a dense stream in memory (ball-major, a ball's 24
slots took 768 bytes of which it used about 100, and a charge of 2e5 balls spent 15-25 %
more time a step); the event records, read only for wall contacts, are ball-major.
``C[C_CUR]`` (the current buffer, when there were two) is kept at 0.

Outputs are accumulated per load sample into the accumulator row that the caller gives
for each step: the radial force per mill-frame bin, the contact torque, the torque-arm
estimate and the number of steps, so that the caller can form box averages over each
sample interval. With ``IP[N_ORD] > 0`` the exact-angle channels are accumulated too, each
split by the phase of the contact (collision or sustained, :data:`PH_SUSTAINED`): the
circumferential Fourier coefficients ``sum f cos(n theta)``, ``sum f sin(n theta)``,
``n < IP[N_ORD]``, of the radial force on the shell proper at the exact mill-frame angle of
each contact: here each shell contact of a recorded step is only appended to a buffer
(``cb_r``, ``cb_f``: its row, ``exp(i theta)``, the force and its phase), and
:func:`~.orders.accumulate_orders` forms the sums after the call, vectorised over the
contacts of each sample; per lifter the radial and face-normal force at its foot and the
moment about the foot (``lift_acc``); and the outward axial force on the end walls per
theta bin (``end_acc``).

Speed: the whole step is in this one kernel, and no array is passed to a helper inside
the ball loop (each such call costs reference-count updates); the wall contacts of a ball
are first collected in a small scratch buffer and then handled inline. Helpers that take
only scalars (:func:`~.contact.contact_force`, the geometry kernels) are free. (The wall
search as one helper shared with the threaded kernel was tried and measured, interleaved on
one settled state of the 3D paper mill: a plain call made the step 25 % slower, numba's
``inline="always"`` 6-16 %; so :mod:`.step_par_chunks` repeats this code instead.)
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import literally

from .._numba import njit_opts
from .cells import build_neighbours
from .contact import model_force
from .geometry import end_wall_gap, lab_angle, lifter_gap, shell_gap
from .rolling import cdt_torque

# ---- indices into the float parameter vector P
K_N, K_T, ZETA_N, ZETA_T, MU, CLAMP = 0, 1, 2, 3, 4, 5
RADIUS, LENGTH, OMEGA, GX, GY, GZ, DT = 6, 7, 8, 9, 10, 11, 12
LIFT_H, LIFT_W, LIFT_COS, LIFT_SIN, LIFT_OFFSET = 13, 14, 15, 16, 17
SKIN, CELL, LIFT_REACH = 18, 19, 20
COLL_WIN = 21  # longest collision of a ball of unit mass, s / sqrt(kg) (see the events)
# contact-model coefficients (c0..c3 of contact.model_force) of ball pairs and of walls,
# and the rolling-resistance coefficient
PC0, PC1, PC2, PC3, WC0, WC1, WC2, WC3, MU_ROLL = 22, 23, 24, 25, 26, 27, 28, 29, 30
# the lifter profile (geometry.PROFILES) and the radius of its rounded top edges
LIFT_PROFILE, LIFT_TOP_R = 31, 32
N_P = 33
# ---- indices into the integer parameter vector IP
DIMS, N_LIFT, N_BINS, HISTORY, N_ORD = 0, 1, 2, 3, 4
MODEL = 5  # contact model id (contact.MODELS)
N_IP = 6
# ---- indices into the counter vector C (in/out)
C_EVENTS, C_REBUILDS, C_CUR, C_ERROR, C_ERR_STEP, C_ERR_BALL, C_NBR, C_OVERFLOW = range(8)
C_CONTACTS = 8  # shell contacts in the exact-angle buffer
N_C = 9
# columns of the packed per-ball rows (pk) the pair loop reads of a partner
PK_X, PK_R, PK_V, PK_W, PK_M = 0, 3, 4, 7, 10
N_PK = 12  # 96 bytes a row
# columns of the exact-angle contact buffer cb_f: cos, sin of the mill-frame theta, the
# radial force, 1 for a sustained contact (0 in its collision)
CB_COS, CB_SIN, CB_F, CB_SUST = 0, 1, 2, 3
N_CB = 4
# error codes
ERR_NONE, ERR_NAN, ERR_ESCAPED, ERR_NEIGHBOURS = 0, 1, 2, 3
# wall ids
WALL_SHELL, WALL_END0, WALL_END1, WALL_LIFTER0 = -1, -2, -3, -10
# event record fields (hist_ev last axis) and output event fields (ev_f columns)
EV_T_START, EV_T_LAST, EV_IMPULSE, EV_PEAK, EV_T_PEAK, EV_THETA, EV_VN0 = range(7)
# the collision part of an event (first touch until the rebound ends: the normal velocity,
# after turning from approach to separation, turns back to approach) and its phase
EV_PHASE, EV_C_IMP, EV_C_TMOM, EV_C_END, EV_C_PEAK, EV_C_THETA = range(7, 13)
# lifter contacts: the lifter's index (-1 for other walls) and the collision's impulse on
# it, radial and face-normal at its foot
EV_LIFTER, EV_C_JR, EV_C_JF = range(13, 16)
N_EV = 16
#: phases of a wall contact: compression, rebound, sustained (after the collision)
PH_COMPRESS, PH_REBOUND, PH_SUSTAINED = 0.0, 1.0, 2.0
# channels of the exact-angle recording: lift_acc columns
LF_RADIAL, LF_FACE, LF_MOMENT = 0, 1, 2
TWO_PI = 2.0 * math.pi


@numba.njit(**njit_opts)
def wall_kind(wid):
    """Event kind (1 shell, 2 lifter, 3 end wall) of a wall id."""
    if wid == WALL_SHELL:
        return 1
    if wid <= WALL_LIFTER0:
        return 2
    return 3


@numba.njit(**njit_opts)
def emit_event(ev_f, ev_i, C, rec, ball, wid, dt):
    """Append the ended wall contact of ``ball`` with wall ``wid`` to the event buffer
    (``ev_f``, ``ev_i`` from ``C[C_EVENTS]``), if there is room: its running record ``rec``
    (``N_EV``), the last touch and the collision's end made durations. (Called only for a
    contact that ended, so the array arguments cost nothing in the ball loop.)"""
    e = C[C_EVENTS]
    if e < ev_f.shape[0]:
        for q in range(N_EV):
            ev_f[e, q] = rec[q]
        ev_f[e, EV_T_LAST] = rec[EV_T_LAST] - rec[EV_T_START] + dt
        ev_f[e, EV_C_END] = rec[EV_C_END] - rec[EV_T_START] + dt
        ev_i[e, 0] = ball
        ev_i[e, 1] = wall_kind(wid)
        C[C_EVENTS] = e + 1


@numba.njit(**njit_opts)
def _wrap(a):
    """``a`` modulo 2 pi, in [0, 2 pi) (floor instead of fmod)."""
    return a - TWO_PI * math.floor(a / TWO_PI)


@numba.njit(**njit_opts)
def drift(lo, hi, pos, vel, angvel, frc, trq, radius, mass, inv_mass, inv_inertia, pos_ref, P, pk):
    """Half kick and drift of balls ``lo .. hi - 1``, gravity as their new force, their
    packed rows ``pk``; has one moved more than skin / 2 since the last neighbour build?
    (The serial kernel calls it once a step for all balls, the threaded one per chunk.)"""
    dt = P[DT]
    gx, gy, gz = P[GX], P[GY], P[GZ]
    rebuild_lim = 0.25 * P[SKIN] * P[SKIN]  # as in needs_rebuild
    mv = False
    for i in range(lo, hi):
        im = 0.5 * dt * inv_mass[i]
        iI = 0.5 * dt * inv_inertia[i]
        for d in range(3):
            vel[i, d] += frc[i, d] * im
            angvel[i, d] += trq[i, d] * iI
            pos[i, d] += dt * vel[i, d]
            trq[i, d] = 0.0  # forces of the new positions start from gravity
        frc[i, 0] = mass[i] * gx
        frc[i, 1] = mass[i] * gy
        frc[i, 2] = mass[i] * gz
        # what the pair loop reads of a partner, in one row
        pk[i, PK_X] = pos[i, 0]
        pk[i, PK_X + 1] = pos[i, 1]
        pk[i, PK_X + 2] = pos[i, 2]
        pk[i, PK_R] = radius[i]
        pk[i, PK_V] = vel[i, 0]
        pk[i, PK_V + 1] = vel[i, 1]
        pk[i, PK_V + 2] = vel[i, 2]
        pk[i, PK_W] = angvel[i, 0]
        pk[i, PK_W + 1] = angvel[i, 1]
        pk[i, PK_W + 2] = angvel[i, 2]
        pk[i, PK_M] = mass[i]
        e0 = pos[i, 0] - pos_ref[i, 0]
        e1 = pos[i, 1] - pos_ref[i, 1]
        e2 = pos[i, 2] - pos_ref[i, 2]
        mv |= e0 * e0 + e1 * e1 + e2 * e2 > rebuild_lim
    return mv


@numba.njit(**njit_opts)
def advance(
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
    model,
):
    """Advance the charge by up to ``n_steps`` steps (a wrapper-free kernel; see the module).

    Parameters
    ----------
    pos, vel, angvel, frc, trq : (n, 3) float64 arrays
        State, updated in place: position (m), velocity (m/s), angular velocity (rad/s),
        and the force (N) and torque (N m) of the last step.
    radius, mass, inv_mass, inv_inertia : (n,) float64 arrays
        Radius (m), mass (kg), 1 / mass, 1 / moment of inertia.
    lift_sc : (n_lifters, 2) float64 array
        Sine and cosine of each lifter's mill-frame angle.
    pos_ref : (n, 3) float64 array
        Positions at the last neighbour-list build.
    nbr_start, nbr_list : int64 arrays
        Half neighbour list (:func:`~.cells.build_neighbours`).
    hp_id, hp_xi, hp_n : (SP, n) int64, (SP, n, 3) float64, (n,) int64 arrays
        Pair history: partner ids, tangential springs, slots used (see the module).
    hw_id, hw_xi, hw_ev, hw_n : (SW, n) int64, (SW, n, 3), (n, SW, N_EV) float64, (n,) int64
        Wall history: wall ids, tangential springs, event records, slots used.
    P, IP : float64 and int64 arrays
        Parameters (indices at the top of this module).
    C : int64 array
        Counters (in/out).
    g0 : int
        Steps done before this call; step ``g`` ends at time ``g dt``.
    n_steps : int
        Steps to do.
    rows : (n_steps,) int64 array, or empty
        Accumulator row of each step (-1: not recorded); empty: nothing recorded.
    load_acc : (n_rows, n_bins) float64; tq_acc, arm_acc : (n_rows,) float64; cnt : (n_rows,) int64
        Accumulators (sums over the steps of each sample).
    ev_f : (cap, N_EV) float64; ev_i : (cap, 2) int64
        Finished events (t_start, duration, impulse, peak, t_peak, theta, vn0, phase,
        collision impulse, its first moment in time, collision duration, collision peak
        force and its theta) and (ball, kind), appended from ``C[C_EVENTS]``.
    cb_r : (cap_c,) int64; cb_f : (cap_c, N_CB) float64
        Shell contacts of the recorded steps (row; cos and sin of theta, radial force,
        sustained flag), appended from ``C[C_CONTACTS]`` when ``IP[N_ORD] > 0``.
    lift_acc : (n_rows, 2, n_lifters, 3) float64
        ``[row, phase, k, :]``: radial (outward) and face-normal force on lifter ``k`` and
        the moment about its foot centre (:data:`LF_RADIAL`, :data:`LF_FACE`, :data:`LF_MOMENT`).
    end_acc : (n_rows, 2, n_bins) float64
        ``[row, phase, bin]``: outward axial force on the end walls per theta bin.
    pk : (n, N_PK) float64
        Scratch: each ball's position, radius, velocity, angular velocity and mass in one
        row (:data:`PK_X`, ...), written in the drift loop: the pair loop reads a partner's
        data from one or two cache lines instead of five arrays.
    model : int
        The contact model (``IP[MODEL]``, :data:`~.contact.MODELS`), a compile-time constant:
        the kernel is compiled once per model (``numba.literally``), so the linear springs
        do not pay for the branch to Hertz-Mindlin (14-20 % of the step when it was a
        run-time branch).

    Returns
    -------
    int
        Steps done: ``n_steps``, fewer when the event buffer is nearly full or on an error
        (``C[C_ERROR]``, ``C[C_ERR_STEP]``, ``C[C_ERR_BALL]``).
    """
    n = pos.shape[0]
    dt = P[DT]
    R = P[RADIUS]
    L = P[LENGTH]
    om = P[OMEGA]
    dims = IP[DIMS]
    n_lift = IP[N_LIFT]
    n_bins = IP[N_BINS]
    history = IP[HISTORY] > 0
    n_ord = IP[N_ORD]
    coll_win = P[COLL_WIN]
    lift_cos, lift_sin = P[LIFT_COS], P[LIFT_SIN]
    pitch = TWO_PI / n_lift if n_lift > 0 else 0.0
    reach = R - P[LIFT_H] - 2.0 * P[LIFT_W]  # balls beyond rho > reach - r may touch a lifter
    SP = hp_id.shape[0]
    SW = hw_id.shape[0]
    cap = ev_f.shape[0]
    gx, gy = P[GX], P[GY]  # the torque arm (gravity itself is set in drift)
    mu = P[MU]
    literally(model)  # one compiled kernel per contact model
    pc0, pc1, pc2, pc3 = P[PC0], P[PC1], P[PC2], P[PC3]
    wc0, wc1, wc2, wc3 = P[WC0], P[WC1], P[WC2], P[WC3]
    mu_roll = P[MU_ROLL]
    clamp = P[CLAMP] > 0.5
    bin_scale = n_bins / TWO_PI
    lift_reach = P[LIFT_REACH]
    lift_off = P[LIFT_OFFSET]
    WB = 16
    wb = np.empty((WB, 7))  # wall contacts of the current ball: gap, normal, point
    wid_b = np.empty(WB, np.int64)
    # the current ball's history as it was before this step: its slots are rewritten in
    # place (each ball's slots are read and written only while that ball is handled)
    sid = np.empty(SP, np.int64)
    sxi = np.empty((SP, 3))
    swid = np.empty(SW, np.int64)
    swxi = np.empty((SW, 3))
    sev = np.empty((SW, N_EV))
    for step in range(n_steps):
        g = g0 + step + 1
        t = g * dt
        phi = om * t
        cphi = math.cos(phi)
        sphi = math.sin(phi)
        row = rows[step] if rows.shape[0] > 0 else -1
        # ---- half kick and drift; has some ball moved more than skin / 2 since the build?
        moved = drift(
            0, n, pos, vel, angvel, frc, trq, radius, mass, inv_mass, inv_inertia, pos_ref, P, pk
        )
        if moved:
            m = build_neighbours(pos, radius, R, L, dims, P[CELL], P[SKIN], nbr_start, nbr_list)
            C[C_REBUILDS] += 1
            C[C_NBR] = m
            if m < 0:
                C[C_ERROR] = ERR_NEIGHBOURS
                C[C_ERR_STEP] = g
                C[C_ERR_BALL] = -m
                return step
            pos_ref[:, :] = pos
        # ---- forces (gravity set in the drift loop above)
        for i in range(n):
            m_old = hp_n[i]
            for s_ in range(m_old):
                sid[s_] = hp_id[s_, i]
                sxi[s_, 0] = hp_xi[s_, i, 0]
                sxi[s_, 1] = hp_xi[s_, i, 1]
                sxi[s_, 2] = hp_xi[s_, i, 2]
            w_old = hw_n[i]
            for s_ in range(w_old):
                swid[s_] = hw_id[s_, i]
                swxi[s_, 0] = hw_xi[s_, i, 0]
                swxi[s_, 1] = hw_xi[s_, i, 1]
                swxi[s_, 2] = hw_xi[s_, i, 2]
                for f in range(N_EV):
                    sev[s_, f] = hw_ev[i, s_, f]
            hp_n[i] = 0
            hw_n[i] = 0
            xi_ = pos[i, 0]
            yi_ = pos[i, 1]
            zi_ = pos[i, 2]
            ri = radius[i]
            mi = mass[i]
            nw = 0  # wall contacts of ball i found so far
            # -- ball pairs (j > i)
            for q in range(nbr_start[i], nbr_start[i + 1]):
                j = nbr_list[q]
                d0 = xi_ - pk[j, PK_X]  # the partner's data from its one packed row
                d1 = yi_ - pk[j, PK_X + 1]
                d2 = zi_ - pk[j, PK_X + 2]
                dist2 = d0 * d0 + d1 * d1 + d2 * d2
                rs = ri + pk[j, PK_R]
                if dist2 >= rs * rs:
                    continue
                dist = math.sqrt(dist2)
                n0 = d0 / dist
                n1 = d1 / dist
                n2 = d2 / dist
                rj = pk[j, PK_R]
                # contact-point velocities: v + w x (-r_i n) for i, v + w x (r_j n) for j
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
                F0 = fn * n0 + f0
                F1 = fn * n1 + f1
                F2 = fn * n2 + f2
                frc[i, 0] += F0
                frc[i, 1] += F1
                frc[i, 2] += F2
                frc[j, 0] -= F0
                frc[j, 1] -= F1
                frc[j, 2] -= F2
                c0 = n1 * f2 - n2 * f1
                c1 = n2 * f0 - n0 * f2
                c2 = n0 * f1 - n1 * f0
                trq[i, 0] -= ri * c0
                trq[i, 1] -= ri * c1
                trq[i, 2] -= ri * c2
                trq[j, 0] -= rj * c0
                trq[j, 1] -= rj * c1
                trq[j, 2] -= rj * c2
                if mu_roll > 0.0:
                    m0, m1, m2 = cdt_torque(
                        wi0 - wj0, wi1 - wj1, wi2 - wj2, n0, n1, n2, fn, mu_roll, ri * rj / rs
                    )
                    trq[i, 0] += m0
                    trq[i, 1] += m1
                    trq[i, 2] += m2
                    trq[j, 0] -= m0
                    trq[j, 1] -= m1
                    trq[j, 2] -= m2
                if history:
                    sn = hp_n[i]
                    if sn < SP:
                        hp_id[sn, i] = j
                        hp_xi[sn, i, 0] = x0
                        hp_xi[sn, i, 1] = x1
                        hp_xi[sn, i, 2] = x2
                        hp_n[i] = sn + 1
                    else:
                        C[C_OVERFLOW] += 1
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
                    C[C_OVERFLOW] += 1  # slot overflow: no history for this contact
                if row >= 0:
                    # resisting torque of the charge: (c x F_ball)_z
                    tq_acc[row] += c0 * F1 - c1 * F0
                    if wid == WALL_SHELL or wid <= WALL_LIFTER0:  # load: shell and lifters
                        if theta < 0.0:
                            theta = _wrap(lab_angle(c0, c1) - phi)
                        fr = -(F0 * c0 + F1 * c1) / math.sqrt(c0 * c0 + c1 * c1)
                        b = int(theta * bin_scale)
                        if b >= n_bins:
                            b = n_bins - 1
                        load_acc[row, b] += fr
                    if n_ord > 0:
                        pi_ = 1 if ph == PH_SUSTAINED else 0
                        if wid == WALL_SHELL:
                            # exp(i theta) of the contact point, theta = lab angle - phi
                            rc = math.sqrt(c0 * c0 + c1 * c1)
                            sa = c0 / rc
                            ca = -c1 / rc
                            e = C[C_CONTACTS]
                            cb_r[e] = row
                            cb_f[e, CB_COS] = ca * cphi + sa * sphi
                            cb_f[e, CB_SIN] = sa * cphi - ca * sphi
                            cb_f[e, CB_F] = fn
                            cb_f[e, CB_SUST] = pi_
                            C[C_CONTACTS] = e + 1
                        elif wid <= WALL_LIFTER0:
                            lift_acc[row, pi_, k, LF_RADIAL] += fr_k
                            lift_acc[row, pi_, k, LF_FACE] += ff_k
                            lift_acc[row, pi_, k, LF_MOMENT] += (c1 + R * cf) * F0 - (
                                c0 - R * sf
                            ) * F1
                        else:
                            if theta < 0.0:
                                theta = _wrap(lab_angle(c0, c1) - phi)
                            b = int(theta * bin_scale)
                            if b >= n_bins:
                                b = n_bins - 1
                            end_acc[row, pi_, b] += fn
            # -- wall contacts of ball i that ended this step become events
            for so in range(w_old):
                wid = swid[so]
                found = False
                for s_ in range(hw_n[i]):
                    if hw_id[s_, i] == wid:
                        found = True
                        break
                if not found:
                    emit_event(ev_f, ev_i, C, sev[so], i, wid, dt)
        # ---- half kick, checks, torque arm
        arm = 0.0
        for i in range(n):
            im = 0.5 * dt * inv_mass[i]
            iI = 0.5 * dt * inv_inertia[i]
            for d in range(3):
                vel[i, d] += frc[i, d] * im
                angvel[i, d] += trq[i, d] * iI
            arm -= mass[i] * (pos[i, 0] * gy - pos[i, 1] * gx)
            rho2 = pos[i, 0] * pos[i, 0] + pos[i, 1] * pos[i, 1]
            bad = ERR_NONE
            if not (math.isfinite(rho2) and math.isfinite(vel[i, 0] + vel[i, 1] + vel[i, 2])):
                bad = ERR_NAN
            elif rho2 > R * R or (dims == 3 and (pos[i, 2] < 0.0 or pos[i, 2] > L)):
                bad = ERR_ESCAPED
            if bad != ERR_NONE:
                C[C_ERROR] = bad
                C[C_ERR_STEP] = g
                C[C_ERR_BALL] = i
                return step + 1
        if row >= 0:
            arm_acc[row] += arm
            cnt[row] += 1
        if C[C_EVENTS] > cap - 4 * n - 16:
            return step + 1
        if n_ord > 0 and row >= 0 and C[C_CONTACTS] > cb_r.shape[0] - n:
            return step + 1  # the contact buffer is nearly full
    return n_steps
