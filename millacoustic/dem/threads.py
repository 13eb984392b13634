"""Threads of the time loop: ``millac simulate --threads N`` (default all cores)."""

from __future__ import annotations

import numba


def set_threads(n: int | None) -> int:
    """Use ``n`` threads in the parallel kernels (``None``: all that numba has, i.e. all
    cores unless ``NUMBA_NUM_THREADS`` says fewer); return the number in use.

    Raises
    ------
    ParameterError
        ``n`` outside ``[1, NUMBA_NUM_THREADS]``.
    """
    from ..errors import ParameterError

    top = numba.config.NUMBA_NUM_THREADS
    if n is None:
        n = top
    if not 1 <= n <= top:
        raise ParameterError(f"--threads {n}: allowed [1, {top}] on this machine")
    numba.set_num_threads(n)
    return n
