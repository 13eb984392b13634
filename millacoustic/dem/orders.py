"""Circumferential orders of the shell contacts buffered by :func:`~.step.advance`.

For each load-sample row, the sums ``sum_i f_i exp(i n theta_i)``, ``n = 0 .. N``, over the
shell contacts ``i`` of that row's steps, split into collision and sustained contacts. The
powers of ``exp(i theta_i)`` are built by repeated multiplication (no trigonometric call),
one order after the other, each a loop over the row's contacts that the compiler
vectorises; the kernel relies on the buffer being in step order, so that the contacts of
one row are contiguous.
"""

from __future__ import annotations

import numba
import numpy as np

from .._numba import njit_fast
from .step import CB_COS, CB_F, CB_SIN, CB_SUST


@numba.njit(**njit_fast)
def accumulate_orders(cb_r, cb_f, m, ord_acc):
    """Add the orders of the first ``m`` buffered contacts to ``ord_acc``.

    Parameters
    ----------
    cb_r : (cap,) int64
        Row of each contact; non-decreasing over ``[0, m)``.
    cb_f : (cap, N_CB) float64
        cos and sin of each contact's theta, its radial force (N), 1 if sustained.
    m : int
        Contacts in the buffer.
    ord_acc : (n_rows, 2, 2, n_ord) float64
        ``[row, phase, cos / sin, n]`` (phase 0 collision, 1 sustained), added to.
    """
    n_ord = ord_acc.shape[3]
    wr = np.empty(m)
    wi = np.empty(m)
    zr = np.empty(m)
    zi = np.empty(m)
    ms = np.empty(m)
    for i in range(m):
        wr[i] = cb_f[i, CB_F]
        wi[i] = 0.0
        zr[i] = cb_f[i, CB_COS]
        zi[i] = cb_f[i, CB_SIN]
        ms[i] = cb_f[i, CB_SUST]
    i0 = 0
    while i0 < m:
        row = cb_r[i0]
        i1 = i0
        while i1 < m and cb_r[i1] == row:
            i1 += 1
        for o in range(n_ord):
            cc = 0.0
            cs = 0.0
            sc = 0.0
            ss = 0.0
            for i in range(i0, i1):
                a = wr[i]
                b = wi[i]
                s_ = ms[i]
                sc += a * s_
                ss += b * s_
                cc += a - a * s_
                cs += b - b * s_
                wr[i] = a * zr[i] - b * zi[i]
                wi[i] = a * zi[i] + b * zr[i]
            ord_acc[row, 0, 0, o] += cc
            ord_acc[row, 0, 1, o] += cs
            ord_acc[row, 1, 0, o] += sc
            ord_acc[row, 1, 1, o] += ss
        i0 = i1
