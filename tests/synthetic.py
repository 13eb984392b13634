"""Synthetic mill-like pressure records with known truth (tests, benchmarks, examples).

The pressure is white Gaussian noise whose power is modulated once per turn (the
microphone passing under the charge) and once per lifter pass::

    p(t) = n(t) sqrt(m(t)),   m(t) = base + exp(kappa (cos phi - 1)) + lift (1 + cos(L phi))^4 / 16
    phi = 2 pi t / period + phase

so the power ``E[p^2] = m(t)`` has period ``period`` exactly, with harmonics of order 1..
(the turn bump) and a line at order ``L`` (the lifters).
"""

from __future__ import annotations

import numpy as np


def mill_like_pressure(
    rng: np.random.Generator,
    *,
    duration_s: float,
    sample_rate_hz: float,
    period_s: float,
    lifter_count: int = 12,
    kappa: float = 2.0,
    base: float = 0.2,
    lift: float = 0.4,
    phase_rad: float = 0.0,
    rms_pa: float = 1.0,
) -> np.ndarray:
    """A mill-like record (module docstring) of ``duration_s`` s at ``sample_rate_hz``.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the noise.
    duration_s, sample_rate_hz, period_s : float
        Record length (s), rate (Hz) and the power's period (s).
    lifter_count : int
        Lifter passes per period (0: none).
    kappa : float
        Sharpness of the once-per-turn bump (von Mises concentration); 0 = no bump.
    base, lift : float
        Constant and lifter parts of the power modulation.
    phase_rad : float
        Phase of the turn at t = 0.
    rms_pa : float
        Scale of the pressure, Pa.

    Returns
    -------
    ndarray (n,) float64
    """
    n = int(round(duration_s * sample_rate_hz))
    t = np.arange(n) / sample_rate_hz
    phi = 2 * np.pi * t / period_s + phase_rad
    m = base + np.exp(kappa * (np.cos(phi) - 1.0))
    if lifter_count > 0:
        m = m + lift * (1.0 + np.cos(lifter_count * phi)) ** 4 / 16.0
    return rms_pa * rng.standard_normal(n) * np.sqrt(m / np.mean(m))
