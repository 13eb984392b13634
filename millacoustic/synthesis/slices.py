"""A 2D slice's forces as the whole mill's: mean linearly, fluctuation like independent slices.

A 2D simulation is one slice of the mill; the mill's length holds ``s = slice_scale`` such
slices (root attribute of ``sim.h5``, docs/dem.md). ``simulate`` writes the slice's forces
multiplied by ``s`` (``/shell/load``, torque, power and the events' impulses), which is
right for what adds up coherently along the length: the mean load of the charge on the
shell, the torque and the power draw.

It is wrong for the impacts. The ``s`` slices of a real mill are not copies of one another:
their impacts happen at independent times, so their fluctuating forces add like independent
noise: power proportional to ``s``, amplitude to ``sqrt(s)``. Multiplying each impact by
``s`` (``s`` identical, simultaneous copies) would make the acoustic power grow like ``s^2``
and a 2D level incomparable with a 3D one. So ``synth`` splits the stored load ``L`` (mill
frame, bins ``j``) into

    Q_j(t) = mean of L over the record at the lab angle theta_j + omega t of bin j
             (the revolution-synchronous mean: the quasi-static load of the charge)
    L_synth = Q + (L - Q) / sqrt(s)

i.e. the mean scaled by ``s`` and the fluctuation by ``sqrt(s)`` relative to the slice.
Impulse and Hertz pulses (one per collision, all of them fluctuation) are scaled by
``1 / sqrt(s)``. ``s = 1`` (3D, or a 2D scene given by ``count`` or ``positions_m``)
changes nothing. See docs/synth.md.
"""

from __future__ import annotations

import math

import numpy as np

#: lab-angle bins of the revolution-synchronous mean (at least this many)
MIN_LAB_BINS = 72
#: rows read at a time in the pre-pass
PASS_ROWS = 65536


class SliceCombiner:
    """``rows -> Q + (rows - Q) / sqrt(s)`` for blocks of ``/shell/load`` (module doc).

    Parameters
    ----------
    load_ds : h5py.Dataset or ndarray, shape (n_samples, n_bins)
        The stored load field, N (slice forces times ``s``).
    bin_deg : ndarray (n_bins,)
        Mill-frame bin centres, degrees.
    sample_rate_hz, t0_s : float
        Of the load field.
    mill_speed_rpm : float
        The mill's speed (bin ``j`` is at lab angle ``bin_deg[j] + 6 rpm t`` degrees).
    slice_scale : float
        ``s``.
    """

    def __init__(self, load_ds, bin_deg, sample_rate_hz, t0_s, mill_speed_rpm, slice_scale):
        self.gain = 1.0 / math.sqrt(slice_scale)
        self.bin_deg = np.asarray(bin_deg, dtype=np.float64)
        self.fs, self.t0 = float(sample_rate_hz), float(t0_s)
        self.deg_s = 6.0 * float(mill_speed_rpm)
        self.n_lab = max(MIN_LAB_BINS, self.bin_deg.size)
        acc = np.zeros(self.n_lab)
        cnt = np.zeros(self.n_lab)
        n = load_ds.shape[0]
        for lo in range(0, n, PASS_ROWS):
            rows = np.asarray(load_ds[lo : lo + PASS_ROWS], dtype=np.float64)
            idx = self._lab_index(lo, rows.shape[0])
            acc += np.bincount(idx.ravel(), weights=rows.ravel(), minlength=self.n_lab)
            cnt += np.bincount(idx.ravel(), minlength=self.n_lab)
        mean = acc.sum() / cnt.sum() if cnt.sum() else 0.0
        with np.errstate(invalid="ignore", divide="ignore"):
            self.profile = np.where(cnt > 0, acc / cnt, mean)  #: (n_lab,) N per bin

    def _lab_deg(self, lo: int, n: int) -> np.ndarray:
        t = self.t0 + (lo + np.arange(n)) / self.fs
        return (self.bin_deg[None, :] + self.deg_s * t[:, None]) % 360.0

    def _lab_index(self, lo: int, n: int) -> np.ndarray:
        lab = self._lab_deg(lo, n)
        return np.minimum((lab * (self.n_lab / 360.0)).astype(np.int64), self.n_lab - 1)

    def quasi_static(self, lo: int, n: int) -> np.ndarray:
        """``Q`` for rows ``[lo, lo + n)``, (n, n_bins), N: the lab-angle profile
        interpolated linearly (circularly) between its bin centres."""
        centres = (np.arange(self.n_lab) + 0.5) * (360.0 / self.n_lab)
        return np.interp(self._lab_deg(lo, n), centres, self.profile, period=360.0)

    def __call__(self, rows: np.ndarray, lo: int) -> np.ndarray:
        q = self.quasi_static(lo, rows.shape[0])
        return q + (rows - q) * self.gain


class OrderSliceCombiner:
    """``x -> Q + (x - Q) / sqrt(s)`` for blocks of the exact-angle load (circumferential
    orders, :mod:`.channels`), the order-domain twin of :class:`SliceCombiner`.

    A row holds ``[C_0 .. C_N, S_0 .. S_N]`` (mill frame). Turned to the lab frame, order
    ``n`` of a row at time ``t`` is ``C_n cos(n w t) - S_n sin(n w t)``,
    ``S_n cos(n w t) + C_n sin(n w t)``; the record's mean of these is the lab-fixed
    profile ``Q`` (the quasi-static load), turned back to the mill frame row by row.

    Parameters
    ----------
    read : callable ``(lo, hi) -> ndarray (hi - lo, 2 (N + 1))``
        The order vectors of the load, N.
    n_rows : int
        Rows of the load.
    n_max : int
        ``N``.
    sample_rate_hz, t0_s, mill_speed_rpm, slice_scale : float
        As for :class:`SliceCombiner`.
    """

    def __init__(self, read, n_rows, n_max, sample_rate_hz, t0_s, mill_speed_rpm, slice_scale):
        self.gain = 1.0 / math.sqrt(slice_scale)
        self.n = np.arange(n_max + 1, dtype=np.float64)
        self.fs, self.t0 = float(sample_rate_hz), float(t0_s)
        self.w = 2.0 * math.pi * float(mill_speed_rpm) / 60.0
        c_acc = np.zeros(n_max + 1)
        s_acc = np.zeros(n_max + 1)
        for lo in range(0, n_rows, PASS_ROWS):
            hi = min(n_rows, lo + PASS_ROWS)
            c, s = self._split(read(lo, hi))
            cos, sin = self._phase(lo, hi - lo)
            c_acc += np.sum(c * cos - s * sin, axis=0)
            s_acc += np.sum(s * cos + c * sin, axis=0)
        k = max(n_rows, 1)
        self.c_lab, self.s_lab = c_acc / k, s_acc / k  #: the lab-fixed profile's orders, N

    def _split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = self.n.size
        return x[:, :m], x[:, m : 2 * m]

    def _phase(self, lo: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        t = self.t0 + (lo + np.arange(n)) / self.fs
        a = self.w * t[:, None] * self.n[None, :]
        return np.cos(a), np.sin(a)

    def quasi_static(self, lo: int, n: int) -> np.ndarray:
        """``Q`` for rows ``[lo, lo + n)`` in the mill frame, (n, 2 (N + 1)), N."""
        cos, sin = self._phase(lo, n)
        qc = self.c_lab * cos + self.s_lab * sin
        qs = self.s_lab * cos - self.c_lab * sin
        return np.concatenate([qc, qs], axis=1)

    def __call__(self, x: np.ndarray, lo: int) -> np.ndarray:
        q = self.quasi_static(lo, x.shape[0])
        return q + (x - q) * self.gain
