"""Readers of other tools' files, into the stage layouts of docs/schema.md.

One module per format:

=================  =========================================  ==========================
kind               reads                                      writes
=================  =========================================  ==========================
``lammps``         LAMMPS / LIGGGHTS ``dump custom`` text     sim.h5
``uff``            UFF58 time records of hammer + response    hammer.h5
``uff-frf``        UFF58 FRFs (pressure / force)              bank.h5
``tdms-hammer``    NI TDMS: force, pressure per group         hammer.h5
``tdms-recording`` NI TDMS: microphone channels               a recording (signal layout)
``mat-hammer``     MATLAB .mat: force, pressure, phi_deg      hammer.h5
``mat-recording``  MATLAB .mat: microphone variables          a recording (signal layout)
=================  =========================================  ==========================

Hammer tests are continuous records, one per position, with one or several hits each,
found by :mod:`millacoustic.formats.hits` and gated by fit-tf as any hit. Where a stage
takes an input file, the reader is picked by its suffix (:func:`load_hammer`,
:func:`load_recording_channels`): fit-tf takes ``.uff``/``.unv``, ``.tdms`` and ``.mat``
hammer tests with the default channel names, compare ``.tdms`` and ``.mat`` recordings.
docs/formats.md gives the layouts each reader expects.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import ParameterError
from ..schema import HammerData
from .hits import HitSettings
from .records import Channel, hammer_from_records, to_si

KINDS = {
    "lammps": "LAMMPS/LIGGGHTS dump custom (text, .gz) -> sim.h5",
    "uff": "UFF58 time records of hammer force and pressure -> hammer.h5",
    "uff-frf": "UFF58 FRFs (Pa/N) -> bank.h5 (inverse FFT inside the valid band)",
    "tdms-hammer": "NI TDMS, a force and a pressure channel per group -> hammer.h5",
    "tdms-recording": "NI TDMS microphone channels -> recording (signal layout)",
    "mat-hammer": "MATLAB .mat force, pressure, phi_deg -> hammer.h5",
    "mat-recording": "MATLAB .mat microphone variables -> recording (signal layout)",
}
#: suffixes a stage accepts for a hammer test, and for a recording
HAMMER_SUFFIXES = (".uff", ".unv", ".tdms", ".mat")
RECORDING_SUFFIXES = (".tdms", ".mat")
#: how a microphone's sensitivity is given (compare reads recordings in Pa only)
MIC_OPTION = "--mic-mv-per-pa (of millac import tdms-recording / mat-recording)"

__all__ = [
    "HAMMER_SUFFIXES",
    "KINDS",
    "RECORDING_SUFFIXES",
    "Channel",
    "HitSettings",
    "load_hammer",
    "load_recording_channels",
]


def load_hammer(
    path: str | os.PathLike,
    *,
    force_channel: str | None = None,
    pressure_channel: str | None = None,
    phi_map: dict | None = None,
    hits: HitSettings | None = None,
    force_mv_per_n: float | None = None,
    pressure_mv_per_pa: float | None = None,
    sample_rate_hz: float | None = None,
    response_node: int | None = None,
) -> HammerData:
    """A hammer test from a ``.uff``/``.unv``, ``.tdms`` or ``.mat`` file, by its suffix.

    ``phi_map`` maps UFF nodes (int) or TDMS groups (str) to phi (deg); ``response_node``
    picks the microphone of a UFF file with several. A TDMS channel without a unit is
    taken as N or Pa with a warning; ``.mat`` variables are N and Pa, or volts when a
    sensitivity is given.
    """
    p = Path(path)
    suf = p.suffix.lower()
    unitless = "si"
    if response_node is not None and suf not in (".uff", ".unv"):
        raise ParameterError(
            f"{p}: --response-node picks a UFF microphone; a {suf} file's channels are "
            "chosen with --pressure-channel"
        )
    if suf in (".uff", ".unv"):
        from .uff import read_uff_hammer

        recs = read_uff_hammer(p, phi_by_node=phi_map, response_node=response_node)
    elif suf == ".tdms":
        from .tdms import read_tdms_hammer

        recs = read_tdms_hammer(
            p,
            force_channel=force_channel or "force",
            pressure_channel=pressure_channel or "pressure",
            phi_by_group=phi_map,
        )
        unitless = "warn"
    elif suf == ".mat":
        from .matlab import read_mat_hammer

        recs = read_mat_hammer(
            p,
            force_var=force_channel or "force",
            pressure_var=pressure_channel or "pressure",
            fs=sample_rate_hz,
        )
    else:
        raise ParameterError(
            f"{p}: suffix {suf!r} is not a hammer-test format; expected one of "
            f"{list(HAMMER_SUFFIXES)}"
        )
    return hammer_from_records(
        recs,
        where=str(p),
        hits=hits,
        force_mv_per_n=force_mv_per_n,
        pressure_mv_per_pa=pressure_mv_per_pa,
        unitless=unitless,
    )


def load_recording_channels(
    path: str | os.PathLike,
    channels=(),
    *,
    sample_rate_hz: float | None = None,
    mic_mv_per_pa=(),
) -> list[Channel]:
    """Microphone channels (Pa) of a ``.tdms`` or ``.mat`` recording, selected by name
    (all channels if none is named), by the file's suffix.

    ``mic_mv_per_pa`` (mV/Pa): one sensitivity for every channel, or one per channel, for
    channels in volts (a ``.mat`` variable is in Pa unless a sensitivity is given; a TDMS
    channel without a unit is taken as Pa with a warning).
    """
    p = Path(path)
    suf = p.suffix.lower()
    if suf == ".tdms":
        from .tdms import read_tdms_channels

        out = read_tdms_channels(p, list(channels))
        unitless = "warn"
    elif suf == ".mat":
        from .matlab import read_mat_channels

        out = read_mat_channels(p, list(channels), fs=sample_rate_hz)
        for c in out:
            c.unit = ""
        unitless = "si"
    else:
        raise ParameterError(
            f"{p}: suffix {suf!r} is not a recording format here; expected one of "
            f"{list(RECORDING_SUFFIXES)}"
        )
    rates = {c.sample_rate_hz for c in out}
    if len(rates) > 1:
        raise ParameterError(f"{p}: the channels have different sample rates {sorted(rates)}")
    n = {c.data.size for c in out}
    if len(n) > 1:
        raise ParameterError(f"{p}: the channels have different lengths {sorted(n)}")
    sens = [float(x) for x in mic_mv_per_pa]
    if len(sens) not in (0, 1, len(out)):
        raise ParameterError(
            f"{p}: {len(sens)} --mic-mv-per-pa for {len(out)} channels "
            f"({[c.name for c in out]}); give one for all or one per channel"
        )
    for k, c in enumerate(out):
        s = sens[k] if len(sens) == len(out) else (sens[0] if sens else None)
        c.data = to_si(c, "pressure", s, str(p), unitless=unitless, option=MIC_OPTION)
        c.unit = "Pa"
    return out
