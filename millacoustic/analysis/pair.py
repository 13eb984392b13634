"""Comparing two analysed records: period discrepancy and order-spectrum agreement."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .analyse import Analysis

#: resolution of the common order grid
ORDER_STEP = 0.02
#: amplitudes below this (relative to the spectrum's maximum) are clipped before the dB view
DB_FLOOR = 1e-4


@dataclass(frozen=True)
class PairComparison:
    """How two records agree.

    Attributes
    ----------
    period_discrepancy : float
        ``(period_a - period_b) / period_b`` (NaN unless both are periodic).
    period_discrepancy_uncertainty : float
        Its standard uncertainty (independent errors).
    period_discrepancy_sigma : float
        ``|period_a - period_b| / sqrt(u_a^2 + u_b^2)``: how many standard uncertainties apart.
    spectral_correlation : float
        Pearson correlation of the two order spectra (amplitude, linear) on ``order``:
        1 = the same lines in the same proportions.
    spectral_correlation_db : float
        The same in dB (weighs the noise floor between the lines as much as the lines).
    harmonic_correlation : float
        Pearson correlation of the harmonic amplitudes of orders 1..N.
    log_spectral_distance_db : float
        RMS difference of the two order spectra in dB, each normalised to its maximum.
    order, a_db, b_db : ndarray (m,)
        The common order grid and both spectra on it (dB re each one's maximum).
    """

    period_discrepancy: float
    period_discrepancy_uncertainty: float
    period_discrepancy_sigma: float
    spectral_correlation: float
    spectral_correlation_db: float
    harmonic_correlation: float
    log_spectral_distance_db: float
    order: np.ndarray
    a_db: np.ndarray
    b_db: np.ndarray


def _pearson(x: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3:
        return float("nan")
    x, y = x[ok] - x[ok].mean(), y[ok] - y[ok].mean()
    den = np.sqrt(np.sum(x * x) * np.sum(y * y))
    return float(np.sum(x * y) / den) if den > 0 else float("nan")


def order_db(order: np.ndarray, amplitude: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """An order spectrum on ``grid``, in dB re its maximum over the grid, floored at -80 dB."""
    a = np.interp(grid, order, amplitude, left=np.nan, right=np.nan)
    m = np.nanmax(a) if np.any(np.isfinite(a)) else np.nan
    return 20 * np.log10(np.maximum(a / m, DB_FLOOR))


def compare_pair(a: Analysis, b: Analysis, *, order_min: float = 0.5) -> PairComparison:
    """Period discrepancy and spectral agreement of two analyses (see :class:`PairComparison`).

    The order spectra are compared on ``order_min .. N + 0.5`` in steps of
    :data:`ORDER_STEP`, ``N`` the smaller harmonic count of the two.
    """
    ta, tb = a.period_s, b.period_s
    ua, ub = a.period_uncertainty_s, b.period_uncertainty_s
    disc = (ta - tb) / tb
    disc_u = (ta / tb) * np.hypot(ua / ta, ub / tb)
    sigma = abs(ta - tb) / np.hypot(ua, ub)
    n = min(a.harmonics.orders.size, b.harmonics.orders.size)
    top = min(n + 0.5, a.order_axis[-1], b.order_axis[-1])
    grid = np.arange(order_min, top + 1e-12, ORDER_STEP)
    adb = order_db(a.order_axis, a.order_amplitude, grid)
    bdb = order_db(b.order_axis, b.order_amplitude, grid)
    ok = np.isfinite(adb) & np.isfinite(bdb)
    lsd = float(np.sqrt(np.mean((adb[ok] - bdb[ok]) ** 2))) if ok.any() else float("nan")
    hc = _pearson(a.harmonics.amplitude[:n], b.harmonics.amplitude[:n])
    lin = _pearson(10 ** (adb / 20), 10 ** (bdb / 20))
    return PairComparison(
        float(disc), float(disc_u), float(sigma), lin, _pearson(adb, bdb), hc, lsd, grid, adb, bdb
    )
