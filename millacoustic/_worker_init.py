"""Preloaded into every worker process of ``run_tasks``'s LocalCluster (dask ``preload``).

A Ctrl-C at the terminal reaches the whole process group: the command and its workers.
The command stops the workers itself (:func:`millacoustic.tasks.run_tasks`), so a worker
ignores SIGINT instead of printing the tracebacks of its half-stopped event loop.
"""

from __future__ import annotations

import contextlib
import signal
import threading


def dask_setup(worker=None) -> None:  # noqa: ARG001 (dask's preload interface)
    """Ignore SIGINT in this worker process (where its main thread runs this)."""
    if threading.current_thread() is threading.main_thread():
        with contextlib.suppress(ValueError, OSError):
            signal.signal(signal.SIGINT, signal.SIG_IGN)
