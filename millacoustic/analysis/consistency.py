"""Does the period found agree with the stated mill speed? (a wrong sample rate, a wrong speed)

The comb searches the mill frequency only within ``+-search_window`` of the stated speed,
so it always returns a frequency near the stated one. Two faults then give a confident,
wrong period:

- the record's sample rate is wrong (a file relabelled, a resampled export), or the stated
  speed is: the power's true fundamental ``f_true = r f_nominal`` lies elsewhere and the
  comb locks onto a harmonic or sub-harmonic of it (``r = 1/2``: the comb finds the second
  harmonic and reports half the true period; ``r = 2``: it finds lines only at its even
  orders);
- the speed is off by a few per cent (inside the window): the estimate is right for the
  data but disagrees with the stated speed.

:func:`check_speed` tests both on the power's spectrum at the comb's estimate ``f``:

``deviation``
    ``f / f_nominal - 1``; beyond ``tolerance`` (default :data:`SPEED_TOLERANCE`, 5 %) the
    record and the stated speed disagree.
``period_multiple`` ``m``
    The power's own fundamental is ``f / m``, the highest of ``3 f, 2 f, f, 2 f / 3, f / 2,
    f / 3`` whose harmonics carry :data:`EXPLAINED_SHARE` (90 %) of the excess power of
    the significant lines found at the orders ``j / 6`` of ``f`` (local maxima on that
    grid, so that the leakage of a strong line does not count) (``m = 1``: consistent;
    ``m = 2``: the power repeats only every two comb periods; ``m = 1/2``: lines only at
    the even orders).

The excess power of a line is ``P / floor - 1``: its periodogram over the noise floor,
less the floor's own expectation; a line is significant when ``P / floor > SNR_USE`` (10:
noise alone reaches it at a given frequency with probability e^-10). When either test fails, :func:`analyse` caps the
confidence at :data:`CONFIDENCE_CAP` (below the periodic threshold), reports no period,
and says which sample rate or speed would match.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..defaults import SPEED_TOLERANCE
from .mill_orders import SNR_USE, Spectrum

#: candidate fundamentals of the power, as multiples of the comb's frequency, highest first
#: (looked for on the orders j / 6 of the comb's frequency, or j / 2 for records of fewer
#: than 12 revolutions; none below 4)
CANDIDATES = tuple(Fraction(x) for x in ("3", "2", "1", "2/3", "1/2", "1/3"))
#: the power's fundamental is the highest candidate whose harmonics carry this share of the
#: significant excess power
EXPLAINED_SHARE = 0.9
#: confidence given to an estimate that fails the check (below CONFIDENCE_PERIODIC)
CONFIDENCE_CAP = 0.5


@dataclass(frozen=True)
class SpeedCheck:
    """Result of :func:`check_speed`."""

    deviation: float  #: f / f_nominal - 1 (NaN without an estimate)
    tolerance: float
    period_multiple: Fraction  #: true period / comb period (1 when consistent)
    consistent: bool
    note: str  #: empty when consistent

    def summary(self) -> dict:
        dev = float(self.deviation)
        return {
            "deviation": dev if np.isfinite(dev) else None,
            "tolerance": float(self.tolerance),
            "period_multiple": float(self.period_multiple),
            "consistent": bool(self.consistent),
        }


def _excess(spec: Spectrum, f_hz: np.ndarray) -> np.ndarray:
    ok = f_hz < 0.5 * spec.rate_hz
    out = np.zeros(f_hz.size)
    if ok.any():
        p = spec.power_exact(f_hz[ok])
        out[ok] = np.clip(p / spec.floor_at(f_hz[ok]) - 1.0, 0.0, None)
    return out


def period_multiple(spec: Spectrum, f_hz: float, n_orders: int) -> Fraction:
    """How many comb periods the power really takes to repeat (module docstring).

    Parameters
    ----------
    spec : Spectrum
        The power envelope's spectrum (:func:`.mill_orders.envelope_spectrum`).
    f_hz : float
        The comb's mill frequency, Hz.
    n_orders : int
        Orders of ``f_hz`` looked at (those below the envelope's Nyquist frequency).
    """
    revolutions = spec.duration_s * f_hz
    # the grid j / G must be resolved: its step f / G at least two periodogram bins
    grid = next((g for g in (6, 2) if revolutions >= 2 * g), 0)
    if grid == 0:
        return Fraction(1)
    j = np.arange(1, grid * n_orders + 1)
    e = _excess(spec, j / grid * f_hz)
    # a line is a local maximum on the grid (not the leakage of a strong neighbour) and
    # significant
    left = np.concatenate([[0.0], e[:-1]])
    right = np.concatenate([e[1:], [0.0]])
    e = np.where((e > SNR_USE - 1.0) & (e >= left) & (e >= right), e, 0.0)
    total = float(e.sum())
    if total <= 0:
        return Fraction(1)
    for r in CANDIDATES:  # highest fundamental first
        g = r * grid
        if g.denominator != 1:
            continue
        on = j % int(g) == 0
        if np.count_nonzero(e[on]) >= 2 and float(e[on].sum()) >= EXPLAINED_SHARE * total:
            return 1 / r
    return Fraction(1)


def check_speed(
    spec: Spectrum,
    *,
    mill_hz: float,
    nominal_hz: float,
    sample_rate_hz: float,
    n_orders: int,
    tolerance: float = SPEED_TOLERANCE,
) -> SpeedCheck:
    """Check the comb's mill frequency against the stated speed (module docstring).

    Parameters
    ----------
    spec : Spectrum
        Spectrum of the power envelope.
    mill_hz : float
        The comb's estimate, Hz (NaN: nothing to check, consistent).
    nominal_hz : float
        The stated speed / 60, Hz.
    sample_rate_hz : float
        The record's stated sample rate, Hz (named in the note).
    n_orders : int
        Orders of the comb.
    tolerance : float
        Allowed relative deviation of ``mill_hz`` from ``nominal_hz``.
    """
    if not np.isfinite(mill_hz):
        return SpeedCheck(float("nan"), tolerance, Fraction(1), True, "")
    dev = mill_hz / nominal_hz - 1.0
    n_ok = max(1, min(n_orders, int(0.5 * spec.rate_hz / mill_hz) - 1))
    m = period_multiple(spec, mill_hz, n_ok)
    rpm = 60.0 * nominal_hz
    true_hz = mill_hz / float(m)  # the power's own fundamental
    ratio = true_hz / nominal_hz  # data / stated
    if m != 1:
        what = f"the power's own fundamental is {float(1 / m):.4g} x the comb's frequency"
        note = (
            f"{what}: the record's own period is {1 / true_hz:.5g} s, {1 / ratio:.3g} x "
            f"the stated {rpm:g} rpm's {1 / nominal_hz:.5g} s; the comb's period "
            f"{1 / mill_hz:.5g} s is not trusted. Check the sample rate (the record says "
            f"{sample_rate_hz:g} Hz; {sample_rate_hz / ratio:.6g} Hz would match) or the "
            f"stated speed ({60 * true_hz:.4g} rpm would match)"
        )
        return SpeedCheck(dev, tolerance, m, False, note)
    if abs(dev) > tolerance:
        note = (
            f"the power's period {1 / mill_hz:.5g} s is {100 * dev:+.2f} % from the stated "
            f"{rpm:g} rpm's {1 / nominal_hz:.5g} s, beyond the tolerance +-{100 * tolerance:g} "
            f"%; not trusted. Check the sample rate (the record says {sample_rate_hz:g} Hz; "
            f"{sample_rate_hz / ratio:.6g} Hz would match) or the stated speed "
            f"({60 * mill_hz:.4g} rpm would match; or widen --speed-tolerance)"
        )
        return SpeedCheck(dev, tolerance, m, False, note)
    return SpeedCheck(dev, tolerance, m, True, "")
