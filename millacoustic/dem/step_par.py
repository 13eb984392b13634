"""The parallel time-step kernel: :func:`~.step.advance` on ``T`` threads, bit for bit.

:func:`advance_par` is the body of :func:`~.step.advance` compiled a second time, with
numba's ``parallel``: the balls are split into ``T`` contiguous ranges by index
(``bounds``, about equal work, :func:`~.cells_par.build_reverse`); each step calls the
passes of :mod:`.step` per range inside ``prange`` (one range per thread), as
:func:`~.cells_par.build_neighbours_par` calls the serial neighbour scan:

1. :func:`~.step.drift` of each range, and whether a ball has moved more than
   ``skin / 2`` (then the neighbour list is rebuilt on the ranges,
   :func:`~.cells_par.build_neighbours_par`, the same list as the serial build's, and its
   reverse list, :func:`~.cells_par.build_reverse`);
2. :func:`~.step_pairs.pair_pass` of each range into the pair buffer (``pf``, ``pc``: the
   pair ``(i, j)`` is handled by the range of ``i``, which touches no other ball);
3. :func:`~.step_walls.wall_pass` of each range: per ball the pair forces from the buffer
   in the serial pass's order, its wall contacts, the half kick and the checks; records
   of the wall contacts and of the ended ones in the range's region of the record buffers
   (range ``c`` from row ``REC_PER_BALL * bounds[c] + REC_PAD * c``);
4. (serial) :func:`~.step_records.apply_records` of the ranges in range order, which is
   ball order, and :func:`~.step_records.close_step`: the accumulators, the exact-angle
   buffer and the events receive the same terms in the same order as serially.

Every floating-point sum is thus formed in the serial kernel's order, whatever ``T``: the
results are bit-identical to :func:`~.step.advance` and across thread counts (tested in
``tests/test_dem_threads.py``). The price is the pair buffer (``pf``: 9 floats per
neighbour-list entry) and the reverse list, built at each neighbour-list rebuild.
"""

from __future__ import annotations

import sys

from .._numba import cache_on_sources, njit_par
from . import step
from .cells_par import build_reverse
from .step import KERNEL_FILES, compiled_as

__all__ = ["advance_par", "build_reverse"]

#: :func:`~.step.advance` on ``len(bounds) - 1`` ranges in parallel (``direct`` False; see
#: the module); the record buffers need ``REC_PER_BALL n + REC_PAD T`` rows
advance_par = compiled_as(step.advance.py_func, "advance_par", njit_par)

cache_on_sources((sys.modules[__name__],), KERNEL_FILES)  # see step.KERNEL_MODULES
