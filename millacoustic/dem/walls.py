"""The walls a ball touches: one routine for the serial and the threaded time step.

:func:`find_walls` lists the shell, lifter and end-wall contacts of one ball into a small
scratch buffer, as both :func:`~.step.advance` and :func:`~.step_par_chunks.chunk_balls`
need them before they compute the wall forces; both kernels thus do the same arithmetic
in the same order, and their results stay bit-identical.
"""

from __future__ import annotations

import math

import numba

from .._numba import njit_opts
from .geometry import end_wall_gap, lab_angle, lifter_gap, shell_gap

# wall ids (negative partner ids of the history slots)
WALL_SHELL, WALL_END0, WALL_END1, WALL_LIFTER0 = -1, -2, -3, -10
#: rows of the wall-contact scratch buffer (a ball touches the shell, at most three
#: lifters and two end walls)
WB = 16
# columns of a scratch row: gap, normal (3), contact point (3)
WB_GAP, WB_N, WB_C = 0, 1, 4
N_WB = 7


@numba.njit(**njit_opts)
def find_walls(
    xi_,
    yi_,
    zi_,
    ri,
    R,
    L,
    dims,
    n_lift,
    reach,
    pitch,
    lift_off,
    lift_reach,
    cphi,
    sphi,
    lift_sc,
    lift_cos,
    lift_sin,
    lift_h,
    lift_w,
    wb,
    wid_b,
):
    """The wall contacts of a ball at ``(xi_, yi_, zi_)`` of radius ``ri``.

    Parameters
    ----------
    xi_, yi_, zi_, ri : float
        Lab-frame centre and radius of the ball, m.
    R, L : float
        Shell radius and mill length, m.
    dims, n_lift : int
        2 or 3; number of lifters.
    reach, pitch, lift_off, lift_reach : float
        Radius inside which no ball touches a lifter (m), lifter pitch, offset of the
        first lifter and angular half-width of a lifter's reach (rad).
    cphi, sphi : float
        Cosine and sine of the mill's rotation angle.
    lift_sc : (n_lift, 2) float64 array
        Sine and cosine of each lifter's mill-frame angle.
    lift_cos, lift_sin, lift_h, lift_w : float
        Lifter face angle's cosine and sine, height and half-width (m).
    wb : (WB, N_WB) float64 array; wid_b : (WB,) int64 array
        Out: per contact the gap (m, negative), the unit normal (lab frame, from the wall
        to the ball), the contact point (m), and the wall id.

    Returns
    -------
    int
        The number of contacts written.
    """
    nw = 0
    # -- shell (the gap first, as in shell_gap: the normal only for the few balls in contact)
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
                xm, ym, ri, R, lift_sc[k, 0], lift_sc[k, 1], lift_cos, lift_sin, lift_h, lift_w
            )
            if gap < 0.0 and nw < WB:
                wb[nw, 0] = gap
                wb[nw, 1] = m0 * cphi - m1 * sphi
                wb[nw, 2] = m0 * sphi + m1 * cphi
                wb[nw, 3] = 0.0
                wb[nw, 4] = e0 * cphi - e1 * sphi
                wb[nw, 5] = e0 * sphi + e1 * cphi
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
    return nw
