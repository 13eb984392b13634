"""signal.h5, written by ``millac synth``, and recordings in the same layout."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

import h5py
import numpy as np

from ._core import (
    STAGE_RECORDING,
    STAGE_SYNTH,
    DatasetSpec,
    _fail,
    _finite,
    _specs,
    attr_float,
    check_writable,
    open_stage_file,
    read_array,
    stage_writer,
    write_array,
    write_dataset,
)

# ----------------------------------------------------------------- synth -> signal.h5
SIGNAL_PRESSURE = DatasetSpec("signal/pressure_pa", "Pa", 2, "fiu", (), "(n_mics, n_samples)")
SIGNAL_MIC = DatasetSpec("signal/mic_theta_deg", "deg", 1, "fiu", (), "mill-frame mic theta")
SIGNAL = _specs(SIGNAL_PRESSURE, SIGNAL_MIC)
SIGNAL_ROOT_ATTRS = ("sample_rate_hz", "mill_speed_rpm", "lifter_count")


@dataclass(frozen=True)
class SignalData:
    """On-shell microphone signals (``signal.h5`` or a measured recording)."""

    pressure_pa: np.ndarray  #: (n_mics, n_samples) Pa
    mic_theta_deg: np.ndarray  #: (n_mics,)
    sample_rate_hz: float
    t0_s: float
    mill_speed_rpm: float
    lifter_count: int
    path: str = ""
    attrs: dict = field(default_factory=dict)


def read_signal(path: str | os.PathLike) -> SignalData:
    """Read and validate a signal file (``stage`` = ``synth`` or ``recording``)."""
    with open_stage_file(
        path,
        stages=(STAGE_SYNTH, STAGE_RECORDING),
        required=SIGNAL,
        root_attrs=SIGNAL_ROOT_ATTRS,
        what="signal file",
    ) as f:
        fs = attr_float(f, "sample_rate_hz", path, positive=True)
        rpm = attr_float(f, "mill_speed_rpm", path, positive=True)
        lifters = int(attr_float(f, "lifter_count", path))
        p = read_array(f, SIGNAL_PRESSURE.path, path)
        p = _finite(p if p.dtype.kind == "f" else p.astype(np.float64), path, SIGNAL_PRESSURE.path)
        mic = _finite(read_array(f, SIGNAL_MIC.path, path, np.float64), path, SIGNAL_MIC.path)
        t0 = float(f["signal"].attrs.get("t0_s", 0.0))
        attrs = {k: f.attrs[k] for k in f.attrs}
    if mic.shape[0] != p.shape[0]:
        raise _fail(
            path,
            f"/signal/pressure_pa has {p.shape[0]} rows for {mic.shape[0]} "
            "microphones in /signal/mic_theta_deg",
        )
    if lifters < 0:
        raise _fail(path, f"root attribute lifter_count={lifters} must be >= 0")
    return SignalData(p, mic, fs, t0, rpm, lifters, str(path), attrs)


def write_signal(
    path: str | os.PathLike,
    pressure_pa: np.ndarray,
    mic_theta_deg,
    sample_rate_hz: float,
    *,
    t0_s: float,
    mill_speed_rpm: float,
    lifter_count: int,
    stage: str = STAGE_SYNTH,
    force: bool = False,
    inputs: Mapping[str, str | os.PathLike] | None = None,
    config_text: str | None = None,
    attrs: Mapping[str, object] | None = None,
    extra: Mapping[str, np.ndarray] | None = None,
) -> None:
    """Write a whole signal file at once (``stage="recording"`` for measured data).

    A wrapper around :func:`signal_writer`; ``pressure_pa`` is (n_mics, n_samples) or
    (n_samples,) Pa, stored as float32; ``extra`` maps further dataset paths to arrays.
    """
    p = np.asarray(pressure_pa, dtype=np.float32)
    if p.ndim == 1:
        p = p[None, :]
    with signal_writer(
        path,
        p.shape[0],
        p.shape[1],
        mic_theta_deg,
        sample_rate_hz,
        t0_s=t0_s,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        stage=stage,
        force=force,
        inputs=inputs,
        config_text=config_text,
        attrs=attrs,
    ) as (f, ds):
        if p.size:
            ds[...] = p
        for k, v in (extra or {}).items():
            write_array(f, k, np.asarray(v))


@contextlib.contextmanager
def signal_writer(
    path: str | os.PathLike,
    n_mics: int,
    n_samples: int,
    mic_theta_deg,
    sample_rate_hz: float,
    *,
    t0_s: float,
    mill_speed_rpm: float,
    lifter_count: int,
    stage: str = STAGE_SYNTH,
    force: bool = False,
    inputs: Mapping[str, str | os.PathLike] | None = None,
    config_text: str | None = None,
    attrs: Mapping[str, object] | None = None,
    chunk: int = 1 << 16,
    allow_incomplete: bool = False,
) -> Iterator[tuple[h5py.File, h5py.Dataset]]:
    """Write a signal file block by block: yields the file and ``/signal/pressure_pa``.

    The dataset is float32 (n_mics, n_samples), chunked along time, filled with zeros
    until written (``ds[:, k0:k1] = block``). Atomic and stamped as :func:`stage_writer`;
    ``stage="recording"`` for measured data; ``allow_incomplete`` as in :func:`stage_writer`.
    """
    with stage_writer(
        path,
        stage,
        force=force,
        allow_incomplete=allow_incomplete,
        inputs=inputs,
        config_text=config_text,
        attrs={
            "sample_rate_hz": float(sample_rate_hz),
            "mill_speed_rpm": float(mill_speed_rpm),
            "lifter_count": int(lifter_count),
            **(attrs or {}),
        },
    ) as f:
        shape = (int(n_mics), int(n_samples))
        chunks = (1, max(1, min(int(chunk), shape[1]))) if shape[1] > 0 else None
        ds = write_array(
            f,
            SIGNAL_PRESSURE.path,
            None,
            unit=SIGNAL_PRESSURE.unit,
            shape=shape,
            dtype=np.float32,
            chunks=chunks,
            fillvalue=0.0,
            **({} if chunks else {"fletcher32": False}),
        )
        write_dataset(f, SIGNAL_MIC, np.atleast_1d(np.asarray(mic_theta_deg, dtype=np.float64)))
        f["signal"].attrs["t0_s"] = float(t0_s)
        yield f, _CheckedDataset(ds, f)


class _CheckedDataset:
    """``/signal/pressure_pa`` whose writes are followed by :func:`check_writable`."""

    def __init__(self, ds: h5py.Dataset, f: h5py.File):
        self._ds, self._f = ds, f

    def __setitem__(self, key, value) -> None:
        self._ds[key] = value
        check_writable(self._f)

    def __getitem__(self, key):
        return self._ds[key]

    def __getattr__(self, name):
        return getattr(self._ds, name)


# ============================================================================ compare
#: keys every signal's entry of compare.json holds (docs/schema.md), and those of the pair
