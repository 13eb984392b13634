"""Reading WAV recordings for ``millac compare``.

A WAV file carries its sample rate but neither the mill speed nor the lifter count (give
them as options) nor a calibration: integer samples are scaled to full scale = 1. Without
a calibration (``--a-pa-per-fs``, or a calibrator recording, :mod:`.calibration`) the
outputs of a WAV input are in full-scale units and its levels in dBFS.

A truncated file (its ``data`` chunk declares more bytes than the file holds: a recorder
that stopped, a copy cut short) is an error that says how much of the record is there,
never a silent analysis of the part that is.
"""

from __future__ import annotations

import os
import struct
import warnings
from pathlib import Path

import numpy as np
from scipy.io import wavfile

from ..errors import SchemaError


def _riff_data_chunk(p: Path) -> tuple[int, int] | None:
    """``(declared, present)`` bytes of the ``data`` chunk of a RIFF/WAVE file, or None
    when the file is not RIFF/WAVE (scipy then says why)."""
    size = p.stat().st_size
    with open(p, "rb") as fh:
        head = fh.read(12)
        if len(head) < 12 or head[:4] not in (b"RIFF", b"RIFX") or head[8:12] != b"WAVE":
            return None
        order = "little" if head[:4] == b"RIFF" else "big"
        pos = 12
        while pos + 8 <= size:
            fh.seek(pos)
            hdr = fh.read(8)
            n = int.from_bytes(hdr[4:8], order)
            if hdr[:4] == b"data":
                return n, size - pos - 8
            pos += 8 + n + (n & 1)
    return None


def read_wav(path: str | os.PathLike, *, channel: int = 0) -> tuple[np.ndarray, float]:
    """Read one channel of a WAV file.

    Parameters
    ----------
    path : path-like
        The WAV file (PCM 8/16/24/32-bit or float).
    channel : int
        Channel (microphone) index, from 0.

    Returns
    -------
    pressure : ndarray (n,) float64
        Samples; integers scaled so that full scale is 1.
    sample_rate_hz : float

    Raises
    ------
    SchemaError
        The file is missing, not a WAV file, truncated, or lacks the channel.
    """
    p = Path(path)
    if not p.exists():
        raise SchemaError(f"{p}: no such file (expected a WAV recording)")
    chunk = _riff_data_chunk(p)
    if chunk is not None and chunk[1] < chunk[0] != 0xFFFFFFFF:
        declared, present = chunk
        raise SchemaError(
            f"{p}: truncated WAV: its header declares {declared} bytes of samples but the "
            f"file holds {present} ({100 * present / declared:.1f} %); the record is "
            "incomplete. Copy the file again, or rewrite its header for the part that is "
            "there (e.g. sox in.wav out.wav) if that part is what you want analysed"
        )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", wavfile.WavFileWarning)  # unknown chunks
            fs, data = wavfile.read(p)
    except (ValueError, OSError, EOFError, struct.error) as exc:  # struct: a truncated header
        raise SchemaError(f"{p}: cannot be read as a WAV file ({exc or 'truncated'})") from None
    data = np.asarray(data)
    if data.ndim == 1:
        data = data[:, None]
    if not 0 <= channel < data.shape[1]:
        raise SchemaError(
            f"{p}: has {data.shape[1]} channel(s); --mic {channel} must be in "
            f"[0, {data.shape[1] - 1}]"
        )
    x = data[:, channel]
    if x.dtype.kind == "u":  # 8-bit WAV is unsigned, centred on 128
        bits = 8 * x.dtype.itemsize
        x = (x.astype(np.float64) - 2 ** (bits - 1)) / 2 ** (bits - 1)
    elif x.dtype.kind == "i":
        x = x.astype(np.float64) / float(np.iinfo(x.dtype).max + 1)
    else:
        x = x.astype(np.float64)
    return x, float(fs)
