"""Threads of the DEM time loop: how many, and the scratch buffers of the parallel kernel.

``threads = 1`` runs the serial :func:`~.step.advance`; more run
:func:`~.step_par.advance_par`, whose results are bit-identical (see :mod:`.step_par`).
``0`` means all the cores numba may use (``NUMBA_NUM_THREADS``, by default the machine's
cores).
"""

from __future__ import annotations

import numba
import numpy as np

from ..errors import ParameterError
from . import step_layout as L
from . import step_par as KP

#: fewest balls per thread worth a thread (below, fewer threads; results are the same)
MIN_BALLS_PER_THREAD = 256
#: adaptive runs: kernel calls between two tries of the kernel not in use
PROBE_EVERY = 16


def available() -> int:
    """Threads numba may start: ``NUMBA_NUM_THREADS`` (default: the machine's cores)."""
    return int(numba.config.NUMBA_NUM_THREADS)


def resolve(threads: int) -> int:
    """``threads`` as a count: 0 is :func:`available`; 1..available allowed."""
    top = available()
    t = int(threads)
    if t == 0:
        return top
    if not 1 <= t <= top:
        raise ParameterError(
            f"threads={threads} is out of range: allowed 1..{top} (the cores numba may use; "
            "0 for all); raise the limit with the environment variable NUMBA_NUM_THREADS"
        )
    return t


def for_balls(threads: int, n: int) -> int:
    """Threads used for ``n`` balls: ``threads`` (:func:`resolve`d), fewer for small scenes
    (:data:`MIN_BALLS_PER_THREAD`), at least 1."""
    return max(1, min(resolve(threads), n // max(1, MIN_BALLS_PER_THREAD)))


def layer() -> str:
    """numba's threading layer (``omp``, ``tbb``, ``workqueue``), or ``serial`` before any
    parallel kernel has run."""
    try:
        return str(numba.threading_layer())
    except ValueError:  # no parallel kernel has run yet
        return "serial"


def record_buffers(n: int, threads: int) -> tuple:
    """The record buffers of both kernels for ``n`` balls on up to ``threads`` ranges:
    ``(wr_f, wr_i, er, erf, armb)`` (:func:`~.step.advance`)."""
    rec = L.REC_PER_BALL * n + L.REC_PAD * max(1, int(threads))
    return (
        np.zeros((rec, L.N_WR)),
        np.zeros((rec, L.N_WI), np.int64),
        np.zeros((rec, 2), np.int64),
        np.zeros((rec, L.N_EV)),
        np.zeros(n),
    )


def serial_arguments(n: int) -> tuple:
    """The last arguments of :func:`~.step.advance` before the model for ``n`` balls:
    ``direct`` and one range of all balls; the pair buffer and reverse list, unused, empty."""
    empty = np.zeros(0, np.int64)
    bounds = np.array([0, n], np.int64)
    return (True, bounds, np.zeros((0, L.N_PF)), np.zeros(0, np.int8), empty, empty)


class ParallelBuffers:
    """Scratch arrays of :func:`~.step_par.advance_par` for ``n`` balls on ``threads``
    (beyond the :func:`record_buffers` that both kernels use).

    Parameters
    ----------
    n : int
        Balls.
    threads : int
        Chunks, one per thread.
    nbr_list : int64 array
        The engine's neighbour list (its capacity sizes the pair buffers).
    adaptive : bool
        :meth:`choose` the kernel by measured speed (particle-steps per wall second of
        the last call on each), trying the other one every :data:`PROBE_EVERY` calls;
        otherwise always the threads.
    """

    def __init__(self, n: int, threads: int, nbr_list: np.ndarray, adaptive: bool = False):
        self.threads = int(threads)
        self.n = int(n)
        self.bounds = np.zeros(self.threads + 1, np.int64)
        self.rv_start = np.zeros(n + 1, np.int64)
        self._list = None  # the neighbour list the pair buffers and reverse list are for
        self._rebuilds = -1  # C[C_REBUILDS] when the reverse list was last valid
        self._size(nbr_list)
        self.adaptive = bool(adaptive)
        self.speed = {True: np.inf, False: np.inf}  # steps per wall second, last call
        self.calls = 0
        self.spc: dict = {}  # steps per call of each kernel (adaptive)
        self.steps = {True: 0, False: 0}  # steps done on threads and serially

    def _size(self, nbr_list: np.ndarray) -> None:
        cap = nbr_list.shape[0]
        self.pf = np.zeros((cap, L.N_PF))
        self.pc = np.zeros(cap, np.int8)
        self.rv_list = np.zeros(cap, np.int64)

    def invalidate(self) -> None:
        """The neighbour list was rebuilt outside the kernel: rebuild the reverse list."""
        self._list = None

    def choose(self) -> bool:
        """Whether the next call runs on the threads."""
        if not self.adaptive:
            return True
        self.calls += 1
        best = self.speed[True] >= self.speed[False]
        return best != (self.calls % PROBE_EVERY == 0)

    def steps_per_call(self, on_threads: bool, current: int) -> int:
        """Steps per call for the kernel chosen: its own, adapted to its speed; a first
        try of a kernel gets 1/16 of the other's."""
        return self.spc.get(on_threads, max(1, current // PROBE_EVERY))

    def measured(
        self, on_threads: bool, done: int, wall_s: float, C: np.ndarray, spc: int = 0
    ) -> None:
        """Record a call's speed and the kernel's adapted steps per call ``spc``; after a
        parallel call the reverse list is current."""
        self.steps[on_threads] += done
        if spc > 0:
            self.spc[on_threads] = int(spc)
        if done > 0:
            self.speed[on_threads] = done / max(wall_s, 1e-9)
        if on_threads:
            self._rebuilds = int(C[L.C_REBUILDS])

    def kernel(self, nbr_start: np.ndarray, nbr_list: np.ndarray, C: np.ndarray) -> tuple:
        """``(advance_par, extra arguments)`` for the current neighbour list (rebuilt by
        the serial kernel since the last parallel call: the reverse list is rebuilt)."""
        if self._list is not nbr_list or self._rebuilds != int(C[L.C_REBUILDS]):
            if self.pf.shape[0] != nbr_list.shape[0]:
                self._size(nbr_list)
            KP.build_reverse(nbr_start, nbr_list, self.n, self.rv_start, self.rv_list, self.bounds)
            self._list = nbr_list
            self._rebuilds = int(C[L.C_REBUILDS])
        numba.set_num_threads(self.threads)
        return KP.advance_par, (False, self.bounds, self.pf, self.pc, self.rv_start, self.rv_list)
