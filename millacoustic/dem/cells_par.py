"""The half neighbour list of :mod:`.cells`, built on threads: the same list, entry for entry.

:func:`build_neighbours_par` bins the balls into cells serially (:func:`~.cells.bin_balls`,
as :func:`~.cells.build_neighbours` does) and then scans the cells around each ball
(:func:`~.cells.scan_neighbours`) on ``T`` chunks of balls in parallel, each chunk into its
own region of ``nbr_list`` (sized in proportion to its balls); the regions are then moved
together, in chunk order. The scan of a ball is that of the serial build, so the list (and
with it every later sum) is identical. A region that overflows falls back to the serial
build.

:func:`build_reverse` gives the parallel time step the reverse of the list (each ball's
entries as the higher ball of a pair) and the chunk bounds of about equal work.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from .._numba import njit_opts, njit_par
from .cells import bin_balls, build_neighbours, scan_neighbours


@numba.njit(**njit_par)
def build_neighbours_par(pos, radius, R, length, dims, cell, skin, nbr_start, nbr_list, bounds):
    """:func:`~.cells.build_neighbours` with the scan on ``len(bounds) - 1`` chunks of
    balls (``bounds`` as in :func:`~.step_par.advance_par`); the same arguments, list and
    return value."""
    n = pos.shape[0]
    T = bounds.shape[0] - 1
    grid = bin_balls(pos, radius, R, length, dims, cell)
    cap = nbr_list.shape[0]
    q_lo = np.empty(T + 1, np.int64)
    for c in range(T + 1):
        q_lo[c] = (cap * bounds[c]) // max(n, 1)
    found = np.zeros(T, np.int64)
    for c in prange(T):
        found[c] = scan_neighbours(
            bounds[c],
            bounds[c + 1],
            q_lo[c],
            q_lo[c + 1],
            pos,
            radius,
            skin,
            dims,
            grid,
            nbr_start,
            nbr_list,
        )
    for c in range(T):
        if found[c] > q_lo[c + 1] - q_lo[c]:  # a region is full: the serial build
            return build_neighbours(pos, radius, R, length, dims, cell, skin, nbr_start, nbr_list)
    # move the regions together, in chunk order
    m = found[0]
    for c in range(1, T):
        shift = q_lo[c] - m
        for i in range(bounds[c], bounds[c + 1]):
            nbr_start[i] -= shift
        for q in range(q_lo[c], q_lo[c] + found[c]):
            nbr_list[q - shift] = nbr_list[q]
        m += found[c]
    nbr_start[n] = m
    return m


@numba.njit(**njit_opts)
def build_reverse(nbr_start, nbr_list, n, rv_start, rv_list, bounds):
    """Reverse of a half neighbour list: for each ball ``j`` the entries ``q`` with
    ``nbr_list[q] == j``, ascending (so ascending in the lower ball ``i``).

    Parameters
    ----------
    nbr_start, nbr_list : int64 arrays
        The half list (:func:`~.cells.build_neighbours`).
    n : int
        Balls.
    rv_start : (n + 1,) int64 array
        Output: entries of ``j`` are ``rv_list[rv_start[j]:rv_start[j + 1]]``.
    rv_list : int64 array, at least ``nbr_start[n]`` long
        Output.
    bounds : (T + 1,) int64 array
        Output: chunk bounds of about equal work (a ball and each of its pairs, both
        sides, count one); any bounds give the same results, these the same speed.
    """
    m = nbr_start[n]
    for j in range(n + 1):
        rv_start[j] = 0
    for q in range(m):
        rv_start[nbr_list[q] + 1] += 1
    for j in range(n):
        rv_start[j + 1] += rv_start[j]
    fill = rv_start[:n].copy()
    for q in range(m):
        j = nbr_list[q]
        rv_list[fill[j]] = q
        fill[j] += 1
    T = bounds.shape[0] - 1
    total = n + 2 * m
    c = 1
    w = 0
    bounds[0] = 0
    for i in range(n):
        w += 1 + (nbr_start[i + 1] - nbr_start[i]) + (rv_start[i + 1] - rv_start[i])
        while c < T and w * T >= c * total:
            bounds[c] = i + 1
            c += 1
    while c < T:
        bounds[c] = n
        c += 1
    bounds[T] = n
