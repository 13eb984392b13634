"""National Instruments TDMS files (LabVIEW, DIAdem, NI data acquisition), via npTDMS.

A TDMS file holds groups of channels. Each channel's sample rate comes from its NI
waveform property ``wf_increment`` (s per sample) and its unit from ``unit_string``
(``N``, ``Pa``, their long names ``Newtons``, ``Pascals``, or ``V`` with a sensitivity;
a channel without a unit is taken as N or Pa with a warning). npTDMS's warnings (a
truncated file) are logged once, with the file's name.

Hammer tests (:func:`read_tdms_hammer`): one group per hit position, holding a force and a
pressure channel (selected by name, ``force`` and ``pressure`` by default), one
continuous record each with one or several hits; the position's relative angle comes
from the group property ``phi_deg`` (or ``phi_by_group``). Mill recordings
(:func:`read_tdms_channels`): channels selected by name (``group/channel`` or
``channel``).
"""

from __future__ import annotations

import contextlib
import logging
import os
from pathlib import Path

import numpy as np

from ..errors import ParameterError, SchemaError
from .records import Channel

log = logging.getLogger("millac")


def _require():
    try:
        import nptdms
    except ImportError:  # pragma: no cover - the formats extra is installed for tests
        raise ParameterError(
            "reading TDMS needs npTDMS: pip install 'millacoustic[formats]'"
        ) from None
    return nptdms


class _Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record):
        self.messages.append(record.getMessage())


@contextlib.contextmanager
def _nptdms_warnings(path: Path):
    """npTDMS's warnings, once, through millac's log with the file's name: npTDMS gives
    each of its loggers its own console handler and lets them propagate too, so that
    every warning would print twice (once in npTDMS's format, once in ours)."""
    from nptdms.log import log_manager

    loggers = list(log_manager.loggers.values())
    saved = [(lg, list(lg.handlers), lg.propagate) for lg in loggers]
    grab = _Collect()
    for lg in loggers:
        for h in list(lg.handlers):
            lg.removeHandler(h)
        lg.addHandler(grab)
        lg.propagate = False
    try:
        yield
    finally:
        for lg, handlers, prop in saved:
            lg.removeHandler(grab)
            for h in handlers:
                lg.addHandler(h)
            lg.propagate = prop
        for m in dict.fromkeys(grab.messages):
            log.warning("%s: npTDMS: %s (a truncated or damaged file?)", path, m)


def _open(path: Path):
    nptdms = _require()
    if not path.exists():
        raise SchemaError(f"{path}: no such file (expected a TDMS file)")
    if path.stat().st_size == 0:
        raise SchemaError(f"{path}: is empty (expected a TDMS file)")
    try:
        with _nptdms_warnings(path):
            f = nptdms.TdmsFile.read(path)
    except Exception as exc:  # npTDMS raises ValueError, KeyError, struct.error ...
        raise SchemaError(
            f"{path}: is not a TDMS file or is damaged ({type(exc).__name__}: {exc})"
        ) from None
    if not any(True for g in f.groups() for _ in g.channels()):
        raise SchemaError(f"{path}: holds no channel (an empty TDMS file?)")
    return f


def _channel(path: Path, group, ch) -> Channel:
    props = ch.properties
    inc = props.get("wf_increment")
    if inc is None or not float(inc) > 0:
        raise SchemaError(
            f"{path}: channel {group.name}/{ch.name} has no wf_increment property "
            "(seconds per sample); write it as a waveform"
        )
    raw = np.asarray(ch[:])
    if raw.dtype.kind not in "fiub":  # text, timestamps, complex: not a signal of samples
        raise ParameterError(
            f"{path}: channel {group.name}/{ch.name} holds {raw.dtype} values, not real "
            "samples; choose a signal channel (the file has "
            f"{[f'{g.name}/{c.name}' for g in [group] for c in g.channels()]} in this group)"
        )
    if raw.dtype.kind in "iub" and raw.size and np.all((raw == 0) | (raw == 1)):
        raise ParameterError(
            f"{path}: channel {group.name}/{ch.name} holds only 0 and 1 ({raw.dtype}): a "
            "digital line, not a force or pressure signal; choose an analog channel"
        )
    return Channel(
        f"{group.name}/{ch.name}",
        raw.astype(np.float64),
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
                f"{p}: group {g.name!r} has no phi_deg property; give --phi {g.name}=DEG"
            )
        recs.append((phi, _channel(p, g, g[force_channel]), _channel(p, g, g[pressure_channel])))
    if not recs:
        raise ParameterError(
            f"{p}: no group holds channels {force_channel!r} and {pressure_channel!r}; "
            f"the file has {list_channels(p)} (choose with --force-channel, --pressure-channel)"
        )
    return recs
