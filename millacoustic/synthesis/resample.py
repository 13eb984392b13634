"""Block-wise polyphase resampling of the load field to the bank's sample rate.

:func:`scipy.signal.resample_poly` (Kaiser window, beta = 5, half-length 10 max(up, down)
taps at the up-sampled rate, cut-off at the lower of the two Nyquist frequencies) computes

    y[k] = sum_n x[n] g[k down - n up + half_len],

which is shift-invariant for shifts of ``down`` input samples (``up`` output samples).
:class:`BlockResampler` therefore reads, for each output block, the input rows the filter
reaches (starting at a multiple of ``down``), resamples them and keeps the block: the result
equals resampling the whole signal at once (to rounding), with memory bounded by the block.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import scipy.signal

from ..errors import ParameterError

#: largest up or down factor accepted (the filter has 20 max(up, down) + 1 taps)
MAX_FACTOR = 1000


def rational_ratio(fs_in_hz: float, fs_out_hz: float) -> tuple[int, int]:
    """``(up, down)``, coprime, with ``fs_out / fs_in = up / down`` exactly (to 1e-9).

    Raises
    ------
    ParameterError
        When no ratio with factors up to :data:`MAX_FACTOR` matches.
    """
    if not (fs_in_hz > 0 and fs_out_hz > 0):
        raise ParameterError(f"sample rates {fs_in_hz} Hz -> {fs_out_hz} Hz must be positive")
    r = Fraction(fs_out_hz / fs_in_hz).limit_denominator(MAX_FACTOR)
    if r.numerator > MAX_FACTOR or abs(float(r) * fs_in_hz - fs_out_hz) > 1e-9 * fs_out_hz:
        raise ParameterError(
            f"cannot resample the load field from {fs_in_hz} Hz to the bank's {fs_out_hz} Hz: "
            f"the ratio is not up/down with up, down <= {MAX_FACTOR}; write the load field at a "
            "rate that divides the bank's (e.g. output.load_rate_hz = 2560 for a 25.6 kHz bank)"
        )
    return r.numerator, r.denominator


def resampled_length(n_in: int, up: int, down: int) -> int:
    """Length of the resampled signal, ``ceil(n_in up / down)`` (as resample_poly)."""
    return -(-n_in * up // down)


class BlockResampler:
    """Random access to blocks of ``resample_poly(x, up, down)`` along time.

    Parameters
    ----------
    x : array-like, shape (n_in, ...)
        The signal, time-major; anything sliceable by rows (ndarray, h5py dataset).
    up, down : int
        Coprime factors (:func:`rational_ratio`); ``up == down == 1`` passes ``x`` through.
    read : callable, optional
        ``read(x, a, b) -> ndarray`` of rows ``a .. b - 1`` as float64, time along ``axis``
        (e.g. validated, projected and transposed as they are read); default
        ``np.asarray(x[a:b], float64)``.
    axis : int
        The time axis of what ``read`` returns (0 by default, -1 for time-last blocks).
    """

    def __init__(self, x, up: int, down: int, *, read=None, axis: int = 0):
        self.x, self.up, self.down, self.axis = x, int(up), int(down), int(axis)
        self.n_in = int(x.shape[0])
        self.n_out = resampled_length(self.n_in, self.up, self.down)
        self.half_len = 10 * max(self.up, self.down)
        self._read = read or (lambda a, lo, hi: np.asarray(a[lo:hi], dtype=np.float64))

    def block(self, k0: int, k1: int) -> np.ndarray:
        """Output samples ``[k0, k1)`` (clipped to ``n_out``), time along ``axis``."""
        k1 = min(k1, self.n_out)
        up, down = self.up, self.down
        if up == down:
            return self._read(self.x, k0, k1)
        # input rows the filter reaches for outputs k0 .. k1-1, n0 a multiple of down
        n0 = max(0, (k0 * down - self.half_len) // up - 1)
        n0 -= n0 % down
        n1 = min(self.n_in, ((k1 - 1) * down + self.half_len) // up + 2)
        seg = self._read(self.x, n0, n1)
        y = scipy.signal.resample_poly(seg, up, down, axis=self.axis)
        s = n0 * up // down
        keep = [slice(None)] * y.ndim
        keep[self.axis] = slice(k0 - s, k1 - s)
        return y[tuple(keep)]
