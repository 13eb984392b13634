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


def permute_history(hp_id, hp_xi, hp_n, hw_id, hw_xi, hw_ev, hw_n, p: np.ndarray) -> int:
    """Move the contact history to the new ball order ``p``.

    Parameters
    ----------
    hp_id, hp_xi, hp_n, hw_id, hw_xi, hw_ev, hw_n : arrays
        Pair and wall history slots as :func:`~.step.advance` (``(SP, n)``, ``(SP, n, 3)``,
        ``(n,)``; ``(SW, n)``, ``(SW, n, 3)``, ``(n, SW, N_EV)``, ``(n,)``), changed in
        place.
    p : (n,) int64 array
        New index -> old index.

    Returns
    -------
    int
        Pair slots dropped because a ball would hold more than ``SP`` (counted as
        overflows).
    """
    S, n = hp_id.shape
    inv = np.empty(n, np.int64)
    inv[p] = np.arange(n)
    # the wall slots move with their ball, each to the same slot; only the used ones are
    # read and written (a whole-array copy would touch every page of the event records)
    owner, slot = np.nonzero(np.arange(hw_id.shape[0])[None, :] < hw_n[:, None])
    ids, xs, evs = hw_id[slot, owner], hw_xi[slot, owner], hw_ev[owner, slot]
    hw_n[:] = hw_n[p]
    new_owner = inv[owner]
    hw_id[slot, new_owner] = ids
    hw_xi[slot, new_owner] = xs
    hw_ev[new_owner, slot] = evs
    hid_c = hp_id.T  # (n, S) views of the slot-major buffers
    hxi_c = hp_xi.transpose(1, 0, 2)
    used = np.arange(S)[None, :] < hp_n[:, None]
    owner, slot = np.nonzero(used)
    pid = hid_c[owner, slot]
    xi = hxi_c[owner, slot]
    a = inv[owner]
    b = inv[pid]
    swap = b < a  # the pair's history goes to its new lower index, seen from there
    new_owner = np.where(swap, b, a)
    new_id = np.where(swap, a, b)
    xi = np.where(swap[:, None], -xi, xi)
    o = np.argsort(new_owner, kind="stable")
    new_owner, new_id, xi = new_owner[o], new_id[o], xi[o]
    counts = np.bincount(new_owner, minlength=n)
    first = np.concatenate(([0], np.cumsum(counts)[:-1]))
    rank = np.arange(new_owner.size) - first[new_owner]
    keep = rank < S
    hid_c[:] = np.iinfo(np.int64).min
    hid_c[new_owner[keep], rank[keep]] = new_id[keep]
    hxi_c[new_owner[keep], rank[keep]] = xi[keep]
    hp_n[:] = np.minimum(counts, S)
    return int(np.count_nonzero(~keep))
