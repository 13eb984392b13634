"""An output folder written as a whole: :func:`staged_folder`.

``millac compare -o DIR`` writes several files (compare.h5, compare.json, figures) into a
folder that may hold other files too (``-o out/`` beside sim.h5). The folder must never
mix the files of two runs, nor lose a good result to a failed or interrupted one:

1. Refuse, without ``force``, if any of the command's own files is already there.
2. Write every new file into a hidden staging folder inside ``DIR`` (same file system,
   so that the renames below are atomic).
3. Commit: with SIGINT and SIGTERM held back (a Ctrl-C waits the few milliseconds the
   commit takes, then acts), remove the completeness marker (compare.json) of the
   earlier run, rename each new file into place, remove the command's own files that the
   new run did not write (stale figures of a ``--no-figures`` run), and rename the new
   marker last.
4. On any error before the commit, the staging folder is removed and ``DIR`` is left as
   it was. Files in ``DIR`` that are not the command's own are never touched.

The commit holds SIGINT, SIGTERM and SIGHUP twice over: blocked for this thread and, on
the main thread, caught by handlers that only note them, so that a signal delivered to
another thread (dask, numba, a progress bar) cannot interrupt the commit either; the
signal noted is raised when the commit is done.

Scratch folders (the staging folder, a library run's ``.run-*``) are named after the
process that made them, :func:`scratch_dir`; one left by a process that was killed
(SIGKILL, a worker stopped by an interrupt) is removed by the next command that writes
there (:func:`clean_stale_scratch`).
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import shutil
import signal
import socket
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

from .errors import OutputExistsError

log = logging.getLogger("millac")

_HELD = tuple(
    s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None
)
#: scratch folders whose maker cannot be identified are stale after this long, s
STALE_SCRATCH_S = 24 * 3600.0
_SCRATCH_RE = re.compile(r"^(?P<prefix>\.run-|\.millac-staging\.)(?P<pid>\d+)@(?P<host>.+)\.[^.]+$")


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold back SIGINT/SIGTERM/SIGHUP during the block; the first one noted is acted on
    (its handler called) when the block ends."""
    noted: list[int] = []
    old_handlers = {}
    if threading.current_thread() is threading.main_thread():
        for sig in _HELD:
            with contextlib.suppress(ValueError, OSError):
                old_handlers[sig] = signal.signal(sig, lambda signum, _f: noted.append(signum))
    block = getattr(signal, "pthread_sigmask", None)
    old_mask = block(signal.SIG_BLOCK, _HELD) if block is not None else None
    try:
        yield
    finally:
        if block is not None:
            block(signal.SIG_SETMASK, old_mask)
        for sig, h in old_handlers.items():
            with contextlib.suppress(ValueError, OSError, TypeError):
                signal.signal(sig, h)
        if noted:
            h = old_handlers.get(noted[0])
            if callable(h):
                h(noted[0], None)
            elif h == signal.SIG_DFL:
                signal.raise_signal(noted[0])


def _live_staging(out: Path) -> list[int]:
    """Ids of other live processes of this host staging a commit into ``out``."""
    from .schema._files import _pid_alive

    host, pids = socket.gethostname(), []
    for c in out.glob(".millac-staging.*"):
        m = _SCRATCH_RE.match(c.name)
        if m and m.group("host") == host:
            pid = int(m.group("pid"))
            if pid != os.getpid() and _pid_alive(pid):
                pids.append(pid)
    return sorted(pids)


def scratch_dir(parent: str | os.PathLike, prefix: str) -> tempfile.TemporaryDirectory:
    """A temporary folder in ``parent`` named ``PREFIX<pid>@<host>.<random>``, removed when
    its block ends; stale ones of this prefix are cleaned first (:func:`clean_stale_scratch`)."""
    clean_stale_scratch(parent, prefix)
    return tempfile.TemporaryDirectory(
        dir=parent, prefix=f"{prefix}{os.getpid()}@{socket.gethostname()}."
    )


def clean_stale_scratch(parent: str | os.PathLike, prefix: str) -> list[Path]:
    """Remove the ``prefix`` scratch folders in ``parent`` whose maker is gone.

    A folder made on this host by a process that no longer runs is stale; one without a
    process id in its name (an older millac's) when older than :data:`STALE_SCRATCH_S`;
    one made on another host is left alone. Returns the folders removed (logged).
    """
    from .schema._files import _pid_alive

    removed = []
    try:
        candidates = [c for c in Path(parent).glob(f"{prefix}*") if c.is_dir()]
    except OSError:
        return removed
    host = socket.gethostname()
    for c in candidates:
        m = _SCRATCH_RE.match(c.name)
        try:
            if m is not None:
                stale = m.group("host") == host and not _pid_alive(int(m.group("pid")))
            else:
                stale = time.time() - c.stat().st_mtime > STALE_SCRATCH_S
        except OSError:
            continue
        if stale:
            shutil.rmtree(c, ignore_errors=True)
            removed.append(c)
            log.info("%s: removed %s, left by a run that was stopped", parent, c.name)
    return removed


def check_folder(outdir: str | os.PathLike, own_names: Iterable[str], *, force: bool) -> list[str]:
    """Refuse ``outdir`` if it is not a folder, or holds one of ``own_names`` without
    ``force``; return the names present.

    Raises
    ------
    OutputExistsError
    """
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out}: exists and is not a folder")
    present = [n for n in own_names if (out / n).exists() or (out / n).is_symlink()]
    if present and not force:
        raise OutputExistsError(
            f"{out}: holds {', '.join(present)} of an earlier run; pass --force to replace "
            "them (or choose another folder)"
        )
    for n in present:
        if (out / n).is_dir():
            raise OutputExistsError(f"{out / n}: is a folder, expected a file; remove it first")
    return present


@contextlib.contextmanager
def staged_folder(
    outdir: str | os.PathLike,
    own_names: Iterable[str],
    *,
    marker: str,
    force: bool = False,
) -> Iterator[Path]:
    """Yield a staging folder; move its files into ``outdir`` as a whole when the block ends.

    Parameters
    ----------
    outdir : path-like
        The output folder, created if missing.
    own_names : iterable of str
        Every file name the command may write there (its own files).
    marker : str
        The one of them written last (its presence marks a complete output).
    force : bool
        Replace the command's own files of an earlier run.

    Raises
    ------
    OutputExistsError
        ``outdir`` is not a folder, or holds one of ``own_names`` and ``force`` is false.
    """
    out = Path(outdir)
    own = tuple(own_names)
    present = check_folder(out, own, force=force)
    out.mkdir(parents=True, exist_ok=True)
    clean_stale_scratch(out, ".millac-staging.")
    busy = _live_staging(out)
    if busy:
        raise OutputExistsError(
            f"{out}: another millac (process {busy[0]}) is writing this folder now; wait "
            "for it to finish, or choose another folder"
        )
    stage = Path(
        tempfile.mkdtemp(prefix=f".millac-staging.{os.getpid()}@{socket.gethostname()}.", dir=out)
    )
    try:
        yield stage
        new = [n for n in own if (stage / n).exists()]
        if marker not in new:
            raise RuntimeError(f"staged output lacks its marker {marker}")  # a bug, not input
        stale = [n for n in present if n not in new]
        with _signals_held():
            if (out / marker).exists():
                (out / marker).unlink()
            for n in new:
                if n != marker:
                    os.replace(stage / n, out / n)
            for n in stale:
                (out / n).unlink()
            os.replace(stage / marker, out / marker)
        if stale:
            log.info("%s: removed %s of the earlier run", out, ", ".join(stale))
    finally:
        shutil.rmtree(stage, ignore_errors=True)
