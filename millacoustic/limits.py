"""Up-front estimates of a run's memory, time and disk, and the limits they are checked against.

A run that would need more memory than the machine has used to start, work for minutes
and then die (1e-4 m balls: 29 s into a ``MemoryError``; 1000 microphones in ``synth``:
17.6 GiB asked for). Now ``simulate`` and ``synth`` estimate what they need before any
work and refuse, with the numbers, a run above its limit:

- memory: ``--max-memory-gb`` [default: :data:`MEMORY_FRACTION` of the memory available
  when the run starts];
- time (``simulate``): ``--max-hours`` [default: :data:`MAX_HOURS`], from the particle-steps
  of the run and a throughput of :data:`PARTICLE_STEPS_PER_S` (docs/benchmarks/dem.md);
- disk: the estimated output against the free space of its folder (and a file-size limit,
  ``ulimit -f``, where one is set).

``--no-limits`` runs anyway. The estimates are logged (``-v``) in any case.
"""

from __future__ import annotations

import logging
import math
import os
import resource
from dataclasses import dataclass
from pathlib import Path

from .errors import ResourceLimitError

log = logging.getLogger("millac")

#: default memory limit, as a fraction of the memory available now
MEMORY_FRACTION = 0.8
#: default time limit of simulate, hours
MAX_HOURS = 24.0
#: DEM throughput the time estimate assumes (a loaded 2-core machine; docs/benchmarks/dem.md)
PARTICLE_STEPS_PER_S = 5e6
GIB = float(1 << 30)


@dataclass(frozen=True)
class Estimate:
    """What a run needs: peak memory and output size in bytes, wall time in s."""

    what: str
    memory_bytes: float
    time_s: float = 0.0
    disk_bytes: float = 0.0
    detail: str = ""


def available_memory_bytes() -> float:
    """Memory available to a new allocation now (``MemAvailable``), bytes."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def free_disk_bytes(folder: str | os.PathLike) -> float:
    """Free space of ``folder``'s file system for this user, capped by ``ulimit -f``, bytes."""
    try:
        st = os.statvfs(folder)
        free = float(st.f_bavail * st.f_frsize)
    except OSError:
        free = math.inf
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    if soft != resource.RLIM_INFINITY:
        free = min(free, float(soft))
    return free


def _fmt_time(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def check(
    est: Estimate,
    *,
    output: str | os.PathLike | None = None,
    max_memory_gb: float | None = None,
    max_hours: float | None = None,
    no_limits: bool = False,
) -> None:
    """Log ``est`` and refuse it above a limit (module docstring), unless ``no_limits``.

    Raises
    ------
    ResourceLimitError
        Naming the estimate, the limit and the options that change it.
    """
    mem_limit = (
        max_memory_gb * GIB
        if max_memory_gb is not None
        else MEMORY_FRACTION * available_memory_bytes()
    )
    t_limit = (max_hours if max_hours is not None else MAX_HOURS) * 3600.0
    log.info(
        "%s: estimated memory %.3g GiB, %s%s%s",
        est.what,
        est.memory_bytes / GIB,
        f"time ~{_fmt_time(est.time_s)}, " if est.time_s else "",
        f"output {est.disk_bytes / GIB:.3g} GiB" if est.disk_bytes else "",
        f" ({est.detail})" if est.detail else "",
    )
    if no_limits:
        return
    hint = "lower the size of the run, or pass --no-limits to run anyway"
    if est.memory_bytes > mem_limit:
        raise ResourceLimitError(
            f"{est.what}: needs about {est.memory_bytes / GIB:.3g} GiB of memory "
            f"({est.detail}); the limit is {mem_limit / GIB:.3g} GiB "
            f"({'--max-memory-gb' if max_memory_gb is not None else '80 % of the memory available'}); "
            f"raise --max-memory-gb, {hint}"
        )
    if est.time_s > t_limit:
        raise ResourceLimitError(
            f"{est.what}: would run for about {_fmt_time(est.time_s)} ({est.detail}); the "
            f"limit is {t_limit / 3600:.3g} h; raise --max-hours, {hint}"
        )
    if output is not None and est.disk_bytes > 0:
        folder = Path(output).parent
        free = free_disk_bytes(folder if str(folder) else ".")
        if est.disk_bytes > free:
            raise ResourceLimitError(
                f"{output}: the output needs about {est.disk_bytes / GIB:.3g} GiB and "
                f"{folder or '.'} has {free / GIB:.3g} GiB free; free space, or {hint}"
            )
