"""``millac infer``."""

from __future__ import annotations

from pathlib import Path

import click

from .common import (
    CONTEXT,
    bank_opt,
    force_opt,
    main,
    mill_opt,
    output_folder_opt,
    recording_opts,
)


@main.command(context_settings=CONTEXT)
@click.argument("recording", type=click.Path(path_type=Path))
@bank_opt
@mill_opt()
@output_folder_opt("state.json, state.h5, state.png")
@click.option(
    "--library",
    type=click.Path(path_type=Path),
    default=None,
    help="Library folder (millac library): filling, toe, shoulder, power and the load profile.",
)
@recording_opts
@click.option(
    "--calibrated/--uncalibrated",
    default=None,
    help="The pressure is in true Pa, so levels count [default: the file's 'calibrated' "
    "attribute; synth files are].",
)
@force_opt
def infer(
    recording: Path,
    bank: Path,
    mill: Path,
    output: Path,
    library: Path | None,
    mill_speed_rpm: float | None,
    lifter_count: int | None,
    buzzer_hz: float | None,
    calibrated: bool | None,
    force: bool,
) -> None:
    """The state of the charge from a recording: force distribution, filling, toe, shoulder, power.

    The recording is inverted through the bank for the power of the fluctuating force
    against the lab angle; a library of simulations of the mill turns that and the other
    features of the sound into filling, toe, shoulder, power and the load profile, with
    their uncertainties (docs/infer.md).

    \b
    Examples:
      millac infer data/measured.h5 --bank out/bank.h5 --mill configs/hosseini2011.yaml \\
          -o out/infer --library out/library
      millac infer rec.wav --mill-speed-rpm 24 --lifters 12 --bank bank.h5 --mill mill.yaml -o inf
    """
    from ..inverse.infer import infer as run_infer

    doc = run_infer(
        recording,
        bank=bank,
        mill=mill,
        outdir=output,
        library=library,
        force=force,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        buzzer_hz=buzzer_hz,
        calibrated=calibrated,
    )

    def f(k):
        v, u = doc.get(k), doc.get(f"{k}_uncertainty")
        return "n/a" if v is None else (f"{v:.4g} ± {u:.2g}" if u is not None else f"{v:.4g}")

    click.echo(
        f"speed {f('speed_rpm')} rpm, filling {f('filling')}, toe {f('toe_deg')} deg, "
        f"shoulder {f('shoulder_deg')} deg, power {f('power_w')} W; "
        f"in_library: {str(doc['in_library']).lower()} -> {output}/state.json"
    )
    for w in doc.get("warnings", []):
        click.echo(f"warning: {w}", err=True)
