"""A float32 WAV in pascals (IEEE float, format tag 3), written block by block.

Unlike the normalised 16-bit WAV, the samples are the pressure itself (Pa), so the file
can be read back as a calibrated recording (``scipy.io.wavfile.read`` returns float32
pascals, and so do audio editors with 32-bit float support). Written under a temporary name
and renamed when complete (:func:`millacoustic.schema.atomic_path`).
"""

from __future__ import annotations

import logging
import os
import struct
from collections.abc import Callable

import numpy as np

from ..errors import ParameterError
from ..schema import atomic_path

log = logging.getLogger("millac")

#: WAVE_FORMAT_IEEE_FLOAT
FORMAT_FLOAT = 3


def _header(n_samples: int, rate: int, n_channels: int = 1) -> bytes:
    block = 4 * n_channels
    data = n_samples * block
    fmt = struct.pack("<HHIIHHH", FORMAT_FLOAT, n_channels, rate, rate * block, block, 32, 0)
    fact = struct.pack("<I", n_samples)
    riff = 4 + (8 + len(fmt)) + (8 + len(fact)) + (8 + data)
    return b"".join(
        [
            b"RIFF",
            struct.pack("<I", riff),
            b"WAVE",
            b"fmt ",
            struct.pack("<I", len(fmt)),
            fmt,
            b"fact",
            struct.pack("<I", len(fact)),
            fact,
            b"data",
            struct.pack("<I", data),
        ]
    )


def write_wav_float32(
    path: str | os.PathLike,
    read: Callable[[int, int], np.ndarray],
    n_samples: int,
    sample_rate_hz: float,
    *,
    force: bool = False,
    block: int = 1 << 16,
) -> None:
    """Write ``read(k0, k1)`` (1-D blocks, Pa) as a mono float32 WAV of pascals.

    Parameters
    ----------
    path : path-like
        Output ``.wav``; not overwritten unless ``force``.
    read : callable
        ``read(k0, k1) -> ndarray (k1 - k0,)`` Pa.
    n_samples : int
    sample_rate_hz : float
        Rounded to an integer (WAV stores whole hertz).
    """
    rate = int(round(sample_rate_hz))
    if rate < 1:
        raise ParameterError(f"sample_rate_hz={sample_rate_hz} cannot be written to a WAV file")
    if 4 * n_samples > 2**32 - 64:
        raise ParameterError(f"{path}: {n_samples} samples exceed the 4 GiB of a WAV file")
    if rate != sample_rate_hz:
        log.warning("%s: WAV sample rate %d Hz (rounded from %.6g Hz)", path, rate, sample_rate_hz)
    with atomic_path(path, force=force, suffix=".wav") as tmp:
        with open(tmp, "wb") as fh:
            fh.write(_header(n_samples, rate))
            for k0 in range(0, n_samples, block):
                x = np.asarray(read(k0, min(k0 + block, n_samples)), dtype="<f4")
                fh.write(x.tobytes())
