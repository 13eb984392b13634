"""``millac synth``."""

from __future__ import annotations

from pathlib import Path

import click

from . import CONTEXT, _echo_summary, force_opt, log, main, output_opt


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
    help="keep: exactly the docs/schema.md formula; remove: zero-phase high-pass at the "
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
    "--angles",
    type=click.Choice(["auto", "exact", "binned"]),
    default="auto",
    show_default=True,
    help="Angles of the shell load: exact (the circumferential orders of sim.h5, any "
    "microphone angle), binned (/shell/load); auto: exact where sim.h5 has it.",
)
@click.option(
    "--max-contact-s",
    type=float,
    default=None,
    help="Pulse models on binned files: longer contacts are the charge riding the shell "
    "and are left out [default: 4 x the median event duration]; with exact angles each "
    "event's collision is used and its sustained contact stays in the slow load.",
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
    angles: str,
    force: bool,
) -> None:
    """Shell forces x impulse-response bank -> on-shell pressure (signal.h5).

    \b
    Examples:
      millac synth sim.h5 bank.h5 -o signal.h5
      millac synth sim.h5 bank.h5 -o signal.h5 --mic-theta-deg 0 --mic-theta-deg 90 --force
      millac synth sim.h5 bank.h5 -o hertz.h5 --pulse hertz --wav hertz.wav
      millac synth sim.h5 bank.h5 -o ac.h5 --quasi-static remove
      millac synth sim.h5 bank.h5 -o binned.h5 --angles binned
    """
    from ..synth import synth as run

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
        angles=angles,
    )
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)
