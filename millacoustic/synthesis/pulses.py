"""Pulse models: the collisions of ``/events`` as forces per load-field bin at the bank's rate.

The DEM's soft springs (``k_n`` = 10 kN/m: ~6 ms contacts) put no energy where a microphone
listens; a birch or steel ball on a steel shell touches for ~0.1 ms. Two models replace
each collision ``i`` (time of peak force ``t_i``, mill-frame ``theta_i``, impulse ``J_i``):

``impulse``
    the paper's Eq. 6: ``f(t) = J_i delta(t - t_i)``, put in the nearest sample as
    ``J_i fs`` (so that ``sum f / fs = J_i``).
``hertz``
    a Hertzian elastic contact with the same impulse, centred on ``t_i``, lasting

        t_c = 2 I delta_max / v,   delta_max = (15 m v^2 / (16 E* sqrt(R)))^(2/5),

    with ``I = int_0^1 du / sqrt(1 - u^(5/2)) = 1.47165`` (so ``t_c = 2.868 (m^2 / (R E*^2
    v))^(1/5)``), ``1 / E* = (1 - nu_b^2) / E_b + (1 - nu_s^2) / E_s`` (ball on a flat steel
    wall: shell and lifter alike), ``m`` and ``R`` the ball's mass and radius and
    ``v`` the approach speed at first touch (floored at :data:`MIN_SPEED_M_S`). The shape is
    the exact solution of ``m delta'' = -(4/3) E* sqrt(R) delta^(3/2)``; each sample holds
    the pulse's mean over the sample interval, so the impulse is exact.

Contacts longer than ``max_contact_s`` are not collisions but the charge riding the shell
(the quasi-static load), and end-wall contacts are not on the shell: ``synth`` leaves both
out of the models.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.integrate
import scipy.sparse

from ..errors import ParameterError

#: impact speeds below this (m/s) are raised to it for the Hertz contact time
MIN_SPEED_M_S = 1e-3
#: default ``max_contact_s`` is this many times the median event duration
MAX_CONTACT_MEDIANS = 4.0


def effective_modulus_pa(
    e_ball_pa: float, nu_ball: float, e_wall_pa: float, nu_wall: float
) -> float:
    """``E* = 1 / ((1 - nu_b^2) / E_b + (1 - nu_w^2) / E_w)``, Pa."""
    return 1.0 / ((1.0 - nu_ball**2) / e_ball_pa + (1.0 - nu_wall**2) / e_wall_pa)


@functools.lru_cache(maxsize=1)
def _hertz_shape() -> tuple[np.ndarray, np.ndarray, float]:
    """Dimensionless Hertz impact ``x'' = -x^(3/2)``, ``x(0) = 0``, ``x'(0) = 1``.

    Returns the grid ``u = tau / tau_c`` in [0, 1], the normalised force CDF on it and
    ``tau_c``.
    """

    def rhs(_t, y):
        return [y[1], -(max(y[0], 0.0) ** 1.5)]

    def end(_t, y):
        return y[0]

    end.terminal, end.direction = True, -1
    sol = scipy.integrate.solve_ivp(
        rhs,
        (0.0, 10.0),
        [0.0, 1.0],
        events=end,
        dense_output=True,
        rtol=1e-12,
        atol=1e-14,
        method="DOP853",
    )
    tau_c = float(sol.t_events[0][0])
    u = np.linspace(0.0, 1.0, 4097)
    f = np.maximum(sol.sol(u * tau_c)[0], 0.0) ** 1.5
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(u))])
    return u, cdf / cdf[-1], tau_c


def hertz_shape_cdf(u: np.ndarray) -> np.ndarray:
    """Fraction of a Hertz pulse's impulse delivered by normalised time ``u = t / t_c``."""
    grid, cdf, _ = _hertz_shape()
    return np.interp(u, grid, cdf, left=0.0, right=1.0)


