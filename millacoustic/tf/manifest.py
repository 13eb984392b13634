"""Hammer tests exported by a data-acquisition system: a YAML manifest of WAV or CSV files.

Each file holds one hit: two channels, force and pressure, in the order ``channels``.
The samples are volts (CSV, float WAV) or integer counts of a PCM WAV, which are volts
times ``2^(bits - 1) / full_scale_v``. Sensitivities convert volts to N and Pa::

    # hammer.yaml
    sample_rate_hz: 25600            # required for CSV without a time column; a WAV's own
                                     # rate must agree with it when both are given
    channels: [force, pressure]      # column / channel order (default)
    force_sensitivity_mv_per_n: 2.25
    pressure_sensitivity_mv_per_pa: 50.0
    full_scale_v: 1.0                # PCM WAV only: volts at integer full scale
    recordings:
      - {file: hits/p000_1.wav, phi_deg: 0}
      - {file: hits/p015_1.csv, phi_deg: 15, channels: [pressure, force]}

Paths are relative to the manifest's folder. A CSV may have a header line and a first
time column (``time_column: true``). The manifest's ``sample_rate_hz`` is trusted: a time
column is checked against it, and one that drifts from ``t0 + k / sample_rate_hz`` by more
than half a sample anywhere in the record (far more than times rounded to a few decimals
can) is an error naming the file. Without ``sample_rate_hz`` the rate is the least-squares
slope of the whole time column (not ``1 / median(dt)``, which rounding biases), taken as
the nearest whole hertz when that is within half a sample over the record.

Every record is checked: a truncated WAV (its data chunk ends before the size its header
states) is an error, and so is a record of fewer than :data:`MIN_RECORD_SAMPLES` samples.
Records of unequal length are not cut to the shortest: the shorter ones are padded to
the longest with their own offset (zero once the gate has removed it; logged with their
names). That is exact for the hammer force (zero after its pulse) and right for the
pressure where the response has died away: a shorter record whose pressure still rings at
its end (RMS of its last :data:`TAIL_FRACTION` above :data:`TAIL_RING_RATIO` times that of
its first, the pre-trigger) is an error. The record lengths are kept in ``HammerData.attrs["record_samples"]``.
Unequal sample rates are an error.
"""

from __future__ import annotations

import logging
import warnings
from pathlib import Path

import numpy as np
import yaml

from ..errors import ConfigError
from ..schema import HammerData

log = logging.getLogger("millac")

#: shortest record accepted (fit-tf needs at least this many samples per hit)
MIN_RECORD_SAMPLES = 256
#: a padded record's tail: this fraction of its length (at least 16 samples) ...
TAIL_FRACTION = 0.05
#: ... must have an RMS below this many times that of its first TAIL_FRACTION (the
#: pre-trigger: the noise), i.e. the response must have sunk to within 20 dB of the noise
TAIL_RING_RATIO = 10.0

KEYS = {
    "sample_rate_hz",
    "channels",
    "force_sensitivity_mv_per_n",
    "pressure_sensitivity_mv_per_pa",
    "full_scale_v",
    "time_column",
    "recordings",
}
REC_KEYS = {
    "file",
    "phi_deg",
    "channels",
    "time_column",
    "force_sensitivity_mv_per_n",
    "pressure_sensitivity_mv_per_pa",
}


