"""Reading WAV recordings for ``millac compare``.

A WAV file carries its sample rate but neither the mill speed nor the lifter count (give
them as options) nor a calibration: integer samples are scaled to full scale = 1 (so
"Pa" in the outputs of a WAV input means full-scale units; the comparison is normalised).
"""

from __future__ import annotations

import os
import struct
import warnings
from pathlib import Path

import numpy as np
from scipy.io import wavfile

from ..errors import SchemaError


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
        The file is missing, not a WAV file, or lacks the channel.
    """
    p = Path(path)
    if not p.exists():
        raise SchemaError(f"{p}: no such file (expected a WAV recording)")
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
