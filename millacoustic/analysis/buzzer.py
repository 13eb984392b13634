"""The microphone-tracking buzzer: a short tone each time the microphone passes a mark.

In the paper's set-up a buzzer of known frequency sounds on the recording each time the
rotating microphone passes a fixed mark in the lab, once per revolution. The passes give
the rotation period and phase (the microphone's lab angle in time); the tone itself must
be notched out before the power analysis, or it adds a once-per-turn line of its own.

A burst starting at ``t_pass`` lasts ``duration_s`` and has raised-cosine ramps of
``ramp_s`` at both ends, so its centre is at ``t_pass + duration_s / 2``. Detection finds
the centre (midpoint of the half-level crossings of the zero-phase tone envelope, exact
for a symmetric burst) and returns ``t_pass = centre - duration_s / 2``.

All times here are measured from the first sample (sample ``k`` at ``k / fs``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy import fft as spfft

from ..errors import ParameterError

log = logging.getLogger("millac")

#: half-width of the notch's flat stop band (Hz)
NOTCH_HALF_WIDTH_HZ = 100.0
#: default ramp of a generated burst (s)
RAMP_S = 0.005
#: the tone must stand this many times (amplitude) above the median in-band envelope
#: (noise alone reaches about 3.5 times its median once in a minute at 50 Hz bandwidth)
MIN_CONTRAST = 6.0


def add_buzzer(
    pressure: np.ndarray,
    sample_rate_hz: float,
    *,
    pass_times_s,
    freq_hz: float,
    duration_s: float,
    amplitude_pa: float,
    ramp_s: float = RAMP_S,
) -> np.ndarray:
    """Add a buzzer burst at each pass of the microphone (a copy; the input is unchanged).

    Parameters
    ----------
    pressure : ndarray (n,)
        Pressure, Pa.
    sample_rate_hz : float
        Its sampling rate, Hz.
    pass_times_s : array_like (n_passes,)
        Onsets of the bursts, s from the first sample. Bursts beyond the record are cut.
    freq_hz : float
        Tone frequency, Hz, below the Nyquist frequency.
    duration_s : float
        Length of each burst, s (ramps included).
    amplitude_pa : float
        Peak amplitude of the tone, Pa.
    ramp_s : float
        Raised-cosine ramps at both ends, s (default 5 ms); at most ``duration_s / 2``.

    Returns
    -------
    ndarray (n,)
        ``pressure`` plus the bursts, in the dtype of ``pressure`` (float64 for ints).
    """
    fs = float(sample_rate_hz)
    if not 0 < freq_hz < fs / 2:
        raise ParameterError(f"buzzer freq_hz={freq_hz} must be in (0, {fs / 2}) (Nyquist)")
    if duration_s <= 0:
        raise ParameterError(f"buzzer duration_s={duration_s} must be positive")
    ramp = min(max(ramp_s, 0.0), duration_s / 2)
    p = np.asarray(pressure)
    out = p.astype(np.float64 if p.dtype.kind != "f" else p.dtype, copy=True)
    nb = int(np.ceil(duration_s * fs)) + 1
    for tp in np.atleast_1d(np.asarray(pass_times_s, dtype=np.float64)):
        k0 = int(np.ceil(tp * fs))
        k = np.arange(k0, k0 + nb)
        tau = k / fs - tp  # time into the burst
        keep = (k >= 0) & (k < out.size) & (tau <= duration_s)
        k, tau = k[keep], tau[keep]
        g = np.ones_like(tau)
        if ramp > 0:
            up, down = tau < ramp, tau > duration_s - ramp
            g[up] = 0.5 - 0.5 * np.cos(np.pi * tau[up] / ramp)
            g[down] = 0.5 - 0.5 * np.cos(np.pi * (duration_s - tau[down]) / ramp)
        out[k] += (amplitude_pa * g * np.sin(2 * np.pi * freq_hz * tau)).astype(out.dtype)
    return out


def _band_mask(n: int, fs: float, freq_hz: float, half_width_hz: float) -> np.ndarray:
    """Zero-phase band mask on the rfft bins: 1 within ``+-half_width``, cosine taper to
    0 at ``+-2 half_width``."""
    f = spfft.rfftfreq(n, 1.0 / fs)
    d = np.abs(f - freq_hz)
    m = np.zeros_like(f)
    m[d <= half_width_hz] = 1.0
    tap = (d > half_width_hz) & (d < 2 * half_width_hz)
    m[tap] = 0.5 + 0.5 * np.cos(np.pi * (d[tap] - half_width_hz) / half_width_hz)
    return m


def _half_width(duration_s: float | None) -> float:
    """Half-width of the tone band, Hz: the burst's main lobe (about 2 / duration)."""
    return 25.0 if duration_s is None else max(3.0 / duration_s, 5.0)


