"""Output files that never replace a good file with a worse one.

Every output is written under a temporary name beside it,
``.NAME.<pid>-<random>.part`` (plus the output's suffix, for tools that go by it), and renamed onto ``NAME`` only when complete. What this
module guarantees (docs/stability.md, "Outputs and faults"):

- the temporary file is removed on every exit Python can catch (an exception, Ctrl-C,
  SIGTERM, which the command line turns into an exception); one left by an exit it
  cannot catch (SIGKILL, a power cut) carries the id of the process that wrote it, and
  the next run that writes the same output removes it once that process is gone;
- an existing output is replaced only with ``--force``, and only by a regular file: a
  device, a FIFO or a socket at the output path is refused, never replaced;
- an output that another live millac process is writing (its temporary file is there)
  is refused, even with ``--force`` (:func:`other_writers`): else the last would win;
- an interrupted or failed run that has something worth keeping (``simulate``) writes it
  to ``NAME.partial.h5`` beside the output (``complete = False``) and leaves the output as
  it was; see :func:`partial_path`;
- a write error (a full disk, a quota, a file-size limit) is an
  :class:`~millacoustic.errors.OutputWriteError` that names the output: HDF5 files are
  written through :class:`GuardedFile`, which keeps the HDF5 library from ever seeing a
  failed write (HDF5 2.0 crashes when it closes a file after one), and the writers check
  it after every block (:func:`check_writable`).
"""

from __future__ import annotations

import errno
import io
import logging
import os
import re
import secrets
import stat
import time
from pathlib import Path

from ..errors import OutputExistsError, OutputWriteError

log = logging.getLogger("millac")

#: temporary files older than this whose writer cannot be identified are stale, s
STALE_UNKNOWN_S = 3600.0
_TMP_RE = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)-[0-9a-f]+\.part(?P<suffix>\.[^.]*)?$")
#: errno values that mean "the output cannot be written" (disk, quota, size limit, ...)
WRITE_ERRNOS = {
    errno.ENOSPC,
    errno.EFBIG,
    errno.EDQUOT,
    errno.EROFS,
    errno.EIO,
    errno.EACCES,
    errno.EPERM,
}


def partial_path(path: str | os.PathLike) -> Path:
    """Where an interrupted run keeps what it computed: ``sim.h5`` -> ``sim.partial.h5``."""
    p = Path(path)
    return p.with_name(f"{p.stem}.partial{p.suffix or '.h5'}")


def _is_regular_or_absent(p: Path) -> bool:
    try:
        st = os.stat(p)
    except FileNotFoundError:
        return True
    return stat.S_ISREG(st.st_mode)


