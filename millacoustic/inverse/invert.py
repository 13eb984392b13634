"""The force distribution on the shell from its sound: a regularised inversion through the bank.

A microphone on the shell turns with it, so at lab angle ``beta`` it hears a force at lab
angle ``alpha`` through the bank's response at the relative angle ``phi = alpha - beta``
(docs/schema.md). Impacts at different places are independent, so their powers add: in a
frequency band ``b``, the revolution-synchronous mean square pressure is::

    P_b(beta) = sum_alpha  F_b(alpha) G_b(alpha - beta)  +  c_b
    G_b(phi)  = mean over the band of |H(phi, f)|^2,   H = DFT of h(phi, .) / fs  (Pa/N)

``F_b(alpha)`` is the variance (N^2) of the fluctuating radial force on the 5-degree lab
bin at ``alpha`` in band ``b`` and ``c_b`` the background (noise) power. Over a revolution
the microphone passes every ``beta``; every microphone adds its own equations. This is a
circular deconvolution in angle, well posed where the response is local (a well damped
shell: ``G_b`` peaked at ``phi = 0``), ill posed where it is not (a lightly damped shell
rings all round). It is solved per band by non-negative least squares with a smoothness
penalty ``lam ||D F_b||^2`` (D the circular second difference), ``lam`` chosen by
generalised cross-validation (GCV) and divided by ``GCV_FACTOR``: GCV on these
heavy-tailed powers smooths the edges of the charge outward by 3-4 degrees; the data weights are the revolution-to-revolution scatter of
``P_b``. The uncertainty of ``F_b`` is the posterior standard deviation of the same
Gaussian problem, ``sqrt(diag((A^T W A + lam D^T D)^-1))``: it grows by itself where the
response does not resolve the angle.

``dynamic_n2(alpha)`` is what the inversion recovers: the power of the fluctuating force
against the lab angle (docs/infer.md), the total of all bands distributed in angle as the
precision-weighted mean of the bands' normalised estimates (each band sees the same places;
a band whose response is broad knows the shape poorly). The static weight of the
charge is silent to an AC-coupled microphone; the load profile follows from the library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.fft as spfft
import scipy.optimize

from ..errors import ParameterError

#: lab bins of the inversion (5 degrees)
N_LAB = 72
#: the lowest band edge analysed, Hz: below, the responses ring for a large part of a turn
MIN_BAND_HZ = 200.0
#: sub-samples per lab bin when the response is averaged over the bin
OVERSAMPLE = 5
#: candidate regularisation weights, relative to trace(A^T W A) / trace(D^T D)
LAMBDAS = np.logspace(-8, 1, 28)
#: the weight used is GCV's times this (a sharper solution than GCV's, measured in docs/infer.md)
GCV_FACTOR = 1e-2


@dataclass(frozen=True)
class Inversion:
    """What :func:`invert` recovers (angles in degrees, lab frame, from the bottom, CCW)."""

    lab_deg: np.ndarray  #: (n,) lab-bin centres in [0, 360)
    dynamic_n2: np.ndarray  #: (n,) fluctuating force power per lab bin, N^2 (all bands)
    dynamic_sigma_n2: np.ndarray  #: (n,) its one-standard-deviation uncertainty, N^2
    bands_hz: np.ndarray  #: (n_bands, 2)
    band_dynamic_n2: np.ndarray  #: (n_bands, n)
    band_sigma_n2: np.ndarray  #: (n_bands, n)
    band_weight: np.ndarray  #: (n_bands,) weight of each band in the shape of dynamic_n2
    floor_pa2: np.ndarray  #: (n_mics, n_bands) background power
    lam: np.ndarray  #: (n_bands,) regularisation weight chosen
    observed_pa2: np.ndarray  #: (n_mics, n_bands, n) P_b(beta), revolution average
    observed_sigma_pa2: np.ndarray  #: (n_mics, n_bands, n)
    fitted_pa2: np.ndarray  #: (n_mics, n_bands, n)
    resolution_deg: float  #: width of the band-summed kernel G at half its peak
    n_revolutions: float


def octave_bands(band_hz, sample_rate_hz: float, *, min_hz: float = MIN_BAND_HZ) -> np.ndarray:
    """Octave bands (edges in Hz, shape (n, 2)) inside the bank's trustworthy band."""
    lo = max(float(band_hz[0]), min_hz)
    hi = min(float(band_hz[1]), 0.45 * sample_rate_hz)
    if not hi > lo * 1.2:
        raise ParameterError(
            f"the bank's band {band_hz[0]:g}-{band_hz[1]:g} Hz leaves no room above "
            f"{min_hz:g} Hz for the inversion; it needs responses up to at least {1.2 * lo:g} Hz"
        )
    edges = [lo]
    while edges[-1] * 2 < hi * 0.999:
        edges.append(edges[-1] * 2)
    edges.append(hi)
    if edges[-1] / edges[-2] < 1.4 and len(edges) > 2:  # merge a sliver at the top
        edges.pop(-2)
    return np.column_stack([edges[:-1], edges[1:]])


