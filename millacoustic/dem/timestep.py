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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError


@dataclass(frozen=True)
class ContactScales:
    """Angular frequencies (rad/s), damping ratios and contact times of the contact modes."""

    omega: dict  #: mode name -> undamped angular frequency
    zeta: dict  #: mode name -> damping ratio of that mode
    contact_time_s: float  #: shortest normal contact duration (half a damped period)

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
        return min(dt_fraction * scales.shortest_period_s, 0.5 * limit)
    dt = float(dt_s)
    if dt > limit:
        fastest = max(scales.omega, key=scales.omega.get)
        raise ParameterError(
            f"{where} = {dt:g} s is unstable for these contacts; the explicit limit is "
            f"{limit:.4g} s (fastest mode: {fastest}, period "
            f"{2 * math.pi / scales.omega[fastest]:.4g} s); use a smaller dt_s or 'auto'"
        )
    return dt
