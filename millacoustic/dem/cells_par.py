"""The half neighbour list of :mod:`.cells`, built on threads: the same list, entry for entry.

:func:`build_neighbours_par` bins the balls into cells serially (as
:func:`~.cells.build_neighbours`) and then scans the cells around each ball on ``T`` chunks
of balls in parallel, each chunk into its own region of ``nbr_list`` (sized in proportion to
its balls); the regions are then moved together, in chunk order. The scan of a ball is that
of the serial build, so the list (and with it every later sum) is identical. A region that
overflows falls back to the serial build.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from .._numba import njit_opts, njit_par
from .cells import build_neighbours


@numba.njit(**njit_opts)
def _scan(
    lo,
    hi,
    q_lo,
    q_hi,
    pos,
    radius,
    skin,
    cid,
    count,
    items,
    sp,
    nx,
    ny,
    nz,
    zr,
    nbr_start,
    nbr_list,
):
    """Neighbours of balls ``lo .. hi - 1`` into ``nbr_list[q_lo:q_hi]`` (as the serial
    build); returns the entries found (more than ``q_hi - q_lo``: not all written)."""
    m = q_lo
    for i in range(lo, hi):
        nbr_start[i] = m
        c = cid[i]
        ix = c % nx
        iy = (c // nx) % ny
        iz = c // (nx * ny)
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        ri = radius[i]
        for dz in range(-zr, zr + 1):
            jz = iz + dz
            if jz < 0 or jz >= nz:
                continue
            for dy in range(-1, 2):
                jy = iy + dy
                if jy < 0 or jy >= ny:
                    continue
                row = (jz * ny + jy) * nx
                q0 = count[row + max(ix - 1, 0)]
                q1 = count[row + min(ix + 1, nx - 1) + 1]
                for q in range(q0, q1):
                    j = items[q]
                    d0 = sp[q, 0] - xi
                    d1 = sp[q, 1] - yi
                    d2 = sp[q, 2] - zi
                    cut = ri + sp[q, 3] + skin
                    if m < q_hi:
                        nbr_list[m] = j
                    m += (j > i) & (d0 * d0 + d1 * d1 + d2 * d2 < cut * cut)
    return m - q_lo


@numba.njit(**njit_par)
def build_neighbours_par(pos, radius, R, length, dims, cell, skin, nbr_start, nbr_list, bounds):
    """:func:`~.cells.build_neighbours` with the scan on ``len(bounds) - 1`` chunks of
    balls (``bounds`` as in :func:`~.step_par.advance_par`); the same arguments, list and
    return value."""
    n = pos.shape[0]
    T = bounds.shape[0] - 1
    nx = max(1, int(math.ceil(2.0 * R / cell)))
    ny = nx
    nz = max(1, int(math.ceil(length / cell))) if dims == 3 else 1
    ncell = nx * ny * nz
    cid = np.empty(n, np.int64)
    count = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        ix = min(max(int((pos[i, 0] + R) / cell), 0), nx - 1)
        iy = min(max(int((pos[i, 1] + R) / cell), 0), ny - 1)
        iz = 0
        if dims == 3:
            iz = min(max(int(pos[i, 2] / cell), 0), nz - 1)
        c = (iz * ny + iy) * nx + ix
        cid[i] = c
        count[c + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    items = np.empty(n, np.int64)
    for i in range(n):
        c = cid[i]
        items[fill[c]] = i
        fill[c] += 1
    sp = np.empty((n, 4))
    for q in range(n):
        j = items[q]
        sp[q, 0] = pos[j, 0]
        sp[q, 1] = pos[j, 1]
        sp[q, 2] = pos[j, 2]
        sp[q, 3] = radius[j]
    cap = nbr_list.shape[0]
    zr = 1 if dims == 3 else 0
    q_lo = np.empty(T + 1, np.int64)
    for c in range(T + 1):
        q_lo[c] = (cap * bounds[c]) // max(n, 1)
    found = np.zeros(T, np.int64)
    for c in prange(T):
        found[c] = _scan(
            bounds[c],
            bounds[c + 1],
            q_lo[c],
            q_lo[c + 1],
            pos,
            radius,
            skin,
            cid,
            count,
            items,
            sp,
            nx,
            ny,
            nz,
            zr,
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
