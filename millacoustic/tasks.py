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
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

log = logging.getLogger("millac")

#: resubmissions of a task that raised (a dead worker's task is resubmitted by the scheduler)
RETRIES = 1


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

    try:
        if workers == 0 and scheduler is None:
            for t in tasks:
                try:
                    record(t, True, t.fn(*t.args))
                except Exception as exc:  # a failed run must not stop the others
                    record(t, False, error=f"{type(exc).__name__}: {exc}")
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
            )
            client = Client(cluster)
        try:
            by_key = {t.key: t for t in tasks}
            futures = [
                client.submit(t.fn, *t.args, key=t.key, pure=False, retries=retries) for t in tasks
            ]
            for fut in as_completed(futures):
                t = by_key[fut.key]
                try:
                    record(t, True, fut.result())
                except Exception as exc:
                    record(t, False, error=f"{type(exc).__name__}: {exc}")
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    finally:
        bar.close()
    return [results[k] for k in keys]


def failures_line(results: Sequence[TaskResult]) -> str:
    """One line naming the failed tasks and their parameters ('' when none failed)."""
    bad = [r for r in results if not r.ok]
    if not bad:
        return ""
    return f"{len(bad)} of {len(results)} tasks failed: " + "; ".join(
        f"{r.key} ({_describe(r.params)}): {r.error}" for r in bad
    )
