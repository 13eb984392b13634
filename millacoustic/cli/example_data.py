"""``millac example-data``."""

from __future__ import annotations

from pathlib import Path

import click

from .common import CONTEXT, _echo_summary, _progress, force_opt, main, progress_opt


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
    from ..lab.experiment import make_example_data

    _echo_summary(
        make_example_data(folder, force=force, progress=_progress(ctx, progress), only=only), ctx
    )
