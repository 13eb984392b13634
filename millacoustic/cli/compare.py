"""``millac compare``."""

from __future__ import annotations

from pathlib import Path

import click

from . import CONTEXT, _echo_summary, allow_incomplete_opt, force_opt, log, main


@main.command(context_settings=CONTEXT)
@click.argument("a", type=click.Path(path_type=Path))
@click.argument("b", type=click.Path(path_type=Path))
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path),
    help="Output folder (compare.json, compare.h5, figures); created if missing.",
)
@click.option(
    "--mill-speed-rpm",
    type=float,
    default=None,
    help="Mill speed, for WAV inputs (signal files carry it; given, it overrides).",
)
@click.option(
    "--lifters",
    "lifter_count",
    type=int,
    default=None,
    help="Lifter count, for WAV inputs (signal files carry it; given, it overrides).",
)
@click.option(
    "--mic",
    type=int,
    default=0,
    show_default=True,
    help="Microphone of both inputs: row of /signal/pressure_pa or WAV channel.",
)
@click.option(
    "--buzzer-hz",
    type=float,
    default=None,
    help="Tracking-buzzer tone (Hz) for inputs without the buzzer_hz attribute.",
)
@click.option(
    "--orders",
    "n_orders",
    type=int,
    default=None,
    help="Harmonics in the comb, table and plots [default: max(16, 2 x lifters)].",
)
@click.option(
    "--search-window",
    type=float,
    default=0.15,
    show_default=True,
    help="Search the mill frequency within nominal x (1 +- this).",
)
@click.option(
    "--figures/--no-figures", default=True, show_default=True, help="Write the PNG figures."
)
@allow_incomplete_opt
@force_opt
@click.pass_context
def compare(
    ctx,
    a: Path,
    b: Path,
    output: Path,
    mill_speed_rpm: float | None,
    lifter_count: int | None,
    mic: int,
    buzzer_hz: float | None,
    n_orders: int | None,
    search_window: float,
    figures: bool,
    allow_incomplete: bool,
    force: bool,
) -> None:
    """Periodicity, order spectra and figures of two signals (simulated, measured).

    A and B are signal files (docs/schema.md) or WAV files. The mill frequency is the
    periodicity of the power A^2, found to a small fraction of the FFT bin; see
    docs/compare.md.

    \b
    Examples:
      millac compare signal.h5 data/measured.h5 -o out/
      millac compare signal.h5 recording.wav -o out/ --mill-speed-rpm 24 --lifters 12
      millac compare sim.h5 lab.h5 -o out/ --buzzer-hz 3000 --mic 1 --force
    """
    from ..compare import compare as run

    summary = run(
        a,
        b,
        output,
        force=force,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        mic=mic,
        buzzer_hz=buzzer_hz,
        n_orders=n_orders,
        search_window=search_window,
        figures=figures,
        allow_incomplete=allow_incomplete,
    )
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)
