"""``millac init-config``."""

from __future__ import annotations

from pathlib import Path

import click

from .common import CONTEXT, force_opt, log, main


@main.command("init-config", context_settings=CONTEXT)
@click.argument("path", type=click.Path(path_type=Path))
@click.option(
    "--example",
    default="hosseini2011",
    show_default=True,
    help="Which example configuration to start from (installed with millac).",
)
@click.option("--list", "list_", is_flag=True, help="List the examples and exit.")
@force_opt
def init_config(path: Path, example: str, list_: bool, force: bool) -> None:
    """Write an example configuration to PATH, to edit and run with `millac simulate`.

    \b
    Examples:
      millac init-config mymill.yaml
      millac init-config series.yaml --example series
      millac init-config x.yaml --list
    """
    from ..configs import example_names
    from ..initconfig import write_example

    if list_:
        click.echo("\n".join(example_names()))
        return
    write_example(path, example, force=force)
    log.info("wrote %s (from the example %s)", path, example)
