"""``millac report``."""

from __future__ import annotations

from pathlib import Path

import click

from .common import CONTEXT, allow_incomplete_opt, force_opt, main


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
@allow_incomplete_opt
@click.option(
    "--infer",
    "infer_dir",
    type=click.Path(path_type=Path),
    default=None,
    help="Output folder of millac infer: adds the charge inferred from the recording.",
)
@click.option(
    "--calibrate",
    "calibrate_dir",
    type=click.Path(path_type=Path),
    default=None,
    help="Output folder of millac calibrate: adds the DEM calibrated by the sound.",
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
    allow_incomplete: bool,
    infer_dir: Path | None,
    calibrate_dir: Path | None,
    force: bool,
) -> None:
    """Write OUTDIR/report.md: the demo's results with figures.

    \b
    Examples:
      millac report out --sim out/sim.h5 --bank out/bank.h5 --signal out/signal.h5 \\
          --measured data/measured.h5 --compare-dir out/compare --timings out/timings.jsonl
    """
    from ..report import write_report

    path = write_report(
        outdir,
        sim=sim,
        bank=bank,
        signal=signal,
        measured=measured,
        compare_dir=compare_dir,
        timings=timings_file,
        force=force,
        allow_incomplete=allow_incomplete,
        infer_dir=infer_dir,
        calibrate_dir=calibrate_dir,
    )
    if not ctx.obj.get("quiet"):
        click.echo(f"  report: {path}")
