"""The linear spring-dashpot contact model of the paper (Hosseini et al. 2011, Eq. 4).

Normal: ``f_n = k_n delta - w c_n v_n`` with ``c_n = 2 zeta_n sqrt(k_n m_eff)``; the
dashpot weight ``w`` is the part of the kick interval spent in contact (1 for sustained
contacts; see :func:`force`). Tangential: a Cundall-Strack spring ``k_t`` with dashpot
``c_t = 2 zeta_t sqrt(k_t m_eff)`` and a Coulomb limit (:func:`~.contact.tangential`).

Model coefficients ``(c0, c1, c2, c3)`` of the common interface
(:func:`~.contact.model_force`): ``(k_n [N/m], k_t [N/m], zeta_n, zeta_t)``.
"""

from __future__ import annotations

import math

import numba

from .._numba import njit_opts
from .contact_tangential import tangential


@numba.njit(**njit_opts)
def force(
    delta, n0, n1, n2, v0, v1, v2, xi0, xi1, xi2, k_n, k_t, zeta_n, zeta_t, mu, m_eff, clamp, dt
):
    """Linear contact force on the ball and the new tangential spring.

    Parameters and returns as :func:`millacoustic.dem.contact.contact_force`.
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
    c_t = 2.0 * zeta_t * math.sqrt(k_t * m_eff)
    f0, f1, f2, x0, x1, x2 = tangential(
        vn, n0, n1, n2, v0, v1, v2, xi0, xi1, xi2, k_t, c_t, mu * abs(fn), dt
    )
    return fn, f0, f1, f2, x0, x1, x2
