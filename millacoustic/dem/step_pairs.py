"""The pair pass of the DEM time step (:mod:`.step`): the ball pairs of an index range of
lower balls, their contact forces and pair history, for the serial driver (forces straight
onto both balls) and for one thread's range (forces into the pair buffer)."""

from __future__ import annotations

import math

import numba
import numpy as np

from .._numba import njit_opts
from . import step_layout as L
from .contact import model_force
from .rolling import cdt_torque


@numba.njit(**njit_opts)
def pair_pass(lo, hi, balls, pairs, hp, P, IP, pk, model, direct):
    """The ball pairs ``(i, j)``, ``j > i``, of the lower balls ``i = lo .. hi - 1``: their
    forces, and ``i``'s pair slots rewritten in place; returns the slots that overflowed.

    ``direct`` (a literal): add each pair's force and torques to both balls' ``frc`` and
    ``trq`` (the serial driver: ``j`` is handled by this call too); otherwise write them to
    ``pf[q]`` and ``pc[q]`` (1: in contact) of list entry ``q`` and touch no other ball
    (the threads: :func:`~.step_walls.wall_pass` adds them up). ``model``: the contact
    model, a literal.
    Other arguments (``balls``, ``pairs``, ``hp``: groups of arrays) as :func:`~.step.advance`.
    """
    pos, vel, angvel, frc, trq, radius, mass, inv_mass, inv_inertia = balls
    hp_id, hp_xi, hp_n = hp
    nbr_start, nbr_list, rv_start, rv_list, pf, pc = pairs

    dt = P[L.DT]
    history = IP[L.HISTORY] > 0
    SP = hp_id.shape[0]
    sid = np.empty(SP, np.int64)  # the ball's pair slots before this step (see the module)
    sxi = np.empty((SP, 3))
    mu = P[L.MU]
    pc0, pc1, pc2, pc3 = P[L.PC0], P[L.PC1], P[L.PC2], P[L.PC3]
    mu_roll = P[L.MU_ROLL]
    clamp = P[L.CLAMP] > 0.5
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
        mi = pk[i, L.PK_M]
        for q in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_list[q]
            d0 = xi_ - pk[j, L.PK_X]  # the partner's data from its one packed row
            d1 = yi_ - pk[j, L.PK_X + 1]
            d2 = zi_ - pk[j, L.PK_X + 2]
            dist2 = d0 * d0 + d1 * d1 + d2 * d2
            rs = ri + pk[j, L.PK_R]
            if dist2 >= rs * rs:
                if not direct:
                    pc[q] = 0
                continue
            dist = math.sqrt(dist2)
            n0 = d0 / dist
            n1 = d1 / dist
            n2 = d2 / dist
            rj = pk[j, L.PK_R]
            # contact-point velocities: v + w x (-r_i n) for i, v + w x (r_j n) for j
            wi0, wi1, wi2 = angvel[i, 0], angvel[i, 1], angvel[i, 2]
            wj0, wj1, wj2 = pk[j, L.PK_W], pk[j, L.PK_W + 1], pk[j, L.PK_W + 2]
            a0 = ri * wi0 + rj * wj0
            a1 = ri * wi1 + rj * wj1
            a2 = ri * wi2 + rj * wj2
            v0 = vel[i, 0] - pk[j, L.PK_V] - (a1 * n2 - a2 * n1)
            v1 = vel[i, 1] - pk[j, L.PK_V + 1] - (a2 * n0 - a0 * n2)
            v2 = vel[i, 2] - pk[j, L.PK_V + 2] - (a0 * n1 - a1 * n0)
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
            mj = pk[j, L.PK_M]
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
            c0 = n1 * f2 - n2 * f1
            c1 = n2 * f0 - n0 * f2
            c2 = n0 * f1 - n1 * f0
            m0 = m1 = m2 = 0.0
            if mu_roll > 0.0:
                m0, m1, m2 = cdt_torque(
                    wi0 - wj0, wi1 - wj1, wi2 - wj2, n0, n1, n2, fn, mu_roll, ri * rj / rs
                )
            if direct:
                frc[i, 0] += F0
                frc[i, 1] += F1
                frc[i, 2] += F2
                frc[j, 0] -= F0
                frc[j, 1] -= F1
                frc[j, 2] -= F2
                trq[i, 0] -= ri * c0
                trq[i, 1] -= ri * c1
                trq[i, 2] -= ri * c2
                trq[j, 0] -= rj * c0
                trq[j, 1] -= rj * c1
                trq[j, 2] -= rj * c2
                if mu_roll > 0.0:
                    trq[i, 0] += m0
                    trq[i, 1] += m1
                    trq[i, 2] += m2
                    trq[j, 0] -= m0
                    trq[j, 1] -= m1
                    trq[j, 2] -= m2
            else:
                pc[q] = 1
                pf[q, L.PF_F] = F0
                pf[q, L.PF_F + 1] = F1
                pf[q, L.PF_F + 2] = F2
                pf[q, L.PF_C] = c0
                pf[q, L.PF_C + 1] = c1
                pf[q, L.PF_C + 2] = c2
                pf[q, L.PF_M] = m0
                pf[q, L.PF_M + 1] = m1
                pf[q, L.PF_M + 2] = m2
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
