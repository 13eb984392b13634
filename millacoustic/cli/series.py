"""``millac series``."""

from __future__ import annotations

from pathlib import Path

import click

from .common import CONTEXT, _echo_summary, _progress, cluster_opts, force_opt, main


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
@cluster_opts
@force_opt
@click.pass_context
def series(
    ctx,
    series_file: Path,
    output: Path,
    only: tuple[str, ...],
    scheduler: str | None,
    workers: int | None,
    force: bool,
) -> None:
    """Parameter series of DEM runs: power draw against speed, filling, dimension.

    \b
    Examples:
      millac series configs/series.yaml -o out/series
      millac series configs/series.yaml -o out/series --only speed --force
    """
    from ..series import run_series

    summary = run_series(
        series_file,
        output,
        force=force,
        only=list(only) or None,
        scheduler=scheduler,
        workers=workers,
        progress=_progress(ctx, None),
    )
    _echo_summary(summary, ctx)
    if "failed" in summary:
        raise click.ClickException(summary["failed"])
