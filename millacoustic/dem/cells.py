"""Cell lists and half Verlet neighbour lists.

A ball's neighbours are the balls ``j > i`` whose surfaces are closer than ``skin``; the
list stays valid while no ball has moved more than ``skin / 2`` since it was built
(:func:`needs_rebuild`). Cells are cubes of side ``>= 2 r_max + skin`` over the box
``[-R, R]^2 x [0, L]`` (one layer in z in 2D), so neighbours lie in the 27 (9) cells around.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .._numba import njit_opts


@numba.njit(**njit_opts)
def bin_balls(pos, radius, R, length, dims, cell):
    """Sort the balls into cells of side ``cell`` over ``[-R, R]^2 x [0, length]``.

    Returns
    -------
    grid : tuple
        ``(nx, ny, nz, cid, count, items, sp)``:
    nx, ny, nz : int
        Cells along x, y, z (``nz = 1`` in 2D).
    cid : (n,) int64 array
        Cell of each ball, ``(iz * ny + iy) * nx + ix``.
    count : (n_cells + 1,) int64 array
        The balls of cell ``c`` are ``items[count[c]:count[c + 1]]``.
    items : (n,) int64 array
        Ball indices in cell order (ascending within a cell).
    sp : (n, 4) float64 array
        Centre and radius of ``items[q]`` in row ``q``, so that a scan of the cells reads
        consecutive memory.
    """
    n = pos.shape[0]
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
    return (nx, ny, nz, cid, count, items, sp)


@numba.njit(**njit_opts)
def scan_neighbours(lo, hi, q_lo, q_hi, pos, radius, skin, dims, grid, nbr_start, nbr_list):
    """Neighbours ``j > i`` of the balls ``lo .. hi - 1`` (``grid`` of :func:`bin_balls`)
    into ``nbr_list[q_lo:q_hi]``, with ``nbr_start[i]`` the first entry of ball ``i``;
    returns the entries found (more than ``q_hi - q_lo``: not all of them written)."""
    nx, ny, nz, cid, count, items, sp = grid
    m = q_lo
    zr = 1 if dims == 3 else 0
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
                # cells ix - 1 .. ix + 1 of a row are consecutive: one run of items
                row = (jz * ny + jy) * nx
                q0 = count[row + max(ix - 1, 0)]
                q1 = count[row + min(ix + 1, nx - 1) + 1]
                # branch-free: whether j > i is a coin toss, which a branch mispredicts
                for q in range(q0, q1):
                    j = items[q]
                    d0 = sp[q, 0] - xi
                    d1 = sp[q, 1] - yi
                    d2 = sp[q, 2] - zi
                    cut = ri + sp[q, 3] + skin
                    if m < q_hi:
                        nbr_list[m] = j  # kept only if m advances
                    m += (j > i) & (d0 * d0 + d1 * d1 + d2 * d2 < cut * cut)
    return m - q_lo


@numba.njit(**njit_opts)
def build_neighbours(pos, radius, R, length, dims, cell, skin, nbr_start, nbr_list):
    """Fill the half neighbour list of the balls at ``pos``.

    Parameters
    ----------
    pos : (n, 3) float64 array
        Ball centres, m (z = 0 in 2D).
    radius : (n,) float64 array
        Ball radii, m.
    R, length : float
        Shell radius and mill length, m (``length`` unused in 2D).
    dims : int
        2 or 3.
    cell : float
        Cell side, m (``>= 2 max(radius) + skin``).
    skin : float
        Extra distance between surfaces kept in the list, m.
    nbr_start : (n + 1,) int64 array
        Output: neighbours of ``i`` are ``nbr_list[nbr_start[i]:nbr_start[i + 1]]``.
    nbr_list : (capacity,) int64 array
        Output.

    Returns
    -------
    int
        Number of entries, or ``-needed`` when ``nbr_list`` is too small (not filled then).
    """
    n = pos.shape[0]
    grid = bin_balls(pos, radius, R, length, dims, cell)
    cap = nbr_list.shape[0]
    m = scan_neighbours(0, n, 0, cap, pos, radius, skin, dims, grid, nbr_start, nbr_list)
    nbr_start[n] = m
    if m > cap:
        return -m
    return m


@numba.njit(**njit_opts)
def needs_rebuild(pos, ref, skin):
    """True when some ball has moved more than ``skin / 2`` since ``ref`` was taken."""
    lim = 0.25 * skin * skin
    for i in range(pos.shape[0]):
        d0 = pos[i, 0] - ref[i, 0]
        d1 = pos[i, 1] - ref[i, 1]
        d2 = pos[i, 2] - ref[i, 2]
        if d0 * d0 + d1 * d1 + d2 * d2 > lim:
            return True
    return False
