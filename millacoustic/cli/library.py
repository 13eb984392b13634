"""``millac library``."""

from __future__ import annotations

from pathlib import Path

import click

from .. import defaults
from .common import (
    CONTEXT,
    _echo_summary,
    _progress,
    bank_opt,
    cluster_opts,
    force_opt,
    main,
    output_folder_opt,
    progress_opt,
    set_every_run_opt,
)


@main.command(context_settings=CONTEXT)
@click.argument("config", type=click.Path(path_type=Path))
@output_folder_opt("one run file per state, library.json", what="Library folder")
@bank_opt
@click.option(
    "--filling",
    default=defaults.FILLINGS,
    show_default=True,
    help="Fillings A:B:N (N values, A..B).",
)
@click.option(
    "--speed-fraction",
    default=defaults.SPEED_FRACTIONS,
    show_default=True,
    help="Speeds as fractions of the critical speed, A:B:N.",
)
@click.option(
    "--seeds",
    type=click.IntRange(min=1),
    default=defaults.SEEDS,
    show_default=True,
    help="Seeds per state (two: 20-30 % less filling error than one on 20-60 s recordings).",
)
@set_every_run_opt
@click.option(
    "--vary",
    multiple=True,
    metavar="KEY=A:B:N|KEY=V1,V2,...",
    help="A nuisance parameter (any numeric config key, or the categories of a text key; "
    "repeatable): every state is simulated at each value and infer marginalises it, e.g. "
    "--vary contact.friction=0.3:0.7:3, --vary contact.model=linear,hertz_mindlin (with the "
    "other model's keys and a step both take: --set contact.youngs_modulus_pa=1e7 --set "
    "contact.restitution=0.4 --set simulation.dt_s=5e-5).",
)
@click.option(
    "--profile",
    type=click.Choice(["inverse", "config"]),
    default=defaults.LIBRARY_PROFILE,
    show_default=True,
    help="The runs' simulation settings before --set: inverse = 3D, dt 1e-4 s, 8 s recorded "
    "after 3 s settling (what infer was measured with; a 2D slice biases the shoulder by 6 "
    "deg and the power by 16 %); config = the config's own.",
)
@click.option(
    "--sims",
    type=click.Path(path_type=Path),
    default=None,
    help="Keep the simulations in this folder and reuse those of the same configuration "
    "(the same library heard through another bank costs only the synthesis).",
)
@click.option(
    "--pulse",
    type=click.Choice(list(defaults.LIBRARY_PULSES)),
    default=defaults.LIBRARY_PULSE,
    show_default=True,
    help="How the runs are heard (synth --pulse): hertz = each collision a Hertz pulse; "
    "load = the load field alone, as a simulation without collision events (--engine "
    "lammps) is heard. With --sims the other hearing costs only the synthesis.",
)
@cluster_opts
@progress_opt
@force_opt
@click.pass_context
def library(
    ctx,
    config: Path,
    output: Path,
    bank: Path,
    filling: str,
    speed_fraction: str,
    seeds: int,
    overrides: tuple[str, ...],
    profile: str,
    vary: tuple[str, ...],
    sims: Path | None,
    pulse: str,
    scheduler: str | None,
    workers: int | None,
    progress: bool | None,
    force: bool,
) -> None:
    """Simulations of the mill over filling x speed (x seeds), heard through the bank.

    Each run is a task on dask (a local cluster over this machine's cores, or the workers
    of --scheduler) and a file named by its parameters; a rerun skips the finished runs and
    redoes the missing or incomplete ones and those heard through another bank (--force:
    all). A failed run is reported with its parameters and does not stop the others.
    The runs are 3D, 8 s after 3 s of settling, whatever the config's own run (--profile);
    Ctrl-C stops the build and keeps the finished runs: rerun the command to go on.

    \b
    Examples:
      millac library configs/hosseini2011.yaml -o out/library --bank out/bank.h5
      millac library configs/hosseini2011.yaml -o lib --bank bank.h5 --filling 0.2:0.4:5 \\
          --speed-fraction 0.6:0.8:5 --seeds 2 --scheduler tcp://head:8786
      millac library configs/hosseini2011.yaml -o lib2 --bank bank2.h5 --sims lib/sims
      millac library configs/hosseini2011.yaml -o lib2d --bank bank.h5 --profile config \\
          --set simulation.duration_s=8
      millac library configs/hosseini2011.yaml -o lib3 --bank bank.h5 \\
          --vary contact.friction=0.3:0.7:3 --vary contact.normal_damping_ratio=0.2,0.4
      millac library configs/hosseini2011.yaml -o lib_load --bank bank.h5 --sims lib/sims \\
          --pulse load
    """
    from ..inverse.library import build_library, parse_range, parse_vary

    summary = build_library(
        config,
        output,
        bank=bank,
        fillings=parse_range(filling, "--filling"),
        speed_fractions=parse_range(speed_fraction, "--speed-fraction"),
        seeds=seeds,
        overrides=list(overrides),
        scheduler=scheduler,
        workers=workers,
        force=force,
        progress=_progress(ctx, progress),
        sims=sims,
        profile=profile,
        vary=dict(parse_vary(v) for v in vary),
        pulse=pulse,
    )
    _echo_summary(summary, ctx)
    if summary.get("failed"):
        raise click.ClickException(summary["failures"])
