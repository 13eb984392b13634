"""``millac compare``."""

from __future__ import annotations

from pathlib import Path

import click

from .. import defaults
from .common import (
    CONTEXT,
    _echo_summary,
    allow_incomplete_opt,
    force_opt,
    log,
    main,
    output_folder_opt,
)

#: per-input options: (name, type, help[, default]); each becomes --a-NAME and --b-NAME
PER_INPUT = (
    ("mic", int, "Microphone of {X}: row of /signal/pressure_pa or WAV channel [--mic, else 0]."),
    ("speed-rpm", float, "Mill speed of {X}, rpm (required for a WAV; overrides a file's)."),
    ("lifters", int, "Lifter count of {X} (required for a WAV; overrides a file's)."),
    ("buzzer-hz", float, "Tracking-buzzer tone on {X}, Hz (a file's buzzer_hz otherwise)."),
    (
        "buzzer-mark-deg",
        float,
        "Lab angle of {X}'s buzzer mark, degrees from the bottom, CCW [file's, else 0].",
    ),
    ("buzzer-duration-s", float, "Length of {X}'s buzzer bursts, s [file's, else found]."),
    ("pa-per-fs", float, "Calibration of WAV {X}: pressure (Pa) that reads as full scale."),
    (
        "calibrator",
        click.Path(path_type=Path),
        "Calibration of WAV {X}: a WAV of a calibrator tone recorded through the same chain.",
    ),
    ("calibrator-db", float, "Level of {X}'s calibrator, dB re 20 uPa.", defaults.CALIBRATOR_DB),
    ("calibrator-hz", float, "Frequency of {X}'s calibrator tone, Hz.", defaults.CALIBRATOR_HZ),
)


def _per_input_options(f):
    for side in ("b", "a"):
        for name, typ, text, *default in reversed(PER_INPUT):
            f = click.option(
                f"--{side}-{name}",
                f"{side}_{name.replace('-', '_')}",
                type=typ,
                default=default[0] if default else None,
                show_default=bool(default),
                help=text.format(X=side.upper()),
            )(f)
    return f


def _options(side: str, kw: dict):
    from ..analysis.inputs import InputOptions

    v = {n.replace("-", "_"): kw.pop(f"{side}_{n.replace('-', '_')}") for n, *_ in PER_INPUT}
    return InputOptions(**v)


@main.command(context_settings=CONTEXT)
@click.argument("a", type=click.Path(path_type=Path))
@click.argument("b", type=click.Path(path_type=Path))
@output_folder_opt("compare.json, compare.h5, figures")
@click.option(
    "--mill-speed-rpm",
    type=float,
    default=None,
    help="Mill speed of the inputs that do not carry one (WAV); per input: --a/--b-speed-rpm.",
)
@click.option(
    "--lifters",
    "lifter_count",
    type=int,
    default=None,
    help="Lifter count of the inputs that do not carry one (WAV); per input: --a/--b-lifters.",
)
@click.option(
    "--mic",
    type=int,
    default=None,
    help="Microphone of both inputs (row of /signal/pressure_pa or WAV channel) [0].",
)
@click.option(
    "--buzzer-hz",
    type=float,
    default=None,
    help="Tracking-buzzer tone (Hz) of the one input that is a recording; else --a/--b-buzzer-hz.",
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
    default=defaults.SEARCH_WINDOW,
    show_default=True,
    help="Search the mill frequency within nominal x (1 +- this).",
)
@click.option("--figures/--no-figures", default=True, show_default=True, help="Write the figures.")
@click.option(
    "--figure-format",
    type=click.Choice(["png", "svg", "pdf"]),
    default="png",
    show_default=True,
    help="File format of the figures (svg, pdf: vector).",
)
@click.option(
    "--speed-tolerance",
    type=float,
    default=defaults.SPEED_TOLERANCE,
    show_default=True,
    help="No period is reported when it differs from the stated speed by more (0.05 = 5 %).",
)
@_per_input_options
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
    mic: int | None,
    buzzer_hz: float | None,
    n_orders: int | None,
    search_window: float,
    speed_tolerance: float,
    figures: bool,
    figure_format: str,
    allow_incomplete: bool,
    force: bool,
    **per_input,
) -> None:
    """Periodicity, order spectra and figures of two signals (simulated, measured).

    A and B are signal files (docs/schema.md) or WAV files. The mill frequency is the
    periodicity of the power A^2, found to a small fraction of the FFT bin, and checked
    against the stated speed; see docs/compare.md. Options --a-* and --b-* apply to one
    input; an uncalibrated WAV's levels are in dBFS.

    \b
    Examples:
      millac compare signal.h5 data/measured.h5 -o out/compare
      millac compare signal.h5 recording.wav -o out/wav --b-speed-rpm 24 --b-lifters 12 \\
          --b-calibrator calibrator.wav --b-calibrator-db 94
      millac compare signal.h5 lab.h5 -o out/lab --b-buzzer-hz 3000 --b-buzzer-mark-deg 90 \\
          --b-mic 1 --force
    """
    from ..analysis.stage import compare as run

    opts = {side: _options(side, per_input) for side in ("a", "b")}
    summary = run(
        a,
        b,
        output,
        force=force,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        mic=mic,
        buzzer_hz=buzzer_hz,
        options_a=opts["a"],
        options_b=opts["b"],
        n_orders=n_orders,
        search_window=search_window,
        speed_tolerance=speed_tolerance,
        figures=figures,
        figure_format=figure_format,
        allow_incomplete=allow_incomplete,
    )
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)
