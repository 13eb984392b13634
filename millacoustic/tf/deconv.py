"""Multi-hit least-squares (H1-type) deconvolution with frequency-dependent regularisation.

With the synth convention ``p = (f * h) / fs`` (docs/schema.md), the records of ``K`` hits at
one angle, zero-padded to ``n_fft >= 2 N`` so that nothing wraps around, satisfy
``P_i(f) = F_i(f) H(f) / fs + E_i(f)`` with noise ``E_i`` of variance ``N s(f)`` per bin
(``s`` is the noise spectrum per sample, ``N`` the record length). The regularised
least-squares estimate is::

    H(f) = fs * sum_i conj(F_i) P_i / (sum_i |F_i|^2 + lambda(f))          (H1, Tikhonov)

``lambda`` by choice of ``regularisation``:

``"auto"``
    ``lambda(f) = fs^2 N s(f) / H_ref^2``: the Wiener choice for a response of typical
    magnitude ``H_ref`` (the RMS of a first estimate over the bins where the force is within
    20 dB of its peak). Where the force has energy, ``sum |F_i|^2 >> lambda`` and the
    estimate is unregularised; where it has none, the gain ``S_ff / (S_ff + lambda)`` fades
    it smoothly to zero and ``|H| <= H_ref / 2 + |H_true|`` everywhere: it cannot blow up.
``"fixed"``
    ``lambda = 1e-3 * max_f sum |F_i|^2``: one Tikhonov constant per angle.
``"none"``
    ``lambda = 1e-12 * max_f sum |F_i|^2`` (only to avoid a division by zero).

No window is applied to the pressure and none is normalised: the force is only gated to
its pulse (:func:`~millacoustic.tf.gating.force_window`, peak 1).
"""

from __future__ import annotations

import numpy as np
import scipy.fft

REGULARISATIONS = ("auto", "fixed", "none")
FIXED_LAMBDA = 1e-3
NONE_LAMBDA = 1e-12


def n_fft_for(n_samples: int) -> int:
    """FFT length for records of ``n_samples``: at least ``2 n`` so the products do not wrap."""
    return scipy.fft.next_fast_len(2 * int(n_samples), real=True)


def spectra(x: np.ndarray, n_fft: int) -> np.ndarray:
    """``rfft`` of each row, zero-padded to ``n_fft``: (n_rows, n_fft // 2 + 1) complex."""
    return scipy.fft.rfft(np.asarray(x, np.float64), n_fft, axis=-1, workers=-1)


