"""Independent runs as tasks on dask.distributed: the machinery of ``library`` and ``series``.

Every task is a plain function call with picklable arguments. :func:`run_tasks` submits them
to a cluster and collects the results as they finish, with a progress bar that counts tasks:

- by default a ``LocalCluster`` of single-threaded worker processes, one per core of this
  machine (``workers``);
- ``scheduler="tcp://HOST:8786"``: a running dask scheduler, whose workers may sit on other
  machines (they need millac installed and the input paths readable);
- ``workers=0``: in this process, one after the other (no dask; for debugging).

A task whose worker dies (killed, out of memory) is resubmitted by the scheduler; a task that
raises is reported with its parameters and does not stop the others.

Ctrl-C (or SIGTERM) stops the whole run within seconds: the finished tasks have written
their outputs (kept), the workers of a LocalCluster are killed (they ignore the terminal's
SIGINT themselves, :mod:`millacoustic._worker_init`, so that only this process decides),
and the interrupt goes on to the caller; a rerun of ``library`` or ``series`` continues
from the finished outputs.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

log = logging.getLogger("millac")

#: resubmissions of a task that raised (a dead worker's task is resubmitted by the scheduler)
RETRIES = 1
#: seconds given to the client and the cluster to close after an interrupt
STOP_TIMEOUT_S = 3.0


@dataclass(frozen=True)
class Task:
    """One call ``fn(*args)``; ``key`` names it (unique), ``params`` describe it to the user."""

    key: str
    fn: Callable
    args: tuple = ()
    params: dict = field(default_factory=dict)


@dataclass
class TaskResult:
    """The outcome of a :class:`Task`: ``value`` when ``ok``, else ``error`` (one line)."""

    key: str
    params: dict
    ok: bool
    value: object = None
    error: str = ""


def _describe(params: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in params.items())


def run_tasks(
    tasks: Sequence[Task],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    desc: str = "tasks",
    retries: int = RETRIES,
) -> list[TaskResult]:
    """Run ``tasks``; return their results in the order given.

    Parameters
    ----------
    tasks : sequence of Task
    scheduler : str, optional
        Address of a running dask scheduler (``tcp://HOST:PORT``).
    workers : int, optional
        Worker processes of the LocalCluster [default: the cores of this machine]; 0 runs
        the tasks in this process.
    progress : bool
        A tqdm bar counting finished tasks.
    desc : str
        Label of the bar.
    retries : int
        Resubmissions of a task that raised.

    Returns
    -------
    list of TaskResult
        One per task; a failed task has ``ok = False`` and the error, and is logged with its
        parameters.
    """
    from tqdm import tqdm

    if not tasks:
        return []
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        raise ValueError("task keys must be unique")
    results: dict[str, TaskResult] = {}
    bar = tqdm(total=len(tasks), unit="task", desc=desc, disable=not progress)

    def record(t: Task, ok: bool, value=None, error: str = "") -> None:
        results[t.key] = TaskResult(t.key, t.params, ok, value, error)
        if not ok:
            log.error("task %s failed (%s): %s", t.key, _describe(t.params), error)
        bar.update(1)

    latch = _InterruptLatch()
    try:
        if workers == 0 and scheduler is None:
            with latch:
                for t in tasks:
                    try:
                        record(t, True, t.fn(*t.args))
                    except Exception as exc:  # a failed run must not stop the others
                        record(t, False, error=f"{type(exc).__name__}: {exc}")
                    latch.check()
            return [results[k] for k in keys]
        from dask.distributed import Client, LocalCluster, as_completed

        # dask's scheduler logs every connection at INFO (its import sets its loggers'
        # levels): below millac's -vv only its warnings show
        if log.getEffectiveLevel() > logging.DEBUG:
            for name in ("distributed", "tornado", "bokeh"):
                logging.getLogger(name).setLevel(logging.WARNING)
        cluster = None
        if scheduler is not None:
            client = Client(scheduler)
        else:
            n = workers if workers is not None else (os.cpu_count() or 1)
            cluster = LocalCluster(
                n_workers=max(1, int(n)),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.WARNING,
                preload=["millacoustic._worker_init"],
            )
            client = Client(cluster)
        interrupted = False
        try:
            by_key = {t.key: t for t in tasks}
            futures = [
                client.submit(t.fn, *t.args, key=t.key, pure=False, retries=retries) for t in tasks
            ]
            with latch:
                for fut in as_completed(futures):
                    t = by_key[fut.key]
                    try:
                        record(t, True, fut.result())
                    except Exception as exc:
                        record(t, False, error=f"{type(exc).__name__}: {exc}")
                    latch.check()
        except KeyboardInterrupt:
            interrupted = True
            _stopping(len(results), len(tasks), desc)
            if cluster is not None:
                _kill_workers(cluster)
            raise
        finally:
            with _quiet_if(interrupted):
                client.close(timeout=STOP_TIMEOUT_S if interrupted else None)
                if cluster is not None:
                    cluster.close(timeout=STOP_TIMEOUT_S if interrupted else None)
    finally:
        bar.close()
    return [results[k] for k in keys]


class _InterruptLatch:
    """Notes SIGINT/SIGTERM while tasks run (then calls the handler as before, which raises).

    An interrupt raised where Python cannot pass it on (inside a finaliser, or held back
    by an HDF5 callback that completes its write) is not lost: :meth:`check`, called after
    every task, raises it. Only on the main thread; elsewhere a no-op.
    """

    def __init__(self):
        self.noted: list[int] = []
        self._old: dict = {}

    def __enter__(self):
        if threading.current_thread() is not threading.main_thread():
            return self
        for sig in (signal.SIGINT, signal.SIGTERM):
            old = signal.getsignal(sig)
            if not callable(old):
                continue  # ignored or default: nothing to pass on

            def handler(signum, frame, _old=old):
                self.noted.append(signum)
                _old(signum, frame)

            with contextlib.suppress(ValueError, OSError):
                signal.signal(sig, handler)
                self._old[sig] = old
        return self

    def __exit__(self, *exc):
        for sig, h in self._old.items():
            with contextlib.suppress(ValueError, OSError, TypeError):
                signal.signal(sig, h)
        self._old = {}
        return False

    def check(self) -> None:
        """Raise KeyboardInterrupt if an interrupt was noted."""
        if self.noted:
            raise KeyboardInterrupt(signal.Signals(self.noted[0]).name)


def _stopping(done: int, total: int, desc: str) -> None:
    """Say what an interrupt keeps, and keep dask quiet while its cluster is torn down."""
    log.warning(
        "interrupted: %d of %d %s tasks had finished (kept); stopping the workers",
        done,
        total,
        desc,
    )
    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


@contextlib.contextmanager
def _quiet_if(flag: bool):
    """Swallow the errors of a cluster torn down after an interrupt (else let them through)."""
    if not flag:
        yield
        return
    try:
        yield
    except Exception as exc:  # the cluster is going away; the interrupt is what matters
        log.debug("while stopping the cluster: %s", exc)


def _kill_workers(cluster) -> None:
    """SIGKILL the worker processes of a LocalCluster (their tasks are abandoned: each
    writes its output atomically, so nothing half-written is left under its name)."""
    for nanny in list(getattr(cluster, "workers", {}).values()):
        pid = getattr(getattr(nanny, "process", None), "pid", None)
        if pid:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


def failures_line(results: Sequence[TaskResult]) -> str:
    """One line naming the failed tasks and their parameters ('' when none failed)."""
    bad = [r for r in results if not r.ok]
    if not bad:
        return ""
    return f"{len(bad)} of {len(results)} tasks failed: " + "; ".join(
        f"{r.key} ({_describe(r.params)}): {r.error}" for r in bad
    )
