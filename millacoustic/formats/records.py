"""Records read from other tools' files, and how they become stage data.

Every reader of :mod:`millacoustic.formats` returns :class:`Channel` records (one signal,
its sample rate, unit and name); :func:`hammer_from_records` turns force/pressure pairs,
one continuous record per position, into :class:`~millacoustic.schema.HammerData` by hit
detection (:mod:`millacoustic.formats.hits`); :func:`to_si` converts volts with a
sensitivity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..schema import HammerData
from .hits import HitSettings, split_hits

#: units accepted as they are for each quantity (case-insensitive)
SI_UNITS = {"force": ("n",), "pressure": ("pa",)}


@dataclass
class Channel:
    """One signal from a file."""

    name: str
    data: np.ndarray  #: (n,)
    sample_rate_hz: float
    unit: str = ""  #: as the file states it ("" if it does not)
    attrs: dict = field(default_factory=dict)


def to_si(ch: Channel, quantity: str, sensitivity_mv: float | None, where: str) -> np.ndarray:
    """The channel in N (``quantity="force"``) or Pa (``"pressure"``).

    A channel in volts (unit ``V``) needs ``sensitivity_mv`` (mV/N or mV/Pa); a channel
    without a unit is taken as SI unless a sensitivity is given.
    """
    u = ch.unit.strip().lower()
    if u in SI_UNITS[quantity] or (u == "" and sensitivity_mv is None):
        return np.asarray(ch.data, np.float64)
    if u in ("v", "volt", "volts", ""):
        if sensitivity_mv is None:
            opt = "--force-mv-per-n" if quantity == "force" else "--pressure-mv-per-pa"
            raise ParameterError(f"{where}: channel {ch.name!r} is in volts; give {opt}")
        return np.asarray(ch.data, np.float64) * 1e3 / float(sensitivity_mv)
    raise ParameterError(
        f"{where}: channel {ch.name!r} has unit {ch.unit!r}; expected "
        f"{'N' if quantity == 'force' else 'Pa'} or V (with a sensitivity)"
    )


def hammer_from_records(
    records,
    *,
    where: str,
    hits: HitSettings | None = None,
    force_mv_per_n: float | None = None,
    pressure_mv_per_pa: float | None = None,
) -> HammerData:
    """Force/pressure records, one continuous record per position, -> hits.

    Parameters
    ----------
    records : sequence of (phi_deg, force Channel, pressure Channel)
    where : str
        The file(s), for messages.
    hits : HitSettings, optional
    force_mv_per_n, pressure_mv_per_pa : float, optional
        Sensitivities for channels in volts.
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
        f = to_si(cf, "force", force_mv_per_n, where)
        p = to_si(cp, "pressure", pressure_mv_per_pa, where)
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