def hertz_contact_time_s(mass_kg, radius_m, speed_m_s, e_star_pa):
    """Hertz contact time of a sphere on a flat, ``2 I delta_max / v`` (module doc), s.

    Parameters
    ----------
    mass_kg, radius_m : float or ndarray
        Ball mass (kg) and radius (m).
    speed_m_s : float or ndarray
        Normal approach speed (m/s), floored at :data:`MIN_SPEED_M_S`.
    e_star_pa : float
        Effective modulus (Pa), :func:`effective_modulus_pa`.
    """
    v = np.maximum(np.abs(np.asarray(speed_m_s, dtype=np.float64)), MIN_SPEED_M_S)
    m = np.asarray(mass_kg, dtype=np.float64)
    r = np.asarray(radius_m, dtype=np.float64)
    delta_max = (15.0 * m * v**2 / (16.0 * e_star_pa * np.sqrt(r))) ** 0.4
    return 2.0 * hertz_integral() * delta_max / v


def hertz_integral() -> float:
    """``I = int_0^1 du / sqrt(1 - u^(5/2))`` = 1.47165, from the dimensionless impact.

    ``x'' = -x^(3/2)``, ``x'(0) = 1`` reaches ``x_max = (5/4)^(2/5)`` and lasts
    ``tau_c = 2 I x_max``.
    """
    return _hertz_shape()[2] / (2.0 * 1.25**0.4)


@dataclass(frozen=True)
class Collisions:
    """Collisions ready for a pulse model (in any order).

    Attributes
    ----------
    t_s : ndarray (n,)
        Time of the peak force, s.
    bin_index : ndarray (n,) int
        Load-field bin of the contact point.
    impulse_n_s : ndarray (n,)
        Impulse, N s.
    contact_s : ndarray (n,) or None
        Pulse length, s (``None``: impulses).
    """

    t_s: np.ndarray
    bin_index: np.ndarray
    impulse_n_s: np.ndarray
    contact_s: np.ndarray | None = None


def nearest_bin(theta_deg: np.ndarray, bin_deg: np.ndarray) -> np.ndarray:
    """Index of the bin centre nearest to each ``theta_deg``, periodically over 360 degrees."""
    d = (
        np.mod(
            np.asarray(theta_deg, dtype=np.float64)[:, None] - np.asarray(bin_deg)[None, :] + 180.0,
            360.0,
        )
        - 180.0
    )
    return np.argmin(np.abs(d), axis=1)


def default_max_contact_s(duration_s: np.ndarray) -> float:
    """``MAX_CONTACT_MEDIANS`` times the median event duration (inf for no events)."""
    d = np.asarray(duration_s, dtype=np.float64)
    return MAX_CONTACT_MEDIANS * float(np.median(d)) if d.size else math.inf


