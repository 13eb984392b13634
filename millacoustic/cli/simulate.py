"""``millac simulate``."""

from __future__ import annotations

from pathlib import Path

import click

from .. import defaults, limits
from .common import (
    CONTEXT,
    _echo_summary,
    _progress,
    force_opt,
    log,
    main,
    max_memory_opt,
    no_limits_opt,
    output_opt,
    progress_opt,
)


def _print_keys(ctx: click.Context, _param, value: bool) -> None:
    if not value or ctx.resilient_parsing:
        return
    from ..config import keys_text

    click.echo(keys_text())
    ctx.exit()


@main.command(context_settings=CONTEXT)
@click.argument("config", type=click.Path(path_type=Path))
@output_opt
@click.option(
    "--set",
    "overrides",
    multiple=True,
    metavar="SECTION.KEY=VALUE",
    help="Override a config value (repeatable), e.g. --set mill.speed_rpm=20; the keys: --keys.",
)
@click.option(
    "--keys",
    is_flag=True,
    expose_value=False,
    is_eager=True,
    callback=_print_keys,
    help="List the configuration keys (default, unit, allowed values, meaning) and exit.",
)
@click.option(
    "--trajectories",
    is_flag=True,
    help="Snapshots (at output.snapshot_rate_hz) also hold every ball's velocity "
    "and angular velocity (larger file).",
)
@max_memory_opt
@click.option(
    "--max-hours",
    type=float,
    default=None,
    help=f"Refuse a run whose estimated wall time exceeds this [default: {limits.MAX_HOURS:g}].",
)
@no_limits_opt
@click.option(
    "--engine",
    type=click.Choice(["millac", "lammps"]),
    default="millac",
    show_default=True,
    help="DEM engine: millac's own time loop, or LAMMPS (pip install 'millacoustic[lammps]'; "
    "3D, radial lifters; the same sim.h5, without events).",
)
@click.option(
    "--mpi",
    type=click.IntRange(1, 4096),
    default=1,
    show_default=True,
    help="MPI processes of the LAMMPS run (--engine lammps).",
)
@click.option(
    "--threads",
    type=click.IntRange(0, None),
    default=defaults.THREADS,
    show_default=True,
    help="Threads of the DEM time loop. 0: all cores (NUMBA_NUM_THREADS), each stretch of "
    "steps on the threads or on one, whichever ran faster when last tried (a machine "
    "busy with other jobs); N: exactly N. The results are bit-identical for any count.",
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
    max_memory_gb: float | None,
    max_hours: float | None,
    no_limits: bool,
    engine: str,
    mpi: int,
    threads: int,
    force: bool,
    progress: bool | None,
) -> None:
    """DEM of the charge in the rotating mill -> shell load field (sim.h5).

    Ctrl-C (or SIGTERM) stops the run within a second; OUTPUT is then left as it was and
    what was computed is in OUTPUT's name with .partial.h5 (complete = False). Memory,
    time and disk are estimated first; a run above a limit is refused (--no-limits).

    \b
    Examples:
      millac simulate configs/hosseini2011.yaml -o sim.h5
      millac simulate configs/hosseini2011.yaml -o sim3d.h5 --set simulation.dimensions=3
      millac simulate configs/hosseini2011.yaml -o fast.h5 \\
          --set simulation.duration_s=5 --set mill.speed_fraction_critical=0.8 --force
      millac simulate configs/hosseini2011.yaml -o sim3d.h5 --threads 2 \\
          --set simulation.dimensions=3
      millac simulate configs/hosseini2011.yaml -o lmp.h5 --engine lammps --mpi 4 \\
          --set simulation.dimensions=3 --set simulation.dt_s=1e-4
    """
    from ..config import load_config
    from ..dem.stage import simulate as run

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
    if mpi > 1 and engine != "lammps":
        raise click.UsageError("--mpi needs --engine lammps")
    if engine == "lammps":
        from ..engines.lammps.reader import simulate_lammps

        summary = simulate_lammps(cfg, output, force=force, mpi=mpi)
    else:
        summary = run(
            cfg,
            output,
            force=force,
            progress=_progress(ctx, progress),
            trajectories=trajectories,
            max_memory_gb=max_memory_gb,
            max_hours=max_hours,
            no_limits=no_limits,
            threads=threads,
        )
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)
