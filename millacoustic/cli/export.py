"""``millac export-vtk``."""

from __future__ import annotations

from pathlib import Path

import click

from .common import CONTEXT, _echo_summary, force_opt, log, main


@main.command("export-vtk", context_settings=CONTEXT)
@click.argument("sim", type=click.Path(path_type=Path))
@click.option(
    "-o", "--output", required=True, type=click.Path(path_type=Path), help="Output folder."
)
@click.option("--every", type=int, default=1, show_default=True, help="Every n-th snapshot.")
@force_opt
@click.pass_context
def export_vtk(ctx, sim: Path, output: Path, every: int, force: bool) -> None:
    """Snapshots of the charge and the shell load -> VTK time series for ParaView.

    Writes OUTPUT/charge.pvd and OUTPUT/shell.pvd (open either in ParaView as one
    time series) with one .vtu per snapshot.

    \b
    Examples:
      millac export-vtk out/sim.h5 -o out/vtk
      millac export-vtk sim.h5 -o vtk --every 5 --force
    """
    from ..formats.vtk import export_vtk as run

    summary = run(sim, output, every=every, force=force)
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)