def noise_spectrum(
    pressure_pa: np.ndarray,
    pulse_start: np.ndarray,
    n_fft: int,
    *,
    frame: int = 256,
    min_frame: int = 32,
    tail_fraction: float = 0.125,
    guard: int = 26,
) -> tuple[np.ndarray, str]:
    """Noise spectrum per sample ``s(f)`` of the microphone, from the data.

    Estimated (Hann-windowed frames, pooled over hits) in the pre-trigger (the samples
    before ``pulse_start - guard``) and in the last ``tail_fraction`` of the records; the
    smaller of the two at each frequency is kept, so a response still ringing in the tail
    does not inflate it. ``E |DFT_N(noise)|^2 = N s(f)``.

    Parameters
    ----------
    pressure_pa : ndarray, (n_hits, n_samples)
        DC-free pressure records (Pa).
    pulse_start : ndarray of int, (n_hits,)
        First sample of each pulse (-1: none; such hits give only their tail).
    n_fft : int
        The rfft grid to return ``s`` on.

    Returns
    -------
    s : ndarray, (n_fft // 2 + 1,)
        Pa^2 per sample and bin (a white noise of variance sigma^2 gives sigma^2).
    source : str
        Which segments it came from.
    """
    n_hits, n = pressure_pa.shape
    pre_len = int(np.min(np.where(pulse_start >= 0, pulse_start, n))) - guard
    tail_len = int(tail_fraction * n)
    usable = max(pre_len, tail_len)
    L = int(frame)
    while L > usable and L > min_frame:
        L //= 2
    L = max(L, min_frame)
    w = np.hanning(L)
    f_coarse = np.fft.rfftfreq(L)
    f_fine = np.fft.rfftfreq(n_fft)
    ests, names = [], []
    for name, a, b in (("pre-trigger", 0, pre_len), ("record tail", n - tail_len, n)):
        if b - a < L:
            continue
        n_fr = (b - a) // L
        seg = pressure_pa[:, a : a + n_fr * L].reshape(n_hits, n_fr, L)
        seg = seg - seg.mean(axis=-1, keepdims=True)
        X = np.fft.rfft(seg * w, axis=-1)
        s = np.mean(np.abs(X) ** 2, axis=(0, 1)) / np.sum(w**2)
        s[0] = s[1]  # the frame mean was removed
        ests.append(s)
        names.append(name)
    if not ests:
        # no quiet segment: a white floor from the quietest tenth of the whole record
        v = np.sort(np.mean(pressure_pa.reshape(n_hits, -1) ** 2, axis=0))
        s = np.full(f_coarse.size, float(np.mean(v[: max(1, v.size // 10)])))
        ests, names = [s], ["quietest samples"]
    s = np.min(np.stack(ests), axis=0)
    return np.interp(f_fine, f_coarse, s), " and ".join(names)


def regularisation(
    kind: str, S_ff: np.ndarray, noise_rec: np.ndarray, href2: float, fs: float
) -> np.ndarray:
    """``lambda(f)`` (N^2 per bin) for each angle; see the module docstring.

    Parameters
    ----------
    S_ff : ndarray, (n_angles, n_freq)
        Summed force auto-spectra (N^2).
    noise_rec : ndarray, (n_freq,)
        Noise variance of one record's DFT bin, ``N s(f)`` (Pa^2).
    href2 : float
        Squared reference magnitude of the response (Pa / (N s))^2.
    """
    peak = np.max(S_ff, axis=-1, keepdims=True)
    floor = NONE_LAMBDA * peak + 1e-300
    if kind == "none":
        return np.broadcast_to(floor, S_ff.shape).copy()
    if kind == "fixed":
        return np.broadcast_to(FIXED_LAMBDA * peak, S_ff.shape).copy()
    return np.maximum(fs**2 * noise_rec[None, :] / href2, floor)


def solve(S_fp: np.ndarray, S_ff: np.ndarray, lam: np.ndarray, fs: float) -> np.ndarray:
    """``H = fs S_fp / (S_ff + lambda)`` (Pa / (N s) per bin)."""
    return fs * S_fp / (S_ff + lam)


def loo_errors(
    F: np.ndarray, P: np.ndarray, lam: np.ndarray, band: np.ndarray | None, fs: float
) -> np.ndarray:
    """Held-out error of each hit: predicted from the other hits at the same angle.

    ``e_i = || P_i - F_i H_{-i} / fs || / || P_i ||`` over the bins in ``band``, where
    ``H_{-i}`` is the estimate from all hits but ``i``. NaN for a single hit.

    Parameters
    ----------
    F, P : ndarray, (K, n_freq) complex
    lam : ndarray, (n_freq,)
    band : ndarray of bool, (n_freq,), or None
        None: ``F``, ``P`` and ``lam`` hold only the bins of the band already.

    Returns
    -------
    ndarray, (K,)
    """
    K = F.shape[0]
    if K < 2:
        return np.full(K, np.nan)
    Fb, Pb, lb = (F, P, lam) if band is None else (F[:, band], P[:, band], lam[band])
    cross = np.conj(Fb) * Pb
    auto = np.abs(Fb) ** 2
    H_loo = fs * (cross.sum(0) - cross) / (auto.sum(0) - auto + lb)
    res = Pb - Fb * H_loo / fs
    return np.sqrt(
        np.sum(np.abs(res) ** 2, axis=1) / np.maximum(np.sum(np.abs(Pb) ** 2, axis=1), 1e-300)
    )


def coherence(F: np.ndarray, P: np.ndarray, block: int) -> np.ndarray:
    """Ordinary coherence across hits, ``|sum F* P|^2 / (sum |F|^2 sum |P|^2)``.

    Computed per bin over the ``K`` hits and averaged over blocks of ``block`` bins.
    Undefined (NaN) for a single hit, where it would be 1 whatever the data.

    Returns
    -------
    ndarray, (ceil(n_freq / block),)
    """
    n_freq = F.shape[1]
    n_out = -(-n_freq // block)
    if F.shape[0] < 2:
        return np.full(n_out, np.nan)
    num = np.abs(np.sum(np.conj(F) * P, axis=0)) ** 2
    den = np.sum(np.abs(F) ** 2, axis=0) * np.sum(np.abs(P) ** 2, axis=0)
    g = np.where(den > 0, num / np.maximum(den, 1e-300), 0.0)
    pad = n_out * block - n_freq
    g = np.concatenate([g, np.full(pad, np.nan)]).reshape(n_out, block)
    return np.nanmean(g, axis=1)


def causal_fit(
    h_full: np.ndarray,
    band_hz,
    fs: float,
    n_taps: int,
    *,
    mu: float = 1e-4,
    iterations: int = 60,
    tol: float = 1e-10,
    guard: int = 256,
    acausal_taps: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The causal response of ``n_taps`` taps whose spectrum best matches ``h_full`` in band.

    A band-limited response is not causal: cutting its negative-time part off would change
    it inside the band too. Instead, solve by conjugate gradients (on the normal equations,
    with FFT products, from the truncated response)::

        min_x  sum_f W(f) |X(f) - T(f)|^2,   x[k] = 0 for k < 0 and k >= n_taps

    with ``W = 1`` in band (and below it) and ``W = mu (f / f_hi)^4`` above it, so the
    response keeps inside the band what was measured and outside it only what causality
    needs, fading with frequency. ``T`` is the spectrum of ``h_full`` cut to its first
    ``n_taps + guard`` and last ``acausal_taps`` (default ``n_taps``) taps, on a grid of about
    ``n_taps + guard + acausal_taps`` (so each iteration costs two short FFTs).

    Parameters
    ----------
    h_full : ndarray, (n_angles, n_fft)
        Band-limited estimates, circular: negative times at the end.
    band_hz : (2,)
    fs : float
    n_taps : int

    Returns
    -------
    x : ndarray, (n_angles, n_taps)
    misfit : ndarray, (n_angles,)
        Relative in-band misfit ``||X - T|| / ||T||`` of the result.
    """
    n_rows, n_fft = h_full.shape
    n_ac = int(acausal_taps if acausal_taps is not None else max(1024, n_taps))
    n_ac = min(n_ac, n_fft // 2)
    head = min(n_taps + guard, n_fft - n_ac)
    m = scipy.fft.next_fast_len(head + n_ac, real=True)
    t = np.zeros((n_rows, m))
    t[:, :head] = h_full[:, :head]
    t[:, m - n_ac :] = h_full[:, n_fft - n_ac :]
    target = scipy.fft.rfft(t, axis=-1)
    f = np.fft.rfftfreq(m, 1 / fs)
    band = (f >= band_hz[0]) & (f <= band_hz[1])
    W = np.where(f <= band_hz[1], 1.0, mu * (f / max(band_hz[1], f[1])) ** 4)

    # these FFTs are short (a few thousand bins per angle): a second worker costs more
    # CPU than it saves (35 % more on the shared 2-core machine)
    def normal(x):
        return scipy.fft.irfft(W * scipy.fft.rfft(x, m), m)[:, :n_taps]

    b = scipy.fft.irfft(W * target, m)[:, :n_taps]
    x = t[:, :n_taps].copy()
    r = b - normal(x)
    p = r.copy()
    rr = np.sum(r * r, axis=1)
    rr0 = np.maximum(np.sum(b * b, axis=1), 1e-300)
    for _ in range(int(iterations)):
        if np.all(rr <= tol * rr0):
            break
        Ap = normal(p)
        alpha = rr / np.maximum(np.sum(p * Ap, axis=1), 1e-300)
        x += alpha[:, None] * p
        r -= alpha[:, None] * Ap
        rn = np.sum(r * r, axis=1)
        p = r + (rn / np.maximum(rr, 1e-300))[:, None] * p
        rr = rn
    X = scipy.fft.rfft(x, m, axis=-1)
    misfit = np.linalg.norm(X[:, band] - target[:, band], axis=1) / np.maximum(
        np.linalg.norm(target[:, band], axis=1), 1e-300
    )
    return x, misfit


def scatter_noise(
    F: np.ndarray, P: np.ndarray, groups: list, *, smooth: int = 64
) -> np.ndarray | None:
    """Noise of a record's DFT bin, ``N s(f)``, from the scatter of the hits about their fit.

    At each angle with ``K >= 2`` hits the unregularised fit leaves residuals
    ``R_i = P_i - F_i H / fs`` with ``E sum_i |R_i|^2 = (K - 1) N s(f)``; these are pooled
    over the angles and smoothed over ``smooth`` bins.

    Parameters
    ----------
    F, P : ndarray, (n_hits, n_freq) complex
    groups : list of ndarray of int
        Hit indices of each angle.

    Returns
    -------
    ndarray, (n_freq,), or None when no angle has two hits.
    """
    acc = np.zeros(F.shape[1])
    dof = 0
    for idx in groups:
        if len(idx) < 2:
            continue
        Fi, Pi = F[idx], P[idx]
        S_ff = np.sum(np.abs(Fi) ** 2, axis=0)
        H_over_fs = np.sum(np.conj(Fi) * Pi, axis=0) / (S_ff + NONE_LAMBDA * S_ff.max() + 1e-300)
        acc += np.sum(np.abs(Pi - Fi * H_over_fs) ** 2, axis=0)
        dof += len(idx) - 1
    if dof == 0:
        return None
    k = max(1, int(smooth))
    return np.convolve(acc / dof, np.ones(k) / k, mode="same")
