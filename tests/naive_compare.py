"""Slow, obviously correct twins of the compare stage's fast functions."""

from __future__ import annotations

import cmath
import math

import numpy as np


def naive_dtft(x, f_hz: float, rate_hz: float) -> complex:
    """``sum_n x[n] exp(-2 pi i f n / rate)`` by a plain loop."""
    s = 0j
    for n, v in enumerate(x):
        s += v * cmath.exp(-2j * math.pi * f_hz * n / rate_hz)
    return s


def naive_comb_argmax(
    xw, rate_hz: float, orders, weights, lo_hz: float, hi_hz: float, n_grid: int = 2001
) -> float:
    """Maximiser of ``sum_k w_k |X(k f)|^2`` on a dense grid, DTFT by explicit sums."""
    n = np.arange(len(xw))
    best, f_best = -1.0, lo_hz
    for f in np.linspace(lo_hz, hi_hz, n_grid):
        s = 0.0
        for k, w in zip(orders, weights, strict=True):
            re = float(np.sum(xw * np.cos(2 * np.pi * k * f * n / rate_hz)))
            im = float(np.sum(xw * np.sin(2 * np.pi * k * f * n / rate_hz)))
            s += w * (re * re + im * im)
        if s > best:
            best, f_best = s, f
    return float(f_best)


def naive_frame_power(p, frame_len: int) -> np.ndarray:
    """Mean square of each whole frame, by loops."""
    out = []
    for i in range(len(p) // frame_len):
        acc = 0.0
        for v in p[i * frame_len : (i + 1) * frame_len]:
            acc += float(v) * float(v)
        out.append(acc / frame_len)
    return np.array(out)


def naive_band_power(freq_hz, psd, lo_hz: float, hi_hz: float) -> float:
    """Integral of a piecewise-constant PSD over ``[lo, hi]``, bin by bin."""
    df = freq_hz[1] - freq_hz[0]
    total = 0.0
    for f, v in zip(freq_hz, psd, strict=True):
        a, b = f - df / 2, f + df / 2
        overlap = min(b, hi_hz) - max(a, lo_hz)
        if overlap > 0:
            total += v * overlap
    return total


def naive_sync_average(power, angle_deg, n_bins: int) -> np.ndarray:
    """Mean power per angle bin / overall mean, by loops."""
    sums = [0.0] * n_bins
    counts = [0] * n_bins
    for p, a in zip(power, angle_deg, strict=True):
        j = min(int(a / (360.0 / n_bins)), n_bins - 1)
        sums[j] += p
        counts[j] += 1
    mean = sum(power) / len(power)
    return np.array([s / c / mean if c else np.nan for s, c in zip(sums, counts, strict=True)])


def naive_buzzer(
    n: int,
    fs: float,
    pass_times_s,
    freq_hz: float,
    duration_s: float,
    amplitude_pa: float,
    ramp_s: float,
) -> np.ndarray:
    """The buzzer bursts alone, sample by sample."""
    out = np.zeros(n)
    for k in range(n):
        t = k / fs
        for tp in pass_times_s:
            tau = t - tp
            if 0 <= tau <= duration_s:
                g = 1.0
                if tau < ramp_s:
                    g = 0.5 - 0.5 * math.cos(math.pi * tau / ramp_s)
                elif tau > duration_s - ramp_s:
                    g = 0.5 - 0.5 * math.cos(math.pi * (duration_s - tau) / ramp_s)
                out[k] += amplitude_pa * g * math.sin(2 * math.pi * freq_hz * tau)
    return out
