"""Calibration of a WAV recording: Pa per full scale, from a number or a calibrator tone.

A WAV file holds numbers, not pascals: ``read_wav`` scales integer samples to full scale = 1.
A level in dB re 20 uPa needs the chain's sensitivity, ``pa_per_fs`` (the pressure, Pa,
that reads as full scale). Either the user knows it, or they recorded a *calibrator*: a
tone of known level (a class-1 acoustic calibrator gives 94 dB re 20 uPa, i.e. 1.002 Pa
RMS, at 1 kHz) through the same microphone, preamplifier and recorder settings. Then

    pa_per_fs = p_rms / x_rms,   p_rms = 20 uPa x 10^(L / 20),

with ``x_rms`` the RMS (full-scale units) of the calibrator record in a band of
+-:data:`BAND_FRACTION` around the tone, over its middle :data:`KEEP` (the ends, where the
calibrator is put on and taken off, are left out). The tone must carry at least
:data:`MIN_TONE_SHARE` of the record's power, or it is not a calibrator recording.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..defaults import CALIBRATOR_DB, CALIBRATOR_HZ
from ..errors import ParameterError
from .acoustics import P_REF_PA
from .wavio import read_wav

#: half-width of the tone band, as a fraction of the tone's frequency
BAND_FRACTION = 0.1
#: share of the record kept, centred (the ends are handling noise)
KEEP = 0.8
#: least share of the record's power that the tone must carry
MIN_TONE_SHARE = 0.8


def tone_rms(x: np.ndarray, sample_rate_hz: float, freq_hz: float) -> tuple[float, float]:
    """RMS of ``x`` within ``freq_hz * (1 +- BAND_FRACTION)``, and the share of the power.

    Parameters
    ----------
    x : ndarray (n,)
        The record (any unit).
    sample_rate_hz, freq_hz : float
        Hz.

    Returns
    -------
    rms : float
        In the unit of ``x``.
    share : float
        Power in the band / power of the mean-removed record, in [0, 1].
    """
    n = x.size
    cut = int(0.5 * (1 - KEEP) * n)
    y = np.asarray(x[cut : n - cut], dtype=np.float64)
    y = y - y.mean()
    spec = np.abs(np.fft.rfft(y)) ** 2
    f = np.fft.rfftfreq(y.size, 1.0 / sample_rate_hz)
    band = np.abs(f - freq_hz) <= BAND_FRACTION * freq_hz
    total = float(spec[1:].sum())
    if total <= 0:
        return 0.0, 0.0
    share = float(spec[band].sum()) / total
    return float(np.sqrt(np.mean(y**2) * share)), share


def pa_per_full_scale(
    path: str | os.PathLike,
    *,
    channel: int = 0,
    level_db: float = CALIBRATOR_DB,
    freq_hz: float = CALIBRATOR_HZ,
) -> float:
    """Sensitivity of a recording chain, Pa per full scale, from a calibrator recording.

    Parameters
    ----------
    path : path-like
        WAV recording of the calibrator tone, made with the settings of the mill recording.
    channel : int
        Channel of the microphone, from 0.
    level_db : float
        The calibrator's level, dB re 20 uPa (94 by default; 114 for a pistonphone's high
        setting).
    freq_hz : float
        The calibrator's frequency, Hz (1000 by default; 250 for many pistonphones).

    Raises
    ------
    ParameterError
        No clear tone at ``freq_hz`` (less than 80 % of the power in its band), or a tone
        above the Nyquist frequency.
    SchemaError
        The file cannot be read as a WAV.
    """
    p = Path(path)
    x, fs = read_wav(p, channel=channel)
    if not 0 < freq_hz < fs / 2:
        raise ParameterError(
            f"{p}: calibrator frequency {freq_hz:g} Hz must lie below the Nyquist "
            f"frequency {fs / 2:g} Hz of the recording"
        )
    rms, share = tone_rms(x, fs, freq_hz)
    if share < MIN_TONE_SHARE or rms <= 0:
        raise ParameterError(
            f"{p}: holds no clear calibrator tone at {freq_hz:g} Hz ({100 * share:.0f} % of "
            f"the power within +-{100 * BAND_FRACTION:g} %, at least {100 * MIN_TONE_SHARE:g} "
            "% needed); give the tone's frequency (--a-calibrator-hz) or --a-pa-per-fs"
        )
    return P_REF_PA * 10 ** (level_db / 20.0) / rms
