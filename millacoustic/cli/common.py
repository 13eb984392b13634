"""The ``millac`` command line: thin click commands that delegate to library functions.

One module per command (``cli/simulate.py`` holds ``millac simulate``, and so on); this
module holds the group, its error handling and the options they share, and
``cli/__init__.py`` imports the command modules so that they register on :func:`main`.

No numerics and no h5py here: each command parses its options, calls one function of the
library and prints its one-paragraph summary. Errors derived from
:class:`~millacoustic.errors.MillacError` are printed on one line and exit non-zero.
"""

from __future__ import annotations

import contextlib
import json
import logging
import signal
import sys
import threading
import time
from pathlib import Path

import click

from .. import limits
from .._version import __version__
from ..errors import MillacError, Terminated
from ._guard import GuardedCommand

log = logging.getLogger("millac")

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


class _Group(click.Group):
    """A group that turns library errors into one-line messages and exit codes; its
    commands refuse an output onto one of their inputs (:mod:`._guard`)."""

    command_class = GuardedCommand

    def invoke(self, ctx: click.Context):
        t0 = time.perf_counter()
        try:
            with _terminate_as_interrupt():
                result = super().invoke(ctx)
            _record_timing(ctx, time.perf_counter() - t0)
            return result
        except MillacError as exc:
            click.echo(f"millac: error: {exc}", err=True)
            sys.exit(exc.exit_code)
        except Terminated as exc:
            click.echo(f"millac: terminated ({exc})", err=True)
            sys.exit(143)
        except KeyboardInterrupt:
            click.echo("millac: interrupted", err=True)
            sys.exit(130)
        except OSError as exc:
            where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            click.echo(f"millac: error: {where}{exc.strerror or exc}", err=True)
            sys.exit(2)
        except (click.exceptions.Exit, click.ClickException, SystemExit):
            raise
        except Exception as exc:  # a bug: say so on one line; --debug shows the traceback
            if ctx.obj and ctx.obj.get("debug"):
                raise
            click.echo(
                f"millac: internal error: {type(exc).__name__}: {exc} "
                "(rerun with --debug for the traceback and please report it)",
                err=True,
            )
            sys.exit(70)


