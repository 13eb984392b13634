"""Contact periods, the automatic time step and the stability check of an explicit dt.

For a linear contact of stiffness ``k`` on an effective mass ``m`` the undamped angular
frequency is ``w = sqrt(k / m)`` and the contact period ``T = 2 pi / w``. Four modes are
considered, for the lightest ball of the charge (mass ``m``):

* normal, ball-ball: ``m_eff = m / 2``; normal, ball-wall: ``m_eff = m``;
* tangential, ball-ball and ball-wall: the contact point of a sphere moves under a
  tangential force with the reduced mass ``m_t = m_eff / (1 + m_eff r^2 / I ...)``, i.e.
  ``m_t = (2/7) m_eff`` for solid spheres (``I = 2/5 m r^2``), so
  ``w_t = sqrt(3.5 k_t / m_eff)``.

``dt_s: auto`` is ``dt_fraction`` (default 0.01; see docs/dem.md) of the shortest period
(:attr:`ContactScales.shortest_period_s`, which also accounts for strong normal damping).

An explicit ``dt`` is refused when it exceeds the stability limit of the velocity-Verlet
step of a damped oscillator with explicit (lagged-velocity) damping,
``dt_max = (2 / w) (sqrt(1 + zeta^2) - zeta)``, for any of the four modes, where the
tangential damping ratio in the reduced-mass mode is ``zeta_t sqrt(m_eff / m_t)``.

Hertz-Mindlin contacts (:func:`hertz_scales`) stiffen with the overlap, so their modes are
taken at the largest overlap, that of a head-on impact at the highest expected impact
speed ``v_max``: ``delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5)``, with the tangent
stiffness ``S_n = 2 E* sqrt(R* delta_max)`` (normal) and ``8 G* sqrt(R* delta_max)``
(tangential); ``zeta = g / 2``. ``dt_fraction`` of the shortest period is then about 1/64
of the Hertz contact time ``t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5)`` at ``v_max``; ``auto``
also stays below :data:`RAYLEIGH_FRACTION` of the Rayleigh time of the smallest ball,
``T_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766)``, the usual bound of Hertzian DEM codes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError

#: ``auto`` dt stays below this fraction of the Rayleigh time (Hertz-Mindlin contacts)
RAYLEIGH_FRACTION = 0.2
#: Hertz contact time constant: ``t_c = HERTZ_TC (m*^2 / (R* E*^2 v))^(1/5)``
HERTZ_TC = 2.8683


@dataclass(frozen=True)
class ContactScales:
    """Angular frequencies (rad/s), damping ratios and contact times of the contact modes."""

    omega: dict  #: mode name -> undamped angular frequency
    zeta: dict  #: mode name -> damping ratio of that mode
    contact_time_s: float  #: shortest normal contact duration (half a damped period)
    rayleigh_time_s: float = 0.0  #: Rayleigh time of the smallest ball (Hertz); 0: none

    @property
    def shortest_period_s(self) -> float:
        """``2 pi / w`` of the fastest mode; for a normal mode with ``zeta_n > 1/2`` the
        dashpot time ``m_eff / c = 1 / (2 zeta w)`` is shorter than ``1 / w`` and
        replaces it (``w -> 2 zeta_n w``), so that overdamped contacts stay accurate."""
        w = max(
            v * (max(1.0, 2.0 * self.zeta[k]) if k.startswith("normal") else 1.0)
            for k, v in self.omega.items()
        )
        return 2.0 * math.pi / w

    @property
    def stable_dt_s(self) -> float:
        """Largest stable explicit dt over all modes, s."""
        return min(
            2.0 / w * (math.sqrt(1.0 + self.zeta[k] ** 2) - self.zeta[k])
            for k, w in self.omega.items()
            if w > 0
        )


def contact_scales(
    k_n: float, k_t: float, zeta_n: float, zeta_t: float, m_min: float, friction: float = 1.0
) -> ContactScales:
    """Contact frequencies for the lightest ball (mass ``m_min`` kg); see the module doc."""
    if k_n <= 0 or m_min <= 0:
        raise ParameterError(f"k_n={k_n} N/m and m_min={m_min} kg must be positive")
    omega, zeta = {}, {}
    for name, m_eff in (("ball-ball", 0.5 * m_min), ("ball-wall", m_min)):
        omega[f"normal {name}"] = math.sqrt(k_n / m_eff)
        zeta[f"normal {name}"] = zeta_n
        if k_t > 0 and friction > 0:
            omega[f"tangential {name}"] = math.sqrt(3.5 * k_t / m_eff)
            zeta[f"tangential {name}"] = zeta_t * math.sqrt(3.5)
    w = omega["normal ball-ball"]
    if zeta_n < 1.0:
        t_c = math.pi / (w * math.sqrt(1.0 - zeta_n**2))
    else:  # overdamped: the force decays on the slow time scale; pi / w as a floor
        t_c = math.pi / w
    return ContactScales(omega, zeta, t_c)


def choose_dt(
    scales: ContactScales, dt_s: float | str, dt_fraction: float, where: str = "simulation.dt_s"
) -> float:
    """The time step: ``dt_fraction`` of the shortest period for ``auto``, else ``dt_s``
    after the stability check.

    Raises
    ------
    ParameterError
        When an explicit ``dt_s`` exceeds the stable limit (the message gives the limit).
    """
    limit = scales.stable_dt_s
    if dt_s == "auto":
        dt = min(dt_fraction * scales.shortest_period_s, 0.5 * limit)
        if scales.rayleigh_time_s > 0:
            dt = min(dt, RAYLEIGH_FRACTION * scales.rayleigh_time_s)
        return dt
    dt = float(dt_s)
    if dt > limit:
        fastest = max(scales.omega, key=scales.omega.get)
        raise ParameterError(
            f"{where} = {dt:g} s is unstable for these contacts; the explicit limit is "
            f"{limit:.4g} s (fastest mode: {fastest}, period "
            f"{2 * math.pi / scales.omega[fastest]:.4g} s); use a smaller dt_s or 'auto'"
        )
    return dt


def hertz_max_overlap(m_eff: float, r_eff: float, e_star: float, v: float) -> float:
    """Largest overlap (m) of an elastic head-on Hertz impact at ``v`` m/s."""
    return (15.0 * m_eff * v * v / (16.0 * e_star * math.sqrt(r_eff))) ** 0.4


def hertz_contact_time(m_eff: float, r_eff: float, e_star: float, v: float) -> float:
    """Elastic Hertz contact time ``2.868 (m*^2 / (R* E*^2 v))^(1/5)``, s."""
    return HERTZ_TC * (m_eff**2 / (r_eff * e_star**2 * v)) ** 0.2


def rayleigh_time(radius: float, density: float, youngs: float, poisson: float) -> float:
    """Rayleigh time ``pi r sqrt(rho / G) / (0.1631 nu + 0.8766)`` of a ball, s."""
    shear = youngs / (2.0 * (1.0 + poisson))
    return math.pi * radius * math.sqrt(density / shear) / (0.1631 * poisson + 0.8766)


def hertz_scales(
    pair: tuple,
    wall: tuple,
    m_min: float,
    r_min: float,
    v_max: float,
    friction: float = 1.0,
    rayleigh_time_s: float = 0.0,
) -> ContactScales:
    """Contact modes of Hertz-Mindlin contacts at the highest impact speed (module doc).

    Parameters
    ----------
    pair, wall : tuple
        ``(E*, G*, g_n, g_t)`` of ball pairs and of ball-wall contacts (Pa, Pa, -, -).
    m_min, r_min : float
        Mass (kg) and radius (m) of the smallest ball.
    v_max : float
        Highest expected impact speed, m/s.
    friction : float
        Friction coefficient (0: no tangential modes).
    rayleigh_time_s : float
        Rayleigh time of the smallest ball (0: not used).
    """
    if m_min <= 0 or r_min <= 0 or v_max <= 0:
        raise ParameterError(
            f"m_min={m_min} kg, r_min={r_min} m and v_max={v_max} m/s must be positive"
        )
    omega, zeta = {}, {}
    t_c = math.inf
    for name, (e_star, g_star, g_n, g_t), m_eff, r_eff in (
        ("ball-ball", pair, 0.5 * m_min, 0.5 * r_min),
        ("ball-wall", wall, m_min, r_min),
    ):
        if e_star <= 0:
            raise ParameterError(f"E* = {e_star} Pa must be positive")
        a = math.sqrt(r_eff * hertz_max_overlap(m_eff, r_eff, e_star, v_max))
        omega[f"normal {name}"] = math.sqrt(2.0 * e_star * a / m_eff)
        zeta[f"normal {name}"] = 0.5 * g_n
        if g_star > 0 and friction > 0:
            omega[f"tangential {name}"] = math.sqrt(3.5 * 8.0 * g_star * a / m_eff)
            zeta[f"tangential {name}"] = 0.5 * g_t * math.sqrt(3.5)
        t_c = min(t_c, hertz_contact_time(m_eff, r_eff, e_star, v_max))
    return ContactScales(omega, zeta, t_c, rayleigh_time_s)
