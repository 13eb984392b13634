"""Tiny stage files for the safety, fuzz and interoperability tests (fast to make and read)."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from millacoustic import schema

FS_LOAD = 2560.0
FS_BANK = 2560.0
N_BINS = 12


def tiny_sim(path: Path, *, n: int = 512, scale: float = 1.0, seed: int = 0) -> Path:
    """A sim.h5 as another DEM code would write it (h5py, only what synth needs)."""
    rng = np.random.default_rng(seed)
    with h5py.File(path, "w") as f:
        f.attrs.update(stage="simulate", schema=1, mill_speed_rpm=24.0, lifter_count=12)
        f.attrs["complete"] = True
        d = f.create_dataset("shell/load", data=scale * rng.standard_normal((n, N_BINS)))
        d.attrs.update(sample_rate_hz=FS_LOAD, t0_s=5.0)
        f["shell/bin_deg"] = np.arange(N_BINS) * 30.0 + 15.0
        f["microphones/theta_deg"] = np.array([7.5])
    return Path(path)


def tiny_bank(path: Path, *, n_angles: int = 4, n_taps: int = 32, force: bool = False) -> Path:
    rng = np.random.default_rng(1)
    schema.write_bank(
        path,
        rng.standard_normal((n_angles, n_taps)) * np.exp(-np.arange(n_taps) / 8.0),
        np.arange(n_angles) * 360.0 / n_angles,
        [10.0, 1000.0],
        FS_BANK,
        quality={k: np.ones(n_angles) for k in schema.QUALITY_FIELDS},
        force=force,
    )
    return Path(path)


def decay_bank(path: Path, fs: float, *, band_hz=(20.0, 3000.0)) -> Path:
    """A bank.h5 of one response at eight angles (every 45 deg): ``exp(-k / 8)``, 64 taps,
    Pa/(N s) at ``fs`` Hz; for the tests in which the bank's shape does not matter."""
    n = 8
    q = {k: np.ones(n) for k in schema.QUALITY_FIELDS}
    ir = np.exp(-np.arange(64) / 8.0) * np.ones((n, 1))
    schema.write_bank(path, ir, np.arange(n) * 45.0, list(band_hz), fs, quality=q)
    return Path(path)


def tiny_hammer(path: Path, *, force: bool = False) -> Path:
    """Two angles, three hits each, of a decaying response to a short pulse."""
    rng = np.random.default_rng(2)
    n, fs = 512, 2560.0
    t = np.arange(n) / fs
    f = np.zeros((6, n))
    f[:, 20:27] = np.sin(np.pi * np.arange(1, 8) / 8.0) * (80.0 + 10.0 * np.arange(6))[:, None]
    h = np.exp(-t / 0.01) * np.sin(2 * np.pi * 300 * t)
    p = np.array([np.convolve(fi, h)[:n] / fs for fi in f]) + 1e-4 * rng.standard_normal((6, n))
    schema.write_hammer(path, f, p, [0.0, 0.0, 0.0, 90.0, 90.0, 90.0], fs, force=force)
    return Path(path)


def tiny_signal(path: Path, *, seconds: float = 8.0, fs: float = 1000.0, force=False) -> Path:
    """A recording with a clear 24 rpm, 12-lifter periodicity (compare accepts it)."""
    rng = np.random.default_rng(3)
    t = np.arange(int(seconds * fs)) / fs
    f_mill = 24.0 / 60.0
    env = 1.0 + 0.8 * np.cos(2 * np.pi * f_mill * t) + 0.5 * np.cos(2 * np.pi * 12 * f_mill * t)
    p = np.sqrt(env.clip(0.05)) * rng.standard_normal(t.size)
    return mill_signal(path, p, fs, stage="recording", force=force)


def mill_signal(
    path: Path, p, fs: float, *, stage="synth", attrs=None, t0_s=0.0, mics=(7.5,), force=False
) -> Path:
    """A signal file of pressure ``p`` ((n_samples,) or (n_mics, n_samples) Pa, ``fs`` Hz)
    from the paper's mill (24 rpm, 12 lifters), microphones at ``mics`` (deg)."""
    schema.write_signal(
        path,
        np.atleast_2d(p),
        list(mics),
        fs,
        t0_s=t0_s,
        mill_speed_rpm=24.0,
        lifter_count=12,
        stage=stage,
        attrs=attrs,
        force=force,
    )
    return Path(path)


def mark_incomplete(path: Path) -> Path:
    with h5py.File(path, "a") as f:
        f.attrs["complete"] = False
    return Path(path)


def chunk_offset(path: Path, name: str) -> tuple[int, int]:
    """File offset and size of the first stored chunk of dataset ``name``."""
    with h5py.File(path, "r") as f:
        info = f[name].id.get_chunk_info(0)
        return int(info.byte_offset), int(info.size)


def true_bank_file(path, damping: float = 0.10, *, fs: float = 8000.0, gain: float = 1.0):
    """bank.h5 of the thin-ring shell's true response (band-limited to 3 kHz, 5-degree steps,
    800 taps at ``fs``), times ``gain``, with a neutral quality (one clean hit a position);
    returns ``path``."""
    from millacoustic.lab.shellmodel import ShellModel

    phi = np.arange(0.0, 360.0, 5.0)
    ir = ShellModel(lowpass_hz=3000.0, damping_ratio=damping).impulse_response(phi, fs, 800)
    n = phi.size
    q = {"n_hits_used": np.ones(n, int), "n_hits_rejected": np.zeros(n, int)}
    q |= {"snr_db": np.full(n, 40.0), "validation_error": np.zeros(n)}
    schema.write_bank(path, gain * ir, phi, np.array([20.0, 3000.0]), fs, quality=q)
    return path


def library_run_file(path, **extra):
    """A complete library run file (run_*.h5) of the paper's mill at 0.3 / 0.7, heard
    through the bank of content "content-a" (file hash "file-a"); ``extra`` attributes."""
    lab = (np.arange(72) + 0.5) * 5.0
    data = {
        schema.LAB_ANGLE.path: lab,
        schema.LAB_LOAD.path: np.ones(72),
        schema.LAB_DYNAMIC.path: np.ones(72),
        schema.OBS_ENVELOPE.path: np.ones((1, 1, 72)),
    }
    attrs = {
        "filling": 0.3,
        "speed_fraction_critical": 0.7,
        "speed_rpm": 24.0,
        "seed": 0,
        "power_w": 300.0,
        "toe_deg": -60.0,
        "shoulder_deg": 100.0,
        "features": json.dumps({"speed_fraction": 0.7}),
        "bank_sha256": "file-a",
        "bank_id": "content-a",
        **extra,
    }
    schema.write_lab(path, schema.STAGE_LIBRARY, data, attrs=attrs)
    return path