@contextlib.contextmanager
def _terminate_as_interrupt():
    """SIGTERM and SIGHUP raise :class:`~millacoustic.errors.Terminated` (a KeyboardInterrupt),
    so that every output's cleanup runs as it does on Ctrl-C; the old handlers come back."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, _frame):
        raise Terminated(signal.Signals(signum).name)

    old = {}
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            with contextlib.suppress(ValueError, OSError):
                old[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            with contextlib.suppress(ValueError, OSError, TypeError):
                signal.signal(sig, h)


def _record_timing(ctx: click.Context, wall_s: float) -> None:
    """Append ``{"command", "argv", "wall_s"}`` to the --timings file, if one was given."""
    path = (ctx.obj or {}).get("timings")
    if not path or ctx.invoked_subcommand is None:
        return
    line = json.dumps(
        {"command": ctx.invoked_subcommand, "argv": sys.argv[1:], "wall_s": round(wall_s, 3)}
    )
    # the command's own output is written by now: a timings file that cannot be written
    # is a warning, never a failure that would make a caller (make) delete that output
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        with open(path, "a") as fh:
            fh.write(line + "\n")
    except OSError as exc:
        logging.getLogger("millac").warning(
            "could not append the wall time to the --timings file %s: %s", path, exc
        )


def _setup_logging(verbose: int, quiet: bool) -> None:
    level = logging.WARNING if quiet else (logging.INFO if verbose <= 1 else logging.DEBUG)
    logging.basicConfig(level=level, format="millac: %(message)s", stream=sys.stderr)
    logging.getLogger("millac").setLevel(level)
    # the numba compiler logs at DEBUG through the root logger: keep it quiet
    logging.getLogger("numba").setLevel(logging.WARNING)


@click.group(cls=_Group, context_settings=CONTEXT)
@click.version_option(__version__, "-V", "--version", prog_name="millac")
@click.option("-v", "--verbose", count=True, help="More messages (-vv: debug).")
@click.option("-q", "--quiet", is_flag=True, help="Only errors and warnings; no progress bars.")
@click.option("--debug", is_flag=True, hidden=True, help="Show tracebacks of internal errors.")
@click.option(
    "--timings",
    type=click.Path(path_type=Path),
    default=None,
    help="Append the command's wall time to this JSON-lines file.",
)
@click.pass_context
def main(ctx: click.Context, verbose: int, quiet: bool, debug: bool, timings: Path | None) -> None:
    """millac: the acoustic signal of a tumbling mill, from DEM to microphone.

    \b
    The pipeline (after Hosseini et al., Minerals Engineering 24 (2011) 1440-1447):
      millac simulate configs/hosseini2011.yaml -o sim.h5     DEM of the charge
      millac fit-tf data/hammer.h5 -o bank.h5                 impact-hammer -> IR bank
      millac synth sim.h5 bank.h5 -o signal.h5                shell forces * bank
      millac compare signal.h5 data/measured.h5 -o out/       periods, order spectra, plots

    File layouts: docs/schema.md. Every output is written atomically and never
    overwritten without --force.
    """
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug
    ctx.obj["timings"] = timings
    ctx.obj["progress"] = not quiet and verbose >= 0
    ctx.obj["quiet"] = quiet
    _setup_logging(verbose + 1, quiet)


def _progress(ctx: click.Context, flag: bool | None) -> bool:
    if flag is not None:
        return flag
    return bool(ctx.obj.get("progress", True)) and sys.stderr.isatty()


def _echo_summary(summary: dict | None, ctx: click.Context) -> None:
    if not summary or ctx.obj.get("quiet"):
        return
    for k, v in summary.items():
        if isinstance(v, float):
            v = f"{v:.6g}"
        click.echo(f"  {k}: {v}")


class FileOutput(click.Path):
    """An output file's path: one that ends in a separator (``-o newdir/``) names a folder
    and is refused (it would become a file named ``newdir``)."""

    def convert(self, value, param, ctx):
        if isinstance(value, str) and value.endswith(("/", "\\")):
            self.fail(
                f"{value!r} names a folder (it ends in '/'); give the output file's name, "
                f"e.g. {value}out.h5",
                param,
                ctx,
            )
        return super().convert(value, param, ctx)


output_opt = click.option(
    "-o", "--output", required=True, type=FileOutput(path_type=Path), help="Output file."
)
force_opt = click.option("--force", is_flag=True, help="Overwrite an existing output.")
#: the shell's bank, of the commands that hear simulations through it
bank_opt = click.option(
    "--bank", required=True, type=click.Path(path_type=Path), help="bank.h5 of the shell."
)


def mill_opt(what: str = ""):
    """``--mill CONFIG.yaml`` (required); ``what`` ends its help."""
    return click.option(
        "--mill",
        required=True,
        type=click.Path(path_type=Path),
        help="The mill's configuration (YAML), as for simulate" + (f": {what}." if what else "."),
    )


def output_folder_opt(contents: str, what: str = "Output folder"):
    """``-o/--output FOLDER`` (required), whose ``contents`` the help names; ``what``
    begins the help."""
    return click.option(
        "-o",
        "--output",
        required=True,
        type=click.Path(path_type=Path),
        help=f"{what} ({contents}); created if missing.",
    )


#: ``--set``, repeatable, of the commands that run many simulations of one configuration
set_every_run_opt = click.option(
    "--set",
    "overrides",
    multiple=True,
    help="Override a config value for every run (repeatable), e.g. --set simulation.duration_s=8.",
)


def recording_opts(f):
    """``--mill-speed-rpm``, ``--lifters`` and ``--buzzer-hz``: what a recording that does
    not carry them (a WAV) needs, of the commands that invert one."""
    f = click.option(
        "--buzzer-hz", type=float, default=None, help="Buzzer tone, for files without it."
    )(f)
    f = click.option(
        "--lifters", "lifter_count", type=int, default=None, help="Lifters, for WAV inputs."
    )(f)
    return click.option(
        "--mill-speed-rpm", type=float, default=None, help="Mill speed, for WAV inputs."
    )(f)


allow_incomplete_opt = click.option(
    "--allow-incomplete",
    is_flag=True,
    help="Use inputs marked complete = False (an interrupted run); the output records it "
    "in its root attribute incomplete_inputs.",
)
max_memory_opt = click.option(
    "--max-memory-gb",
    type=float,
    default=None,
    help="Refuse a run whose estimated memory exceeds this [default: "
    f"{100 * limits.MEMORY_FRACTION:g} % of the memory available now].",
)
no_limits_opt = click.option(
    "--no-limits",
    is_flag=True,
    help="Run even when the up-front estimate of memory, time or disk exceeds its limit.",
)


def cluster_opts(f):
    """``--scheduler`` and ``--workers``: where the tasks of a command run (dask)."""
    f = click.option(
        "--workers",
        type=click.IntRange(min=0),
        default=None,
        help="Worker processes of the local cluster [default: the cores]; 0: in this process.",
    )(f)
    return click.option(
        "--scheduler",
        default=None,
        help="Address of a running dask scheduler (tcp://HOST:8786) [default: a local cluster].",
    )(f)


progress_opt = click.option(
    "--progress/--no-progress",
    default=None,
    help="Show a progress bar [default: when stderr is a terminal].",
)
