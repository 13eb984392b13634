"""The tangential part shared by every contact model: a Cundall-Strack spring with
history, a dashpot and a Coulomb limit (the spring truncated at the limit after Luding
2008, Granular Matter 10:235). The models differ only in ``k_t`` and ``c_t``."""

from __future__ import annotations

import math

import numba

from .._numba import njit_opts


@numba.njit(**njit_opts)
def tangential(vn, n0, n1, n2, v0, v1, v2, xi0, xi1, xi2, k_t, c_t, flim, dt):
    """Tangential force on the ball and the new spring.

    Parameters
    ----------
    vn : float
        Normal relative velocity ``v . n``, m/s.
    n0, n1, n2, v0, v1, v2, xi0, xi1, xi2 : float
        Unit normal, contact-point relative velocity (m/s), spring of the last step (m).
    k_t, c_t : float
        Tangential stiffness (N/m, > 0) and dashpot (N s/m) of this step.
    flim : float
        Coulomb limit ``mu |f_n|``, N.
    dt : float
        Time step, s (the spring grows by ``v_t dt``).

    Returns
    -------
    ft0, ft1, ft2, x0, x1, x2 : float
        Tangential force (N) and spring (m): the spring is rotated into the current tangent
        plane with its length kept; when sliding it holds what the limit allows.
    """
    t0 = v0 - vn * n0
    t1 = v1 - vn * n1
    t2 = v2 - vn * n2
    xn = xi0 * n0 + xi1 * n1 + xi2 * n2
    old2 = xi0 * xi0 + xi1 * xi1 + xi2 * xi2
    x0 = xi0 - xn * n0
    x1 = xi1 - xn * n1
    x2 = xi2 - xn * n2
    new2 = x0 * x0 + x1 * x1 + x2 * x2
    if new2 > 0.0:
        s = math.sqrt(old2 / new2)
        x0 *= s
        x1 *= s
        x2 *= s
    x0 += t0 * dt
    x1 += t1 * dt
    x2 += t2 * dt
    f0 = -k_t * x0 - c_t * t0
    f1 = -k_t * x1 - c_t * t1
    f2 = -k_t * x2 - c_t * t2
    fmag2 = f0 * f0 + f1 * f1 + f2 * f2
    if fmag2 > flim * flim:  # |f| > flim without a square root for sticking contacts
        s = flim / math.sqrt(fmag2)  # fmag2 > 0 here
        f0 *= s
        f1 *= s
        f2 *= s
        x0 = -(f0 + c_t * t0) / k_t
        x1 = -(f1 + c_t * t1) / k_t
        x2 = -(f2 + c_t * t2) / k_t
    return f0, f1, f2, x0, x1, x2