class PulseSource:
    """Blocks of the per-bin force ``(k1 - k0, n_bins)`` at ``fs`` of a pulse model.

    Sample ``k`` is the mean force over ``[t0 + (k - 1/2) / fs, t0 + (k + 1/2) / fs)``;
    for impulses the whole impulse goes to the sample nearest to ``t_i``.

    Parameters
    ----------
    col : Collisions
    n_bins : int
    fs_hz : float
        Output rate (the bank's), Hz.
    t0_s : float
        Time of sample 0, s.
    n_out : int
        Number of samples; pulses outside ``[0, n_out)`` are cut off there.
    weights : ndarray, shape (n, n_bins), optional
        Instead of one bin per collision, collision ``i`` adds its pulse times
        ``weights[i]`` to every column (e.g. ``cos(n theta_i)``, ``sin(n theta_i)``: the
        circumferential orders of exact angles, :mod:`.orders`); ``bin_index`` is then
        ignored.
    """

    def __init__(
        self,
        col: Collisions,
        n_bins: int,
        fs_hz: float,
        t0_s: float,
        n_out: int,
        *,
        weights: np.ndarray | None = None,
    ):
        self.n_bins, self.fs, self.t0, self.n_out = int(n_bins), float(fs_hz), t0_s, int(n_out)
        if weights is not None:
            weights = np.asarray(weights, dtype=np.float64)
            if weights.shape != (np.size(col.t_s), self.n_bins):
                raise ParameterError(
                    f"weights have shape {weights.shape}; expected ({np.size(col.t_s)}, {n_bins})"
                )
        elif col.bin_index.size and (col.bin_index.min() < 0 or col.bin_index.max() >= n_bins):
            raise ParameterError(f"bin_index must lie in [0, {n_bins})")
        pos = (np.asarray(col.t_s, dtype=np.float64) - t0_s) * self.fs  # in samples
        if col.contact_s is None:
            first = np.floor(pos + 0.5)
            self._width = 1
        else:
            n_len = np.asarray(col.contact_s, dtype=np.float64) * self.fs
            start = pos - 0.5 * n_len  # pulse start, in samples (the peak is at its middle)
            first = np.floor(start + 0.5)
            self._width = int(np.ceil(n_len.max())) + 2 if n_len.size else 1
        # invariant: self._first is ascending, and pulse i covers samples
        # _first[i] .. _first[i] + _width - 1 (zeros beyond its end)
        order = np.argsort(first, kind="stable")
        self._first = first[order].astype(np.int64)
        self._J = np.asarray(col.impulse_n_s, dtype=np.float64)[order] * self.fs
        self._w = None if weights is None else weights[order]
        self._bin = (
            np.zeros(order.size, np.int64)
            if weights is not None
            else np.asarray(col.bin_index, dtype=np.int64)[order]
        )
        if col.contact_s is None:
            self._start = self._len = None
        else:
            self._start, self._len = start[order], n_len[order]

    def block(self, k0: int, k1: int) -> np.ndarray:
        """Force samples ``[k0, k1)``, N, shape (k1 - k0, n_bins)."""
        k1 = min(k1, self.n_out)
        out = np.zeros((max(k1 - k0, 0), self.n_bins))
        if k1 <= k0 or self._first.size == 0:
            return out
        lo = np.searchsorted(self._first, k0 - self._width + 1, side="left")
        hi = np.searchsorted(self._first, k1, side="left")
        sel = np.arange(lo, hi)
        if sel.size == 0:
            return out
        J, b = self._J[sel], self._bin[sel]
        if self._start is None:
            k = self._first[sel]
            ok = (k >= k0) & (k < k1)
            if self._w is not None:
                return self._weighted(k[ok] - k0, sel[ok] - lo, J[ok], sel, out.shape[0])
            np.add.at(out, (k[ok] - k0, b[ok]), J[ok])
            return out
        # samples first .. first + width - 1 of each pulse; sample k covers [k - 1/2, k + 1/2)
        k = self._first[sel, None] + np.arange(self._width)[None, :]
        u_lo = (k - 0.5 - self._start[sel, None]) / self._len[sel, None]
        u_hi = (k + 0.5 - self._start[sel, None]) / self._len[sel, None]
        val = J[:, None] * (hertz_shape_cdf(u_hi) - hertz_shape_cdf(u_lo))
        ok = (k >= k0) & (k < k1) & (val != 0.0)
        if self._w is not None:
            ev = np.broadcast_to((sel - lo)[:, None], k.shape)
            return self._weighted(k[ok] - k0, ev[ok], val[ok], sel, out.shape[0])
        np.add.at(out, (k[ok] - k0, np.broadcast_to(b[:, None], k.shape)[ok]), val[ok])
        return out

    def _weighted(self, rows, events, val, sel, m) -> np.ndarray:
        """``sum_i pulse_i weights[i]``: a sparse (m, n_sel) pulse matrix times the weights."""
        pm = scipy.sparse.csr_matrix((val, (rows, events)), shape=(m, sel.size))
        return np.asarray(pm @ self._w[sel])
