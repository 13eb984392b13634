"""The acoustic view: Welch PSD, octave / third-octave band levels, and the
revolution-synchronous average of the power against the microphone's lab angle.

Band levels follow the base-10 bands of IEC 61260-1: third-octave mid-band frequencies
``f_m = 1000 * 10^(k / 10)`` Hz, octaves every third of those (``k`` a multiple of 3),
band edges ``f_m * 10^(-+b / 20)`` with ``b = 1`` (third octaves) or ``3`` (octaves).
Levels are in dB re 20 uPa: ``L = 10 log10(integral of the PSD over the band / p_ref^2)``,
for a pressure in Pa. For an uncalibrated record (a WAV without ``--a-pa-per-fs`` or a
calibrator tone; full scale = 1) they are in dBFS instead, ``p_ref^2 = 1/2`` (AES17: a
full-scale sine is 0 dBFS), and never drawn on the same axis as levels in dB re 20 uPa.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal as sps

from ..errors import ParameterError

P_REF_PA = 20e-6
#: reference mean square of dBFS (full scale = 1): a full-scale sine is 0 dBFS (AES17)
FS_REF_MEAN_SQUARE = 0.5
LEVEL_UNIT_PA = "dB re 20 uPa"
LEVEL_UNIT_FS = "dBFS"
#: width of the circular smoothing behind the loudest lab angle (degrees)
LOUDEST_SMOOTH_DEG = 30.0


def welch_psd(
    pressure: np.ndarray, sample_rate_hz: float, *, resolution_hz: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided power spectral density of the pressure (Welch, Hann, 50 % overlap).

    Parameters
    ----------
    pressure : ndarray (n,)
        Pressure, Pa.
    sample_rate_hz : float
        Sampling rate, Hz.
    resolution_hz : float, optional
        Wanted bin width, Hz; segments are the next power of two of ``fs / resolution``
        samples (default about 4 Hz: 8192 samples at 25.6 kHz, 0.32 s), at most the record.

    Returns
    -------
    freq_hz : ndarray (m,)
    psd_pa2_hz : ndarray (m,)
        Pa^2/Hz; ``sum(psd) * df`` is the variance of the pressure.
    """
    fs = float(sample_rate_hz)
    res = resolution_hz or 4.0
    nper = int(2 ** np.ceil(np.log2(max(fs / res, 16))))
    nper = min(nper, pressure.size)
    f, p = sps.welch(
        np.asarray(pressure, dtype=np.float64),
        fs,
        window="hann",
        nperseg=nper,
        noverlap=nper // 2,
        detrend="constant",
        scaling="density",
    )
    return f, p


