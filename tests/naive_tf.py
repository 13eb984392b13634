"""Slow, obviously correct twins for the fit-tf stage and the shell model."""

from __future__ import annotations

import math

import numpy as np


def modal_velocity_response(
    model, phi_deg: float, sample_rate_hz: float, n_taps: int
) -> np.ndarray:
    """The shell model's unfiltered h(phi, t), tap by tap and mode by mode (Pa per N s)."""
    n, omega, sigma, mass = model.modes()
    out = np.zeros(n_taps)
    for k in range(n_taps):
        t = k / sample_rate_hz
        acc = 0.0
        for nn, w, s, m in zip(n, omega, sigma, mass, strict=True):
            wd = math.sqrt(w * w - s * s)
            acc += (
                math.cos(nn * math.radians(phi_deg))
                / m
                * math.exp(-s * t)
                * (math.cos(wd * t) - s / wd * math.sin(wd * t))
            )
        out[k] = model.mic_coupling_pa_s_m * acc
    return out


def convolve(force_n: np.ndarray, h: np.ndarray, sample_rate_hz: float) -> np.ndarray:
    """``p[k] = sum_n f[n] h[k - n] / fs`` by a double loop, truncated to len(force)."""
    n = len(force_n)
    p = np.zeros(n)
    for k in range(n):
        for j in range(max(0, k - len(h) + 1), k + 1):
            p[k] += force_n[j] * h[k - j]
    return p / sample_rate_hz


def interpolate(ir: np.ndarray, phi_deg: np.ndarray, q: float) -> np.ndarray:
    """Linear periodic interpolation at one angle, by searching the bracketing pair."""
    q = q % 360.0
    m = len(phi_deg)
    for i in range(m):
        a, b = phi_deg[i], phi_deg[(i + 1) % m] + (360.0 if i == m - 1 else 0.0)
        qq = q if q >= a else q + 360.0
        if a <= qq <= b:
            t = (qq - a) / (b - a)
            return (1 - t) * ir[i] + t * ir[(i + 1) % m]
    raise AssertionError("unreachable")


def time_domain_ls(force: list, pressure: list, n_taps: int, sample_rate_hz: float) -> np.ndarray:
    """Unregularised least-squares h from hits, by building the convolution matrices."""
    rows_a, rows_b = [], []
    for f, p in zip(force, pressure, strict=True):
        n = len(f)
        A = np.zeros((n, n_taps))
        for k in range(n):
            for j in range(n_taps):
                if 0 <= k - j < n:
                    A[k, j] = f[k - j] / sample_rate_hz
        rows_a.append(A)
        rows_b.append(p)
    return np.linalg.lstsq(np.vstack(rows_a), np.concatenate(rows_b), rcond=None)[0]
