"""Wall geometry: each kernel answers "gap, normal and contact point" for one ball.

Lab frame: origin on the mill axis, x to the right, y up, z along the axis. A lab angle
``a`` is measured from the bottom (6 o'clock) counter-clockwise: the point at ``a`` on a
circle of radius R is ``(R sin a, -R cos a)``. The shell turns at ``omega > 0``
(counter-clockwise) and a mill-frame angle ``theta`` is at lab angle ``theta + omega t``.

``gap < 0`` is an overlap of ``-gap`` m. The normal ``(n0, n1, n2)`` is a unit vector from
the wall towards the ball centre; ``(c0, c1, c2)`` is the contact point on the wall.

Lifter ``k`` stands on the shell at mill-frame ``theta_k = offset + k 360 / count``; its
profile (``mill.lifters.profile``, :data:`PROFILES`) is

* ``rectangular``: a bar whose axis leaves the shell at ``angle`` to the local tangent
  (90 deg = radial; below 90 the top leans towards +theta, the direction of rotation);
  ``height`` is its radial height (axis length ``height / sin(angle)``) and ``thickness``
  its width across the axis;
* ``trapezoid``: radial, its top ``thickness`` wide at ``height``, its two faces at
  ``angle`` to the tangent (below 90 the lifter widens towards the shell);
* ``round``: a bar of diameter ``height`` touching the shell along the foot line.

The foot of a bar or trapezoid extends one thickness below the shell so that it leaves no
notch; ``top_r`` rounds the top edges of both. In 3D a lifter spans the whole length.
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


#: lifter profiles (``mill.lifters.profile``) and their kernel ids (``P[LIFT_PROFILE]``)
PROFILES = {"rectangular": 0, "round": 1, "trapezoid": 2}
PROFILE_RECTANGULAR, PROFILE_ROUND, PROFILE_TRAPEZOID = 0, 1, 2


@numba.njit(**njit_opts)
def lifter_gap(x, y, r, R, st, ct, cos_a, sin_a, height, thickness, profile, top_r):
    """Gap between a ball and lifter ``k`` in the frame where the lifter is at ``theta_k``.

    Every profile is a convex polygon grown by a disk (a Minkowski sum): the bar shrunk by
    ``top_r`` and rounded again by ``top_r``, a point grown by the bar's radius. So the gap
    is the distance to the shrunk polygon less the rounding radius, the normal that of
    the shrunk polygon, and the contact point the polygon's nearest point moved out along
    the normal by the rounding radius (closed forms, no iteration).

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
        Cosine and sine of ``angle_deg``: the rectangular bar's lean (the angle of its axis
        to the local tangent), the trapezoid's face angle to the tangent; not read for a
        round bar.
    height, thickness : float
        Radial height (a round bar's diameter) and width (the trapezoid's top width), m.
    profile : float
        :data:`PROFILES` id.
    top_r : float
        Radius of the rounded top edges, m (0: sharp).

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
    if profile == PROFILE_RECTANGULAR:
        a0 = cos_a * t0 + sin_a * ur0  # bar axis
        a1 = cos_a * t1 + sin_a * ur1
    else:  # round bars and trapezoids stand radially
        a0 = ur0
        a1 = ur1
    p0 = -a1  # across the bar
    p1 = a0
    d0 = x - b0
    d1 = y - b1
    if profile == PROFILE_ROUND:
        # a disk of diameter height touching the shell at the foot
        rb = 0.5 * height
        e0 = d0 - rb * a0
        e1 = d1 - rb * a1
        dist = math.sqrt(e0 * e0 + e1 * e1)
        if dist > 0.0:
            n0 = e0 / dist
            n1 = e1 / dist
        else:
            n0 = a0
            n1 = a1
        return dist - rb - r, n0, n1, b0 + rb * (a0 + n0), b1 + rb * (a1 + n1)
    s = d0 * a0 + d1 * a1
    q = d0 * p0 + d1 * p1
    if profile == PROFILE_TRAPEZOID:
        return _trapezoid_gap(
            s, q, r, b0, b1, a0, a1, p0, p1, cos_a, sin_a, height, thickness, top_r
        )
    # the rectangle shrunk by top_r: s in [-thickness, s_top], q in [-hw, hw]
    s_top = height / sin_a - top_r
    s_bot = -thickness
    hw = 0.5 * thickness - top_r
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
        return -depth - top_r - r, n0, n1, c0 + top_r * n0, c1 + top_r * n1
    c0 = b0 + sc * a0 + qc * p0
    c1 = b1 + sc * a1 + qc * p1
    e0 = x - c0
    e1 = y - c1
    dist = math.sqrt(e0 * e0 + e1 * e1)
    n0 = e0 / dist
    n1 = e1 / dist
    return dist - top_r - r, n0, n1, c0 + top_r * n0, c1 + top_r * n1


@numba.njit(**njit_opts)
def _trapezoid_gap(s, q, r, b0, b1, a0, a1, p0, p1, cos_a, sin_a, height, thickness, top_r):
    """:func:`lifter_gap` of a symmetric trapezoid: top ``thickness`` wide at radial
    ``height``, faces at ``angle`` to the tangent, the top edges rounded by ``top_r``.

    In the bar's frame (``s`` radial from the foot, ``q`` across, ``u = |q|``) the shrunk
    trapezoid has the top ``s = s_t`` for ``u <= w_t``, the face from ``(s_t, w_t)`` down
    to ``(s_b, w_b)`` with the outward normal ``(cos a, sin a)`` and the foot ``s = s_b``
    below the shell (never the way out of a ball inside)."""
    tan_half = (1.0 - cos_a) / sin_a  # tan(a / 2)
    s_t = height - top_r
    s_b = -thickness
    w_t = 0.5 * thickness - top_r * tan_half
    face_len = (s_t - s_b) / sin_a
    w_b = w_t + face_len * cos_a
    u = abs(q)
    sg = 1.0 if q >= 0.0 else -1.0
    f_top = s - s_t
    f_face = cos_a * (s - s_t) + sin_a * (u - w_t)
    if f_top <= 0.0 and f_face <= 0.0 and s >= s_b:
        # inside: out through the nearer of the top and the face
        if f_top >= f_face:
            ns, nu, f = 1.0, 0.0, f_top
        else:
            ns, nu, f = cos_a, sin_a, f_face
        cs = s - f * ns
        cu = u - f * nu
        dist = f
    else:
        # the nearest of the top, the face and the foot (segments)
        cs, cu = s_t, min(max(u, 0.0), w_t)
        es, eu = s - cs, u - cu
        dist2 = es * es + eu * eu
        v = min(max(-(s - s_t) * sin_a + (u - w_t) * cos_a, 0.0), face_len)
        fs, fu = s_t - v * sin_a, w_t + v * cos_a
        es, eu = s - fs, u - fu
        d2 = es * es + eu * eu
        if d2 < dist2:
            cs, cu, dist2 = fs, fu, d2
        fs, fu = s_b, min(max(u, 0.0), w_b)
        es, eu = s - fs, u - fu
        d2 = es * es + eu * eu
        if d2 < dist2:
            cs, cu, dist2 = fs, fu, d2
        dist = math.sqrt(dist2)
        ns = (s - cs) / dist
        nu = (u - cu) / dist
    n0 = ns * a0 + sg * nu * p0
    n1 = ns * a1 + sg * nu * p1
    c0 = b0 + cs * a0 + sg * cu * p0 + top_r * n0
    c1 = b1 + cs * a1 + sg * cu * p1 + top_r * n1
    return dist - top_r - r, n0, n1, c0, c1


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
