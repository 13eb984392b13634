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
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import signal
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from .errors import OutputExistsError

log = logging.getLogger("millac")

_HELD = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold back SIGINT/SIGTERM (delivered when the block ends); a no-op where unsupported."""
    block = getattr(signal, "pthread_sigmask", None)
    if block is None:
        yield
        return
    old = block(signal.SIG_BLOCK, _HELD)
    try:
        yield
    finally:
        block(signal.SIG_SETMASK, old)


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
    stage = Path(tempfile.mkdtemp(prefix=".millac-staging.", dir=out))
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
