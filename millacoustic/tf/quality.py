"""How far to trust a bank: the valid band, band-limited errors and SNR.

The valid band
--------------
``[lo, hi]`` with ``lo = 2 fs / N`` (two bins of the record's resolution; 4 Hz for 0.5 s)
and ``hi`` the lowest frequency above ``lo`` where, at any angle, either the expected
per-bin SNR of the estimate ``r(f) = S_ff(f) H_ref^2 / (fs^2 N s(f))`` falls below
``min_snr_db`` (20 dB), or the force auto-spectrum falls more than ``force_range_db``
(40 dB) below its peak; and at most ``0.45 fs``. Inside it the regularisation gain is
at least ``r / (r + 1) >= 0.99``.

The error measure
-----------------
:func:`band_error` is the relative L2 error of the frequency response inside the band,
``||H_est - H_true|| / ||H_true||`` over the rfft bins in ``[lo, hi]`` of both impulse
responses zero-padded to the same length; by Parseval this is the relative L2 error of
the band-limited impulse responses.
"""

from __future__ import annotations

import numpy as np
import scipy.fft

MIN_SNR_DB = 20.0
FORCE_RANGE_DB = 40.0
MAX_BAND_FRACTION = 0.45


def valid_band(
    freq_hz: np.ndarray,
    S_ff: np.ndarray,
    noise_rec: np.ndarray,
    href2: float,
    fs: float,
    n_samples: int,
    *,
    min_snr_db: float = MIN_SNR_DB,
    force_range_db: float = FORCE_RANGE_DB,
) -> np.ndarray:
    """The band ``[lo, hi]`` (Hz) in which every angle's estimate is trustworthy.

    Parameters
    ----------
    freq_hz : ndarray, (n_freq,)
    S_ff : ndarray, (n_angles, n_freq)
        Summed force auto-spectra (N^2).
    noise_rec : ndarray, (n_freq,)
        Noise variance of a record's DFT bin (Pa^2).
    href2 : float
        Squared reference response magnitude.

    Returns
    -------
    ndarray, (2,)
    """
    lo = 2.0 * fs / n_samples
    r = S_ff * href2 / (fs**2 * np.maximum(noise_rec, 1e-300))[None, :]
    ok = (r >= 10 ** (min_snr_db / 10)) & (
        S_ff >= 10 ** (-force_range_db / 10) * np.max(S_ff, axis=1, keepdims=True)
    )
    ok = np.all(ok, axis=0) & (freq_hz <= MAX_BAND_FRACTION * fs)
    i0 = int(np.searchsorted(freq_hz, lo))
    bad = np.flatnonzero(~ok[i0:])
    i_hi = i0 + (int(bad[0]) - 1 if bad.size else ok.size - 1 - i0)
    if i_hi <= i0:
        return np.array([lo, lo])
    return np.array([lo, float(freq_hz[i_hi])])


def band_mask(freq_hz: np.ndarray, band_hz) -> np.ndarray:
    """Bins inside ``[lo, hi]``."""
    return (freq_hz >= band_hz[0]) & (freq_hz <= band_hz[1])


def band_error(
    ir_est: np.ndarray,
    ir_true: np.ndarray,
    sample_rate_hz: float,
    band_hz,
    n_fft: int | None = None,
) -> np.ndarray:
    """Relative L2 error of the frequency response inside the band, per angle.

    Parameters
    ----------
    ir_est, ir_true : ndarray, (n_angles, n_taps_est), (n_angles, n_taps_true)
        Impulse responses (Pa per N s), tap 0 at the impulse.
    sample_rate_hz : float
    band_hz : (2,)
    n_fft : int, optional
        Common zero-padded length (default: the longer of the two).

    Returns
    -------
    ndarray, (n_angles,)
        ``||H_est - H_true|| / ||H_true||`` over the bins in the band.
    """
    a, b = np.atleast_2d(ir_est), np.atleast_2d(ir_true)
    n = int(n_fft or max(a.shape[1], b.shape[1]))
    A, B = scipy.fft.rfft(a, n, axis=-1), scipy.fft.rfft(b, n, axis=-1)
    m = band_mask(np.fft.rfftfreq(n, 1 / sample_rate_hz), band_hz)
    return np.sqrt(
        np.sum(np.abs(A[:, m] - B[:, m]) ** 2, axis=1)
        / np.maximum(np.sum(np.abs(B[:, m]) ** 2, axis=1), 1e-300)
    )


def snr_db(P: np.ndarray, noise_rec: np.ndarray) -> float:
    """Pressure SNR of a set of hits (dB): mean record power over noise power, minus one.

    Parameters
    ----------
    P : ndarray, (K, n_freq) complex
        rfft of the records.
    noise_rec : ndarray, (n_freq,)
    """
    w = np.full(P.shape[1], 2.0)
    w[0] = 1.0
    if P.shape[1] > 1:
        w[-1] = 1.0
    total = float(np.mean(np.sum(w * np.abs(P) ** 2, axis=1)))
    noise = float(np.sum(w * noise_rec))
    return float(10 * np.log10(max(total / max(noise, 1e-300) - 1.0, 1e-12)))
