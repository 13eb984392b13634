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
