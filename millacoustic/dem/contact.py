"""The contact models of millac, for ball pairs and ball-wall contacts alike, behind one
interface, :func:`model_force`.

Models (``contact.model`` in the config), each in its own module with the same call:

* ``linear`` (:mod:`.contact_linear`): the paper's linear spring-dashpot normal force
  (Hosseini et al. 2011, Eq. 4) and a Cundall-Strack tangential spring;
* ``hertz_mindlin`` (:mod:`.contact_hertz`): Hertz normal and Mindlin tangential
  stiffness from Young's modulus and Poisson ratio, Tsuji damping from the restitution.

Both share the tangential spring with history and the Coulomb limit
(:mod:`.contact_tangential`). Rolling resistance is a separate torque (:mod:`.rolling`).
A wall is a partner of infinite mass and radius, so ``m_eff = m`` and ``r_eff = r`` for
walls and ``m1 m2 / (m1 + m2)``, ``r1 r2 / (r1 + r2)`` for pairs.

Conventions: ``n`` is the unit normal pointing from the partner (or wall) towards the
ball, ``delta > 0`` the overlap in m, ``v`` the velocity of the ball's contact point
relative to the partner's (m/s). The returned force acts on the ball; the partner gets
minus it.
"""

from __future__ import annotations

import numba

from .._numba import njit_opts
from . import contact_hertz, contact_linear

#: contact model ids (``contact.model`` -> the kernel's integer parameter)
LINEAR, HERTZ_MINDLIN = 0, 1
MODELS = {"linear": LINEAR, "hertz_mindlin": HERTZ_MINDLIN}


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
    return contact_linear.force(
        delta, n0, n1, n2, v0, v1, v2, xi0, xi1, xi2, k_n, k_t, zeta_n, zeta_t, mu, m_eff, clamp, dt
    )


@numba.njit(**njit_opts)
def model_force(
    model, delta, n0, n1, n2, v0, v1, v2, xi0, xi1, xi2, c0, c1, c2, c3, mu, m_eff, r_eff, clamp, dt
):
    """The force of contact model ``model`` (:data:`MODELS`): the one interface.

    Parameters
    ----------
    model : int
        :data:`LINEAR` or :data:`HERTZ_MINDLIN`.
    delta, n0..n2, v0..v2, xi0..xi2 : float
        Overlap (m), unit normal, contact-point relative velocity (m/s), tangential spring
        of the last step (m); see :func:`contact_force`.
    c0, c1, c2, c3 : float
        The model's coefficients: linear ``(k_n, k_t, zeta_n, zeta_t)``, Hertz-Mindlin
        ``(E*, G*, g_n, g_t)`` (each model's module doc).
    mu : float
        Coulomb friction coefficient.
    m_eff, r_eff : float
        Effective mass (kg) and radius (m).
    clamp : bool
        No attractive normal force.
    dt : float
        Time step, s.

    Returns
    -------
    fn, ft0, ft1, ft2, x0, x1, x2 : float
        As :func:`contact_force`.
    """
    if model == HERTZ_MINDLIN:
        return contact_hertz.force(
            delta,
            n0,
            n1,
            n2,
            v0,
            v1,
            v2,
            xi0,
            xi1,
            xi2,
            c0,
            c1,
            c2,
            c3,
            mu,
            m_eff,
            r_eff,
            clamp,
            dt,
        )
    return contact_linear.force(
        delta, n0, n1, n2, v0, v1, v2, xi0, xi1, xi2, c0, c1, c2, c3, mu, m_eff, clamp, dt
    )
