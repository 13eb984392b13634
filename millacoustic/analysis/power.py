"""The power A^2 of the microphone pressure and its envelope.

The paper (Hosseini et al. 2011, Fig. 10) compares the power ``A^2`` of the on-shell
pressure, normalised to its maximum. Here ``A^2 = p^2`` is first averaged over short
frames (about 1 ms: the *frame power*, for the angle view) and then low-pass filtered and
decimated to the *envelope* (about 100 Hz: the periodicity analysis and Fig. 10).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal as sps

from ..errors import ParameterError

#: target rate of the frame power (Hz): 1 ms frames
FRAME_RATE_HZ = 1000.0
#: lowest rate of the envelope (Hz): 10 ms resolution in the Fig. 10 view
ENVELOPE_RATE_HZ = 100.0


@dataclass(frozen=True)
class PowerEnvelope:
    """Frame power and envelope of one pressure record.

    Attributes
    ----------
    frame_power : ndarray (n_frames,)
        Mean of ``p^2`` over consecutive frames of ``frame_len`` samples, Pa^2.
    frame_rate_hz : float
        Rate of ``frame_power``.
    frame_t0_s : float
        Time of the centre of frame 0, s.
    envelope : ndarray (n_env,)
        ``frame_power`` low-pass filtered (zero phase) and decimated, Pa^2.
    envelope_rate_hz : float
        Rate of ``envelope``.
    envelope_t0_s : float
        Time of envelope sample 0, s (the same instant as frame 0).
    """

    frame_power: np.ndarray
    frame_rate_hz: float
    frame_t0_s: float
    envelope: np.ndarray
    envelope_rate_hz: float
    envelope_t0_s: float

    def envelope_time(self) -> np.ndarray:
        """Times of the envelope samples, s, shape (n_env,)."""
        return self.envelope_t0_s + np.arange(self.envelope.size) / self.envelope_rate_hz

    def frame_time(self) -> np.ndarray:
        """Times of the frame centres, s, shape (n_frames,)."""
        return self.frame_t0_s + np.arange(self.frame_power.size) / self.frame_rate_hz


def frame_power(pressure: np.ndarray, frame_len: int) -> np.ndarray:
    """Mean of ``pressure**2`` over consecutive frames of ``frame_len`` samples.

    Parameters
    ----------
    pressure : ndarray (n,)
        Pressure, Pa.
    frame_len : int
        Samples per frame (>= 1). A trailing partial frame is dropped.

    Returns
    -------
    ndarray (n // frame_len,)
        Frame power, Pa^2, float64.
    """
    if frame_len < 1:
        raise ParameterError(f"frame_len={frame_len} must be a positive integer")
    n = (pressure.size // frame_len) * frame_len
    p = np.asarray(pressure[:n], dtype=np.float64).reshape(-1, frame_len)
    return np.einsum("ij,ij->i", p, p) / frame_len


def power_envelope(
    pressure: np.ndarray,
    sample_rate_hz: float,
    *,
    min_envelope_rate_hz: float = ENVELOPE_RATE_HZ,
    t0_s: float = 0.0,
) -> PowerEnvelope:
    """Frame power (about 1 kHz) and envelope (at least ``min_envelope_rate_hz``) of ``p^2``.

    Parameters
    ----------
    pressure : ndarray (n,)
        Pressure, Pa; sample ``k`` at ``t0_s + k / sample_rate_hz``.
    sample_rate_hz : float
        Sampling rate of ``pressure``, Hz.
    min_envelope_rate_hz : float
        Lowest acceptable envelope rate, Hz; it must cover the highest mill order analysed
        with margin (default 100 Hz = 10 ms, order 100 at 24 rpm).
    t0_s : float
        Time of the first sample, s.

    Returns
    -------
    PowerEnvelope
    """
    fs = float(sample_rate_hz)
    q1 = max(1, int(round(fs / FRAME_RATE_HZ)))
    fp = frame_power(pressure, q1)
    frame_rate = fs / q1
    q2 = max(1, int(frame_rate // max(min_envelope_rate_hz, 1e-9)))
    if q2 > 1 and fp.size > 8 * q2:
        env = sps.resample_poly(fp, 1, q2, padtype="line")
    else:
        q2 = 1
        env = fp.copy()
    t_frame0 = t0_s + (q1 - 1) / (2.0 * fs)
    return PowerEnvelope(fp, frame_rate, t_frame0, env, frame_rate / q2, t_frame0)


def normalise_max(power: np.ndarray) -> np.ndarray:
    """``power / max(power)`` (the paper's Fig. 10 normalisation); dimensionless."""
    m = float(np.max(power))
    return power / m if m > 0 else np.zeros_like(power)


def normalise_robust(power: np.ndarray) -> np.ndarray:
    """``power / median(power)``: insensitive to a few loud impacts; dimensionless."""
    m = float(np.median(power))
    return power / m if m > 0 else np.zeros_like(power)
