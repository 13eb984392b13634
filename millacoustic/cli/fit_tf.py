"""``millac fit-tf``."""

from __future__ import annotations

from pathlib import Path

import click

from .. import defaults
from .common import CONTEXT, _echo_summary, allow_incomplete_opt, force_opt, log, main, output_opt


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
    default=defaults.REGULARISATION,
    show_default=True,
    help="Deconvolution regularisation.",
)
@click.option(
    "--symmetry",
    type=click.Choice(["auto", "on", "off"]),
    default=defaults.SYMMETRY,
    show_default=True,
    help="Mirror symmetry G(phi) = G(360 - phi): auto tests it on the mirrored pairs "
    "against the hit-to-hit scatter and applies it if they agree; off fits the full circle.",
)
@click.option(
    "--plot",
    type=click.Path(path_type=Path),
    default=None,
    help="Also write a quality plot (PNG); an existing one is replaced only with --force.",
)
@allow_incomplete_opt
@force_opt
@click.pass_context
def fit_tf(
    ctx,
    hammer: Path,
    output: Path,
    ir_length_s: float | None,
    regularisation: str,
    symmetry: str,
    plot: Path | None,
    allow_incomplete: bool,
    force: bool,
) -> None:
    """Impact-hammer tests -> angular impulse-response bank (bank.h5).

    HAMMER is a hammer.h5 recording (docs/schema.md) or a YAML manifest of WAV/CSV files.

    \b
    Examples:
      millac fit-tf data/hammer.h5 -o bank.h5
      millac fit-tf tests.yaml -o bank.h5 --plot bank.png --force
      millac fit-tf hammer.h5 -o bank.h5 --symmetry off
    """
    from ..tf.stage import fit_tf as run

    summary = run(
        hammer,
        output,
        force=force,
        ir_length_s=ir_length_s,
        regularisation=regularisation,
        plot=plot,
        allow_incomplete=allow_incomplete,
        symmetry=symmetry,
    )
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)
