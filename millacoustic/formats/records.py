"""Records read from other tools' files, and how they become stage data.

Every reader of :mod:`millacoustic.formats` returns :class:`Channel` records (one signal,
its sample rate, unit and name); :func:`hammer_from_records` turns force/pressure pairs,
one continuous record per position, into :class:`~millacoustic.schema.HammerData` by hit
detection (:mod:`millacoustic.formats.hits`); :func:`to_si` converts volts with a
sensitivity.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..schema import HammerData
from .hits import HitSettings, split_hits

log = logging.getLogger("millac")

#: units of each quantity and their factor to SI (N, Pa, V), matched case-insensitively
UNITS = {
    "force": {"n": 1.0, "newton": 1.0, "newtons": 1.0, "kn": 1e3, "lbf": 4.4482216152605},
    "pressure": {"pa": 1.0, "pascal": 1.0, "pascals": 1.0, "kpa": 1e3, "hpa": 1e2, "mbar": 1e2},
    "volt": {"v": 1.0, "volt": 1.0, "volts": 1.0, "mv": 1e-3},
}
SI_NAME = {"force": "N", "pressure": "Pa"}
SENSITIVITY_OPTION = {"force": "--force-mv-per-n", "pressure": "--pressure-mv-per-pa"}
#: what a channel without a unit is taken as: SI ("si"), SI with a warning ("warn"), or
#: refused ("refuse")
UNITLESS = ("si", "warn", "refuse")


def normalise_unit(unit: str) -> str:
    """A unit label as the readers compare it: stripped, lower case, "" for none/NONE."""
    u = str(unit).strip().lower()
    return "" if u in ("none", "-", "") else u


@dataclass
class Channel:
    """One signal from a file."""

    name: str
    data: np.ndarray  #: (n,)
    sample_rate_hz: float
    unit: str = ""  #: as the file states it ("" if it does not)
    attrs: dict = field(default_factory=dict)


def to_si(
    ch: Channel,
    quantity: str,
    sensitivity_mv: float | None,
    where: str,
    *,
    unitless: str = "si",
    option: str | None = None,
) -> np.ndarray:
    """The channel in N (``quantity="force"``) or Pa (``"pressure"``).

    Parameters
    ----------
    ch : Channel
    quantity : {"force", "pressure"}
    sensitivity_mv : float, optional
        mV/N or mV/Pa, for a channel in volts (``V``, ``mV``, ``volts``); a channel without
        a unit is taken as volts when it is given.
    where : str
        The file, for messages.
    unitless : {"si", "warn", "refuse"}
        A channel without a unit and without a sensitivity: taken as SI, taken as SI with
        a logged warning, or refused.
    option : str, optional
        The sensitivity's option name, for messages [by the quantity].

    Raises
    ------
    ParameterError
        An unknown unit, volts without a sensitivity, a sensitivity for a channel in N or
        Pa, a sensitivity that is not positive.
    """
    opt = option or SENSITIVITY_OPTION[quantity]
    si = SI_NAME[quantity]
    u = normalise_unit(ch.unit)
    x = np.asarray(ch.data, np.float64)
    if sensitivity_mv is not None and not (np.isfinite(sensitivity_mv) and sensitivity_mv > 0):
        raise ParameterError(f"{opt}={sensitivity_mv} must be a positive sensitivity (mV/{si})")
    if u in UNITS[quantity]:
        if sensitivity_mv is not None:
            raise ParameterError(
                f"{where}: channel {ch.name!r} is in {ch.unit!r} already; {opt} is for a "
                "channel in volts: leave it out"
            )
        return x * UNITS[quantity][u]
    if u in UNITS["volt"] or (u == "" and sensitivity_mv is not None):
        if sensitivity_mv is None:
            raise ParameterError(
                f"{where}: channel {ch.name!r} is in {ch.unit!r}; give its sensitivity "
                f"with {opt} (mV/{si})"
            )
        return x * UNITS["volt"].get(u, 1.0) * 1e3 / float(sensitivity_mv)
    if u == "":
        if unitless == "refuse":
            raise ParameterError(
                f"{where}: channel {ch.name!r} has no unit; expected {si} (or volts with {opt})"
            )
        if unitless == "warn":
            log.warning(
                "%s: channel %r has no unit; taken as %s (give it a unit, or %s for volts)",
                where,
                ch.name,
                si,
                opt,
            )
        return x
    known = sorted(UNITS[quantity]) + sorted(UNITS["volt"])
    raise ParameterError(
        f"{where}: channel {ch.name!r} has unit {ch.unit!r}; expected {si} or one of "
        f"{known} (volts with {opt})"
    )


def hammer_from_records(
    records,
    *,
    where: str,
    hits: HitSettings | None = None,
    force_mv_per_n: float | None = None,
    pressure_mv_per_pa: float | None = None,
    unitless: str = "si",
) -> HammerData:
    """Force/pressure records, one continuous record per position, -> hits.

    Parameters
    ----------
    records : sequence of (phi_deg, force Channel, pressure Channel)
    where : str
        The file(s), for messages.
    hits : HitSettings, optional
    force_mv_per_n, pressure_mv_per_pa : float, optional
        Sensitivities for channels in volts (or without a unit).
    unitless : {"si", "warn", "refuse"}
        A channel without a unit: see :func:`to_si`.
    """
    F, P, phi, fs_all, counts = [], [], [], [], []
    for ph, cf, cp in records:
        name = f"{where}: {cf.name}/{cp.name}"
        if cf.sample_rate_hz != cp.sample_rate_hz:
            raise ParameterError(
                f"{name}: force at {cf.sample_rate_hz:g} Hz, pressure at {cp.sample_rate_hz:g} Hz"
            )
        if not (0 <= ph < 360):
            raise ParameterError(f"{name}: phi_deg={ph} is outside [0, 360)")
        f = to_si(cf, "force", force_mv_per_n, where, unitless=unitless)
        p = to_si(cp, "pressure", pressure_mv_per_pa, where, unitless=unitless)
        if f.shape != p.shape:
            raise ParameterError(f"{name}: force has {f.size} samples, pressure {p.size}")
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(p))):
            raise ParameterError(f"{name}: holds NaN or infinite samples")
        hf, hp = split_hits(f, p, cf.sample_rate_hz, hits, where=name)
        F.append(hf)
        P.append(hp)
        phi += [float(ph)] * hf.shape[0]
        fs_all.append(cf.sample_rate_hz)
        counts.append(hf.shape[0])
    if not F:
        raise ParameterError(f"{where}: no force/pressure records found")
    if max(fs_all) - min(fs_all) > 1e-9 * max(fs_all):
        raise ParameterError(f"{where}: records at different sample rates {sorted(set(fs_all))}")
    n = min(x.shape[1] for x in F)
    if any(x.shape[1] != n for x in F):
        # windows of one length per record; pad the shorter positions' with their offsets
        from ..tf.manifest import pad_records

        fl = [row for x in F for row in x]
        pl = [row for x in P for row in x]
        force, pres = pad_records(where, fl, pl, [where] * len(fl))
    else:
        force, pres = np.concatenate(F), np.concatenate(P)
    return HammerData(
        force,
        pres,
        np.asarray(phi),
        float(fs_all[0]),
        where,
        {"source": where, "hits_per_record": counts},
    )
