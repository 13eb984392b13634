"""Leave-one-angle-out errors of a modal bank and of linear interpolation."""

from __future__ import annotations

import numpy as np
import scipy.fft

from .modal_base import ModalFit, _smooth, mirror_fold, shapes


def loo_angle_errors(
    fit: ModalFit,
    ir: np.ndarray,
    phi_deg: np.ndarray,
    sample_rate_hz: float,
    band_hz,
    *,
    symmetric: bool,
    max_bins: int = 160,
) -> tuple[np.ndarray, np.ndarray]:
    """Leave-one-angle-out error of the modal model and of linear interpolation.

    Each bank angle (with its mirror, when the symmetry pooled them) is left out and
    predicted from the others: by linear interpolation between its neighbours, and by the
    modal model's orders, their responses re-estimated at every frequency from the other
    angles (least squares with a prior: each order's power spectrum, smoothed, from the
    whole fit; poles and order assignment are kept). Error: relative L2 inside the band.

    Returns
    -------
    modal, linear : ndarray, (n_angles,)
        NaN where too few angles remain.
    """
    from .bank import interpolate_bank
    from .quality import band_error

    ir = np.asarray(ir, np.float64)
    phi = np.asarray(phi_deg, np.float64)
    n_taps = ir.shape[1]
    n_fft = scipy.fft.next_fast_len(2 * n_taps, real=True)
    freq = np.fft.rfftfreq(n_fft, 1 / sample_rate_hz)
    inb = np.flatnonzero((freq >= band_hz[0]) & (freq <= band_hz[1]))
    sel = inb[np.unique(np.linspace(0, inb.size - 1, min(max_bins, inb.size)).astype(int))]
    H = scipy.fft.rfft(ir, n_fft, axis=1)[:, sel].T  # (n_f, n_angles)
    A = scipy.fft.rfft(fit.order_ir, n_fft, axis=1)[:, sel]
    P = np.stack([_smooth(a, 9) for a in np.abs(A) ** 2]).T + 1e-30  # (n_f, n_terms)
    noise = 1e-4 * np.mean(np.abs(H) ** 2, axis=1)  # (n_f,)
    S = shapes(fit.order, fit.kind, phi)
    key = np.round(mirror_fold(phi) if symmetric else phi, 6)
    modal = np.full(phi.size, np.nan)
    linear = np.full(phi.size, np.nan)
    # the prior covariance of the responses at all the bank angles, per frequency:
    # K_full[f, a, b] = sum_i S[a, i] P[f, i] S[b, i]. Leaving angles out takes its rows
    # and columns, and the prediction at the left-out angles its cross terms, so it is
    # formed once (not once per angle left out)
    K_full = np.einsum("ai,fi,bi->fab", S, P, S, optimize=True)
    for k in np.unique(key):
        out = key == k
        rest = ~out
        if rest.sum() < 2:
            continue
        r_idx, o_idx = np.flatnonzero(rest), np.flatnonzero(out)
        K = K_full[:, r_idx[:, None], r_idx[None, :]]
        K[:, np.arange(r_idx.size), np.arange(r_idx.size)] += noise[:, None]
        alpha = np.linalg.solve(K, H[:, rest][..., None])[..., 0]
        pred = np.einsum("fjr,fr->fj", K_full[:, o_idx[:, None], r_idx[None, :]], alpha)
        num = np.sum(np.abs(pred - H[:, out]) ** 2, axis=0)
        den = np.maximum(np.sum(np.abs(H[:, out]) ** 2, axis=0), 1e-300)
        modal[out] = np.sqrt(num / den)
        lin = interpolate_bank(ir[rest], phi[rest], phi[out])
        linear[out] = band_error(lin, ir[out], sample_rate_hz, band_hz, n_fft)
    return modal, linear


def overall(err: np.ndarray) -> float:
    """The RMS of the per-angle errors (NaN when none is finite)."""
    e = err[np.isfinite(err)]
    return float(np.sqrt(np.mean(e**2))) if e.size else float("nan")
