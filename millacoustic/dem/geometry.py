"""Wall geometry: each kernel answers "gap, normal and contact point" for one ball.

Lab frame: origin on the mill axis, x to the right, y up, z along the axis. A lab angle
``a`` is measured from the bottom (6 o'clock) counter-clockwise: the point at ``a`` on a
circle of radius R is ``(R sin a, -R cos a)``. The shell turns at ``omega > 0``
(counter-clockwise) and a mill-frame angle ``theta`` is at lab angle ``theta + omega t``.

``gap < 0`` is an overlap of ``-gap`` m. The normal ``(n0, n1, n2)`` is a unit vector from
the wall towards the ball centre; ``(c0, c1, c2)`` is the contact point on the wall.

Lifter ``k`` is a rectangular bar whose foot is centred on the shell at mill-frame
``theta_k = offset + k 360 / count``. Its axis leaves the shell at ``angle`` to the local
tangent (90 deg = radial; below 90 the top leans towards +theta, the direction of
rotation); ``height`` is its radial height (axis length ``height / sin(angle)``) and
``thickness`` its width across the axis. The foot extends one thickness below the shell
so that a tilted bar leaves no notch. In 3D the bar spans the whole length.
"""

from __future__ import annotations

import math

import numba

from .._numba import njit_opts


@numba.njit(**njit_opts)
def lab_angle(x, y):
    """Lab angle in rad, in (-pi, pi], of the point (x, y) (0 at the bottom, CCW)."""
    return math.atan2(x, -y)


@numba.njit(**njit_opts)
def shell_gap(x, y, r, R):
    """Gap between a ball (centre x, y; radius r) and the inside of the shell of radius R.

    Returns
    -------
    gap, n0, n1, c0, c1 : float
        Gap in m; in-plane inward normal; contact point on the shell (m).
    """
    rho = math.sqrt(x * x + y * y)
    if rho > 0.0:
        e0 = x / rho
        e1 = y / rho
    else:
        e0 = 0.0
        e1 = -1.0
    return R - rho - r, -e0, -e1, R * e0, R * e1


@numba.njit(**njit_opts)
def lifter_gap(x, y, r, R, st, ct, cos_a, sin_a, height, thickness):
    """Gap between a ball and lifter bar ``k`` in the frame where the bar is at ``theta_k``.

    Parameters
    ----------
    x, y : float
        Ball centre in the mill frame (m).
    r : float
        Ball radius (m).
    R : float
        Shell radius (m).
    st, ct : float
        Sine and cosine of the mill-frame angle of the lifter foot.
    cos_a, sin_a : float
        Cosine and sine of the face angle to the tangent.
    height, thickness : float
        Radial height and width of the bar (m).

    Returns
    -------
    gap, n0, n1, c0, c1 : float
        Gap (m), normal (towards the ball), contact point (m), in the same frame as x, y.
    """
    # foot centre, inward radial unit, tangent (towards +theta)
    b0 = R * st
    b1 = -R * ct
    ur0 = -st
    ur1 = ct
    t0 = ct
    t1 = st
    a0 = cos_a * t0 + sin_a * ur0  # bar axis
    a1 = cos_a * t1 + sin_a * ur1
    p0 = -a1  # across the bar
    p1 = a0
    d0 = x - b0
    d1 = y - b1
    s = d0 * a0 + d1 * a1
    q = d0 * p0 + d1 * p1
    s_top = height / sin_a
    s_bot = -thickness
    hw = 0.5 * thickness
    sc = min(max(s, s_bot), s_top)
    qc = min(max(q, -hw), hw)
    if sc == s and qc == q:
        # centre inside the bar: push out through the nearest of top and sides
        dtop = s_top - s
        dp = hw - q
        dm = q + hw
        if dtop <= dp and dtop <= dm:
            n0, n1, depth = a0, a1, dtop
            c0 = b0 + s_top * a0 + q * p0
            c1 = b1 + s_top * a1 + q * p1
        elif dp <= dm:
            n0, n1, depth = p0, p1, dp
            c0 = b0 + s * a0 + hw * p0
            c1 = b1 + s * a1 + hw * p1
        else:
            n0, n1, depth = -p0, -p1, dm
            c0 = b0 + s * a0 - hw * p0
            c1 = b1 + s * a1 - hw * p1
        return -depth - r, n0, n1, c0, c1
    c0 = b0 + sc * a0 + qc * p0
    c1 = b1 + sc * a1 + qc * p1
    e0 = x - c0
    e1 = y - c1
    dist = math.sqrt(e0 * e0 + e1 * e1)
    return dist - r, e0 / dist, e1 / dist, c0, c1


@numba.njit(**njit_opts)
def end_wall_gap(z, r, length, which):
    """Gap to the end wall at z = 0 (``which = 0``) or z = length (``which = 1``).

    Returns
    -------
    gap, n2, c2 : float
        Gap (m), axial component of the normal, axial coordinate of the contact point.
    """
    if which == 0:
        return z - r, 1.0, 0.0
    return length - z - r, -1.0, length
