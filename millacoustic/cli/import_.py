"""``millac import``."""

from __future__ import annotations

from pathlib import Path

import click

from ..config import Output
from .common import CONTEXT, _echo_summary, force_opt, log, main, output_opt


def _kinds_help() -> str:
    from ..formats import KINDS

    return "\n".join(f"  {k:<15} {v}" for k, v in KINDS.items())


def _phi_map(items: tuple[str, ...]) -> dict | None:
    out: dict = {}
    for it in items:
        key, sep, val = it.partition("=")
        if not sep:
            raise click.BadParameter(f"{it!r}: expected KEY=DEG (a UFF node or TDMS group)")
        try:
            out[int(key) if key.strip().lstrip("-").isdigit() else key] = float(val)
        except ValueError:
            raise click.BadParameter(f"{it!r}: {val!r} is not an angle in degrees") from None
    return out or None


KIND_CHOICE = click.Choice(
    ["lammps", "uff", "uff-frf", "tdms-hammer", "tdms-recording", "mat-hammer", "mat-recording"]
)


@main.command("import", context_settings=CONTEXT)
@click.argument("kind", type=KIND_CHOICE)
@click.argument("inputs", nargs=-1, required=True, type=click.Path(path_type=Path))
@output_opt
@click.option("--mill-speed-rpm", type=float, default=None, help="lammps, recordings: mill speed.")
@click.option("--mill-diameter-m", type=float, default=None, help="lammps: inner shell diameter.")
@click.option("--lifters", type=int, default=None, help="lammps, recordings: lifter count.")
@click.option(
    "--axis",
    default="z",
    show_default=True,
    help="lammps: the mill's axis (x, y, z; '-z' for a drum turning clockwise about +z).",
)
@click.option("--up", default=None, help="lammps: the direction against gravity [y, or z].")
@click.option(
    "--center-m",
    type=float,
    nargs=2,
    default=(0.0, 0.0),
    show_default=True,
    help="lammps: the axis position in the two other coordinates.",
)
@click.option(
    "--dt-s", type=float, default=None, help="lammps: the time step (if the dump has no TIME)."
)
@click.option(
    "--shell-bins",
    type=int,
    default=Output.shell_bins,
    show_default=True,
    help="lammps: theta bins (as output.shell_bins).",
)
@click.option(
    "--wall-fix",
    default=None,
    help="lammps: ID of the shell's wall fix, where the dump holds several [the only one].",
)
@click.option(
    "--snapshot-every", type=int, default=1, show_default=True, help="lammps: frames per snapshot."
)
@click.option("--force-channel", default=None, help="Hammer: force channel / variable [force].")
@click.option(
    "--pressure-channel", default=None, help="Hammer: pressure channel / variable [pressure]."
)
@click.option(
    "--phi",
    "phi",
    multiple=True,
    help="Hammer, FRF: KEY=DEG, the angle of a UFF hit node or TDMS group (repeatable).",
)
@click.option(
    "--pretrigger-s", type=float, default=0.02, show_default=True, help="Hammer: pre-trigger."
)
@click.option(
    "--hit-length-s", type=float, default=None, help="Hammer: hit window [from the hit spacing]."
)
@click.option(
    "--force-mv-per-n", type=float, default=None, help="Hammer: force sensitivity (volt data)."
)
@click.option(
    "--pressure-mv-per-pa", type=float, default=None, help="Hammer: mic sensitivity (volt data)."
)
@click.option(
    "--mic-mv-per-pa",
    type=float,
    multiple=True,
    help="Recordings: mic sensitivity for volt data (one for all, or one per --channel).",
)
@click.option(
    "--response-node",
    type=int,
    default=None,
    help="uff, uff-frf: the microphone's node where the file holds several.",
)
@click.option("--sample-rate-hz", type=float, default=None, help=".mat: sample rate [variable fs].")
@click.option(
    "--band-hz", type=float, nargs=2, default=None, help="uff-frf: valid band [the FRFs' band]."
)
@click.option(
    "--channel", "channels", multiple=True, help="Recordings: microphone channel (repeatable)."
)
@click.option(
    "--mic-theta-deg",
    type=float,
    multiple=True,
    help="Recordings: mill-frame mic angle per channel.",
)
@force_opt
@click.pass_context
def import_(ctx, kind: str, inputs, output: Path, phi, force: bool, **opts) -> None:
    """Another tool's files -> a stage file (sim.h5, hammer.h5, bank.h5, a recording).

    \b
    KIND is one of:
    {kinds}

    Layouts each reader expects, and LAMMPS and LIGGGHTS inputs that write what `lammps` needs:
    docs/formats.md.

    \b
    Examples:
      millac import lammps drum.dump.gz -o sim.h5 --mill-speed-rpm 30 --mill-diameter-m 0.2 --axis -z --dt-s 1e-5
      millac import lammps dump*.liggghts -o sim.h5 --mill-speed-rpm 30 --mill-diameter-m 0.2 --dt-s 1e-5 --wall-fix shell
      millac import uff hammer.uff -o hammer.h5 --phi 1=0 --phi 2=15
      millac import uff-frf frf.uff -o bank.h5 --band-hz 50 5000
      millac import tdms-hammer hammer.tdms -o hammer.h5 --force-channel Force --pressure-channel Mic
      millac import mat-recording mill.mat -o rec.h5 --channel mic1 --mill-speed-rpm 24 --lifters 12
      millac import tdms-recording mill.tdms -o rec.h5 --channel mic1 --mic-mv-per-pa 50 --mill-speed-rpm 24 --lifters 12
    """
    from ..formats.convert import import_file

    summary = import_file(kind, list(inputs), output, force=force, phi_map=_phi_map(phi), **opts)
    log.info("wrote %s", output)
    _echo_summary(summary, ctx)


import_.help = import_.help.replace("{kinds}", _kinds_help().replace("\n", "\n    "))
