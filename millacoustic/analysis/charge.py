"""Where the charge bears on the shell: the lab-frame load profile, its toe and shoulder.

One definition serves the simulate report and ``millac infer`` (docs/infer.md):

    Toe and shoulder are lab angles in (-180, 180], from the bottom, counter-clockwise.
    Take the revolution-averaged radial shell load against the lab angle, smoothed over
    10 degrees; from its peak, the toe is the first angle clockwise (decreasing angle) and
    the shoulder the first angle counter-clockwise (increasing angle) where it falls to
    10 % of the peak.

The crossing is interpolated linearly between the two lab bins on either side of it, so the
result is not quantised to the bin width. A mill-frame bin at theta is at lab angle
``theta + omega t`` at time t (docs/schema.md).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import schema
from ..errors import ParameterError

#: width of the circular moving average before the 10 % crossings, degrees
SMOOTH_DEG = 10.0
#: the fraction of the peak that marks the toe and the shoulder
LEVEL = 0.1


def wrap_deg(a):
    """Angles in (-180, 180], degrees."""
    a = np.asarray(a, dtype=np.float64)
    w = 180.0 - np.mod(180.0 - a, 360.0)
    return float(w) if w.ndim == 0 else w


def lab_profile(
    load: np.ndarray,
    bin_deg: np.ndarray,
    *,
    t0_s: float,
    sample_rate_hz: float,
    speed_rpm: float,
    n_lab_bins: int = 72,
) -> tuple[np.ndarray, np.ndarray]:
    """Revolution-averaged radial shell load against the lab angle.

    Parameters
    ----------
    load : ndarray, shape (n_samples, n_bins)
        Radial load per mill-frame bin, N (``/shell/load``); sample ``k`` at
        ``t0_s + k / sample_rate_hz``.
    bin_deg : ndarray, shape (n_bins,)
        Mill-frame bin centres, degrees.
    t0_s, sample_rate_hz : float
        Time of the first sample (s) and sample rate (Hz).
    speed_rpm : float
        Mill speed, rpm (counter-clockwise).
    n_lab_bins : int
        Lab bins over 360 degrees (72 = 5 degrees).

    Returns
    -------
    lab_deg : ndarray, shape (n_lab_bins,)
        Lab-bin centres in [0, 360), degrees from the bottom, counter-clockwise.
    load_n : ndarray, shape (n_lab_bins,)
        Mean load per lab bin, N (the mill-frame bins that fall in it, summed).
    """
    x = np.asarray(load, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != np.size(bin_deg):
        raise ParameterError(
            f"load has shape {x.shape}; expected (n_samples, {np.size(bin_deg)}) (one column "
            "per bin_deg)"
        )
    if n_lab_bins < 1:
        raise ParameterError(f"n_lab_bins={n_lab_bins} must be a positive integer")
    t = t0_s + np.arange(x.shape[0]) / float(sample_rate_hz)
    lab = np.mod(np.asarray(bin_deg)[None, :] + speed_rpm * 6.0 * t[:, None], 360.0)
    idx = np.minimum((lab * n_lab_bins / 360.0).astype(np.int64), n_lab_bins - 1)
    acc = np.bincount(idx.ravel(), weights=x.ravel(), minlength=n_lab_bins)
    centres = (np.arange(n_lab_bins) + 0.5) * 360.0 / n_lab_bins
    return centres, acc / max(x.shape[0], 1)


def lab_load_profile(sim: str | Path, n_lab_bins: int = 72, max_samples: int = 200_000):
    """Mean radial shell load (N) against lab angle (degrees from the bottom, CCW) of a
    ``sim.h5``: :func:`lab_profile` of its ``/shell/load``, every ``step``-th sample so that
    at most ``max_samples`` are read.

    A mill-frame bin at theta is at lab angle ``theta + omega t`` at time t.

    Returns
    -------
    lab_deg : ndarray (n_lab_bins,)
        Lab-bin centres, degrees.
    load_n : ndarray (n_lab_bins,)
        Mean radial load per lab bin, N (summed over the mill-frame bins that fall in it).
    """
    meta = schema.read_sim_meta(sim)
    step = max(1, meta.n_samples // max_samples)
    with schema.open_sim_load(sim) as ds:
        load = np.asarray(ds[::step], dtype=np.float64)
    return lab_profile(
        load,
        meta.bin_deg,
        t0_s=meta.t0_s,
        sample_rate_hz=meta.sample_rate_hz / step,
        speed_rpm=meta.mill_speed_rpm,
        n_lab_bins=n_lab_bins,
    )


def smooth_circular(values: np.ndarray, step_deg: float, width_deg: float = SMOOTH_DEG):
    """Circular moving average over ``width_deg`` of values on a uniform grid of
    ``step_deg``: a box of exactly that width (the end bins weighted by the fraction of
    them that it covers)."""
    v = np.asarray(values, dtype=np.float64)
    half = 0.5 * width_deg / step_deg  # half-width of the box, in bins
    m = int(math.ceil(half - 0.5))
    k_all = np.arange(-m, m + 1)
    # the length of bin k ([k - 1/2, k + 1/2]) that lies inside the box [-half, half]
    w = np.clip(np.minimum(k_all + 0.5, half) - np.maximum(k_all - 0.5, -half), 0.0, None)
    w /= w.sum()
    k = w.size // 2
    out = np.zeros_like(v)
    for i, wi in enumerate(w):
        out += wi * np.roll(v, k - i)
    return out


def toe_and_shoulder(
    lab_deg: np.ndarray,
    load_n: np.ndarray,
    *,
    level: float = LEVEL,
    smooth_deg: float = SMOOTH_DEG,
) -> tuple[float, float]:
    """Toe and shoulder of a lab-frame load profile (the definition above).

    Parameters
    ----------
    lab_deg : ndarray, shape (n,)
        Uniform lab-bin centres over 360 degrees, ascending.
    load_n : ndarray, shape (n,)
        Revolution-averaged radial shell load per bin, N (or any non-negative profile:
        infer applies it to the dynamic force power too).
    level : float
        Fraction of the peak (0.1).
    smooth_deg : float
        Width of the circular moving average, degrees (10); 0: none.

    Returns
    -------
    (toe_deg, shoulder_deg) : tuple of float
        Lab angles in (-180, 180]; NaN when the profile carries nothing, or never falls to
        ``level`` of its peak.
    """
    lab = np.asarray(lab_deg, dtype=np.float64)
    y = np.asarray(load_n, dtype=np.float64)
    n = y.size
    if n < 3 or lab.size != n:
        raise ParameterError(f"lab_deg ({lab.size}) and load_n ({n}) need the same size >= 3")
    if not 0 < level < 1:
        raise ParameterError(f"level={level} must lie in (0, 1)")
    y = np.where(np.isfinite(y), y, 0.0)
    if not np.any(y > 0):
        return math.nan, math.nan
    step = 360.0 / n
    s = smooth_circular(y, step, smooth_deg) if smooth_deg > 0 else y
    i0 = int(np.argmax(s))
    thr = level * s[i0]

    def cross(direction: int) -> float:
        i = i0
        for _ in range(n - 1):
            j = i + direction
            if s[j % n] <= thr:
                a_i, a_j = lab[i0] + (i - i0) * step, lab[i0] + (j - i0) * step
                v_i, v_j = s[i % n], s[j % n]
                f = (v_i - thr) / (v_i - v_j) if v_i != v_j else 0.0
                return wrap_deg(a_i + f * (a_j - a_i))
            i = j
        return math.nan

    return cross(-1), cross(+1)


def circular_stats(lab_deg: np.ndarray, weight: np.ndarray) -> tuple[float, float]:
    """Circular mean (in (-180, 180]) and circular standard deviation (degrees) of a
    non-negative profile; NaN when it carries nothing."""
    w = np.clip(np.nan_to_num(np.asarray(weight, dtype=np.float64)), 0.0, None)
    if w.sum() <= 0:
        return math.nan, math.nan
    z = np.sum(w * np.exp(1j * np.radians(lab_deg))) / w.sum()
    r = min(abs(z), 1.0 - 1e-12)
    return wrap_deg(math.degrees(np.angle(z))), math.degrees(math.sqrt(-2.0 * math.log(r)))
