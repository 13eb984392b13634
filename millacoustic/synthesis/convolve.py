"""Streaming overlap-add FFT convolution, summed over bank angles; the quasi-static filter.

Overlap-add
-----------
A block of ``L`` input samples, zero-padded to ``n_fft >= L + n_k - 1``, convolved in the
frequency domain with each of the ``n_angles`` kernels of length ``n_k`` and summed over
angles, gives ``L + n_k - 1`` output samples. The first ``L`` are final once the previous
block's tail (its last ``n_k - 1`` samples) is added; the rest is carried to the next block.
Memory is ``O(n_fft (n_mics n_angles))``, whatever the signal's length.

Quasi-static load
-----------------
A hammer test measures an AC-coupled response: below the bank's ``band_hz[0]`` it is noise,
not the shell's response to the weight of the charge turning with it (a slow, large
component at the first mill orders). :func:`highpass_kernels` removes it with a zero-phase
(symmetric, linear-phase, centred) FIR high-pass ``delta - lowpass``. Because the chain is
linear and time-invariant, filtering each bank impulse response once is the same as
filtering every bin of the load field before the convolution, and much cheaper.
"""

from __future__ import annotations

import numpy as np
import scipy.fft
import scipy.signal

from ..errors import ParameterError

#: smallest FFT length of a block (2**16 samples = 2.6 s at 25.6 kHz)
MIN_FFT = 1 << 16
#: the high-pass FIR has about this many samples per period of its cut-off frequency
HIGHPASS_PERIODS = 6.0


def fft_length(n_kernel: int, min_fft: int = MIN_FFT) -> int:
    """FFT length of a block: a fast size >= ``max(min_fft, 4 n_kernel)``.

    Four kernel lengths keep the overlap-add overhead ``n_fft / L`` under 1.34.
    """
    return scipy.fft.next_fast_len(max(int(min_fft), 4 * int(n_kernel)), real=True)


class OverlapAdd:
    """Streaming ``y_m = sum_a x_{m,a} * k_a`` for several microphones.

    Parameters
    ----------
    kernels : ndarray, shape (n_angles, n_k)
        One FIR kernel per bank angle (already scaled by ``1 / fs``).
    n_mics : int
        Number of microphones (independent outputs sharing the kernels).
    n_fft : int, optional
        FFT length; default :func:`fft_length`. Blocks hold ``block_len = n_fft - n_k + 1``
        samples.

    Notes
    -----
    ``push`` takes the projected input ``x`` of shape (n_mics, n_angles, m), ``m <=
    block_len``, time along the last (contiguous) axis, and returns the ``m`` samples
    (n_mics, m) that are final; ``flush`` returns the last ``n_k - 1`` samples. The
    concatenation of all returned samples is the full linear convolution (length
    ``n_in + n_k - 1``).
    """

    def __init__(self, kernels: np.ndarray, n_mics: int, *, n_fft: int | None = None):
        k = np.asarray(kernels, dtype=np.float64)
        if k.ndim != 2 or k.shape[0] == 0 or k.shape[1] == 0:
            raise ParameterError(f"kernels have shape {k.shape}; expected (n_angles, n_k) >= 1")
        self.n_angles, self.n_k = k.shape
        self.n_mics = int(n_mics)
        self.n_fft = int(n_fft) if n_fft is not None else fft_length(self.n_k)
        self.block_len = self.n_fft - self.n_k + 1
        if self.block_len < 1:
            raise ParameterError(f"n_fft={self.n_fft} is shorter than the kernels ({self.n_k})")
        self._K = scipy.fft.rfft(k, self.n_fft, axis=1)  # (n_angles, n_freq)
        self._tail = np.zeros((self.n_mics, self.n_k - 1))

    def push(self, x: np.ndarray) -> np.ndarray:
        """Convolve one block ``x`` (n_mics, n_angles, m); return its final (n_mics, m) samples."""
        m = x.shape[-1]
        if m > self.block_len or x.shape[:2] != (self.n_mics, self.n_angles):
            raise ParameterError(
                f"block of shape {x.shape}; expected ({self.n_mics}, {self.n_angles}, "
                f"<= {self.block_len})"
            )
        X = scipy.fft.rfft(x, self.n_fft, axis=-1)
        Y = np.einsum("maf,af->mf", X, self._K)
        y = scipy.fft.irfft(Y, self.n_fft, axis=-1)[:, : m + self.n_k - 1]
        y[:, : self.n_k - 1] += self._tail
        self._tail = y[:, m:].copy()
        return y[:, :m]

    def flush(self) -> np.ndarray:
        """The remaining ``n_k - 1`` samples (n_mics, n_k - 1); resets the state."""
        t, self._tail = self._tail, np.zeros_like(self._tail)
        return t


def lowpass_fir(cutoff_hz: float, fs_hz: float) -> np.ndarray:
    """Symmetric windowed-sinc low-pass (Blackman), odd length, unit DC gain.

    Its length is ``HIGHPASS_PERIODS fs / cutoff`` (odd): -6 dB at ``cutoff_hz``, the
    transition spanning about ``0.5 - 1.5 cutoff_hz`` and more than 70 dB of rejection
    beyond it.
    """
    if not (0.0 < cutoff_hz < 0.5 * fs_hz):
        raise ParameterError(
            f"high-pass cut-off {cutoff_hz} Hz must lie in (0, {0.5 * fs_hz}) Hz at fs = {fs_hz} Hz"
        )
    n = int(np.ceil(HIGHPASS_PERIODS * fs_hz / cutoff_hz)) | 1
    return scipy.signal.firwin(n, cutoff_hz, fs=fs_hz, window="blackman")


def highpass_kernels(ir: np.ndarray, cutoff_hz: float, fs_hz: float) -> tuple[np.ndarray, int]:
    """Zero-phase high-pass of each impulse response: ``h - lowpass * h``.

    Parameters
    ----------
    ir : ndarray, shape (n_angles, n_taps)
        Impulse responses, tap 0 at the impulse.
    cutoff_hz : float
        -6 dB frequency, Hz (the bank's ``band_hz[0]``).
    fs_hz : float
        Sample rate, Hz.

    Returns
    -------
    kernels : ndarray, shape (n_angles, n_taps + n_lp - 1)
        Filtered responses; sample ``i`` is lag ``i - delay`` (the filter is centred, so
        the kernel starts ``delay`` samples before the impulse).
    delay : int
        ``(n_lp - 1) / 2`` samples.
    """
    lp = lowpass_fir(cutoff_hz, fs_hz)
    delay = (lp.size - 1) // 2
    h = np.asarray(ir, dtype=np.float64)
    low = scipy.signal.oaconvolve(h, lp[None, :], mode="full", axes=1)
    out = -low
    out[:, delay : delay + h.shape[1]] += h
    return out, delay


def highpass_gain(cutoff_hz: float, fs_hz: float, freqs_hz) -> np.ndarray:
    """Amplitude gain of the quasi-static high-pass ``delta - lowpass`` at ``freqs_hz``."""
    lp = lowpass_fir(cutoff_hz, fs_hz)
    n = np.arange(lp.size) - (lp.size - 1) // 2  # centred: the low-pass is real, even
    f = np.atleast_1d(np.asarray(freqs_hz, dtype=np.float64))
    lp_gain = np.cos(2.0 * np.pi * f[:, None] * n[None, :] / fs_hz) @ lp
    return np.abs(1.0 - lp_gain)