def _positive(where: str, key: str, v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: {key}={v!r} must be a number") from None
    if not (np.isfinite(x) and x > 0):
        raise ConfigError(f"{where}: {key}={x} must be a positive number")
    return x


def _read_wav(path: Path, full_scale_v: float) -> tuple[np.ndarray, float]:
    # imported here: scipy.io (its sparse and MATLAB readers) takes 0.3-0.5 s to import,
    # and every millac command imports this module (through the formats' help text)
    import scipy.io.wavfile

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", scipy.io.wavfile.WavFileWarning)
            fs, x = scipy.io.wavfile.read(path)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot be read as WAV ({exc})") from None
    for w in caught:
        if "EOF" in str(w.message):
            raise ConfigError(
                f"{path}: the WAV file is truncated ({w.message}); copy it again from the "
                "acquisition system"
            )
    if x.dtype.kind in "iu":
        bits = 8 * x.dtype.itemsize
        off = 2 ** (bits - 1) if x.dtype.kind == "u" else 0
        x = (x.astype(np.float64) - off) / 2 ** (bits - 1) * full_scale_v
    return np.asarray(x, np.float64), float(fs)


def rate_from_time_column(path, t: np.ndarray, fs_manifest: float | None) -> float:
    """The sample rate of a record whose time column is ``t`` (s), checked.

    With ``fs_manifest`` (the manifest's ``sample_rate_hz``, trusted) the column must stay
    within half a sample of ``t[0] + k / fs_manifest``; without it, the rate is the
    least-squares slope of the column, snapped to the nearest whole hertz when that stays
    within half a sample over the record.

    Raises
    ------
    ConfigError
        The column does not increase, or disagrees with ``fs_manifest`` beyond rounding.
    """
    t = np.asarray(t, np.float64)
    dt = np.diff(t)
    if dt.size == 0 or not np.all(dt > 0):
        raise ConfigError(f"{path}: the time column must increase")
    k = np.arange(t.size, dtype=np.float64)
    if fs_manifest is not None:
        dev = np.abs(t - t[0] - k / fs_manifest)
        worst = float(np.max(dev)) * fs_manifest
        if worst > 0.5:
            slope = float(np.polyfit(k, t, 1)[0])
            raise ConfigError(
                f"{path}: the time column steps at {1 / slope:.7g} Hz and drifts "
                f"{worst:.3g} samples from the manifest's sample_rate_hz={fs_manifest:.7g} "
                "(more than rounding); fix sample_rate_hz or the file"
            )
        return float(fs_manifest)
    slope = float(np.polyfit(k - k.mean(), t, 1)[0])
    fs = 1.0 / slope
    whole = float(np.round(fs))
    if whole > 0 and np.max(np.abs(t - t[0] - k / whole)) * whole <= 0.5:
        return whole
    return fs


def _read_csv(path: Path, time_column: bool) -> tuple[np.ndarray, np.ndarray | None]:
    try:
        with open(path) as fh:
            first = fh.readline()
        skip = 0
        try:
            [float(t) for t in first.replace(";", ",").split(",") if t.strip()]
        except ValueError:
            skip = 1
        x = np.loadtxt(path, delimiter=",", skiprows=skip, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot be read as CSV of numbers ({exc})") from None
    t = None
    if time_column:
        t = x[:, 0]
        x = x[:, 1:]
    return x, t


def read_manifest(path: str | Path) -> HammerData:
    """Read a YAML manifest of WAV/CSV hits into :class:`~millacoustic.schema.HammerData`.

    Raises
    ------
    ConfigError
        Unknown keys, missing files, wrong channel counts, unequal sample rates.
    """
    mp = Path(path)
    try:
        doc = yaml.safe_load(mp.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{mp}: no such manifest") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{mp}: not valid YAML ({exc})") from None
    if not isinstance(doc, dict):
        raise ConfigError(f"{mp}: a manifest is a mapping with a 'recordings' list")
    unknown = set(doc) - KEYS
    if unknown:
        raise ConfigError(f"{mp}: unknown key(s) {sorted(unknown)}; known: {sorted(KEYS)}")
    recs = doc.get("recordings")
    if not isinstance(recs, list) or not recs:
        raise ConfigError(f"{mp}: 'recordings' must be a non-empty list of {{file, phi_deg}}")
    fs_cfg = doc.get("sample_rate_hz")
    fs_cfg = None if fs_cfg is None else _positive(str(mp), "sample_rate_hz", fs_cfg)
    full_scale = _positive(str(mp), "full_scale_v", doc.get("full_scale_v", 1.0))
    forces, pressures, phis, rates, files = [], [], [], [], []
    for i, rec in enumerate(recs):
        where = f"{mp}: recordings[{i}]"
        if not isinstance(rec, dict) or "file" not in rec or "phi_deg" not in rec:
            raise ConfigError(f"{where} must be a mapping with 'file' and 'phi_deg'")
        unknown = set(rec) - REC_KEYS
        if unknown:
            raise ConfigError(
                f"{where}: unknown key(s) {sorted(unknown)}; known: {sorted(REC_KEYS)}"
            )
        chans = rec.get("channels", doc.get("channels", ["force", "pressure"]))
        if sorted(chans) != ["force", "pressure"]:
            raise ConfigError(f"{where}: channels={chans}; expected an order of force, pressure")
        s_f = _positive(
            where,
            "force_sensitivity_mv_per_n",
            rec.get("force_sensitivity_mv_per_n", doc.get("force_sensitivity_mv_per_n")),
        )
        s_p = _positive(
            where,
            "pressure_sensitivity_mv_per_pa",
            rec.get("pressure_sensitivity_mv_per_pa", doc.get("pressure_sensitivity_mv_per_pa")),
        )
        fp = (mp.parent / str(rec["file"])).resolve()
        if not fp.exists():
            raise ConfigError(f"{where}: file {fp} does not exist")
        if fp.suffix.lower() == ".wav":
            x, fs = _read_wav(fp, full_scale)
        elif fp.suffix.lower() in (".csv", ".txt"):
            x, t = _read_csv(fp, bool(rec.get("time_column", doc.get("time_column", False))))
            fs = None if t is None else rate_from_time_column(fp, t, fs_cfg)
        else:
            raise ConfigError(f"{where}: {fp.name} is neither .wav nor .csv")
        if x.ndim != 2 or x.shape[1] != 2:
            raise ConfigError(
                f"{fp}: holds {1 if x.ndim == 1 else x.shape[1]} channel(s); "
                "expected 2 (force and pressure)"
            )
        if fs is None:
            if fs_cfg is None:
                raise ConfigError(
                    f"{where}: {fp.name} has no sample rate; give sample_rate_hz in the manifest"
                )
            fs = fs_cfg
        elif fs_cfg is not None and abs(fs - fs_cfg) > 1e-6 * fs_cfg:
            raise ConfigError(
                f"{fp}: sample rate {fs:.6g} Hz differs from the manifest's "
                f"sample_rate_hz={fs_cfg:.6g}"
            )
        if not np.all(np.isfinite(x)):
            raise ConfigError(f"{fp}: holds NaN or infinite samples")
        if x.shape[0] < MIN_RECORD_SAMPLES:
            raise ConfigError(
                f"{fp}: holds {x.shape[0]} samples per channel; a hit needs at least "
                f"{MIN_RECORD_SAMPLES}"
            )
        volts_f = x[:, chans.index("force")]
        volts_p = x[:, chans.index("pressure")]
        forces.append(volts_f * 1e3 / s_f)
        pressures.append(volts_p * 1e3 / s_p)
        phis.append(float(rec["phi_deg"]))
        rates.append(float(fs))
        files.append(fp)
    if max(rates) - min(rates) > 1e-6 * max(rates):
        raise ConfigError(
            f"{mp}: the recordings have different sample rates "
            f"({min(rates):.6g} to {max(rates):.6g} Hz); resample them first"
        )
    phi = np.asarray(phis)
    bad = ~np.isfinite(phi) | (phi < 0) | (phi >= 360)
    if bad.any():
        raise ConfigError(f"{mp}: phi_deg={phi[bad][0]} is outside [0, 360)")
    lengths = [len(f) for f in forces]
    force_n, pressure_pa = pad_records(mp, forces, pressures, files)
    return HammerData(
        force_n,
        pressure_pa,
        phi,
        rates[0],
        str(mp),
        {"manifest": str(mp), "record_samples": lengths},
    )


def pad_records(where, forces, pressures, names) -> tuple[np.ndarray, np.ndarray]:
    """Stack hits of unequal length, padding the shorter ones with zeros to the longest.

    A shorter record whose pressure still rings at its end (see the module docstring) is
    an error naming it: padding it would cut its response off.

    Returns
    -------
    force_n, pressure_pa : ndarray, (n_hits, n_max)
    """
    n = max(len(f) for f in forces)
    short = [i for i, f in enumerate(forces) if len(f) < n]
    for i in short:
        p = np.asarray(pressures[i], np.float64)
        m = max(16, int(TAIL_FRACTION * p.size))
        head, tail = p[:m] - np.median(p[:m]), p[-m:] - np.median(p[:m])
        noise = float(np.sqrt(np.mean(head**2)))
        ring = float(np.sqrt(np.mean(tail**2)))
        if ring > TAIL_RING_RATIO * noise:
            raise ConfigError(
                f"{names[i]}: the record of {p.size} samples is shorter than the longest "
                f"({n}) and its pressure still rings at its end (tail RMS "
                f"{ring / max(noise, 1e-300):.3g} times the pre-trigger's); record it "
                "longer or leave it out"
            )
    if short:
        log.warning(
            "%s: %d of %d records shorter than the longest (%d samples) padded to it: %s",
            where,
            len(short),
            len(forces),
            n,
            ", ".join(f"{Path(str(names[i])).name} ({len(forces[i])})" for i in short),
        )
    F = np.empty((len(forces), n))
    P = np.empty((len(forces), n))
    for i, (f, p) in enumerate(zip(forces, pressures, strict=True)):
        # padded with the record's own offset (force: its median; pressure: the median of
        # its first samples, the pre-trigger), so that the gate's DC removal makes it zero
        F[i, : len(f)], F[i, len(f) :] = f, np.median(f)
        P[i, : len(p)], P[i, len(p) :] = p, np.median(p[: max(1, len(p) // 20)])
    return F, P
