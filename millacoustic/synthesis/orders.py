"""Eq. 17 at exact contact angles, through circumferential orders.

The DEM records the radial shell force as its circumferential Fourier coefficients per
load sample (``/shell/orders_n``, docs/schema.md)::

    C_n(t) = sum_i f_i(t) cos(n theta_i),   S_n(t) = sum_i f_i(t) sin(n theta_i),   n = 0..N

over the contacts ``i`` at their exact mill-frame angles. The bank's response is expanded
in the same orders, from ``model.response`` (:mod:`millacoustic.bankmodels`) on a fine phi
grid by an FFT over phi::

    h(phi, t) = a_0(t) + sum_{n >= 1} a_n(t) cos(n phi) + b_n(t) sin(n phi)

and with ``phi_i = theta_i - theta_m`` (microphone at ``theta_m``) Eq. 17 becomes, exactly
for orders up to N::

    p_m = a_0 * C_0 + sum_n a_n * (C_n cos n theta_m + S_n sin n theta_m)
                        + b_n * (S_n cos n theta_m - C_n sin n theta_m)

one convolution per kernel ``a_0, a_1..a_N, b_1..b_N`` (2 N + 1), whatever the number of
contacts, microphones are chosen after the run. Column layout of an order vector:
``[C_0 .. C_N, S_0 .. S_N]`` (``2 (N + 1)``), as ``/shell/orders_n[k].ravel()``.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

#: smallest phi grid of the order expansion (1 degree)
MIN_GRID = 360


def order_vectors(theta_deg, n_max: int) -> np.ndarray:
    """``[cos(n theta), sin(n theta)]``, n = 0..N, for each angle: (n_theta, 2 (N + 1))."""
    th = np.radians(np.atleast_1d(np.asarray(theta_deg, dtype=np.float64)))
    n = np.arange(int(n_max) + 1)
    a = th[:, None] * n[None, :]
    return np.concatenate([np.cos(a), np.sin(a)], axis=1)


def bank_orders(model, n_max: int, *, n_grid: int | None = None) -> tuple[np.ndarray, float]:
    """The bank's response in circumferential orders, and the energy share above ``n_max``.

    Parameters
    ----------
    model : BankModel
        :func:`millacoustic.bankmodels.get`; its ``response(phi_deg)`` (n_phi, n_taps).
    n_max : int
        Highest order N (>= 0).
    n_grid : int, optional
        phi grid points; default ``max(360, 4 (N + 1))``, even.

    Returns
    -------
    kernels : ndarray, shape (2 N + 1, n_taps)
        ``a_0, a_1 .. a_N, b_1 .. b_N``, Pa/(N s).
    left_out : float
        Share of the response's energy (summed over taps, on the grid) in orders above N:
        what the truncation leaves out.
    """
    n_max = int(n_max)
    if n_max < 0:
        raise ParameterError(f"n_max={n_max} must be >= 0")
    m = int(n_grid) if n_grid else max(MIN_GRID, 4 * (n_max + 1))
    m += m % 2
    if m < 2 * n_max + 2:
        raise ParameterError(f"n_grid={m} must be at least 2 (n_max + 1) = {2 * n_max + 2}")
    phi = np.arange(m) * 360.0 / m
    h = np.asarray(model.response(phi), dtype=np.float64)
    H = np.fft.rfft(h, axis=0) / m  # H_n = (1/M) sum_j h(phi_j) exp(-i n phi_j)
    a = 2.0 * H[: n_max + 1].real
    a[0] *= 0.5
    b = -2.0 * H[1 : n_max + 1].imag
    power = np.sum(np.abs(H) ** 2, axis=1)
    power[1:] *= 2.0  # orders n and -n
    if m % 2 == 0:
        power[-1] *= 0.5  # the Nyquist order has no twin
    total = float(power.sum())
    left = float(power[n_max + 1 :].sum()) / total if total > 0 else 0.0
    return np.concatenate([a, b], axis=0), left


def order_weights(n_max: int, mic_theta_deg) -> np.ndarray:
    """Order vector ``[C_0..C_N, S_0..S_N]`` -> kernel inputs, per microphone.

    Returns
    -------
    ndarray, shape (n_mics, 2 (N + 1), 2 N + 1)
        ``W[m]``: column ``0`` (kernel ``a_0``) takes ``C_0``; column ``n`` (``a_n``)
        takes ``C_n cos n theta_m + S_n sin n theta_m``; column ``N + n`` (``b_n``) takes
        ``S_n cos n theta_m - C_n sin n theta_m``. The same layout as
        :func:`.project.bank_weights`, for :func:`.project.projector`.
    """
    n_max = int(n_max)
    mics = np.atleast_1d(np.asarray(mic_theta_deg, dtype=np.float64))
    W = np.zeros((mics.size, 2 * (n_max + 1), 2 * n_max + 1))
    n = np.arange(1, n_max + 1)
    for m, mic in enumerate(np.radians(mics)):
        c, s = np.cos(n * mic), np.sin(n * mic)
        W[m, 0, 0] = 1.0
        W[m, n, n] = c  # C_n -> a_n
        W[m, n_max + 1 + n, n] = s  # S_n -> a_n
        W[m, n_max + 1 + n, n_max + n] = c  # S_n -> b_n
        W[m, n, n_max + n] = -s  # C_n -> b_n
    return W


def orders_needed(model, n_min: int, n_cap: int, tol: float = 1e-6) -> int:
    """Smallest N in ``[n_min, n_cap]`` whose orders hold all but ``tol`` of the response's
    energy (``n_cap`` if none does): how far collisions at exact angles need expanding."""
    n_cap = max(int(n_cap), int(n_min))
    m = max(MIN_GRID, 4 * (n_cap + 1))
    m += m % 2
    h = np.asarray(model.response(np.arange(m) * 360.0 / m), dtype=np.float64)
    power = np.sum(np.abs(np.fft.rfft(h, axis=0) / m) ** 2, axis=1)
    power[1:] *= 2.0
    power[-1] *= 0.5
    tail = (power.sum() - np.cumsum(power)) / max(power.sum(), 1e-300)  # share above n
    ok = np.flatnonzero(tail[int(n_min) : n_cap + 1] <= tol)
    return int(n_min) + int(ok[0]) if ok.size else n_cap
