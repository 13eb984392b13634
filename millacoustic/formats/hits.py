"""Hit detection in continuous hammer records: one long record per position -> hits.

A data-acquisition system left running while the shell is struck several times at one
position gives one long force and pressure record. Hits are found on the force:

* **Local baseline.** The force's baseline is the median of blocks of ``baseline_s``
  (50 ms: many times a hammer pulse of 0.15-1 ms, short against a sensor's or an
  amplifier's drift), interpolated linearly between the blocks' centres. The noise is the
  robust MAD of the force minus that baseline, so a slow drift neither raises the trigger
  level nor crosses it. The windows hold the force minus its baseline.
* **Polarity.** A hammer's force on the shell is compressive, positive. With
  ``polarity="auto"`` a record whose largest excursion from the baseline is negative is
  taken as a hammer of negative polarity (a sensor wired or scaled with the other sign):
  its force is negated, with a warning. ``"positive"`` / ``"negative"`` force the choice.
* **Triggers.** A hit starts where the force first rises above ``trigger_snr`` times its
  noise; its window begins ``pretrigger_s`` before that. A rise within the hold of the
  previous hit belongs to it (a double hit: kept inside the window so that the gate
  rejects it, as for any other hit).
* **Windows per hit.** The window length is ``hit_length_s``, by default 90 % of the
  *median* spacing of the triggers (one close pair does not shorten the other hits'
  windows), at most :data:`MAX_HIT_S`. A hit with less room (the next hit, or the
  record's end, comes sooner) keeps what room it has when its pressure has died down
  by then (the tail's RMS under ``TAIL_RING_RATIO`` times the pre-trigger's, as for
  padded records in :mod:`millacoustic.tf.manifest`), padded with zero force and its
  pre-trigger pressure; else it is dropped with a warning that says why.

The windows then go through fit-tf's gate (:mod:`millacoustic.tf.gating`) exactly as hits
recorded one per file.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..tf.gating import MAD_SIGMA
from ..tf.manifest import MIN_RECORD_SAMPLES, TAIL_FRACTION, TAIL_RING_RATIO

log = logging.getLogger("millac")

#: longest automatic hit window (s)
MAX_HIT_S = 2.0
#: default pre-trigger (s): the gate wants at least 32 samples of it plus its 1 ms margin
PRETRIGGER_S = 0.02
#: block length of the force's local baseline (s)
BASELINE_S = 0.05
#: the window's guard against the next hit: this fraction of the spacing
GAP_FRACTION = 0.9
POLARITIES = ("auto", "positive", "negative")


@dataclass(frozen=True)
class HitSettings:
    """How hits are found in a continuous record."""

    trigger_snr: float = 20.0  #: trigger level / force noise
    pretrigger_s: float = PRETRIGGER_S
    hit_length_s: float | None = None  #: None: from the spacing of the hits
    baseline_s: float = BASELINE_S  #: block of the local baseline (s)
    polarity: str = "auto"  #: one of :data:`POLARITIES`


def local_baseline(x: np.ndarray, n_block: int) -> np.ndarray:
    """Median of blocks of ``n_block`` samples, linear between (and beyond) their centres.

    Parameters
    ----------
    x : ndarray, (n,)
    n_block : int
        Block length (samples); a record shorter than two blocks has its median.

    Returns
    -------
    ndarray, (n,)
    """
    x = np.asarray(x, np.float64)
    nb = x.size // max(1, int(n_block))
    if nb < 2:
        return np.full(x.size, float(np.median(x)) if x.size else 0.0)
    edges = np.linspace(0, x.size, nb + 1).astype(np.int64)
    med = np.array([np.median(x[a:b]) for a, b in zip(edges[:-1], edges[1:], strict=True)])
    c = 0.5 * (edges[:-1] + edges[1:] - 1)
    t = np.arange(x.size, dtype=np.float64)
    base = np.interp(t, c, med)
    # linear beyond the first and last centres (np.interp holds the end values flat)
    lo, hi = t < c[0], t > c[-1]
    base[lo] = med[0] + (t[lo] - c[0]) * (med[1] - med[0]) / (c[1] - c[0])
    base[hi] = med[-1] + (t[hi] - c[-1]) * (med[-1] - med[-2]) / (c[-1] - c[-2])
    return base


def detrended_force(
    force: np.ndarray, fs: float, settings: HitSettings, *, where: str = "record"
) -> tuple[np.ndarray, float, int]:
    """The force minus its local baseline, with the sign of a positive hammer.

    Returns
    -------
    force : ndarray, (n,)
        Force minus baseline (N), negated for a hammer of negative polarity.
    noise : float
        Robust standard deviation of it (N).
    sign : int
        +1, or -1 where the record was negated.
    """
    if settings.polarity not in POLARITIES:
        raise ParameterError(f"polarity={settings.polarity!r} must be one of {POLARITIES}")
    f = np.asarray(force, np.float64)
    f = f - local_baseline(f, max(1, int(round(settings.baseline_s * fs))))
    noise = MAD_SIGMA * float(np.median(np.abs(f))) if f.size else 0.0
    pos = float(np.max(f)) if f.size else 0.0
    neg = float(-np.min(f)) if f.size else 0.0
    sign = 1
    if settings.polarity == "negative":
        sign = -1
    elif settings.polarity == "auto" and neg > pos and neg > settings.trigger_snr * noise:
        sign = -1
        log.warning(
            "%s: the force's largest excursion is negative (%.4g N against %.4g N): taken "
            "as a hammer of negative polarity and negated (a compressive force is positive)",
            where,
            -neg,
            pos,
        )
    return sign * f, noise, sign


def trigger_samples(
    force: np.ndarray, fs: float, settings: HitSettings, *, noise: float | None = None
) -> np.ndarray:
    """Sample indices where hits start (the force crosses the trigger level upwards).

    ``force`` is taken as it is when ``noise`` is given (a force from
    :func:`detrended_force`); else it is detrended first. Crossings closer than the hit
    window (or, before the window is known, than half the pre-trigger plus 5 ms) to a
    previous trigger belong to that hit.
    """
    if noise is None:
        f, noise, _ = detrended_force(force, fs, settings)
    else:
        f = np.asarray(force, np.float64)
    peak = float(np.max(np.abs(f))) if f.size else 0.0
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


def _rings(p: np.ndarray, n_pre: int) -> tuple[bool, float]:
    """Whether a window's pressure still rings at its end; and tail RMS / pre-trigger RMS."""
    n_pre = max(16, n_pre)
    m = max(16, int(TAIL_FRACTION * p.size))
    if p.size < n_pre + m:
        return True, float("inf")
    head = p[:n_pre] - np.median(p[:n_pre])
    tail = p[-m:] - np.median(p[:n_pre])
    noise = float(np.sqrt(np.mean(head**2)))
    ring = float(np.sqrt(np.mean(tail**2)))
    ratio = ring / max(noise, 1e-300)
    return ratio > TAIL_RING_RATIO, ratio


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
        The force minus its local baseline (positive pulses), the pressure as recorded.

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
    f, noise, _ = detrended_force(f, fs, s, where=where)
    starts = trigger_samples(f, fs, s, noise=noise)
    if starts.size == 0:
        hint = ""
        if f.size and -float(np.min(f)) > s.trigger_snr * noise:
            hint = (
                f"; the force dips to {float(np.min(f)):.4g} N: a hammer of negative "
                "polarity? leave the polarity on auto, or negate the force"
            )
        raise ParameterError(
            f"{where}: no hit found (no force above {s.trigger_snr:g} x its noise "
            f"{noise:.3g} N; largest {float(np.max(f)) if f.size else 0.0:.4g} N){hint}"
        )
    pre = int(round(s.pretrigger_s * fs))
    gaps = np.diff(starts)
    if s.hit_length_s is not None:
        n_win = int(round(s.hit_length_s * fs))
    elif gaps.size:
        n_win = min(int(GAP_FRACTION * np.median(gaps)), int(MAX_HIT_S * fs))
    else:
        n_win = min(f.size - starts[0] + pre, int(MAX_HIT_S * fs))
    if n_win < MIN_RECORD_SAMPLES:
        raise ParameterError(
            f"{where}: hit windows of {n_win} samples are too short (hits "
            f"{np.median(gaps) / fs if gaps.size else 0.0:.3g} s apart?); give a longer hit "
            "length or space the hits further"
        )
    F, P = [], []
    n_pre = pre - int(round(1e-3 * fs))  # the gate's pre-trigger, before its 1 ms margin
    for k, k0 in enumerate(starts.tolist()):
        a = k0 - pre
        at = f"{where}: hit at {k0 / fs:.4g} s"
        if a < 0:
            log.warning("%s dropped: it starts within the pre-trigger of the record", at)
            continue
        room = f.size - a
        cut = "the record's end"
        if k + 1 < starts.size:
            nxt = int(GAP_FRACTION * (starts[k + 1] - k0))
            if nxt < room:
                room, cut = nxt, f"the next hit at {starts[k + 1] / fs:.4g} s"
        b = a + min(n_win, room)
        fw, pw = f[a:b], p[a:b]
        if b - a < n_win:
            rings, ratio = _rings(pw, n_pre)
            if b - a < MIN_RECORD_SAMPLES or rings:
                log.warning(
                    "%s dropped: %s comes %.4g s after it and its pressure still rings "
                    "(tail RMS %.3g x the pre-trigger's; at most %g to keep a shorter window)",
                    at,
                    cut,
                    (b - a - pre) / fs,
                    ratio,
                    TAIL_RING_RATIO,
                )
                continue
            pad = n_win - (b - a)
            fw = np.concatenate([fw, np.zeros(pad)])
            pw = np.concatenate([pw, np.full(pad, np.median(pw[: max(16, n_pre)]))])
            log.info("%s: window of %d samples (%s) padded to %d", at, b - a, cut, n_win)
        F.append(fw)
        P.append(pw)
    if not F:
        raise ParameterError(
            f"{where}: every hit was dropped (window past the record's ends, or cut while "
            "the pressure still rings); record longer after the last hit or space the hits"
        )
    return np.stack(F), np.stack(P)
