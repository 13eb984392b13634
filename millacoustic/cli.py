"""The ``millac`` command line: thin click commands that delegate to library functions.

No numerics and no h5py here: each command parses its options, calls one function of the
library and prints its one-paragraph summary. Errors derived from
:class:`~millacoustic.errors.MillacError` are printed on one line and exit non-zero.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from pathlib import Path

import click

from ._version import __version__
from .errors import MillacError

log = logging.getLogger("millac")

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


class _Group(click.Group):
    """A group that turns library errors into one-line messages and exit codes."""

    def invoke(self, ctx: click.Context):
        t0 = time.perf_counter()
        try:
            result = super().invoke(ctx)
            _record_timing(ctx, time.perf_counter() - t0)
            return result
        except MillacError as exc:
            click.echo(f"millac: error: {exc}", err=True)
            sys.exit(exc.exit_code)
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


def _record_timing(ctx: click.Context, wall_s: float) -> None:
    """Append ``{"command", "argv", "wall_s"}`` to the --timings file, if one was given."""
    path = (ctx.obj or {}).get("timings")
    if not path or ctx.invoked_subcommand is None:
        return
    with open(path, "a") as fh:
        fh.write(
            json.dumps(
                {
                    "command": ctx.invoked_subcommand,
                    "argv": sys.argv[1:],
                    "wall_s": round(wall_s, 3),
                }
            )
            + "\n"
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


output_opt = click.option(
    "-o", "--output", required=True, type=click.Path(path_type=Path), help="Output file."
)
force_opt = click.option("--force", is_flag=True, help="Overwrite an existing output.")
progress_opt = click.option(
    "--progress/--no-progress",
    default=None,
    help="Show a progress bar [default: when stderr is a terminal].",
)


# ---------------------------------------------------------------------------- demo helpers
@main.command("example-data", context_settings=CONTEXT)
@click.argument("folder", type=click.Path(path_type=Path), default=Path("data"))
@click.option(
    "--only",
    type=click.Choice(["hammer", "measured"]),
    default=None,
    help="Write only one of the two files.",
)
@force_opt
@progress_opt
@click.pass_context
def example_data(ctx, folder: Path, only: str | None, force: bool, progress: bool | None) -> None:
    """Write the demo's SYNTHETIC example data: hammer.h5 and measured.h5 (data/README.md).

    \b
    Examples:
      millac example-data data/
      millac example-data data/ --only hammer --force
    """
    from .experiment import make_example_data

    _echo_summary(
        make_example_data(folder, force=force, progress=_progress(ctx, progress), only=only), ctx
    )


@main.command(context_settings=CONTEXT)
@click.argument("outdir", type=click.Path(path_type=Path))
@click.option("--sim", type=click.Path(path_type=Path), required=True, help="sim.h5")
@click.option("--bank", type=click.Path(path_type=Path), required=True, help="bank.h5")
@click.option("--signal", type=click.Path(path_type=Path), required=True, help="signal.h5")
@click.option(
    "--measured",
    type=click.Path(path_type=Path),
    required=True,
    help="The recording compared against.",
)
@click.option(
    "--compare-dir",
    type=click.Path(path_type=Path),
    required=True,
    help="Output folder of millac compare.",
)
@click.option(
    "--timings",
    "timings_file",
    type=click.Path(path_type=Path),
    default=None,
    help="JSON-lines file of stage wall times (millac --timings).",
)
@force_opt
@click.pass_context
def report(
    ctx,
    outdir: Path,
    sim: Path,
    bank: Path,
    signal: Path,
    measured: Path,
    compare_dir: Path,
    timings_file: Path | None,
    force: bool,
) -> None:
    """Write OUTDIR/report.md: the demo's results with figures.

    \b
    Examples:
      millac report out --sim out/sim.h5 --bank out/bank.h5 --signal out/signal.h5 \\
          --measured data/measured.h5 --compare-dir out/compare --timings out/timings.jsonl
    """
    from .report import write_report

    path = write_report(
        outdir,
        sim=sim,
        bank=bank,
        signal=signal,
        measured=measured,
        compare_dir=compare_dir,
        timings=timings_file,
        force=force,
    )
    if not ctx.obj.get("quiet"):
        click.echo(f"  report: {path}")


@main.command(context_settings=CONTEXT)
@click.argument("series_file", type=click.Path(path_type=Path))
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path),
    help="Output folder (series.md, series.json, series.png).",
)
@click.option("--only", multiple=True, help="Run only this series (repeatable).")
@force_opt
@click.pass_context
def series(ctx, series_file: Path, output: Path, only: tuple[str, ...], force: bool) -> None:
    """Parameter series of DEM runs: power draw against speed, filling, dimension.

    \b
    Examples:
      millac series configs/series.yaml -o out/series
      millac series configs/series.yaml -o out/series --only speed --force
    """
    from .series import run_series

    _echo_summary(run_series(series_file, output, force=force, only=list(only) or None), ctx)


# ---------------------------------------------------------------------------- simulate
@main.command(context_settings=CONTEXT)
@click.argument("config", type=click.Path(path_type=Path))
@output_opt
@click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="SECTION.KEY=VALUE",
    help="Override a config value (repeatable), e.g. --set mill.speed_rpm=20.",
)
@click.option(
    "--trajectories",
    is_flag=True,
    help="Snapshots (at output.snapshot_rate_hz) also hold every ball's velocity "
    "and angular velocity (larger file).",
)
@force_opt
@progress_opt
@click.pass_context
def simulate(
    ctx,
    config: Path,
    output: Path,
    overrides: tuple[str, ...],
    trajectories: bool,
    force: bool,
    progress: bool | None,
) -> None:
    """DEM of the charge in the rotating mill -> shell load field (sim.h5).

    \b
    Examples:
      millac simulate configs/hosseini2011.yaml -o sim.h5
      millac simulate configs/hosseini2011.yaml -o sim3d.h5 --set simulation.dimensions=3
      millac simulate configs/hosseini2011.yaml -o fast.h5 \\
          --set simulation.duration_s=5 --set mill.speed_fraction_critical=0.8 --force
    """
    from .config import load_config
    from .simulate import simulate as run

    cfg = load_config(config, overrides)
    log.info(
        "%s: %d balls, %dD, %.4g rpm = %.1f %% of critical (N_c = 42.3/sqrt(D-d) = %.4g rpm)",
        config,
        cfg.ball_count,
        cfg.simulation.dimensions,
        cfg.speed_rpm,
        100 * cfg.fraction_critical,
        cfg.critical_speed_rpm,
    )
    summary = run(
        cfg, output, force=force, progress=_progress(ctx, progress), trajectories=trajectories
    )
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)


# ---------------------------------------------------------------------------- fit-tf
@main.command("fit-tf", context_settings=CONTEXT)
@click.argument("hammer", type=click.Path(path_type=Path))
@output_opt
@click.option(
    "--ir-length-s",
    type=float,
    default=None,
    help="Impulse-response length in s [default: where it sinks into the noise].",
)
@click.option(
    "--regularisation",
    type=click.Choice(["auto", "fixed", "none"]),
    default="auto",
    show_default=True,
    help="Deconvolution regularisation.",
)
@click.option(
    "--plot", type=click.Path(path_type=Path), default=None, help="Also write a quality plot (PNG)."
)
@force_opt
@click.pass_context
def fit_tf(
    ctx,
    hammer: Path,
    output: Path,
    ir_length_s: float | None,
    regularisation: str,
    plot: Path | None,
    force: bool,
) -> None:
    """Impact-hammer tests -> angular impulse-response bank (bank.h5).

    HAMMER is a hammer.h5 recording (docs/schema.md) or a YAML manifest of WAV/CSV files.

    \b
    Examples:
      millac fit-tf data/hammer.h5 -o bank.h5
      millac fit-tf tests.yaml -o bank.h5 --plot bank.png --force
    """
    from .fit_tf import fit_tf as run

    summary = run(
        hammer,
        output,
        force=force,
        ir_length_s=ir_length_s,
        regularisation=regularisation,
        plot=plot,
    )
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)


# ---------------------------------------------------------------------------- synth
@main.command(context_settings=CONTEXT)
@click.argument("sim", type=click.Path(path_type=Path))
@click.argument("bank", type=click.Path(path_type=Path))
@output_opt
@click.option(
    "--mic-theta-deg",
    "mic_theta_deg",
    type=float,
    multiple=True,
    help="Mill-frame microphone angle (repeatable) [default: from sim.h5].",
)
@click.option(
    "--pulse",
    type=click.Choice(["load", "impulse", "hertz"]),
    default="load",
    show_default=True,
    help="Force model: the DEM load field, impulses, or Hertz pulses.",
)
@click.option(
    "--wav",
    type=click.Path(path_type=Path),
    default=None,
    help="Also write a normalised 16-bit WAV (first microphone) to listen to.",
)
@click.option(
    "--quasi-static",
    "quasi_static",
    type=click.Choice(["remove", "keep"]),
    default="keep",
    show_default=True,
    help="keep: exactly the STAGES.md formula; remove: zero-phase high-pass at the "
    "bank's band_hz[0] (the hammer-measured response cannot carry the "
    "charge's turning weight).",
)
@click.option(
    "--interp",
    type=click.Choice(["linear", "nearest"]),
    default="linear",
    show_default=True,
    help="Bank between its angles: linear in phi (the contract's formula) or the "
    "nearest angle (keeps the energy of sparse banks; docs/synth.md).",
)
@click.option(
    "--max-contact-s",
    type=float,
    default=None,
    help="Pulse models: longer contacts are the charge riding the shell and are "
    "left out [default: 4 x the median event duration].",
)
@force_opt
@click.pass_context
def synth(
    ctx,
    sim: Path,
    bank: Path,
    output: Path,
    mic_theta_deg: tuple[float, ...],
    pulse: str,
    wav: Path | None,
    quasi_static: str,
    interp: str,
    max_contact_s: float | None,
    force: bool,
) -> None:
    """Shell forces x impulse-response bank -> on-shell pressure (signal.h5).

    \b
    Examples:
      millac synth sim.h5 bank.h5 -o signal.h5
      millac synth sim.h5 bank.h5 -o signal.h5 --mic-theta-deg 0 --mic-theta-deg 90 --force
      millac synth sim.h5 bank.h5 -o hertz.h5 --pulse hertz --wav hertz.wav
      millac synth sim.h5 bank.h5 -o ac.h5 --quasi-static remove
    """
    from .synth import synth as run

    summary = run(
        sim,
        bank,
        output,
        mic_theta_deg=list(mic_theta_deg) or None,
        pulse=pulse,
        wav=wav,
        force=force,
        quasi_static=quasi_static,
        max_contact_s=max_contact_s,
        interp=interp,
    )
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)


# ---------------------------------------------------------------------------- compare
@main.command(context_settings=CONTEXT)
@click.argument("a", type=click.Path(path_type=Path))
@click.argument("b", type=click.Path(path_type=Path))
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path),
    help="Output folder (compare.json, compare.h5, figures); created if missing.",
)
@click.option(
    "--mill-speed-rpm",
    type=float,
    default=None,
    help="Mill speed, for WAV inputs (signal files carry it; given, it overrides).",
)
@click.option(
    "--lifters",
    "lifter_count",
    type=int,
    default=None,
    help="Lifter count, for WAV inputs (signal files carry it; given, it overrides).",
)
@click.option(
    "--mic",
    type=int,
    default=0,
    show_default=True,
    help="Microphone of both inputs: row of /signal/pressure_pa or WAV channel.",
)
@click.option(
    "--buzzer-hz",
    type=float,
    default=None,
    help="Tracking-buzzer tone (Hz) for inputs without the buzzer_hz attribute.",
)
@click.option(
    "--orders",
    "n_orders",
    type=int,
    default=None,
    help="Harmonics in the comb, table and plots [default: max(16, 2 x lifters)].",
)
@click.option(
    "--search-window",
    type=float,
    default=0.15,
    show_default=True,
    help="Search the mill frequency within nominal x (1 +- this).",
)
@click.option(
    "--figures/--no-figures", default=True, show_default=True, help="Write the PNG figures."
)
@force_opt
@click.pass_context
def compare(
    ctx,
    a: Path,
    b: Path,
    output: Path,
    mill_speed_rpm: float | None,
    lifter_count: int | None,
    mic: int,
    buzzer_hz: float | None,
    n_orders: int | None,
    search_window: float,
    figures: bool,
    force: bool,
) -> None:
    """Periodicity, order spectra and figures of two signals (simulated, measured).

    A and B are signal files (docs/schema.md) or WAV files. The mill frequency is the
    periodicity of the power A^2, found to a small fraction of the FFT bin; see
    docs/compare.md.

    \b
    Examples:
      millac compare signal.h5 data/measured.h5 -o out/
      millac compare signal.h5 recording.wav -o out/ --mill-speed-rpm 24 --lifters 12
      millac compare sim.h5 lab.h5 -o out/ --buzzer-hz 3000 --mic 1 --force
    """
    from .compare import compare as run

    summary = run(
        a,
        b,
        output,
        force=force,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        mic=mic,
        buzzer_hz=buzzer_hz,
        n_orders=n_orders,
        search_window=search_window,
        figures=figures,
    )
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)


if __name__ == "__main__":  # pragma: no cover
    main()
