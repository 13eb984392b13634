"""numba options from one place.

Every kernel module does ``from ._numba import njit_opts`` (or ``..``) and decorates with
``@numba.njit(**njit_opts)``; parallel kernels use ``njit_par``. ``cache=True`` keeps the
compiled machine code in ``__pycache__`` so only the first run after an install compiles.

Threads that wait without spinning: the threaded DEM kernel meets its threads three times
a step (about 100 us apart), and an OpenMP runtime's idle threads spin before they sleep
(GNU libgomp about 300,000 times by default, Intel's and LLVM's 200 ms). On a machine whose
cores are busy with other work the spinning thread takes the core its partner needs: two
threads ran 14x slower than one (the 3D paper mill, a 2-core machine at load 11-15, even
with a spin count of 10,000: 8-13x), and 1.1-1.8x slower when they waited passively. So
:func:`wait_passively` sets ``OMP_WAIT_POLICY=PASSIVE`` and ``KMP_BLOCKTIME=0`` when this
module is imported, before numba loads the runtime (at its first parallel launch); a value
the user has set is kept.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping

njit_opts = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
njit_par = {**njit_opts, "parallel": True}
#: reductions that may be reordered (vectorised sums of many terms; results to rounding)
njit_fast = {**njit_opts, "fastmath": True}
#: OpenMP settings of idle threads: sleep at once (GNU, LLVM and Intel runtimes)
PASSIVE_WAIT = {"OMP_WAIT_POLICY": "PASSIVE", "KMP_BLOCKTIME": "0"}


def wait_passively(environ: MutableMapping[str, str] = os.environ) -> dict[str, str]:
    """Set :data:`PASSIVE_WAIT` in ``environ`` where the user has not set the key; returns
    the settings now in force. Takes effect only for an OpenMP runtime loaded afterwards
    (numba loads its threading layer at the first parallel kernel call)."""
    for key, value in PASSIVE_WAIT.items():
        environ.setdefault(key, value)
    return {key: environ[key] for key in PASSIVE_WAIT}


wait_passively()


def cache_on_sources(modules, files) -> int:
    """Key the on-disk cache of every cached kernel in ``modules`` on all of ``files``.

    numba keys a cached function on its own file only (modification time and size), and a
    kernel's machine code holds the code of the kernels it calls: after an edit of, say,
    the wall pass, a driver in another file would load its old machine code from the cache
    and run the old pass. Keyed on the stamps of all ``files`` (each one's modification
    time and size), an edit of any of them recompiles every kernel keyed so, once;
    an installed package, whose files do not change, compiles once as before. Call it
    before the first call of any of the kernels, with the same ``files`` for all of them.
    Returns the number of kernels keyed.
    """
    import numba

    stamp = tuple((os.stat(f).st_mtime, os.stat(f).st_size) for f in files)
    done = 0
    for m in modules:
        for obj in vars(m).values():
            if not isinstance(obj, numba.core.dispatcher.Dispatcher):
                continue
            cache_file = getattr(getattr(obj, "_cache", None), "_cache_file", None)
            if hasattr(cache_file, "_source_stamp"):  # numba's IndexDataCacheFile
                cache_file._source_stamp = stamp
                done += 1
    return done