def band_centres(fraction: int, f_lo_hz: float, f_hi_hz: float) -> np.ndarray:
    """Exact base-10 mid-band frequencies (Hz) of bands wholly inside ``[f_lo, f_hi]``.

    Parameters
    ----------
    fraction : int
        1 (octave) or 3 (third octave).
    """
    if fraction not in (1, 3):
        raise ParameterError(f"fraction={fraction} must be 1 (octave) or 3 (third octave)")
    step = 3 if fraction == 1 else 1
    half = 10 ** ((3 // fraction) / 20)  # edge ratio
    ks = np.arange(-40, 14)
    ks = ks[ks % step == 0]
    fm = 1000.0 * 10 ** (ks / 10)
    ok = (fm / half >= f_lo_hz) & (fm * half <= f_hi_hz)
    return fm[ok]


def band_levels(
    freq_hz: np.ndarray,
    psd: np.ndarray,
    *,
    fraction: int = 3,
    min_bins: float = 3.0,
    ref_pa2: float = P_REF_PA**2,
) -> tuple[np.ndarray, np.ndarray]:
    """Band levels (dB re 20 uPa) from a one-sided PSD, exact fractional-bin overlap.

    Each PSD bin ``i`` is taken as constant over ``[f_i - df/2, f_i + df/2]``; a band's
    power is the sum of ``psd_i`` times the overlap of that interval with the band.

    Parameters
    ----------
    freq_hz, psd : ndarray (m,)
        Equally spaced bins from :func:`welch_psd`, Pa^2/Hz.
    fraction : int
        1 (octave) or 3 (third octave).
    min_bins : float
        Only bands at least this many bins wide (narrower ones are not resolved).
    ref_pa2 : float
        Reference mean square: ``(20 uPa)^2`` (dB SPL), or :data:`FS_REF_MEAN_SQUARE`
        (dBFS) for a record in full-scale units.

    Returns
    -------
    centre_hz, level_db : ndarray (n_bands,)
    """
    df = float(freq_hz[1] - freq_hz[0])
    half = 10 ** ((3 // fraction) / 20)
    lo_lim = max(df / 2, min_bins * df / (half - 1 / half))
    fm = band_centres(fraction, lo_lim, float(freq_hz[-1]) + df / 2)
    lo_e = freq_hz - df / 2
    hi_e = freq_hz + df / 2
    out = np.empty(fm.size)
    for j, c in enumerate(fm):
        a, b = c / half, c * half
        ov = np.clip(np.minimum(hi_e, b) - np.maximum(lo_e, a), 0.0, None)
        out[j] = float(np.sum(psd * ov))
    with np.errstate(divide="ignore"):
        return fm, 10 * np.log10(out / ref_pa2)


def overall_level_db(pressure: np.ndarray, *, ref_pa2: float = P_REF_PA**2) -> float:
    """Overall level of the mean-removed pressure: dB re 20 uPa, or dBFS with
    ``ref_pa2 = FS_REF_MEAN_SQUARE`` (see :func:`band_levels`)."""
    p = np.asarray(pressure, dtype=np.float64)
    return float(10 * np.log10(np.var(p) / ref_pa2))


@dataclass(frozen=True)
class SyncAverage:
    """Power against the microphone's lab angle, averaged over revolutions."""

    angle_deg: np.ndarray  #: (n_bins,) bin centres, 0 = bottom, counter-clockwise
    power: np.ndarray  #: (n_bins,) mean power in the bin / mean power (NaN in empty bins)
    count: np.ndarray  #: (n_bins,) samples per bin
    loudest_deg: float  #: bin centre of the maximum of the profile smoothed over 30 degrees


def lab_angle_deg(
    t_s: np.ndarray, *, theta0_deg: float, t_ref_s: float, period_s: float
) -> np.ndarray:
    """Lab angle of a mill-frame point that is at ``theta0_deg`` at ``t_ref_s``, for a mill
    turning counter-clockwise once per ``period_s``: in [0, 360)."""
    return np.mod(theta0_deg + 360.0 * (np.asarray(t_s) - t_ref_s) / period_s, 360.0)


def sync_average(power: np.ndarray, angle_deg: np.ndarray, *, n_bins: int = 72) -> SyncAverage:
    """Revolution-synchronous average of ``power`` in ``n_bins`` lab-angle bins.

    Parameters
    ----------
    power : ndarray (n,)
        Power samples (e.g. the frame power), Pa^2.
    angle_deg : ndarray (n,)
        Lab angle of the microphone at each sample, degrees in [0, 360).
    n_bins : int
        Bins over 360 degrees (72 = 5 degrees).
    """
    if n_bins < 1:
        raise ParameterError(f"n_bins={n_bins} must be a positive integer")
    idx = np.minimum((np.asarray(angle_deg) * n_bins / 360.0).astype(np.int64), n_bins - 1)
    s = np.bincount(idx, weights=power, minlength=n_bins)
    c = np.bincount(idx, minlength=n_bins)
    mean = float(np.mean(power))
    with np.errstate(invalid="ignore", divide="ignore"):
        avg = s / c / (mean if mean > 0 else np.nan)
    centres = (np.arange(n_bins) + 0.5) * 360.0 / n_bins
    # the loudest direction from the profile smoothed over LOUDEST_SMOOTH_DEG (circularly),
    # so that one noisy bin does not decide
    width = max(1, int(round(LOUDEST_SMOOTH_DEG * n_bins / 360.0))) | 1
    filled = np.where(np.isfinite(avg), avg, np.nanmean(avg) if np.any(c) else 0.0)
    smooth = np.convolve(
        np.concatenate(
            [filled[-(width // 2) :] if width > 1 else filled[:0], filled, filled[: width // 2]]
        ),
        np.ones(width) / width,
        mode="valid",
    )
    loud = float(centres[int(np.argmax(smooth))]) if np.any(c) else float("nan")
    return SyncAverage(centres, avg, c, loud)
