"""``millac calibrate``."""

from __future__ import annotations

from pathlib import Path

import click

from ..defaults import CALIBRATE_BATCH, CALIBRATE_ROUNDS, CALIBRATE_SEED
from ..inverse.emulator import REPLICATES
from .common import (
    CONTEXT,
    _echo_summary,
    _progress,
    bank_opt,
    cluster_opts,
    force_opt,
    main,
    mill_opt,
    output_folder_opt,
    progress_opt,
    recording_opts,
    set_every_run_opt,
)


@main.command(context_settings=CONTEXT)
@click.argument("recording", type=click.Path(path_type=Path))
@bank_opt
@mill_opt("the keys not varied")
@output_folder_opt("calibration.json, calibrated.yaml, figures, runs/")
@click.option(
    "--vary",
    multiple=True,
    required=True,
    help="A numeric config key and its range LO:HI (a uniform prior), or a text key's "
    "categories A,B,... (each calibrated on its own, then compared), repeatable, e.g. "
    "--vary contact.friction=0.2:0.8, --vary mill.lifters.profile=rectangular,trapezoid.",
)
@click.option(
    "--filling",
    type=str,
    default=None,
    help="The charge's filling (fraction of the mill's volume): 0.3; 0.3±0.02 or 0.3+-0.02 to "
    "carry its uncertainty (a nuisance, marginalised); or infer's state.json "
    "[default: inferred with --library, with its sigma].",
)
@click.option(
    "--library",
    type=click.Path(path_type=Path),
    default=None,
    help="Library folder (millac library) to infer the filling from when --filling is not given.",
)
@set_every_run_opt
@click.option(
    "--initial",
    "n_initial",
    type=click.IntRange(min=3),
    default=None,
    help="Simulations of the space-filling design [default: 10 per varied key].",
)
@click.option(
    "--rounds",
    type=click.IntRange(min=0),
    default=CALIBRATE_ROUNDS,
    show_default=True,
    help="Rounds of sequential design (new simulations where the posterior is).",
)
@click.option(
    "--batch",
    type=click.IntRange(min=1),
    default=CALIBRATE_BATCH,
    show_default=True,
    help="Simulations per round of sequential design.",
)
@click.option(
    "--replicates",
    type=click.IntRange(min=0),
    default=REPLICATES,
    show_default=True,
    help="Design points run again with another seed: their scatter floors each feature's.",
)
@click.option(
    "--seed",
    type=int,
    default=CALIBRATE_SEED,
    show_default=True,
    help="Seed of the design and the runs.",
)
@recording_opts
@cluster_opts
@progress_opt
@force_opt
@click.pass_context
def calibrate(
    ctx,
    recording: Path,
    bank: Path,
    mill: Path,
    output: Path,
    vary: tuple[str, ...],
    filling: str | None,
    library: Path | None,
    overrides: tuple[str, ...],
    n_initial: int | None,
    rounds: int,
    batch: int,
    replicates: int,
    seed: int,
    mill_speed_rpm: float | None,
    lifter_count: int | None,
    buzzer_hz: float | None,
    scheduler: str | None,
    workers: int | None,
    progress: bool | None,
    force: bool,
) -> None:
    """The DEM parameters whose simulated sound matches a recording.

    Simulates the mill at the recording's speed and filling over the varied keys' ranges
    (each run a task on dask, as for library; a rerun skips the finished runs), emulates the
    sound's features with Gaussian processes and gives each key's posterior: its value, a
    90 % credible interval, and whether the sound determines it at all (a key it cannot
    tell is reported as not identifiable and keeps the configuration's value). Writes
    calibration.json, calibrated.yaml (ready for simulate), a posterior figure per key,
    comparison.png and calibration.md (docs/calibrate.md). A text key's categories
    (the lifter profile, the contact model) are calibrated one at a time in OUTDIR/KEY-VALUE
    and compared by the measured misfit of the run each hands on: one is chosen only when
    it beats the others by more than twice the misfits' scatter.

    \b
    Examples:
      millac calibrate rec.h5 --bank bank.h5 --mill configs/hosseini2011.yaml -o cal \\
          --filling 0.3 --vary contact.friction=0.2:0.8 --vary contact.normal_damping_ratio=0.1:0.6
      millac calibrate rec.h5 --bank bank.h5 --mill mill.yaml -o cal --library lib \\
          --vary contact.friction=0.2:0.8 --set simulation.duration_s=8 --scheduler tcp://head:8786
      millac calibrate rec.h5 --bank bank.h5 --mill mill.yaml -o cal --filling out/infer/state.json \\
          --vary contact.friction=0.2:0.8
      millac calibrate rec.h5 --bank bank.h5 --mill mill.yaml -o cal --filling 0.3 \\
          --vary contact.friction=0.2:0.8 --vary mill.lifters.profile=rectangular,trapezoid
    """
    from ..inverse.calchoice import calibrate_categories as run_calibrate

    summary = run_calibrate(
        recording,
        bank=bank,
        mill=mill,
        outdir=output,
        vary=list(vary),
        filling=filling,
        library=library,
        overrides=list(overrides),
        n_initial=n_initial,
        rounds=rounds,
        batch=batch,
        replicates=replicates,
        seed=seed,
        scheduler=scheduler,
        workers=workers,
        progress=_progress(ctx, progress),
        force=force,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        buzzer_hz=buzzer_hz,
    )
    _echo_summary(summary, ctx)
    if summary.get("failed"):
        raise click.ClickException(summary["failures"])
