"""Recordings that cannot say what compare and infer would report: refused or warned.

:func:`check_recording` runs on every microphone record before it is analysed:

* **non-finite, silent or constant** (a muted channel, a disconnected microphone, a file
  of zeros, a DC level): refused, :class:`~millacoustic.errors.ParameterError` naming the
  file and the microphone. Without this a constant recording gave a confident filling.
* **clipped**: more than :data:`CLIP_FRACTION` of the samples sit at the record's own
  extremes, held somewhere for :data:`CLIP_RUN` samples or more (an ADC or amplifier at
  its rail); a warning: the power, the spectra and the features are biased low.
  A coarsely quantised record (fewer than :data:`MIN_LEVELS` distinct values) is not
  judged: its peaks repeat without being clipped.
* **implausible sample rate**: below :data:`MIN_SOUND_RATE_HZ` (a mill's sound, its
  impacts and the shell's modes, spans 0.1-10 kHz; a file relabelled to the wrong rate
  turns its periodicity into another): a warning that asks to check the rate.
"""

from __future__ import annotations

import logging

import numpy as np

from ..errors import ParameterError

log = logging.getLogger("millac")

#: warn when more than this fraction of the samples sit at the record's extremes
CLIP_FRACTION = 1e-3
#: ... in runs of at least this many consecutive samples
CLIP_RUN = 3
#: records with fewer distinct values are not judged for clipping
MIN_LEVELS = 256
#: warn below this sample rate, Hz
MIN_SOUND_RATE_HZ = 2000.0


def _clipped_fraction(x: np.ndarray) -> tuple[float, float, float]:
    """Fraction of the samples at the max or the min, where either is held for a run of
    at least CLIP_RUN samples (a flat top); and the two levels."""
    hi, lo = float(np.max(x)), float(np.min(x))
    n_at, flat = 0, False
    for level in (hi, lo):
        at = x == level
        n_at += int(at.sum())
        d = np.diff(np.concatenate([[0], at.astype(np.int8), [0]]))
        lengths = np.flatnonzero(d == -1) - np.flatnonzero(d == 1)
        flat = flat or bool(lengths.size and lengths.max() >= CLIP_RUN)
    return (n_at / x.size if flat else 0.0), hi, lo


def check_recording(
    pressure: np.ndarray, sample_rate_hz: float, *, where: str, unit: str = "Pa"
) -> list[str]:
    """Refuse a record that holds no sound; return (and log) warnings about its quality.

    Parameters
    ----------
    pressure : ndarray, (n,)
        One microphone's record.
    sample_rate_hz : float
    where : str
        Names the file and the microphone in messages.
    unit : str
        Of ``pressure`` ("Pa", or "full scale" for an uncalibrated WAV), for messages.

    Returns
    -------
    list of str
        Warnings (each also logged).

    Raises
    ------
    ParameterError
        Non-finite, silent or constant records.
    """
    x = np.asarray(pressure, np.float64)
    if x.size == 0:
        raise ParameterError(f"{where}: the record is empty")
    bad = ~np.isfinite(x)
    if bad.any():
        raise ParameterError(
            f"{where}: {int(bad.sum())} of {x.size} samples are NaN or infinite; "
            "repair or cut the record"
        )
    ptp = float(np.ptp(x))
    if ptp == 0.0 or ptp <= 1e-12 * float(np.max(np.abs(x))):
        what = "silent (all zero)" if not np.any(x) else f"constant ({x[0]:.6g} {unit})"
        raise ParameterError(
            f"{where}: the record is {what}: it holds no sound to analyse (a muted channel, "
            "a disconnected microphone?); check the recording"
        )
    notes = []
    if np.unique(x[: min(x.size, 1 << 20)]).size >= MIN_LEVELS:
        frac, hi, lo = _clipped_fraction(x)
        if frac > CLIP_FRACTION:
            notes.append(
                f"{where}: {100 * frac:.3g} % of the samples sit at the record's extremes "
                f"({hi:.6g} / {lo:.6g} {unit}), flat for {CLIP_RUN} samples or more: the "
                "recording is clipped; its power, spectra and features are biased low (record with "
                "more headroom)"
            )
    if sample_rate_hz < MIN_SOUND_RATE_HZ:
        notes.append(
            f"{where}: sampled at {sample_rate_hz:g} Hz; a mill's sound (impacts, shell modes "
            f"at 0.1-10 kHz) needs at least {MIN_SOUND_RATE_HZ:g} Hz, usually 8 kHz or more: "
            "is the file's sample rate right?"
        )
    for n in notes:
        log.warning("%s", n)
    return notes
