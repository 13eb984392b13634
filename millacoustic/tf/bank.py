"""The bank's shape: angles and mirror symmetry, impulse-response length, fade-out, and
linear periodic interpolation in phi.

Symmetry
--------
A shell struck at ``phi`` sounds at the microphone as when struck at ``360 - phi``
(``G(phi) = G(360 - phi)``). The bank holds every measured angle and its mirror; the
estimate at ``phi`` pools the hits measured at ``phi`` and at ``360 - phi``, which is
the force-weighted average of the two. When only one side of a pair was measured
(e.g. 0-180 deg only) the other is its mirror image; when both were, their
asymmetry ``||H(phi) - H(360 - phi)|| / ||(H(phi) + H(360 - phi)) / 2||`` inside the
band is reported.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

ANGLE_TOL_DEG = 1e-6


def mirror_deg(phi) -> np.ndarray:
    """``(360 - phi) mod 360``, with values within ANGLE_TOL_DEG of 360 mapped to 0."""
    m = np.mod(360.0 - np.asarray(phi, np.float64), 360.0)
    return np.where(m > 360.0 - ANGLE_TOL_DEG, 0.0, m)


def unique_angles(phi) -> tuple[np.ndarray, np.ndarray]:
    """Distinct angles (ascending) and, for each input, the index of its angle."""
    key = np.round(np.asarray(phi, np.float64) / ANGLE_TOL_DEG).astype(np.int64)
    uk, inv = np.unique(key, return_inverse=True)
    return uk * ANGLE_TOL_DEG, inv


def bank_angles(measured: np.ndarray, symmetric: bool) -> tuple[np.ndarray, list, list]:
    """The bank's angles and, for each, which measured angles feed it.

    Parameters
    ----------
    measured : ndarray, (n_measured,)
        Distinct measured angles, ascending.
    symmetric : bool
        Apply ``G(phi) = G(360 - phi)``.

    Returns
    -------
    phi : ndarray, (n_angles,)
        Ascending in [0, 360).
    sources : list of list of int
        Indices into ``measured`` pooled for each bank angle.
    pair : list of (int, int) or None
        For each bank angle, the two measured angles whose asymmetry is reported.
    """
    if not symmetric:
        return measured.copy(), [[i] for i in range(measured.size)], [None] * measured.size
    allphi, _ = unique_angles(np.concatenate([measured, mirror_deg(measured)]))
    sources, pairs = [], []
    for p in allphi:
        mine = [
            i
            for i, m in enumerate(measured)
            if abs(m - p) < ANGLE_TOL_DEG or abs(m - mirror_deg(p)) < ANGLE_TOL_DEG
        ]
        sources.append(mine)
        pairs.append((mine[0], mine[1]) if len(mine) == 2 else None)
    return allphi, sources, pairs


def choose_length(
    h_full: np.ndarray,
    noise_tap_var: np.ndarray,
    fs: float,
    n_max: int,
    *,
    window_s: float = 5e-3,
    smooth: int = 5,
    factor: float = 2.0,
    margin: float = 1.2,
    n_min: int = 256,
) -> int:
    """Taps until the responses sink into the noise floor.

    The energy of each response in windows of ``window_s``, divided by its noise energy
    per tap (from the noise model), is averaged over the angles and over ``smooth``
    neighbouring windows (so that the noise fluctuates by a few tenths of a dB only);
    the end of the last window above ``factor`` (3 dB), times ``margin``, is the length,
    clipped to ``[n_min, n_max]``.

    Parameters
    ----------
    h_full : ndarray, (n_angles, n)
        Causal part of the estimated responses (Pa / (N s)).
    noise_tap_var : ndarray, (n_angles,)
        Noise variance per tap of each estimate ((Pa / (N s))^2).
    fs : float
    n_max : int

    Returns
    -------
    int
    """
    w = max(1, int(round(window_s * fs)))
    n = h_full.shape[1]
    e = h_full[:, : n - n % w].reshape(h_full.shape[0], -1, w)
    e = np.mean(e**2, axis=-1) / np.maximum(noise_tap_var, 1e-300)[:, None]
    e = np.mean(e, axis=0)
    k = max(1, min(int(smooth), e.size))
    e = np.convolve(e, np.ones(k) / k, mode="same")
    idx = np.flatnonzero(e > factor)
    last = (int(idx[-1]) + 1) * w if idx.size else 0
    return int(np.clip(int(np.ceil(last * margin)), min(n_min, n_max), n_max))


def fade_out(n_taps: int, fade_taps: int) -> np.ndarray:
    """1, then a half-Hann from 1 to 0 over the last ``fade_taps`` taps: (n_taps,)."""
    w = np.ones(n_taps)
    k = int(min(max(fade_taps, 0), n_taps))
    if k:
        w[n_taps - k :] = 0.5 + 0.5 * np.cos(np.pi * (np.arange(k) + 1) / k)
    return w


def interpolate_bank(ir: np.ndarray, phi_deg: np.ndarray, phi_query) -> np.ndarray:
    """The bank at arbitrary angles: linear in phi, periodic over 360 deg.

    Parameters
    ----------
    ir : ndarray, (n_angles, n_taps)
        Bank responses (Pa per N s).
    phi_deg : ndarray, (n_angles,)
        Strictly ascending in [0, 360).
    phi_query : array_like, (n_query,)
        Any real angles (deg); taken mod 360.

    Returns
    -------
    ndarray, (n_query, n_taps)
        A one-angle bank is constant in phi.
    """
    ir = np.asarray(ir, np.float64)
    phi = np.asarray(phi_deg, np.float64)
    q = np.atleast_1d(np.asarray(phi_query, np.float64))
    if not np.all(np.isfinite(q)):
        raise ParameterError(f"interpolate_bank: phi_query holds NaN or infinite angles: {q}")
    q = np.mod(q, 360.0)
    q = np.where(q >= 360.0, q - 360.0, q)  # mod of a tiny negative number rounds to 360
    if ir.ndim != 2 or phi.shape != (ir.shape[0],) or phi.size == 0:
        raise ParameterError(
            f"interpolate_bank: ir shape {ir.shape} does not match phi_deg shape {phi.shape}"
        )
    if np.any(np.diff(phi) <= 0) or phi[0] < 0 or phi[-1] >= 360:
        raise ParameterError("interpolate_bank: phi_deg must be strictly ascending in [0, 360)")
    if phi.size == 1:
        return np.repeat(ir, q.size, axis=0)
    ext = np.concatenate([phi, [phi[0] + 360.0]])
    j = np.searchsorted(ext, q, side="right") - 1
    j = np.where(q < phi[0], -1, j)  # before the first angle: between the last and the first
    lo = np.mod(j, phi.size)
    hi = np.mod(j + 1, phi.size)
    p_lo = np.where(j < 0, phi[-1] - 360.0, ext[np.clip(j, 0, phi.size)])
    p_hi = np.where(j < 0, phi[0], ext[np.clip(j + 1, 0, phi.size)])
    t = (q - p_lo) / (p_hi - p_lo)
    return (1 - t)[:, None] * ir[lo] + t[:, None] * ir[hi]