@dataclass(frozen=True)
class BuzzerPasses:
    """Passes of the microphone found from the buzzer.

    Attributes
    ----------
    pass_times_s : ndarray (n_passes,)
        Onsets, s from the first sample.
    period_s, period_uncertainty_s : float
        Rotation period from a straight line through the passes and its standard
        uncertainty, s (NaN with fewer than 2 passes; uncertainty NaN with fewer than 3).
    phase_s : float
        The line's onset of revolution 0, s from the first sample.
    freq_hz, duration_s : float
        Tone frequency and burst length used, Hz and s.
    contrast : float
        Tone level over the in-band background (amplitude ratio).
    """

    pass_times_s: np.ndarray
    period_s: float
    period_uncertainty_s: float
    phase_s: float
    freq_hz: float
    duration_s: float
    contrast: float

    @property
    def n_passes(self) -> int:
        return int(self.pass_times_s.size)


def tone_envelope(
    pressure: np.ndarray, sample_rate_hz: float, *, freq_hz: float, half_width_hz: float
) -> np.ndarray:
    """Zero-phase amplitude envelope of ``pressure`` in the band ``freq_hz +- half_width_hz``
    (the magnitude of the band's analytic signal), Pa, shape (n,)."""
    n = pressure.size
    X = spfft.rfft(np.asarray(pressure, dtype=np.float64))
    X *= _band_mask(n, sample_rate_hz, freq_hz, half_width_hz)
    full = np.zeros(n, dtype=np.complex128)
    full[: X.size] = X
    full[1 : (n + 1) // 2] *= 2.0  # analytic signal: double positive, drop negative
    return np.abs(spfft.ifft(full))


def detect_buzzer(
    pressure: np.ndarray,
    sample_rate_hz: float,
    *,
    freq_hz: float,
    duration_s: float | None = None,
) -> BuzzerPasses:
    """Find the buzzer passes: tone envelope, threshold, half-level crossings.

    Parameters
    ----------
    pressure : ndarray (n,)
        Pressure, Pa.
    sample_rate_hz : float
        Sampling rate, Hz.
    freq_hz : float
        Tone frequency, Hz.
    duration_s : float, optional
        Burst length, s. Without it the median half-level width is used (shorter than
        the burst by one ramp, so the onsets come half a ramp late).

    Returns
    -------
    BuzzerPasses
        With no passes (and NaN period) when no tone stands ``MIN_CONTRAST`` times above
        the in-band background.
    """
    fs = float(sample_rate_hz)
    if not 0 < freq_hz < fs / 2:
        raise ParameterError(
            f"buzzer_hz={freq_hz} must be in (0, {fs / 2}) (Nyquist at sample_rate_hz={fs})"
        )
    env = tone_envelope(pressure, fs, freq_hz=freq_hz, half_width_hz=_half_width(duration_s))
    nan = float("nan")
    background = float(np.median(env))
    top = float(np.max(env))
    dur = duration_s if duration_s is not None else nan
    if not top > MIN_CONTRAST * background:
        return BuzzerPasses(np.empty(0), nan, nan, nan, freq_hz, dur, top / max(background, 1e-300))
    starts, stops = _runs(env, background + 0.5 * (top - background))
    # level of the bursts: the median of their peaks, robust to one loud pass
    peaks = np.array([env[a:b].max() for a, b in zip(starts, stops, strict=True)])
    level = float(np.median(peaks))
    if not level > MIN_CONTRAST * background:
        return BuzzerPasses(
            np.empty(0), nan, nan, nan, freq_hz, dur, level / max(background, 1e-300)
        )
    thr = background + 0.5 * (level - background)
    starts, stops = _runs(env, thr)
    t_up = _crossing(env, starts, thr) / fs
    t_dn = _crossing(env, stops, thr) / fs
    width = t_dn - t_up
    min_width = 0.3 * duration_s if duration_s is not None else 2e-3
    ok = width >= min_width
    t_up, t_dn = t_up[ok], t_dn[ok]
    if duration_s is None:
        dur = float(np.median(t_dn - t_up)) if t_up.size else nan
    centre = 0.5 * (t_up + t_dn)
    passes = centre - dur / 2
    period, unc, phase = _line_fit(passes)
    return BuzzerPasses(passes, period, unc, phase, freq_hz, dur, level / max(background, 1e-300))


def _runs(env: np.ndarray, thr: float) -> tuple[np.ndarray, np.ndarray]:
    """Start (first above) and stop (first below) indices of runs of ``env > thr`` that
    begin and end inside the record."""
    above = env > thr
    d = np.diff(above.astype(np.int8))
    starts = np.flatnonzero(d == 1) + 1
    stops = np.flatnonzero(d == -1) + 1
    if stops.size and starts.size and stops[0] < starts[0]:
        stops = stops[1:]
    m = min(starts.size, stops.size)
    return starts[:m], stops[:m]


def _crossing(env: np.ndarray, idx: np.ndarray, thr: float) -> np.ndarray:
    """Fractional sample index where ``env`` crosses ``thr`` between ``idx - 1`` and ``idx``."""
    y0, y1 = env[idx - 1], env[idx]
    return idx - 1 + (thr - y0) / (y1 - y0)


def _line_fit(passes: np.ndarray) -> tuple[float, float, float]:
    """Period, its standard uncertainty and phase of ``t = phase + period * rev``."""
    nan = float("nan")
    if passes.size < 2:
        return nan, nan, (float(passes[0]) if passes.size else nan)
    t0 = float(np.median(np.diff(passes)))
    rev = np.round((passes - passes[0]) / t0)
    A = np.column_stack([np.ones_like(rev), rev])
    coef, *_ = np.linalg.lstsq(A, passes, rcond=None)
    phase, period = float(coef[0]), float(coef[1])
    if passes.size < 3:
        return period, nan, phase
    resid = passes - A @ coef
    s2 = float(resid @ resid) / (passes.size - 2)
    unc = float(np.sqrt(s2 / np.sum((rev - rev.mean()) ** 2)))
    return period, unc, phase


def notch_buzzer(
    pressure: np.ndarray,
    sample_rate_hz: float,
    *,
    freq_hz: float,
    duration_s: float | None = None,
    half_width_hz: float | None = None,
) -> np.ndarray:
    """Remove the buzzer tone: a zero-phase band stop around ``freq_hz``.

    The stop band is flat over ``freq_hz +- half_width_hz`` and tapers (raised cosine) to
    pass at twice that. The default, ``max(NOTCH_HALF_WIDTH_HZ, 3 / duration_s)``, covers
    the spread of 5 ms ramps: it leaves under 1e-3 of a burst's energy. The mill's sound in
    that band goes too, at all times alike, so the periodicity of the power is untouched.

    Returns
    -------
    ndarray (n,) float64
    """
    fs = float(sample_rate_hz)
    if not 0 < freq_hz < fs / 2:
        raise ParameterError(f"buzzer_hz={freq_hz} must be in (0, {fs / 2}) (Nyquist)")
    if half_width_hz is None:
        half_width_hz = max(NOTCH_HALF_WIDTH_HZ, _half_width(duration_s))
    n = pressure.size
    X = spfft.rfft(np.asarray(pressure, dtype=np.float64))
    X *= 1.0 - _band_mask(n, fs, freq_hz, half_width_hz)
    return spfft.irfft(X, n)
