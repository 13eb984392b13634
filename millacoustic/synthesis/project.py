"""Load-field bins -> weights on the bank angles.

The microphone rotates with the shell, so bin ``j`` at mill-frame ``bin_deg[j]`` excites the
microphone at ``mic_theta`` at the fixed relative angle
``phi_j = (bin_deg[j] - mic_theta) mod 360``. The bank is interpolated linearly in phi,
periodically over 360 degrees (docs/schema.md), so

    h(phi_j, t) = (1 - w_j) h_a(t) + w_j h_{a+1}(t),

and by linearity ``sum_j f_j * h(phi_j) = sum_a (sum_j W[j, a] f_j) * h_a``: the bins are
projected onto the bank angles first and there is one convolution per bank angle.

On request (``interp="nearest"``) each bin takes the response of the nearest bank angle
instead. Responses at neighbouring angles differ in phase (the shell's waves travel), so a
linear blend of two of them partly cancels: between bank angles 15 degrees apart the
blended response of the damped shell model loses energy, which modulates what the turning
microphone hears at the bank's angular step. Nearest-angle responses keep their energy
(docs/synth.md, docs/benchmarks.md).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError


def relative_angle_deg(theta_deg: np.ndarray, mic_theta_deg: float) -> np.ndarray:
    """``phi = (theta - theta_mic) mod 360`` in [0, 360) degrees (docs/schema.md convention)."""
    phi = np.mod(np.asarray(theta_deg, dtype=np.float64) - float(mic_theta_deg), 360.0)
    # np.mod can return 360.0 for tiny negative differences
    phi[phi >= 360.0] = 0.0
    return phi


#: interpolation of the bank between its angles: the contract's default, and the alternative
INTERPOLATIONS = ("linear", "nearest")


def bank_weights(
    bin_deg: np.ndarray, phi_deg: np.ndarray, mic_theta_deg, *, interp: str = "linear"
) -> np.ndarray:
    """Periodic interpolation weights of each bin on the bank angles, per microphone.

    Parameters
    ----------
    bin_deg : ndarray, shape (n_bins,)
        Mill-frame theta of the load-field bin centres, degrees (any real value).
    phi_deg : ndarray, shape (n_angles,)
        Bank angles, strictly ascending in [0, 360) degrees.
    mic_theta_deg : float or sequence of float, length n_mics
        Mill-frame microphone positions, degrees.
    interp : {"linear", "nearest"}
        Linear in phi (docs/schema.md, default), or the nearest bank angle (a tie goes to the
        lower one).

    Returns
    -------
    ndarray, shape (n_mics, n_bins, n_angles)
        ``W[m, j, a]``: weight of bank angle ``a`` in ``h(phi_j)`` for microphone ``m``.
        Each row has at most two non-zero entries (one for ``"nearest"``) and sums to 1. A bank of one angle gets
        weight 1 everywhere; between the last angle and the first one + 360 the weights
        wrap.
    """
    if interp not in INTERPOLATIONS:
        raise ParameterError(f"interp={interp!r}; expected one of {list(INTERPOLATIONS)}")
    phi_bank = np.asarray(phi_deg, dtype=np.float64)
    bins = np.asarray(bin_deg, dtype=np.float64)
    mics = np.atleast_1d(np.asarray(mic_theta_deg, dtype=np.float64))
    if phi_bank.ndim != 1 or phi_bank.size == 0:
        raise ParameterError(f"phi_deg has shape {phi_bank.shape}; expected (n_angles,) >= 1")
    if np.any(np.diff(phi_bank) <= 0) or phi_bank[0] < 0 or phi_bank[-1] >= 360:
        raise ParameterError(
            f"phi_deg = {phi_bank.tolist()} must be strictly ascending in [0, 360)"
        )
    if bins.ndim != 1 or not np.all(np.isfinite(bins)):
        raise ParameterError(
            f"bin_deg must be a 1-D array of finite angles, got shape {bins.shape}"
        )
    if mics.ndim != 1 or mics.size == 0 or not np.all(np.isfinite(mics)):
        raise ParameterError(f"mic_theta_deg = {mics.tolist()}; expected one or more finite angles")
    n_a = phi_bank.size
    W = np.zeros((mics.size, bins.size, n_a))
    if n_a == 1:
        W[:] = 1.0
        return W
    # periodic extension: angle a+1 of the last one is phi_bank[0] + 360
    ext = np.append(phi_bank, phi_bank[0] + 360.0)
    cols = np.arange(bins.size)
    for m, mic in enumerate(mics):
        phi = relative_angle_deg(bins, mic)
        below = phi < phi_bank[0]
        phi = np.where(below, phi + 360.0, phi)  # those lie between the last angle and 360 + first
        lo = np.searchsorted(ext, phi, side="right") - 1
        lo = np.clip(lo, 0, n_a - 1)
        w_hi = (phi - ext[lo]) / (ext[lo + 1] - ext[lo])
        if interp == "nearest":
            w_hi = (w_hi > 0.5).astype(np.float64)
        np.add.at(W[m], (cols, lo), 1.0 - w_hi)
        np.add.at(W[m], (cols, (lo + 1) % n_a), w_hi)
    return W


def projector(weights: np.ndarray):
    """``x (m, n_bins) -> (x @ W).T`` for all microphones at once: (n_mics n_angles, m).

    The result is time-last and C-contiguous, row ``m n_angles + a`` for microphone ``m``
    and bank angle ``a``, as the FFTs of :class:`.convolve.OverlapAdd` want it. Projection
    is a per-sample linear map, so it commutes with resampling and filtering along time:
    the engine projects first, at the load field's (lower) rate.

    Parameters
    ----------
    weights : ndarray, shape (n_mics, n_bins, n_angles)
        :func:`bank_weights`.
    """
    n_mics, n_bins, n_angles = weights.shape
    w_t = np.ascontiguousarray(weights.transpose(0, 2, 1).reshape(n_mics * n_angles, n_bins))

    def project(x: np.ndarray) -> np.ndarray:
        if x.ndim != 2 or x.shape[1] != n_bins:
            raise ParameterError(f"force block has shape {x.shape}; expected (m, {n_bins} bins)")
        return w_t @ x.T

    return project
