"""The Hertz-Mindlin contact model from material properties, with the damping of
Tsuji et al. (1992) in the form LIGGGHTS and LAMMPS use (``model hertz tangential
history``; LAMMPS ``pair granular hertz/material ... damping coeff_restitution
tangential mindlin``).

With the contact radius ``a = sqrt(R* delta)``:

* normal: ``f_n = k_n delta - c_n v_n``, ``k_n = 4/3 E* a``, ``c_n = g_n sqrt(S_n m*)``,
  ``S_n = 2 E* a`` (the tangent stiffness ``d f / d delta``);
* tangential: ``k_t = S_t = 8 G* a`` (Mindlin's no-slip stiffness),
  ``c_t = g_t sqrt(S_t m*)``, Cundall-Strack spring and Coulomb limit
  (:func:`~.contact_tangential.tangential`);
* ``g_n = g_t = -2 sqrt(5/6) beta``, ``beta = ln e / sqrt(ln^2 e + pi^2)`` for the
  restitution coefficient ``e``.

Effective moduli: ``1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2``,
``1/G* = 2 (2 - nu1)(1 + nu1)/E1 + 2 (2 - nu2)(1 + nu2)/E2``; ``R* = r1 r2 / (r1 + r2)``
(a wall: ``R* = r``), ``m* = m1 m2 / (m1 + m2)`` (a wall: ``m``).

The damping scales with ``delta^(1/4)``, so the restitution does not depend on the impact
speed; it is a function of ``g_n`` alone (:func:`~.analytic.hertz_collision`). Without the
clamp (an attractive dashpot allowed, as LIGGGHTS's default) the map above gives exactly
``e``; with ``clamp_normal_force`` the ball leaves earlier and faster (0.55 for e = 0.5),
so :func:`damping_for_restitution` solves for the ``g_n`` that gives ``e`` there too.

Model coefficients ``(c0, c1, c2, c3)`` of the common interface
(:func:`~.contact.model_force`): ``(E* [Pa], G* [Pa], g_n, g_t)``.
"""

from __future__ import annotations

import functools
import math

import numba

from .._numba import njit_opts
from .contact_tangential import tangential

SQRT_5_6 = math.sqrt(5.0 / 6.0)


def effective_moduli(e1: float, nu1: float, e2: float, nu2: float) -> tuple[float, float]:
    """``(E*, G*)`` in Pa of two materials (Young's moduli in Pa, Poisson ratios)."""
    e_star = 1.0 / ((1.0 - nu1**2) / e1 + (1.0 - nu2**2) / e2)
    g_star = 1.0 / (2.0 * (2.0 - nu1) * (1.0 + nu1) / e1 + 2.0 * (2.0 - nu2) * (1.0 + nu2) / e2)
    return e_star, g_star


def damping_factor(restitution: float) -> float:
    """``g = -2 sqrt(5/6) beta`` with ``beta = ln e / sqrt(ln^2 e + pi^2)`` (0 for e = 1)."""
    if restitution >= 1.0:
        return 0.0
    le = math.log(restitution)
    return -2.0 * SQRT_5_6 * le / math.sqrt(le * le + math.pi**2)


@functools.lru_cache(maxsize=64)
def damping_for_restitution(restitution: float, clamped: bool) -> float:
    """The damping factor ``g`` whose collisions have restitution ``restitution``: the
    closed-form map without the clamp, solved on :func:`~.analytic.hertz_collision` with it."""
    g0 = damping_factor(restitution)
    if not clamped or g0 == 0.0:
        return g0
    from scipy.optimize import brentq

    from .analytic import hertz_collision

    return float(
        brentq(lambda g: hertz_collision(g, True)[0] - restitution, 0.0, 4.0 * g0 + 1.0, xtol=1e-7)
    )


def restitution_of_damping(g: float) -> float:
    """The inverse of :func:`damping_factor`: the ``e`` whose unclamped map is ``g``
    (what LAMMPS and LIGGGHTS must be given to damp with ``g``)."""
    if g <= 0.0:
        return 1.0
    b = g / (2.0 * SQRT_5_6)  # = -beta = -ln e / sqrt(ln^2 e + pi^2)
    return math.exp(-math.pi * b / math.sqrt(1.0 - b * b))


@numba.njit(**njit_opts)
def force(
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
    e_star,
    g_star,
    g_n,
    g_t,
    mu,
    m_eff,
    r_eff,
    clamp,
    dt,
):
    """Hertz-Mindlin contact force on the ball and the new tangential spring.

    Parameters
    ----------
    delta, n0..n2, v0..v2, xi0..xi2 : float
        Overlap (m), unit normal, contact-point relative velocity (m/s), spring (m), as in
        :func:`millacoustic.dem.contact.contact_force`.
    e_star, g_star : float
        Effective Young's and shear moduli, Pa.
    g_n, g_t : float
        Damping factors (module doc); 0: elastic.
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
        Normal force (N, > 0 repulsive), tangential force (N) and spring (m).
    """
    vn = v0 * n0 + v1 * n1 + v2 * n2
    a = math.sqrt(r_eff * delta)
    s_n = 2.0 * e_star * a
    fn = (2.0 / 3.0) * s_n * delta - g_n * math.sqrt(s_n * m_eff) * vn
    if clamp and fn < 0.0:
        fn = 0.0
    if g_star <= 0.0 or mu <= 0.0:
        return fn, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    k_t = 8.0 * g_star * a
    c_t = g_t * math.sqrt(k_t * m_eff)
    f0, f1, f2, x0, x1, x2 = tangential(
        vn, n0, n1, n2, v0, v1, v2, xi0, xi1, xi2, k_t, c_t, mu * abs(fn), dt
    )
    return fn, f0, f1, f2, x0, x1, x2
