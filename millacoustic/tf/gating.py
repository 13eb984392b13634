"""Hit gating: DC removal, pulse detection, and rejection of unusable hits with a reason.

A hit is rejected, before any averaging, when its force record shows

* ``missing pulse``: no sample exceeds ``pulse_snr`` times the force noise (robust MAD);
  the reason hints at a hammer of negative polarity where the force dips below minus that;
* ``double hit``: a second pulse (a region above ``double_fraction`` of the peak, separate
  from the first) or a dip inside the pulse below half of the smaller of its two maxima;
* ``implausible pulse``: the pulse lasts longer than ``max_pulse_s`` (20 ms; a rubber tip's
  lasts about 1 ms): not a hammer's, or a record labelled with the wrong sample rate;
* ``clipped force``: ``clip_samples`` or more consecutive samples within ``clip_tol`` of the
  largest (a flat top: an overloaded amplifier or ADC);
* ``clipped pressure``: ``clip_samples`` consecutive samples at exactly the extreme value
  of the microphone channel (an ADC at its rail; ``clip_tol_pressure``: the low modes of the
  shell make broad, smooth pressure peaks that would pass the force's tolerance).

A pulse as short as the hard tip's (a few samples) cannot show a flat top of
``clip_samples``; such a clipped hit is caught as an outlier.

Outliers against the other hits at the same angle are found later, by the held-out
prediction error (:mod:`millacoustic.tf.deconv`).

DC offsets are removed from both channels: the force by the median of the record outside
the pulse, the pressure by the median of the pre-trigger (the samples before the pulse),
or by the record mean if there is no pre-trigger of at least ``min_pretrigger`` samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: MAD -> standard deviation of a normal distribution
MAD_SIGMA = 1.4826


@dataclass(frozen=True)
class GateSettings:
    """Thresholds of the gate (dimensionless unless stated)."""

    pulse_snr: float = 20.0
    double_fraction: float = 0.05
    clip_tol: float = 1e-4
    clip_tol_pressure: float = 1e-9
    clip_samples: int = 3
    min_pretrigger: int = 32
    window_margin_s: float = 1e-3
    max_pulse_s: float = 0.02  #: a longer force pulse is no hammer's (or a wrong sample rate)


@dataclass(frozen=True)
class GatedHits:
    """Result of :func:`gate_hits`.

    Attributes
    ----------
    force_n, pressure_pa : ndarray, (n_hits, n_samples)
        DC-free records; the force is windowed to its pulse (zero outside it, with
        ``window_margin_s`` of tapered margin), never rescaled.
    used : ndarray of bool, (n_hits,)
    reasons : list of str
        Empty for a used hit, else why it was rejected.
    pulse_start, pulse_end : ndarray of int, (n_hits,)
        First and last sample of the (first) pulse; -1 if none.
    force_noise_n : ndarray, (n_hits,)
        Robust standard deviation of the force outside its pulse (N).
    """

    force_n: np.ndarray
    pressure_pa: np.ndarray
    used: np.ndarray
    reasons: list
    pulse_start: np.ndarray
    pulse_end: np.ndarray
    force_noise_n: np.ndarray


def _median(x: np.ndarray) -> float:
    """``np.median`` of a finite 1-D array, the same value by the same arithmetic (the
    middle element, or the mean of the two middle ones), without its overhead: a hit's
    gate takes six medians of its records, and numpy's own checks cost more than the
    partition itself at these lengths."""
    n = x.size
    k = n // 2
    if n % 2:
        return float(np.partition(x, k)[k])
    part = np.partition(x, (k - 1, k))
    return float((part[k - 1] + part[k]) / 2)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True in a 1-D mask."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _flat_top(x: np.ndarray, tol: float, count: int) -> int:
    """Longest run of samples within ``tol * max`` of the maximum of ``x``."""
    top = float(np.max(x))
    if top <= 0:
        return 0
    runs = _runs(x >= top * (1 - tol))
    return max(e - s + 1 for s, e in runs) if runs else 0


def _gate_one(f: np.ndarray, p: np.ndarray, fs: float, g: GateSettings):
    """Gate one hit; returns (force, pressure, reason, start, end, noise)."""
    med = _median(f)
    f = f - med
    noise = MAD_SIGMA * _median(np.abs(f - _median(f)))
    peak = float(np.max(f))
    scale = max(float(np.max(np.abs(f))), 1e-300)
    if peak <= g.pulse_snr * max(noise, 1e-12 * scale) or peak <= 0:
        low = float(np.min(f))
        hint = ""
        if -low > g.pulse_snr * max(noise, 1e-12 * scale) and -low > peak:
            hint = (
                f"; the force dips to {low:.3g} N: a hammer of negative polarity? negate "
                "the force (millac import negates it by itself)"
            )
        return (
            f,
            p - float(np.mean(p)),
            f"missing pulse (peak force {peak:.3g} N, noise {noise:.3g} N{hint})",
            -1,
            -1,
            noise,
        )
    i_pk = int(np.argmax(f))
    thr = max(g.double_fraction * peak, 5 * noise)
    regions = _runs(f > thr)
    main = next(r for r in regions if r[0] <= i_pk <= r[1])
    # refine the noise outside the pulse, and the DC of the force from there
    outside = np.ones(f.size, bool)
    outside[max(0, main[0] - 5) : main[1] + 6] = False
    if outside.sum() > 16:
        dc = _median(f[outside])
        f = f - dc
        noise = MAD_SIGMA * _median(np.abs(f[outside]))
    start, end = main
    # the pulse begins where the force leaves the noise, a little before crossing thr
    lo = start
    while lo > 0 and f[lo - 1] > 3 * noise:
        lo -= 1
    hi = end
    while hi < f.size - 1 and f[hi + 1] > 3 * noise:
        hi += 1
    # pressure DC: the pre-trigger
    pre = lo - int(g.window_margin_s * fs)
    if pre >= g.min_pretrigger:
        p = p - _median(p[:pre])
    else:
        p = p - float(np.mean(p))
    if (hi - lo + 1) / fs > g.max_pulse_s:
        return (
            f,
            p,
            f"implausible pulse (it lasts {(hi - lo + 1) / fs:.3g} s at {fs:g} Hz; a hammer "
            f"pulse lasts under {1e3 * g.max_pulse_s:g} ms: is the sample rate right?)",
            lo,
            hi,
            noise,
        )
    others = [r for r in regions if r != main and np.max(f[r[0] : r[1] + 1]) > thr]
    if others:
        r = max(others, key=lambda r: np.max(f[r[0] : r[1] + 1]))
        pk2 = float(np.max(f[r[0] : r[1] + 1]))
        dt_ms = 1e3 * (r[0] - start) / fs
        reason = (
            f"double hit (second pulse at {dt_ms:.2f} ms, {100 * pk2 / peak:.0f} % of the first)"
        )
        return f, p, reason, lo, hi, noise
    seg = f[start : end + 1]
    # a dip between two maxima inside the main pulse (a rebound during contact): the
    # valley depth below the lower of the maxima on its left and right
    rim = np.minimum(np.maximum.accumulate(seg), np.maximum.accumulate(seg[::-1])[::-1])
    j = int(np.argmax(rim - seg))
    if rim[j] - seg[j] > 0.3 * rim[j] and rim[j] > 0.2 * peak:
        return (
            f,
            p,
            f"double hit (force dips to {100 * seg[j] / peak:.0f} % of the peak inside the pulse)",
            lo,
            hi,
            noise,
        )
    n_flat = _flat_top(seg, g.clip_tol, g.clip_samples)
    if n_flat >= g.clip_samples:
        return (
            f,
            p,
            f"clipped force (flat top of {n_flat} samples at {peak:.4g} N)",
            lo,
            hi,
            noise,
        )
    for sign in (1.0, -1.0):
        n_flat = _flat_top(sign * p, g.clip_tol_pressure, g.clip_samples)
        if n_flat >= g.clip_samples and np.max(sign * p) > 0:
            return (
                f,
                p,
                f"clipped pressure (flat top of {n_flat} samples at "
                f"{sign * np.max(sign * p):.4g} Pa)",
                lo,
                hi,
                noise,
            )
    return f, p, "", lo, hi, noise


def force_window(n: int, start: int, end: int, margin: int) -> np.ndarray:
    """A force window: 1 over ``[start, end]``, half-Hann tapers of ``margin`` samples, 0 else.

    Its peak is 1 and the force is never rescaled (no ``N / sum(w)`` normalisation).
    """
    w = np.zeros(n)
    a = max(0, start - margin)
    b = min(n, end + margin + 1)
    w[max(0, start) : min(n, end + 1)] = 1.0
    if margin > 0:
        ramp = 0.5 - 0.5 * np.cos(np.pi * (np.arange(margin) + 0.5) / margin)
        left = np.arange(a, max(0, start))
        w[left] = ramp[margin - (start - left)]
        right = np.arange(min(n, end + 1), b)
        w[right] = ramp[::-1][right - end - 1]
    return w


def gate_hits(
    force_n: np.ndarray,
    pressure_pa: np.ndarray,
    sample_rate_hz: float,
    settings: GateSettings | None = None,
) -> GatedHits:
    """Remove DC, detect the pulse of each hit and reject unusable hits with a reason.

    Parameters
    ----------
    force_n, pressure_pa : ndarray, (n_hits, n_samples)
        Raw records (N, Pa).
    sample_rate_hz : float
    settings : GateSettings, optional

    Returns
    -------
    GatedHits
    """
    g = settings or GateSettings()
    fs = float(sample_rate_hz)
    n_hits, n = force_n.shape
    F = np.empty_like(force_n, dtype=np.float64)
    P = np.empty_like(pressure_pa, dtype=np.float64)
    used = np.zeros(n_hits, bool)
    reasons: list[str] = []
    starts = np.full(n_hits, -1)
    ends = np.full(n_hits, -1)
    noise = np.zeros(n_hits)
    margin = max(1, int(round(g.window_margin_s * fs)))
    for i in range(n_hits):
        f, p, why, lo, hi, nz = _gate_one(
            np.asarray(force_n[i], np.float64), np.asarray(pressure_pa[i], np.float64), fs, g
        )
        if lo >= 0:
            f = f * force_window(n, lo, hi, margin)
        F[i], P[i] = f, p
        used[i] = why == ""
        reasons.append(why)
        starts[i], ends[i], noise[i] = lo, hi, nz
    return GatedHits(F, P, used, reasons, starts, ends, noise)
