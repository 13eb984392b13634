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


def order_responses(ctx, assign: dict):
    """The modal model's order responses for an assignment ``{(class, pole): order}``,
    built from scratch in one pass over all classes (as tf/modal_orders.py built them
    before it kept each class's per assignment): (order, kind, order_ir, pole_hz,
    pole_order)."""
    import scipy.fft

    from millacoustic.tf.modal_base import _aliases

    s_all = 2j * np.pi * ctx.freq
    terms = {}
    p_hz, p_order = [], []
    for c, idx in ctx.groups.items():
        fit = ctx.fits[c]
        T = fit.terms(s_all) * ctx.rot[None, None, :]
        for r, i in enumerate(idx):
            kind = int(ctx.cls_k[i])
            signs = dict(_aliases(c, kind, ctx.m, ctx.n_max))
            signs.setdefault(c, 1.0)
            acc = {}
            for k, pole in enumerate(fit.poles):
                if (c, k) not in assign:
                    continue
                n = assign[(c, k)] if assign[(c, k)] in signs else c
                acc[(n, kind)] = acc.get((n, kind), 0.0) + signs[n] * T[r, k]
                if r == 0:
                    p_hz.append(pole.imag / (2 * np.pi))
                    p_order.append(n)
            if not acc:
                acc[(c, kind)] = np.zeros(ctx.freq.size, complex)
            resid = ctx.Bf[i] - sum(signs[k[0]] * v for k, v in acc.items())
            power = {k: np.abs(v) ** 2 for k, v in acc.items()}
            p_sum = sum(power.values()) + 1e-300
            if len(acc) == 1:
                power = {k: np.ones(ctx.freq.size) for k in acc}
                p_sum = float(len(acc))
            for key, v in acc.items():
                terms[key] = v + signs[key[0]] * resid * power[key] / p_sum
    keys = sorted(terms)
    g = scipy.fft.irfft(np.stack([terms[k] for k in keys]), ctx.n_fft, axis=1)[:, : ctx.n_taps]
    return (
        np.array([k[0] for k in keys]),
        np.array([k[1] for k in keys]),
        g,
        np.asarray(p_hz),
        np.asarray(p_order),
    )


def loo_modal_errors(fit, ir, phi, fs, band_hz, key, max_bins: int = 160) -> np.ndarray:
    """The modal model's leave-one-angle-out error, angle by angle: each left-out angle's
    prior covariance formed afresh from the other angles' shapes (as tf/modal_loo.py did
    before it formed the covariance of all angles once)."""
    import scipy.fft

    from millacoustic.tf.modal_base import _smooth, shapes

    n_fft = scipy.fft.next_fast_len(2 * ir.shape[1], real=True)
    freq = np.fft.rfftfreq(n_fft, 1 / fs)
    inb = np.flatnonzero((freq >= band_hz[0]) & (freq <= band_hz[1]))
    sel = inb[np.unique(np.linspace(0, inb.size - 1, min(max_bins, inb.size)).astype(int))]
    H = scipy.fft.rfft(ir, n_fft, axis=1)[:, sel].T
    A = scipy.fft.rfft(fit.order_ir, n_fft, axis=1)[:, sel]
    P = np.stack([_smooth(a, 9) for a in np.abs(A) ** 2]).T + 1e-30
    noise = 1e-4 * np.mean(np.abs(H) ** 2, axis=1)
    S = shapes(fit.order, fit.kind, phi)
    out = np.full(phi.size, np.nan)
    for k in np.unique(key):
        o = key == k
        if np.sum(~o) < 2:
            continue
        SR, SJ = S[~o], S[o]
        num = np.zeros(int(o.sum()))
        for f in range(sel.size):
            K = (SR * P[f]) @ SR.T + noise[f] * np.eye(SR.shape[0])
            alpha = np.linalg.solve(K, H[f, ~o])
            pred = (SJ * P[f]) @ SR.T @ alpha
            num += np.abs(pred - H[f, o]) ** 2
        out[o] = np.sqrt(num / np.maximum(np.sum(np.abs(H[:, o]) ** 2, axis=0), 1e-300))
    return out
