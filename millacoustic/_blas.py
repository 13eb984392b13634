"""One BLAS thread for code made of many small linear-algebra calls.

OpenBLAS (numpy's and scipy's BLAS) splits even a 1000 x 74 normal-equations product
over all cores, and its idle threads spin before they sleep. The modal fit of a hammer
test makes a few thousand such small products and solves; on the shared 2-core machine
the second thread only waited, and ``M.T @ M`` of a 1000 x 74 matrix took 2-6 ms of CPU
instead of 0.2 ms on one thread (numpy's einsum, single-threaded and unblocked: 1.5 ms).
:func:`one_blas_thread` limits the BLAS libraries loaded at that moment to one thread for
the duration of a ``with`` block (threadpoolctl, about 1 ms to find them; the limit is
process-wide, and the previous limits come back on leaving). FFTs (scipy's pocketfft,
``workers=``) are not affected.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with one BLAS thread (the previous limits are restored after)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
