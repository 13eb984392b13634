"""Hit detection in continuous hammer records: one long record per position -> hits.

A data-acquisition system left running while the shell is struck several times at one
position gives one long force and pressure record. Each hit starts where the force first
rises above ``trigger_snr`` times its noise (robust MAD of the whole record, after the
median is removed); a hit's window begins ``pretrigger_s`` before that and lasts
``hit_length_s``. A rise within the window of the previous hit belongs to it (a double
hit: kept inside the window so that the gate rejects it, as for any other hit). The
windows then go through fit-tf's gate (:mod:`millacoustic.tf.gating`) exactly as hits
recorded one per file.

``hit_length_s`` by default is the shortest spacing between consecutive triggers minus
the pre-trigger and a guard of 10 %, at most :data:`MAX_HIT_S`; a window that would run
past the record's end is dropped (logged).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..tf.gating import MAD_SIGMA

log = logging.getLogger("millac")

#: longest automatic hit window (s)
MAX_HIT_S = 2.0
#: default pre-trigger (s): the gate wants at least 32 samples of it plus its 1 ms margin
PRETRIGGER_S = 0.02


@dataclass(frozen=True)
class HitSettings:
    """How hits are found in a continuous record."""

    trigger_snr: float = 20.0  #: trigger level / force noise
    pretrigger_s: float = PRETRIGGER_S
    hit_length_s: float | None = None  #: None: from the spacing of the hits


def trigger_samples(force: np.ndarray, fs: float, settings: HitSettings) -> np.ndarray:
    """Sample indices where hits start (the force crosses the trigger level upwards).

    Crossings closer than the hit window (or, before the window is known, than half the
    pre-trigger plus 5 ms) to a previous trigger belong to that hit.
    """
    f = np.asarray(force, np.float64)
    f = f - np.median(f)
    noise = MAD_SIGMA * float(np.median(np.abs(f)))
    peak = float(np.max(f)) if f.size else 0.0
    level = settings.trigger_snr * max(noise, 1e-12 * max(peak, 1e-300))
    above = f > level
    rises = np.flatnonzero(above[1:] & ~above[:-1]) + 1
    if above.size and above[0]:
        rises = np.concatenate([[0], rises])
    hold = settings.hit_length_s or (settings.pretrigger_s / 2 + 5e-3)
    hold_n = max(1, int(round(hold * fs)))
    out: list[int] = []
    for r in rises.tolist():
        if not out or r - out[-1] >= hold_n:
            out.append(r)
    return np.asarray(out, dtype=np.int64)


def split_hits(
    force: np.ndarray,
    pressure: np.ndarray,
    fs: float,
    settings: HitSettings | None = None,
    *,
    where: str = "record",
) -> tuple[np.ndarray, np.ndarray]:
    """Cut a continuous record into hit windows.

    Parameters
    ----------
    force, pressure : ndarray, (n,)
        Simultaneous force (N) and pressure (Pa).
    fs : float
        Sample rate (Hz).
    settings : HitSettings, optional
    where : str
        Names the record in errors and messages.

    Returns
    -------
    force_n, pressure_pa : ndarray, (n_hits, n_window)

    Raises
    ------
    ParameterError
        No hit found, or windows too short for the gate (under 256 samples).
    """
    s = settings or HitSettings()
    f = np.asarray(force, np.float64)
    p = np.asarray(pressure, np.float64)
    if f.shape != p.shape or f.ndim != 1:
        raise ParameterError(
            f"{where}: force {f.shape} and pressure {p.shape} must be equal 1-D records"
        )
    starts = trigger_samples(f, fs, s)
    if starts.size == 0:
        raise ParameterError(
            f"{where}: no hit found (no force above {s.trigger_snr:g} x its noise)"
        )
    pre = int(round(s.pretrigger_s * fs))
    if s.hit_length_s is not None:
        n_win = int(round(s.hit_length_s * fs))
    else:
        gaps = np.diff(starts)
        n_win = int(0.9 * gaps.min()) if gaps.size else f.size - starts[0] + pre
        n_win = min(n_win, int(MAX_HIT_S * fs))
    if n_win < 256:
        raise ParameterError(
            f"{where}: hit windows of {n_win} samples are too short (hits "
            f"{np.diff(starts).min() / fs:.3g} s apart?); give a longer hit length or "
            "space the hits further"
        )
    F, P = [], []
    for k0 in starts:
        a = k0 - pre
        b = a + n_win
        if a < 0 or b > f.size:
            log.warning(
                "%s: hit at %.4g s dropped: its window runs past the record", where, k0 / fs
            )
            continue
        F.append(f[a:b])
        P.append(p[a:b])
    if not F:
        raise ParameterError(f"{where}: every hit's window runs past the record's ends")
    return np.stack(F), np.stack(P)
