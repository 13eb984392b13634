"""A normalised 16-bit PCM WAV of one microphone, written block by block.

The signal is scaled so that its largest absolute value maps to :data:`FULL_SCALE` of
the int16 range (a silent signal stays silent). The file is written under a temporary
name and renamed when complete (:func:`millacoustic.schema.atomic_path`).
"""

from __future__ import annotations

import logging
import os
import wave
from collections.abc import Callable

import numpy as np

from ..errors import ParameterError
from ..schema import atomic_path

log = logging.getLogger("millac")

#: peak of the normalised signal, as a fraction of int16 full scale
FULL_SCALE = 0.98


def write_wav(
    path: str | os.PathLike,
    read: Callable[[int, int], np.ndarray],
    n_samples: int,
    sample_rate_hz: float,
    peak: float,
    *,
    force: bool = False,
    block: int = 1 << 16,
) -> float:
    """Write ``read(k0, k1)`` (1-D blocks, Pa) as a mono 16-bit WAV, normalised by ``peak``.

    Parameters
    ----------
    path : path-like
        Output ``.wav``; not overwritten unless ``force``.
    read : callable
        ``read(k0, k1) -> ndarray (k1 - k0,)``: samples of the signal.
    n_samples : int
    sample_rate_hz : float
        Rounded to an integer (WAV stores whole hertz).
    peak : float
        Largest absolute value of the signal, Pa (0: the file is silent).
    force : bool

    Returns
    -------
    float
        The scale, Pa per int16 unit (0 for a silent signal).
    """
    rate = int(round(sample_rate_hz))
    if rate < 1:
        raise ParameterError(f"sample_rate_hz={sample_rate_hz} cannot be written to a WAV file")
    if rate != sample_rate_hz:
        log.warning("%s: WAV sample rate %d Hz (rounded from %.6g Hz)", path, rate, sample_rate_hz)
    gain = FULL_SCALE * 32767.0 / peak if peak > 0 else 0.0
    with atomic_path(path, force=force, suffix=".wav") as tmp:
        with wave.open(str(tmp), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(rate)
            for k0 in range(0, n_samples, block):
                x = np.asarray(read(k0, min(k0 + block, n_samples)), dtype=np.float64) * gain
                w.writeframes(np.clip(np.rint(x), -32767, 32767).astype("<i2").tobytes())
    return 1.0 / gain if gain else 0.0
