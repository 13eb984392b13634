"""The one contact law of millac, for ball pairs and ball-wall contacts alike.

Linear spring-dashpot normal force (Hosseini et al. 2011, Eq. 4) and a Cundall-Strack
tangential spring with history and a Coulomb limit. A wall is a partner of infinite mass,
so ``m_eff = m`` for walls and ``m1 m2 / (m1 + m2)`` for pairs.

The normal dashpot is weighted at the first and last step of a contact by the fraction
of the step spent in contact (see :func:`contact_force`).

Conventions: ``n`` is the unit normal pointing from the partner (or wall) towards the
ball, ``delta > 0`` the overlap in m, ``v`` the velocity of the ball's contact point
relative to the partner's (m/s). The returned force acts on the ball; the partner gets
minus it.
"""

from __future__ import annotations

import math

import numba

from .._numba import njit_opts


@numba.njit(**njit_opts)
def contact_force(
    delta, n0, n1, n2, v0, v1, v2, xi0, xi1, xi2, k_n, k_t, zeta_n, zeta_t, mu, m_eff, clamp, dt
):
    """Normal and tangential contact force on the ball, and the new tangential spring.

    Parameters
    ----------
    delta : float
        Overlap in m (> 0 in contact).
    n0, n1, n2 : float
        Unit normal, from the partner towards the ball.
    v0, v1, v2 : float
        Velocity of the ball's contact point relative to the partner's, m/s.
    xi0, xi1, xi2 : float
        Tangential spring elongation carried from the previous step (m); zero for a new
        contact.
    k_n, k_t : float
        Normal and tangential stiffness, N/m. ``k_t = 0`` or ``mu = 0``: no tangential force.
    zeta_n, zeta_t : float
        Damping ratios; ``c = 2 zeta sqrt(k m_eff)``.
    mu : float
        Coulomb friction coefficient: ``|f_t| <= mu |f_n|``.
    m_eff : float
        Effective mass, kg.
    clamp : bool
        True: the normal force is never attractive (``f_n = max(f_n, 0)``).
    dt : float
        Time step, s (the spring grows by ``v_t dt``).

    Returns
    -------
    fn : float
        Normal force magnitude along ``n`` (N; > 0 repulsive).
    ft0, ft1, ft2 : float
        Tangential force on the ball, N.
    x0, x1, x2 : float
        Updated tangential spring, m (the spring is kept in the tangent plane and
        truncated at the Coulomb limit after Luding 2008, Granular Matter 10:235).
    """
    vn = v0 * n0 + v1 * n1 + v2 * n2
    c_n = 2.0 * zeta_n * math.sqrt(k_n * m_eff)
    # The dashpot acts over the part of the kick interval [t - dt/2, t + dt/2] spent in
    # contact, ~ delta / (|vn| dt) + 1/2 (onset and release fall between steps); 1 for
    # sustained contacts. This removes the O(dt) restitution error of a dashpot switched
    # on for a whole step (docs/dem.md).
    # (delta >= avn / 2, the usual case, is w = 1 without a division)
    avn = abs(vn) * dt
    w = 1.0
    if delta < 0.5 * avn:
        w = delta / avn + 0.5
    fn = k_n * delta - w * c_n * vn
    if clamp and fn < 0.0:
        fn = 0.0
    if k_t <= 0.0 or mu <= 0.0:
        return fn, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # tangential relative velocity
    t0 = v0 - vn * n0
    t1 = v1 - vn * n1
    t2 = v2 - vn * n2
    # rotate the old spring into the current tangent plane, keeping its length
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
    c_t = 2.0 * zeta_t * math.sqrt(k_t * m_eff)
    f0 = -k_t * x0 - c_t * t0
    f1 = -k_t * x1 - c_t * t1
    f2 = -k_t * x2 - c_t * t2
    fmag2 = f0 * f0 + f1 * f1 + f2 * f2
    flim = mu * abs(fn)
    if fmag2 > flim * flim:  # |f| > flim without a square root for sticking contacts
        s = flim / math.sqrt(fmag2)  # fmag2 > 0 here
        f0 *= s
        f1 *= s
        f2 *= s
        # sliding: the spring holds what the Coulomb limit allows
        x0 = -(f0 + c_t * t0) / k_t
        x1 = -(f1 + c_t * t1) / k_t
        x2 = -(f2 + c_t * t2) / k_t
    return fn, f0, f1, f2, x0, x1, x2