def kernel_table(
    model, bands_hz: np.ndarray, n_lab: int = N_LAB, *, speed_rpm: float = 0.0
) -> np.ndarray:
    """``G_b(phi)`` on the lab grid: (n_bands, n_lab), (Pa/N)^2 (band mean of ``|H|^2``).

    Entry ``k`` is for a microphone at ``phi = k 360 / n_lab`` (averaged over the bin)
    from the force, *at the time it is heard*: the microphone turns on while the shell
    rings, so the response heard ``tau`` after an impact left it at the relative angle
    ``phi + omega tau``, ``G_b(phi) = sum_tau e_b(phi + omega tau, tau)`` with ``e_b`` the
    band-passed response's energy per tap. At ``speed_rpm = 0`` this is the band mean of
    ``|H(phi, f)|^2``.

    Parameters
    ----------
    model : millacoustic.bankmodels.BankModel
        The bank's response at any relative angle.
    bands_hz : ndarray, shape (n_bands, 2)
    n_lab : int
    speed_rpm : float
        Mill speed, rpm.
    """
    step = 360.0 / n_lab
    n_fine = n_lab * OVERSAMPLE
    phi = (np.arange(n_fine) + 0.5) * 360.0 / n_fine - 0.5 * step  # bin k spans k +- step/2
    h = model.response(phi) / model.sample_rate_hz  # Pa/N per sample
    n_t = h.shape[1]
    n_fft = spfft.next_fast_len(2 * n_t)
    Hf = spfft.rfft(h, n_fft, axis=1)
    f = spfft.rfftfreq(n_fft, 1.0 / model.sample_rate_hz)
    # tap k (lag tau_k, two-sided after the band-pass) is heard omega tau_k further on:
    # s_k grid steps, split between the grid points floor(s_k) and floor(s_k) + 1
    lag = np.where(np.arange(n_fft) < n_fft // 2, np.arange(n_fft), np.arange(n_fft) - n_fft)
    s_k = speed_rpm * 6.0 * lag / model.sample_rate_hz / (360.0 / n_fine)
    m0 = np.floor(s_k).astype(np.int64)
    frac = s_k - m0
    shifts = np.unique(np.concatenate([m0, m0 + 1]))
    col = np.searchsorted(shifts, m0)
    W = np.zeros((n_fft, shifts.size))
    W[np.arange(n_fft), col] += 1.0 - frac
    W[np.arange(n_fft), col + 1] += frac
    out = np.empty((bands_hz.shape[0], n_lab))
    for b, (lo, hi) in enumerate(bands_hz):
        m = (f >= lo) & (f < hi)
        e = spfft.irfft(np.where(m[None, :], Hf, 0.0), n_fft, axis=1) ** 2  # (n_fine, n_fft)
        E = e @ W  # (n_fine, n_shifts): the energy heard at each grid shift
        g = np.zeros(n_fine)
        for j, sh in enumerate(shifts):
            # e(phi + shift, tau) at phi: the value of the grid point sh further on
            g += np.roll(E[:, j], -int(sh))
        g *= n_fft / (2.0 * max(int(np.sum(m)), 1))
        out[b] = g.reshape(n_lab, OVERSAMPLE).mean(axis=1)
    return out


def band_power_frames(
    pressure: np.ndarray, sample_rate_hz: float, bands_hz: np.ndarray, frame_len: int
) -> np.ndarray:
    """Mean square of ``pressure`` in each band, per frame: (n_bands, n_frames), Pa^2.

    Bands are cut by FFT masks over the whole record (zero phase, exact edges).
    """
    return band_mean_squares(pressure, sample_rate_hz, bands_hz, (frame_len,))[0]


def band_mean_squares(
    pressure: np.ndarray, sample_rate_hz: float, bands_hz: np.ndarray, frame_lens
) -> list[np.ndarray]:
    """:func:`band_power_frames` on frames of each of ``frame_lens`` samples, the bands
    cut once: a list of (n_bands, n_frames) arrays, Pa^2."""
    p = np.asarray(pressure, dtype=np.float64)
    lens = [int(n) for n in frame_lens]
    if any(n < 1 for n in lens):
        raise ParameterError(f"frame lengths {lens} must be positive numbers of samples")
    X = spfft.rfft(p)
    f = spfft.rfftfreq(p.size, 1.0 / sample_rate_hz)
    out = [np.empty((bands_hz.shape[0], p.size // n)) for n in lens]
    for b, (lo, hi) in enumerate(bands_hz):
        y2 = spfft.irfft(np.where((f >= lo) & (f < hi), X, 0.0), p.size) ** 2
        for n, o in zip(lens, out, strict=True):
            o[b] = np.mean(y2[: o.shape[1] * n].reshape(o.shape[1], n), axis=1)
    return out


def sync_bins(
    power: np.ndarray, angle_deg: np.ndarray, revolution: np.ndarray, n_lab: int = N_LAB
) -> tuple[np.ndarray, np.ndarray]:
    """Revolution-synchronous mean of frame powers per lab bin and its standard error.

    Parameters
    ----------
    power : ndarray, shape (n_bands, n_frames)
    angle_deg : ndarray, shape (n_frames,)
        The microphone's lab angle at each frame, degrees.
    revolution : ndarray, shape (n_frames,)
        Revolution index of each frame (the scatter between revolutions is the error).

    Returns
    -------
    mean, sigma : ndarray, shape (n_bands, n_lab)
        Pa^2; sigma from the scatter of the per-revolution means (frames' own scatter when
        fewer than 3 revolutions), floored at 1 % of the band's mean; a bin the
        microphone never passed has mean 0 and sigma inf (no equation).
    """
    idx = np.minimum((np.mod(angle_deg, 360.0) * n_lab / 360.0).astype(np.int64), n_lab - 1)
    nb = power.shape[0]
    cnt = np.bincount(idx, minlength=n_lab).astype(np.float64)
    if np.sum(cnt > 0) < n_lab / 2:
        raise ParameterError(
            f"the recording covers {np.sum(cnt > 0)} of {n_lab} lab-angle bins (less than "
            "half a revolution); infer needs at least half a turn of the mill, better many"
        )
    empty = cnt == 0
    cnt = np.where(empty, 1.0, cnt)
    mean = np.stack([np.bincount(idx, weights=power[b], minlength=n_lab) / cnt for b in range(nb)])
    revs = np.unique(revolution)
    sigma = np.empty_like(mean)
    if revs.size >= 3:
        key = idx + n_lab * np.searchsorted(revs, revolution)
        n_cell = np.bincount(key, minlength=n_lab * revs.size).reshape(revs.size, n_lab)
        for b in range(nb):
            s = np.bincount(key, weights=power[b], minlength=n_lab * revs.size)
            s = s.reshape(revs.size, n_lab)
            with np.errstate(invalid="ignore", divide="ignore"):
                per_rev = np.where(n_cell > 0, s / n_cell, np.nan)
            k = np.sum(n_cell > 0, axis=0)
            sigma[b] = np.nanstd(per_rev, axis=0, ddof=1) / np.sqrt(np.maximum(k, 1))
    else:
        for b in range(nb):
            sq = np.bincount(idx, weights=power[b] ** 2, minlength=n_lab) / cnt
            sigma[b] = np.sqrt(np.maximum(sq - mean[b] ** 2, 0.0) / cnt)
    floor = 0.01 * np.sum(mean, axis=1, keepdims=True) / np.sum(~empty)
    sigma = np.maximum(np.nan_to_num(sigma, nan=0.0), floor)
    # a bin the microphone never passed carries no equation
    return np.where(empty, 0.0, mean), np.where(empty, np.inf, sigma)


def _circulant(g: np.ndarray) -> np.ndarray:
    """``A[i, j] = g[(j - i) mod n]``: the power at microphone bin i from force bin j."""
    n = g.size
    i = np.arange(n)
    return g[(i[None, :] - i[:, None]) % n]


def _second_difference(n: int) -> np.ndarray:
    D = -2.0 * np.eye(n)
    D[np.arange(n), (np.arange(n) + 1) % n] = 1.0
    D[np.arange(n), (np.arange(n) - 1) % n] = 1.0
    return D


def solve_band(
    y: np.ndarray, sigma: np.ndarray, g: np.ndarray, *, lam: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
    """One band: non-negative ``F`` and floors ``c`` with ``y_m ~ A F + c_m``.

    Parameters
    ----------
    y, sigma : ndarray, shape (n_mics, n)
        Observed synchronous power and its standard error, Pa^2.
    g : ndarray, shape (n,)
        ``G_b`` on the lab grid (:func:`kernel_table`), (Pa/N)^2.
    lam : float, optional
        Regularisation weight (relative); by default GCV's times ``GCV_FACTOR``.

    Returns
    -------
    F, F_sigma : ndarray, shape (n,)
        N^2.
    floors : ndarray, shape (n_mics,)
        Pa^2.
    lam : float
    fitted : ndarray, shape (n_mics, n)
    """
    n_mics, n = y.shape
    scale_y = float(np.mean(y[np.isfinite(sigma)])) or 1.0
    scale_g = float(np.max(g)) or 1.0
    A1 = _circulant(g / scale_g)
    # unknowns: F (n) then one floor per microphone
    A = np.zeros((n_mics * n, n + n_mics))
    for m in range(n_mics):
        A[m * n : (m + 1) * n, :n] = A1
        A[m * n : (m + 1) * n, n + m] = 1.0
    w = (1.0 / (sigma / scale_y)).ravel()
    b = (y / scale_y).ravel()
    Aw, bw = A * w[:, None], b * w
    D = np.zeros((n, n + n_mics))
    D[:, :n] = _second_difference(n)
    R = D.T @ D
    R[n:, n:] += 1e-9 * np.eye(n_mics)  # the floors: free, but keep the matrix invertible
    AtA, Atb = Aw.T @ Aw, Aw.T @ bw
    rel = np.trace(AtA[:n, :n]) / np.trace(R[:n, :n])
    if lam is None:
        best = (math.inf, LAMBDAS[0])
        m_rows = bw.size
        for cand in LAMBDAS:
            M = AtA + cand * rel * R
            try:
                x = np.linalg.solve(M, Atb)
                tr = np.trace(np.linalg.solve(M, AtA))
            except np.linalg.LinAlgError:
                continue
            r = bw - Aw @ x
            gcv = m_rows * float(r @ r) / max(m_rows - tr, 1e-9) ** 2
            if gcv < best[0]:
                best = (gcv, cand)
        lam = float(best[1]) * GCV_FACTOR
    x, _ = scipy.optimize.nnls(
        np.vstack([Aw, math.sqrt(lam * rel) * D]), np.concatenate([bw, np.zeros(n)])
    )
    # A force spread evenly round the shell sounds like background noise: the floors and
    # the mean of F are told apart only by F >= 0 (the quietest angles carry no force). The
    # covariance is that of F with the floors held at their fitted values.
    cov = np.linalg.inv(AtA[:n, :n] + lam * rel * R[:n, :n])
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    k = scale_y / scale_g
    fitted = (A @ x).reshape(n_mics, n) * scale_y
    return x[:n] * k, sd * k, x[n:] * scale_y, lam, fitted


def invert(
    band_frames: list[np.ndarray],
    angles_deg: list[np.ndarray],
    revolutions: list[np.ndarray],
    kernels: np.ndarray,
    bands_hz: np.ndarray,
    *,
    lam: float | None = None,
) -> Inversion:
    """Invert the band powers of one or more microphones for the dynamic force power.

    Parameters
    ----------
    band_frames : list (n_mics) of ndarray, shape (n_bands, n_frames_m)
        :func:`band_power_frames` of each microphone, Pa^2.
    angles_deg : list (n_mics) of ndarray, shape (n_frames_m,)
        Lab angle of that microphone at each frame, degrees.
    revolutions : list (n_mics) of ndarray, shape (n_frames_m,)
        Revolution index of each frame.
    kernels : ndarray, shape (n_bands, n_lab)
        :func:`kernel_table`.
    bands_hz : ndarray, shape (n_bands, 2)
    lam : float, optional
        Fixed regularisation weight (default: GCV's per band times ``GCV_FACTOR``).

    Returns
    -------
    Inversion
    """
    n_bands, n = kernels.shape
    obs = [
        sync_bins(p, a, r, n) for p, a, r in zip(band_frames, angles_deg, revolutions, strict=True)
    ]
    y = np.stack([o[0] for o in obs])  # (n_mics, n_bands, n)
    s = np.stack([o[1] for o in obs])
    F = np.empty((n_bands, n))
    Fs = np.empty((n_bands, n))
    floors = np.empty((y.shape[0], n_bands))
    lams = np.empty(n_bands)
    fitted = np.empty_like(y)
    for b in range(n_bands):
        F[b], Fs[b], floors[:, b], lams[b], fitted[:, b] = solve_band(
            y[:, b], s[:, b], kernels[b], lam=lam
        )
    # Every band sees the same places; its estimate of the angular shape is weighted by its
    # precision (a band whose response is broad is smoothed hard and knows the shape
    # poorly), and the combined shape carries the total power of all bands.
    tot = F.sum(axis=1)
    ok = tot > 0
    rel_sd = np.where(ok[:, None], Fs / np.where(ok, tot, 1.0)[:, None], np.inf)
    w = np.where(ok, 1.0 / np.mean(rel_sd, axis=1) ** 2, 0.0)
    if w.sum() > 0:
        w /= w.sum()
        shape = np.sum(w[:, None] * F / np.where(ok, tot, 1.0)[:, None], axis=0)
        shape_sd = np.sqrt(np.sum((w[:, None] * np.where(ok[:, None], rel_sd, 0.0)) ** 2, axis=0))
    else:
        shape, shape_sd = np.zeros(n), np.zeros(n)
    g = kernels.sum(axis=0)
    above = g >= 0.5 * g.max()
    resolution = float(np.sum(above) * 360.0 / n)
    n_rev = float(max(np.ptp(np.concatenate(revolutions)) + 1, 1)) if revolutions else 0.0
    return Inversion(
        lab_deg=(np.arange(n) + 0.5) * 360.0 / n,
        dynamic_n2=shape * tot.sum(),
        dynamic_sigma_n2=shape_sd * tot.sum(),
        band_weight=w,
        bands_hz=bands_hz,
        band_dynamic_n2=F,
        band_sigma_n2=Fs,
        floor_pa2=floors,
        lam=lams,
        observed_pa2=y,
        observed_sigma_pa2=s,
        fitted_pa2=fitted,
        resolution_deg=resolution,
        n_revolutions=n_rev,
    )
