"""National Instruments TDMS files (LabVIEW, DIAdem, NI data acquisition), via npTDMS.

A TDMS file holds groups of channels. Each channel's sample rate comes from its NI
waveform property ``wf_increment`` (s per sample) and its unit from ``unit_string``
(``N``, ``Pa``, or ``V`` with a sensitivity).

Hammer tests (:func:`read_tdms_hammer`): one group per hit position, holding a force and a
pressure channel (selected by name, ``force`` and ``pressure`` by default), one
continuous record each with one or several hits; the position's relative angle comes
from the group property ``phi_deg`` (or ``phi_by_group``). Mill recordings
(:func:`read_tdms_channels`): channels selected by name (``group/channel`` or
``channel``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import ParameterError, SchemaError
from .records import Channel


def _require():
    try:
        import nptdms
    except ImportError:  # pragma: no cover - the formats extra is installed for tests
        raise ParameterError(
            "reading TDMS needs npTDMS: pip install 'millacoustic[formats]'"
        ) from None
    return nptdms


def _open(path: Path):
    nptdms = _require()
    if not path.exists():
        raise SchemaError(f"{path}: no such file (expected a TDMS file)")
    try:
        return nptdms.TdmsFile.read(path)
    except Exception as exc:  # npTDMS raises ValueError, KeyError, struct.error ...
        raise SchemaError(f"{path}: cannot be read as TDMS ({type(exc).__name__}: {exc})") from None


def _channel(path: Path, group, ch) -> Channel:
    props = ch.properties
    inc = props.get("wf_increment")
    if inc is None or not float(inc) > 0:
        raise SchemaError(
            f"{path}: channel {group.name}/{ch.name} has no wf_increment property "
            "(seconds per sample); write it as a waveform"
        )
    return Channel(
        f"{group.name}/{ch.name}",
        np.asarray(ch[:], np.float64),
        1.0 / float(inc),
        str(props.get("unit_string", "")),
        {k: props[k] for k in props},
    )


def list_channels(path: str | os.PathLike) -> list[str]:
    """``group/channel`` names of a TDMS file."""
    f = _open(Path(path))
    return [f"{g.name}/{c.name}" for g in f.groups() for c in g.channels()]


def read_tdms_channels(path: str | os.PathLike, names=None) -> list[Channel]:
    """Channels selected by name (``group/channel`` or a channel name unique in the file);
    all channels if ``names`` is empty."""
    p = Path(path)
    f = _open(p)
    chans = [(g, c) for g in f.groups() for c in g.channels()]
    if not names:
        return [_channel(p, g, c) for g, c in chans]
    out = []
    for n in names:
        hit = [(g, c) for g, c in chans if n in (c.name, f"{g.name}/{c.name}")]
        if len(hit) != 1:
            known = [f"{g.name}/{c.name}" for g, c in chans]
            raise ParameterError(
                f"{p}: channel {n!r} "
                + ("is in several groups; name it group/channel" if hit else "not found")
                + f"; the file has {known}"
            )
        out.append(_channel(p, *hit[0]))
    return out


def read_tdms_hammer(
    path: str | os.PathLike,
    *,
    force_channel: str = "force",
    pressure_channel: str = "pressure",
    phi_by_group: dict | None = None,
) -> list[tuple[float, Channel, Channel]]:
    """(phi_deg, force, pressure) per group holding both channels (see the module doc)."""
    p = Path(path)
    f = _open(p)
    recs = []
    for g in f.groups():
        names = [c.name for c in g.channels()]
        if force_channel not in names or pressure_channel not in names:
            continue
        if phi_by_group and g.name in phi_by_group:
            phi = float(phi_by_group[g.name])
        elif "phi_deg" in g.properties:
            phi = float(g.properties["phi_deg"])
        else:
            raise ParameterError(
                f"{p}: group {g.name!r} has no phi_deg property; give --group-phi {g.name}=ANGLE"
            )
        recs.append((phi, _channel(p, g, g[force_channel]), _channel(p, g, g[pressure_channel])))
    if not recs:
        raise ParameterError(
            f"{p}: no group holds channels {force_channel!r} and {pressure_channel!r}; "
            f"the file has {list_channels(p)} (choose with --force-channel, --pressure-channel)"
        )
    return recs
