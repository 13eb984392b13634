"""Rolling resistance: the constant directional torque model (LIGGGHTS
``rolling_friction cdt``; Zhou et al. 1999, Ai et al. 2011 model A).

A torque of constant magnitude ``mu_r R* |f_n|`` opposes the relative rolling of the two
surfaces: ``M = -mu_r R* |f_n| w_r / |w_r|`` on the ball, with ``w_r`` the relative
angular velocity ``w_ball - w_partner`` less its component along the normal (torsion is
not resisted). A ball rolling on a flat wall decelerates at ``5/7 mu_r g`` and stops
after ``7 v0^2 / (10 mu_r g)``. Off (``mu_r = 0``) by default.
"""

from __future__ import annotations

import math

import numba

from .._numba import njit_opts


@numba.njit(**njit_opts)
def cdt_torque(w0, w1, w2, n0, n1, n2, fn, mu_r, r_eff):
    """Rolling-resistance torque (N m) on the ball for the relative angular velocity
    ``(w0, w1, w2)`` (rad/s), unit normal ``n``, normal force ``fn`` (N), coefficient
    ``mu_r`` and effective radius ``r_eff`` (m)."""
    wn = w0 * n0 + w1 * n1 + w2 * n2
    r0 = w0 - wn * n0
    r1 = w1 - wn * n1
    r2 = w2 - wn * n2
    m2 = r0 * r0 + r1 * r1 + r2 * r2
    if m2 <= 0.0:
        return 0.0, 0.0, 0.0
    s = -mu_r * r_eff * abs(fn) / math.sqrt(m2)
    return s * r0, s * r1, s * r2