def check_output(path: str | os.PathLike, force: bool) -> Path:
    """Refuse to overwrite ``path`` unless ``force``; refuse non-regular files; check the folder.

    Also removes stale temporary files of ``path`` left by killed runs
    (:func:`clean_stale_temporaries`).

    Returns
    -------
    pathlib.Path
        The output path.

    Raises
    ------
    OutputExistsError
        The output exists (without ``force``), is a folder, a device, a FIFO or a socket,
        or its folder does not exist.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputExistsError(f"{p}: is a folder, expected a file name")
    if not _is_regular_or_absent(p):
        raise OutputExistsError(
            f"{p}: is not a regular file (a device, FIFO or socket); millac writes only "
            "regular files and never replaces one that is not: choose another output path"
        )
    if p.exists() and not force:
        raise OutputExistsError(f"{p}: output exists; pass --force to overwrite it")
    if not p.parent.exists():
        raise OutputExistsError(f"{p}: folder {p.parent} does not exist; create it first")
    clean_stale_temporaries(p)
    busy = other_writers(p)
    if busy:
        raise OutputExistsError(
            f"{p}: another millac (process {busy[0]}) is writing it now; wait for it to "
            "finish, or choose another output path (two writers of one file: the last "
            "would win)"
        )
    return p


def _temporaries(p: Path) -> list[tuple[Path, re.Match | None]]:
    """The temporary files beside ``p`` that may be its own: each with its name's match
    of :data:`_TMP_RE` (None: an older naming without a process id); none if the folder
    cannot be read."""
    try:
        candidates = list(p.parent.glob(f".{p.name}.*.part*"))
    except OSError:
        return []
    out = []
    for c in candidates:
        m = _TMP_RE.match(c.name)
        if m is not None and m.group("name") != p.name:
            continue  # another file's temporary (a longer name with p's as its start)
        out.append((c, m))
    return out


def other_writers(path: str | os.PathLike) -> list[int]:
    """Ids of other live processes writing ``path`` now (from their temporary files)."""
    out = []
    for _, m in _temporaries(Path(path)):
        if m is None:
            continue
        pid = int(m.group("pid"))
        if pid != os.getpid() and _pid_alive(pid):
            out.append(pid)
    return sorted(out)


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale_temporaries(path: str | os.PathLike) -> list[Path]:
    """Remove temporary files of ``path`` whose writing process no longer runs.

    Such files are left only by exits that no handler sees (SIGKILL, a crash of the
    interpreter, a power cut). Returns the files removed (each is logged).
    """
    p = Path(path)
    removed = []
    for c, m in _temporaries(p):
        try:
            if m is not None:
                stale = not _pid_alive(int(m.group("pid")))
            else:  # an older naming without a process id
                stale = time.time() - c.stat().st_mtime > STALE_UNKNOWN_S
            if stale and c.is_file():
                c.unlink()
                removed.append(c)
                log.warning(
                    "%s: removed %s, a temporary file left by a run that was killed", p, c.name
                )
        except OSError:
            continue
    return removed


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def make_temp(p: Path, suffix: str) -> Path:
    """A new empty file beside ``p``, named after this process, with normal permissions."""
    for _ in range(100):
        tmp = p.parent / f".{p.name}.{os.getpid()}-{secrets.token_hex(4)}.part{suffix}"
        try:
            fd = os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666 & ~_umask())
        except FileExistsError:
            continue
        except OSError as exc:
            raise write_error(p, exc) from None
        os.close(fd)
        return tmp
    raise OutputWriteError(f"{p}: cannot create a temporary file beside it")


def is_write_error(exc: BaseException) -> bool:
    """Whether ``exc`` (an OSError or an HDF5 error) says that writing failed."""
    if isinstance(exc, OSError) and exc.errno in WRITE_ERRNOS:
        return True
    text = str(exc)
    return any(
        s in text
        for s in (
            "write failed",
            "No space left",
            "File too large",
            "Disk quota",
            "Can't write",
            "unable to write",
            "unable to extend file",
        )
    )


def write_error(p: Path, exc: BaseException) -> OutputWriteError:
    """One-line :class:`OutputWriteError` naming the output and the cause."""
    cause = getattr(exc, "strerror", None) or str(exc).split("(")[0].strip() or type(exc).__name__
    for code, text in ((errno.ENOSPC, "No space left on device"), (errno.EFBIG, "File too large")):
        if os.strerror(code) in str(exc) or getattr(exc, "errno", None) == code:
            cause = text
    return OutputWriteError(
        f"{p}: cannot write the output ({cause}); nothing was replaced; free space in "
        f"{p.parent or '.'} (or raise the limit) and rerun"
    )


def replace(tmp: Path, p: Path) -> None:
    """Rename ``tmp`` onto ``p``, refusing a ``p`` that became a non-regular file meanwhile."""
    if not _is_regular_or_absent(p):
        raise OutputExistsError(f"{p}: is not a regular file; not replaced ({tmp} removed)")
    try:
        os.replace(tmp, p)
    except OSError as exc:
        raise write_error(p, exc) from None


class GuardedFile(io.RawIOBase):
    """A file for h5py's ``fileobj`` driver that stops writing at the first failure.

    A failed write is recorded in :attr:`error` and reported to HDF5 as done, as are all
    later writes (dropped): the HDF5 library never sees a write fail, so closing the file
    cannot crash it. The writers call :func:`check_writable` after each block and the
    stage writer before it renames, so the failure still stops the run, by name.

    Ctrl-C (or SIGTERM) arriving while HDF5 is inside one of these callbacks is held
    back until the operation is done and raised by :meth:`check`, for the same reason:
    reads and writes go through ``os.pread``/``os.pwrite`` at explicit offsets, so an
    operation can be repeated after an interruption without harm.
    """

    def __init__(self, path: str | os.PathLike, output: str | os.PathLike | None = None):
        super().__init__()
        self.path = Path(path)
        self.output = Path(output) if output is not None else self.path
        self._fd = os.open(self.path, os.O_RDWR)
        self._pos = 0
        self.error: OSError | None = None
        self.pending: BaseException | None = None

    def _hold(self, fn, *args):
        """Run ``fn(*args)`` to completion; an interrupt meanwhile is kept in ``pending``."""
        while True:
            try:
                return fn(*args)
            except KeyboardInterrupt as exc:
                self.pending = self.pending or exc

    def readable(self) -> bool:
        return True

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = 0) -> int:
        return self._hold(self._seek, offset, whence)

    def _seek(self, offset: int, whence: int) -> int:
        if whence == 0:
            pos = offset
        elif whence == 1:
            pos = self._pos + offset
        else:
            pos = os.fstat(self._fd).st_size + offset
        self._pos = pos
        return pos

    def tell(self) -> int:
        return self._pos

    def readinto(self, b) -> int:
        return self._hold(self._readinto, b)

    def _readinto(self, b) -> int:
        mv = memoryview(b).cast("B")
        data = os.pread(self._fd, mv.nbytes, self._pos)
        mv[: len(data)] = data
        self._pos += len(data)
        return len(data)

    def write(self, b) -> int:
        return self._hold(self._write, b)

    def _write(self, b) -> int:
        mv = memoryview(b).cast("B")
        if self.error is None:
            try:
                n = 0
                while n < mv.nbytes:
                    n += os.pwrite(self._fd, mv[n:], self._pos + n)
            except OSError as exc:
                self.error = exc
        self._pos += mv.nbytes
        return mv.nbytes

    def truncate(self, size: int | None = None) -> int:
        return self._hold(self._truncate, size)

    def _truncate(self, size: int | None) -> int:
        size = self._pos if size is None else size
        if self.error is None:
            try:
                os.ftruncate(self._fd, size)
            except OSError as exc:
                self.error = exc
        return size

    def flush(self) -> None:
        pass  # os.pwrite does not buffer

    def check(self) -> None:
        """Raise a held-back interrupt, or :class:`OutputWriteError` naming the output if a
        write has failed."""
        if self.pending is not None:
            exc, self.pending = self.pending, None
            raise exc
        if self.error is not None:
            raise write_error(self.output, self.error)

    def close(self) -> None:
        if self.closed:
            return
        try:
            super().close()
        finally:
            os.close(self._fd)
