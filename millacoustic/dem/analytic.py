"""Closed forms of the linear spring-dashpot collision, the oracles of the contact tests.

A head-on collision of effective mass ``m``, stiffness ``k`` and dashpot ``c`` obeys
``m delta'' + c delta' + k delta = 0`` with ``delta(0) = 0``, ``delta'(0) = v0``. Write
``w0 = sqrt(k / m)``, ``gamma = c / (2 m) = zeta w0``.

Unclamped (the dashpot may pull): the contact ends when the overlap returns to zero,
``t_c = pi / w`` with ``w = w0 sqrt(1 - zeta^2)``, and ``e = exp(-pi zeta / sqrt(1 - zeta^2))``.
For ``zeta >= 1`` the overlap never returns to zero: ``e = 0``, ``t_c = inf``.

Clamped (the normal force is never attractive): the contact ends when the force
``k delta + c delta'`` vanishes, before the overlap does. After T. Schwager and
T. Poeschel, "Coefficient of restitution and linear-dashpot model revisited",
Granular Matter 9 (2007) 465-469, Eqs. (10)-(14): with ``delta = (v0 / w) e^{-gamma t} sin(w t)``
the force vanishes at ``tan(w t_c) = 2 gamma w / (gamma^2 - w^2)``, i.e.

* ``zeta < 1``: ``w t_c = atan2(2 gamma w, gamma^2 - w^2)`` (in (pi/2, pi) for
  ``zeta < 1/sqrt(2)``, in (0, pi/2) above) and
  ``e = -e^{-gamma t_c} (cos(w t_c) - (gamma / w) sin(w t_c))``;
* ``zeta > 1`` (overdamped, ``W = sqrt(gamma^2 - w0^2)``): ``tanh(W t_c) = 2 gamma W /
  (gamma^2 + W^2)`` and ``e = -e^{-gamma t_c} (cosh(W t_c) - (gamma / W) sinh(W t_c))``;
* ``zeta = 1`` (critical, ``delta = v0 t e^{-w0 t}``): ``t_c = 2 / w0`` and ``e = e^{-2}``,
  the common limit of both branches.
"""

from __future__ import annotations

import math


def restitution(zeta: float, clamped: bool) -> float:
    """Coefficient of restitution of a linear spring-dashpot contact (see module doc)."""
    t = contact_time(zeta, 1.0, clamped)  # w0 = 1
    if not math.isfinite(t):
        return 0.0
    g = zeta
    if not clamped:
        return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2))
    if zeta < 1.0:
        w = math.sqrt(1.0 - g * g)
        return -math.exp(-g * t) * (math.cos(w * t) - g / w * math.sin(w * t))
    if zeta > 1.0:
        W = math.sqrt(g * g - 1.0)
        return -math.exp(-g * t) * (math.cosh(W * t) - g / W * math.sinh(W * t))
    return -math.exp(-t) * (1.0 - t)  # zeta = 1: delta = v0 t e^{-t}


def contact_time(zeta: float, w0: float, clamped: bool) -> float:
    """Contact duration in s for ``w0 = sqrt(k / m_eff)`` rad/s (see module doc)."""
    g = zeta * w0
    if not clamped:
        if zeta >= 1.0:
            return math.inf
        return math.pi / (w0 * math.sqrt(1.0 - zeta**2))
    if zeta < 1.0:
        w = w0 * math.sqrt(1.0 - zeta**2)
        return math.atan2(2.0 * g * w, g * g - w * w) / w
    if zeta > 1.0:
        W = w0 * math.sqrt(zeta**2 - 1.0)
        return math.atanh(2.0 * g * W / (g * g + W * W)) / W
    # critical: w0^2 t + 2 w0 (1 - w0 t) = 0 with delta = v0 t e^{-w0 t}  ->  t = 2 / w0
    return 2.0 / w0


def hertz_collision(g: float, clamped: bool) -> tuple[float, float]:
    """Restitution and dimensionless contact time of a damped Hertz collision.

    The head-on collision ``m x'' = -4/3 E* sqrt(R) x^(3/2) - g sqrt(2 E* sqrt(R x) m) x'``
    (:mod:`.contact_hertz`), made dimensionless with the elastic largest overlap
    ``d = (15 m v^2 / (16 E* sqrt(R)))^(2/5)`` and the time ``d / v``, is
    ``s'' = -5/4 s^(3/2) - g sqrt(15/8) s^(1/4) s'``, ``s(0) = 0``, ``s'(0) = 1``: the
    restitution ``e`` depends on ``g`` alone, not on the impact speed, and the contact time
    is ``tau d / v``. Solved here to 1e-10 (the elastic ``tau`` is 2.9432, i.e.
    ``t_c = 2.868 (m^2 / (R E*^2 v))^(1/5)``). Clamped: the contact ends when the force
    vanishes, and the ball leaves at the speed it has then.

    Returns
    -------
    e : float
        Restitution coefficient.
    tau : float
        Contact time in units of ``d / v``.
    """
    from scipy.integrate import solve_ivp

    c = g * math.sqrt(15.0 / 8.0)

    def force(s, u):
        sp = max(s, 0.0)
        return -1.25 * sp**1.5 - c * sp**0.25 * u

    def rhs(_t, y):
        f = force(y[0], y[1])
        if clamped and f > 0.0:  # the force would pull: the ball is free
            f = 0.0
        return [y[1], f]

    def back(_t, y):  # the overlap returns to zero
        return y[0]

    back.terminal, back.direction = True, -1

    def released(_t, y):  # the unclamped force crosses zero (clamped release)
        return force(y[0], y[1])

    released.terminal, released.direction = True, 1
    events = [back, released] if clamped else [back]
    sol = solve_ivp(
        rhs, (0.0, 50.0), [0.0, 1.0], events=events, rtol=1e-10, atol=1e-12, max_step=0.5
    )
    if clamped and sol.t_events[1].size:
        return -float(sol.y_events[1][0][1]), float(sol.t_events[1][0])
    if sol.t_events[0].size:
        return -float(sol.y_events[0][0][1]), float(sol.t_events[0][0])
    return 0.0, math.inf
