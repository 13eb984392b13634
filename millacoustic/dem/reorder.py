"""Spatial ordering of the balls: renumber them cell by cell so that neighbours lie close
in memory.

The kernels walk the balls in index order and read each ball's neighbours; with the balls
in their initial order (or mixed by the tumbling) the neighbours of consecutive balls lie
anywhere in the arrays, and a large charge reads most of them from main memory. The
:class:`~.engine.Engine` therefore renumbers the balls of a large scene in the order of the
neighbour-list cells (z, then y, then x) at its start and every :data:`SORT_EVERY_REBUILDS`
neighbour-list rebuilds. Every per-ball array and the contact history move with their
balls; a pair's history stays on its lower (new) index, the tangential spring negated when
the roles swap. Only the order of the floating-point sums changes. Outputs keep the
original ball ids (:attr:`~.engine.Engine.order`).
"""

from __future__ import annotations

import numpy as np

#: balls from which the engine reorders by default (a smaller charge fits the caches)
SORT_MIN_BALLS = 4096
#: neighbour-list rebuilds between two reorderings
SORT_EVERY_REBUILDS = 16


def cell_order(pos: np.ndarray, R: float, length: float, dims: int, cell: float) -> np.ndarray:
    """Permutation ``p`` (new index -> old) that sorts the balls by neighbour-list cell.

    Parameters
    ----------
    pos : (n, 3) float64 array
        Ball centres, m.
    R, length : float
        Shell radius and length, m.
    dims : int
        2 or 3.
    cell : float
        Cell side, m (as :func:`~.cells.build_neighbours`).
    """
    nx = max(1, int(np.ceil(2.0 * R / cell)))
    ix = np.clip(((pos[:, 0] + R) / cell).astype(np.int64), 0, nx - 1)
    iy = np.clip(((pos[:, 1] + R) / cell).astype(np.int64), 0, nx - 1)
    iz = np.zeros_like(ix)
    if dims == 3:
        nz = max(1, int(np.ceil(length / cell)))
        iz = np.clip((pos[:, 2] / cell).astype(np.int64), 0, nz - 1)
    return np.argsort((iz * nx + iy) * nx + ix, kind="stable")


def permute_history(hid, hxi, hev, nsl, cur: int, p: np.ndarray) -> int:
    """Move the current contact history (buffer ``cur``) to the new ball order ``p``.

    Parameters
    ----------
    hid, hxi, hev, nsl : arrays
        History slots as :func:`~.step.advance` (``(2, S, n)``, ``(2, S, n, 3)``,
        ``(2, n, S, N_EV)``, ``(2, n)``), changed in place (buffer ``cur``).
    cur : int
        The buffer the next step reads.
    p : (n,) int64 array
        New index -> old index.

    Returns
    -------
    int
        Slots dropped because a ball would hold more than ``S`` (counted as overflows).
    """
    S, n = hid.shape[1], hid.shape[2]
    hid_c = hid[cur].T  # (n, S) views of the slot-major buffers
    hxi_c = hxi[cur].transpose(1, 0, 2)
    inv = np.empty(n, np.int64)
    inv[p] = np.arange(n)
    used = np.arange(S)[None, :] < nsl[cur][:, None]
    owner, slot = np.nonzero(used)
    pid = hid_c[owner, slot]
    xi = hxi_c[owner, slot]
    ev = hev[cur][owner, slot]
    a = inv[owner]
    pair = pid >= 0
    b = np.where(pair, inv[np.maximum(pid, 0)], pid)
    swap = pair & (b < a)  # the pair's history goes to its new lower index, seen from there
    new_owner = np.where(swap, b, a)
    new_id = np.where(swap, a, b)
    xi = np.where(swap[:, None], -xi, xi)
    o = np.lexsort((pid < 0, new_owner))  # pairs before walls, as the kernel writes them
    new_owner, new_id, xi, ev = new_owner[o], new_id[o], xi[o], ev[o]
    counts = np.bincount(new_owner, minlength=n)
    first = np.concatenate(([0], np.cumsum(counts)[:-1]))
    rank = np.arange(new_owner.size) - first[new_owner]
    keep = rank < S
    hid_c[:] = np.iinfo(np.int64).min
    hid_c[new_owner[keep], rank[keep]] = new_id[keep]
    hxi_c[new_owner[keep], rank[keep]] = xi[keep]
    hev[cur][new_owner[keep], rank[keep]] = ev[keep]
    nsl[cur] = np.minimum(counts, S)
    return int(np.count_nonzero(~keep))
