"""Slow, obviously correct twins of ``millac synth`` (docs/schema.md, Eq. 17 of the paper)."""

from __future__ import annotations

import numpy as np


def naive_bank_response(ir: np.ndarray, phi_deg: np.ndarray, phi: float) -> np.ndarray:
    """``h(phi)``: the bank interpolated linearly in phi, periodically over 360 degrees.

    Walks the bank angles to find the pair that brackets ``phi`` (the last one pairs with
    the first one + 360).
    """
    n = len(phi_deg)
    if n == 1:
        return ir[0].copy()
    phi = phi % 360.0
    for a in range(n):
        lo = phi_deg[a]
        hi = phi_deg[a + 1] if a + 1 < n else phi_deg[0] + 360.0
        for p in (phi, phi + 360.0):
            if lo <= p < hi:
                w = (p - lo) / (hi - lo)
                return (1.0 - w) * ir[a] + w * ir[(a + 1) % n]
    raise AssertionError(f"no bracket for phi={phi}")


def naive_synth(
    load: np.ndarray,
    bin_deg: np.ndarray,
    ir: np.ndarray,
    phi_deg: np.ndarray,
    fs: float,
    mic_theta_deg,
) -> np.ndarray:
    """The direct double sum of docs/schema.md, at the bank's rate::

        p_m[k] = sum_j sum_n load[n, j] (1 / fs) h(phi_j, k - n),  phi_j = (bin_j - mic_m) mod 360

    Returns (n_mics, n_samples): the load field's length.
    """
    n, n_bins = load.shape
    mics = np.atleast_1d(mic_theta_deg)
    p = np.zeros((len(mics), n))
    for m, mic in enumerate(mics):
        for j in range(n_bins):
            h = naive_bank_response(ir, phi_deg, (bin_deg[j] - mic) % 360.0)
            for tap in range(min(len(h), n)):  # p[k] += load[k - tap] h[tap] / fs
                p[m, tap:] += load[: n - tap, j] * h[tap] / fs
    return p


def naive_pulse_train(
    t_s: np.ndarray,
    bin_index: np.ndarray,
    impulse: np.ndarray,
    n: int,
    n_bins: int,
    fs: float,
    t0: float,
    shape_cdf=None,
    contact_s=None,
) -> np.ndarray:
    """Per-bin force of collisions, one event and one sample at a time.

    Without ``shape_cdf``: all of impulse ``J`` in the sample nearest to ``t`` as ``J fs``.
    With it: sample ``k`` gets ``J fs`` times the share of the pulse (centred on ``t``,
    ``contact_s`` long) that falls in ``[t0 + (k - 1/2)/fs, t0 + (k + 1/2)/fs)``.
    """
    out = np.zeros((n, n_bins))
    for i in range(len(t_s)):
        if shape_cdf is None:
            k = int(np.floor((t_s[i] - t0) * fs + 0.5))
            if 0 <= k < n:
                out[k, bin_index[i]] += impulse[i] * fs
            continue
        start = t_s[i] - 0.5 * contact_s[i]
        for k in range(n):
            a = (t0 + (k - 0.5) / fs - start) / contact_s[i]
            b = (t0 + (k + 0.5) / fs - start) / contact_s[i]
            if b <= 0.0 or a >= 1.0:
                continue
            out[k, bin_index[i]] += impulse[i] * fs * (shape_cdf(b) - shape_cdf(a))
    return out


def naive_contact_synth(
    sample: np.ndarray,
    theta_deg: np.ndarray,
    force: np.ndarray,
    response,
    fs: float,
    mic_theta_deg,
    n: int,
) -> np.ndarray:
    """Eq. 17 contact by contact: ``p_m[k] = sum_i f_i (1 / fs) h(phi_i, k - n_i)``.

    Contact ``i`` is a force ``force[i]`` (N) held over load sample ``sample[i]`` at the
    exact mill-frame angle ``theta_deg[i]``; ``response(phi) -> (n_taps,)`` is the bank's
    response at one relative angle ``phi = (theta_i - theta_m) mod 360``. Returns
    (n_mics, n).
    """
    mics = np.atleast_1d(mic_theta_deg)
    p = np.zeros((len(mics), n))
    for m, mic in enumerate(mics):
        for i in range(len(sample)):
            h = response((theta_deg[i] - mic) % 360.0)
            k0 = int(sample[i])
            taps = min(len(h), n - k0)
            if taps > 0:
                p[m, k0 : k0 + taps] += force[i] * h[:taps] / fs
    return p
