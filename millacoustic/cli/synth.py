"""``millac synth``."""

from __future__ import annotations

from pathlib import Path

import click

from .common import (
    CONTEXT,
    _echo_summary,
    allow_incomplete_opt,
    force_opt,
    log,
    main,
    max_memory_opt,
    no_limits_opt,
    output_opt,
)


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
    help="Also write a WAV of the first microphone (see --wav-format).",
)
@click.option(
    "--wav-format",
    type=click.Choice(["pcm16", "float32"]),
    default="pcm16",
    show_default=True,
    help="pcm16: 16-bit normalised to the peak, to listen to; float32: pascals.",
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
    type=click.Choice(["linear", "nearest", "modal"]),
    default=None,
    help="Bank between its angles: linear in phi (the contract's formula), the nearest "
    "angle, or the bank's modal model (the response at each exact angle; docs/fit_tf.md) "
    "[default: modal when the bank holds a model, else linear].",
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
@allow_incomplete_opt
@max_memory_opt
@no_limits_opt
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
    wav_format: str,
    quasi_static: str,
    interp: str | None,
    max_contact_s: float | None,
    allow_incomplete: bool,
    max_memory_gb: float | None,
    no_limits: bool,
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
      millac synth sim.h5 bank.h5 -o lin.h5 --interp linear
      millac synth sim.h5 bank.h5 -o binned.h5 --angles binned
    """
    from ..synthesis.stage import synth as run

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
        wav_format=wav_format,
        allow_incomplete=allow_incomplete,
        max_memory_gb=max_memory_gb,
        no_limits=no_limits,
        angles=angles,
    )
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)
