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
time column (``time_column: true``; its step gives the sample rate). Records of unequal
length are cut to the shortest (logged); unequal sample rates are an error.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import scipy.io.wavfile
import yaml

from ..errors import ConfigError
from ..schema import HammerData

log = logging.getLogger("millac")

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
    try:
        fs, x = scipy.io.wavfile.read(path)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: cannot be read as WAV ({exc})") from None
    if x.dtype.kind in "iu":
        bits = 8 * x.dtype.itemsize
        off = 2 ** (bits - 1) if x.dtype.kind == "u" else 0
        x = (x.astype(np.float64) - off) / 2 ** (bits - 1) * full_scale_v
    return np.asarray(x, np.float64), float(fs)


def _read_csv(path: Path, time_column: bool) -> tuple[np.ndarray, float | None]:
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
    fs = None
    if time_column:
        dt = np.diff(x[:, 0])
        if dt.size == 0 or not np.all(dt > 0):
            raise ConfigError(f"{path}: the time column must increase")
        fs = 1.0 / float(np.median(dt))
        x = x[:, 1:]
    return x, fs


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
    forces, pressures, phis, rates = [], [], [], []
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
            x, fs = _read_csv(fp, bool(rec.get("time_column", doc.get("time_column", False))))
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
        volts_f = x[:, chans.index("force")]
        volts_p = x[:, chans.index("pressure")]
        forces.append(volts_f * 1e3 / s_f)
        pressures.append(volts_p * 1e3 / s_p)
        phis.append(float(rec["phi_deg"]))
        rates.append(float(fs))
    if max(rates) - min(rates) > 1e-6 * max(rates):
        raise ConfigError(
            f"{mp}: the recordings have different sample rates "
            f"({min(rates):.6g} to {max(rates):.6g} Hz); resample them first"
        )
    n = min(len(f) for f in forces)
    if any(len(f) != n for f in forces):
        log.warning(
            "%s: recordings of %d to %d samples cut to the shortest, %d",
            mp,
            n,
            max(len(f) for f in forces),
            n,
        )
    phi = np.asarray(phis)
    bad = ~np.isfinite(phi) | (phi < 0) | (phi >= 360)
    if bad.any():
        raise ConfigError(f"{mp}: phi_deg={phi[bad][0]} is outside [0, 360)")
    return HammerData(
        np.stack([f[:n] for f in forces]),
        np.stack([p[:n] for p in pressures]),
        phi,
        rates[0],
        str(mp),
        {"manifest": str(mp)},
    )
