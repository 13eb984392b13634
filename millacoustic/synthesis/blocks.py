"""The block loop of Eq. 17 and its one composition, :func:`stream`, which both the stage
(:func:`millacoustic.synthesis.stage.synth`, into the file) and the array-level entry points
:func:`synthesize` and :func:`synthesize_exact` (into memory) run.

For microphone ``m`` (docs/schema.md, default path)::

    p_m[k] = sum_j sum_n load[n, j] (1 / fs) h(phi_mj, k - n)
    phi_mj = (bin_deg[j] - theta_m) mod 360

computed as ``sum_a (load @ W_m)[:, a] * (h_a / fs)`` (:mod:`.project`), block by block
(:class:`.convolve.OverlapAdd`). The projection is done at the load field's rate and the
projected columns are resampled to the bank's rate on the fly
(:class:`.resample.BlockResampler`): both are linear, so the order does not change the
result. The output has the load field's length (at the bank's rate) and start time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from .convolve import OverlapAdd, highpass_kernels
from .project import bank_weights, projector
from .resample import BlockResampler, rational_ratio, resampled_length

#: ``source(k0, k1) -> ndarray (n_mics n_angles, k1 - k0)``: projected force, bank's rate, N
Source = Callable[[int, int], np.ndarray]
#: ``sink(i0, y)`` receives output samples ``i0 .. i0 + m - 1``, ``y`` (n_mics, m), Pa
Sink = Callable[[int, np.ndarray], None]


def bank_kernels(ir: np.ndarray, fs_hz: float, highpass_hz: float | None) -> tuple[np.ndarray, int]:
    """Convolution kernels ``h_a / fs`` (optionally zero-phase high-passed) and their delay.

    Parameters
    ----------
    ir : ndarray, shape (n_angles, n_taps)
        Bank impulse responses, Pa/(N s).
    fs_hz : float
        Bank sample rate, Hz.
    highpass_hz : float or None
        Cut-off of the quasi-static filter (:func:`.convolve.highpass_kernels`); ``None``
        or 0 keeps the exact docs/schema.md formula.

    Returns
    -------
    kernels : ndarray, shape (n_angles, n_k)
        Pa/N per sample.
    delay : int
        Kernel sample ``delay`` is lag 0.
    """
    k = np.asarray(ir, dtype=np.float64) / fs_hz
    if highpass_hz:
        return highpass_kernels(k, highpass_hz, fs_hz)
    return k, 0


def run_blocks(
    source: Source,
    n_out: int,
    n_mics: int,
    kernels: np.ndarray,
    delay: int,
    sink: Sink,
    *,
    n_fft: int | None = None,
) -> None:
    """Stream ``n_out`` samples of ``sum_a x_{m,a} * kernels[a]`` into ``sink``.

    Parameters
    ----------
    source : Source
        ``source(k0, k1)``: the force projected on the bank angles at the bank's rate,
        (n_mics n_angles, k1 - k0), time-last (:func:`.project.projector`), read in order
        in blocks of ``block_len`` samples.
    n_out : int
        Samples of the source and of the output.
    n_mics : int
    kernels : ndarray, shape (n_angles, n_k)
        :func:`bank_kernels`.
    delay : int
        Output sample ``i`` is convolution sample ``i + delay`` (``0 <= delay < n_k``).
    sink : Sink
        Receives the output in order, in blocks.
    n_fft : int, optional
        FFT length (:func:`.convolve.fft_length` by default).
    """
    oa = OverlapAdd(kernels, n_mics, n_fft=n_fft)
    if not 0 <= delay < oa.n_k:
        raise ParameterError(f"delay={delay} must lie in [0, {oa.n_k})")
    done = 0  # convolution samples produced so far

    def emit(y: np.ndarray) -> None:
        nonlocal done
        i0 = done - delay
        m = y.shape[1]
        a, b = max(0, -i0), min(m, n_out - i0)
        if b > a:
            sink(i0 + a, y[:, a:b])
        done += m

    for k0 in range(0, n_out, oa.block_len):
        x = source(k0, min(k0 + oa.block_len, n_out))
        emit(oa.push(x.reshape(n_mics, oa.n_angles, x.shape[1])))
        if done - delay >= n_out:
            return
    if n_out > 0:
        emit(oa.flush())


def run_to_array(
    source: Source,
    n_out: int,
    n_mics: int,
    kernels: np.ndarray,
    delay: int,
    *,
    n_fft: int | None = None,
) -> np.ndarray:
    """:func:`run_blocks` into memory: the output, (n_mics, n_out) float64, Pa."""
    out = np.zeros((n_mics, n_out))

    def sink(i0: int, y: np.ndarray) -> None:
        out[:, i0 : i0 + y.shape[1]] = y

    run_blocks(source, n_out, n_mics, kernels, delay, sink, n_fft=n_fft)
    return out


@dataclass(frozen=True)
class Plan:
    """What Eq. 17 needs besides the force: the projection on the bank's angles (or
    circumferential orders), the responses and the quasi-static filter.

    Attributes
    ----------
    project : callable
        ``project(rows) -> (n_mics n_angles, m)``: force rows (m, n_cols), N, onto the
        kernels' angles, time-last (:func:`.project.projector`).
    ir : ndarray, shape (n_angles, n_taps)
        Bank impulse responses at those angles (or orders), Pa/(N s).
    bank_rate_hz : float
        Sample rate of ``ir`` and of the output, Hz.
    n_mics : int
    highpass_hz : float or None
        The zero-phase quasi-static high-pass (:func:`bank_kernels`); None: the exact
        docs/schema.md formula.
    n_fft : int or None
        FFT block length; the result does not depend on it (to rounding).
    """

    project: Callable[[np.ndarray], np.ndarray]
    ir: np.ndarray
    bank_rate_hz: float
    n_mics: int
    highpass_hz: float | None = None
    n_fft: int | None = None


def run_plan(plan: Plan, source: Source, n_out: int, sink: Sink) -> None:
    """:func:`run_blocks` of ``source`` (already projected, at the bank's rate) through
    ``plan``'s kernels into ``sink``."""
    kernels, delay = bank_kernels(plan.ir, plan.bank_rate_hz, plan.highpass_hz)
    run_blocks(source, n_out, plan.n_mics, kernels, delay, sink, n_fft=plan.n_fft)


def stream(
    plan: Plan,
    rows,
    read: Callable[[object, int, int], np.ndarray],
    ratio: tuple[int, int],
    sink: Sink,
    *,
    add: Source | None = None,
    n_out: int | None = None,
) -> int:
    """Eq. 17 of a force sampled at the load's rate, streamed into ``sink``.

    The rows are projected at the load's rate, the projected columns resampled to the
    bank's rate block by block (:class:`.resample.BlockResampler`; both steps are linear,
    so their order does not change the result) and convolved with the kernels.

    Parameters
    ----------
    plan : Plan
    rows : array-like, shape (n_samples, ...)
        The force at the load's rate (an array or an open HDF5 dataset); only its length
        and ``read`` touch it.
    read : callable
        ``read(rows, lo, hi) -> ndarray (hi - lo, n_cols)`` float64, N: rows ``lo..hi``
        as ``plan.project`` takes them.
    ratio : (int, int)
        ``(up, down)``: bank rate / load rate (:func:`.resample.rational_ratio`).
    sink : Sink
        Receives the output, (n_mics, m) Pa blocks in order.
    add : Source, optional
        A source added after the resampling (pulses at the bank's rate, already projected).
    n_out : int, optional
        Output samples [default: all, ``ceil(n_samples up / down)``].

    Returns
    -------
    int
        Output samples written.
    """
    rs = BlockResampler(rows, *ratio, read=lambda a, lo, hi: plan.project(read(a, lo, hi)), axis=-1)
    source = rs.block
    if add is not None:

        def source(k0: int, k1: int) -> np.ndarray:
            return rs.block(k0, k1) + add(k0, k1)

    n_out = rs.n_out if n_out is None else n_out
    run_plan(plan, source, n_out, sink)
    return n_out


def stream_to_array(plan: Plan, rows, read, ratio: tuple[int, int]) -> np.ndarray:
    """:func:`stream` into memory: the output, (n_mics, n_out) float64, Pa."""
    up, down = ratio
    out = np.zeros((plan.n_mics, resampled_length(len(rows), up, down)))

    def sink(i0: int, y: np.ndarray) -> None:
        out[:, i0 : i0 + y.shape[1]] = y

    stream(plan, rows, read, ratio, sink)
    return out


def synthesize(
    load: np.ndarray,
    bin_deg: np.ndarray,
    load_rate_hz: float,
    ir: np.ndarray,
    phi_deg: np.ndarray,
    bank_rate_hz: float,
    mic_theta_deg,
    *,
    highpass_hz: float | None = None,
    n_fft: int | None = None,
    interp: str = "linear",
) -> np.ndarray:
    """On-shell pressure of a load field (Eq. 17); a wrapper around :func:`run_blocks`.

    Parameters
    ----------
    load : ndarray, shape (n_samples, n_bins)
        Radial force on the shell per mill-frame bin, N, at ``load_rate_hz``.
    bin_deg : ndarray, shape (n_bins,)
        Bin-centre theta, degrees.
    load_rate_hz : float
        Sample rate of ``load``, Hz. If it differs from ``bank_rate_hz`` the load is
        resampled (polyphase, anti-aliased: :mod:`.resample`).
    ir : ndarray, shape (n_angles, n_taps)
        Bank impulse responses, Pa/(N s); tap 0 at the impulse.
    phi_deg : ndarray, shape (n_angles,)
        Bank angles, ascending in [0, 360), degrees.
    bank_rate_hz : float
        Bank sample rate, Hz.
    mic_theta_deg : float or sequence of float (n_mics,)
        Mill-frame microphone positions, degrees.
    highpass_hz : float, optional
        Remove the load's content below this frequency with the zero-phase high-pass of
        :func:`.convolve.highpass_kernels` (``synth`` passes the bank's ``band_hz[0]``).
        ``None`` (default): exactly the docs/schema.md formula.
    n_fft : int, optional
        FFT block length; the result does not depend on it (to rounding).
    interp : {"linear", "nearest"}
        Interpolation of the bank between its angles (:func:`.project.bank_weights`);
        ``"linear"`` is the docs/schema.md formula.

    Returns
    -------
    ndarray, shape (n_mics, n_out), float64
        Pressure, Pa, ``n_out = ceil(n_samples bank_rate_hz / load_rate_hz)``; sample ``k``
        at the load's ``t0 + k / bank_rate_hz``.
    """
    x = np.asarray(load)
    if x.ndim != 2:
        raise ParameterError(f"load has shape {x.shape}; expected (n_samples, n_bins)")
    if not np.all(np.isfinite(x)):
        raise ParameterError("load holds NaN or infinite values")
    mics = np.atleast_1d(np.asarray(mic_theta_deg, dtype=np.float64))
    weights = bank_weights(bin_deg, phi_deg, mics, interp=interp)
    if weights.shape[1] != x.shape[1]:
        raise ParameterError(
            f"bin_deg has {weights.shape[1]} entries for {x.shape[1]} load columns"
        )
    plan = Plan(projector(weights), ir, bank_rate_hz, mics.size, highpass_hz, n_fft)
    ratio = rational_ratio(load_rate_hz, bank_rate_hz)
    return stream_to_array(plan, x, lambda a, lo, hi: np.asarray(a[lo:hi], np.float64), ratio)


def synthesize_exact(
    orders: np.ndarray,
    load_rate_hz: float,
    model,
    mic_theta_deg,
    *,
    highpass_hz: float | None = None,
    n_fft: int | None = None,
) -> np.ndarray:
    """On-shell pressure of a load given by its circumferential orders (Eq. 17 at exact
    angles, :mod:`.orders`); a wrapper around :func:`run_blocks`.

    Parameters
    ----------
    orders : ndarray, shape (n_samples, 2, N + 1)
        ``[:, 0, n] = sum_i f_i cos(n theta_i)``, ``[:, 1, n] = sum_i f_i sin(n theta_i)``,
        N, at ``load_rate_hz`` (the layout of ``/shell/orders_n``).
    load_rate_hz : float
        Sample rate of ``orders``, Hz (resampled to the bank's rate when it differs).
    model : BankModel
        :func:`millacoustic.bankmodels.get`: the response at any phi.
    mic_theta_deg : float or sequence of float (n_mics,)
        Mill-frame microphone positions, degrees.
    highpass_hz : float, optional
        The quasi-static high-pass (:func:`.convolve.highpass_kernels`); None: none.
    n_fft : int, optional
        FFT block length.

    Returns
    -------
    ndarray, shape (n_mics, n_out), float64
        Pressure, Pa, ``n_out = ceil(n_samples bank_rate / load_rate_hz)``.
    """
    from .orders import bank_orders, order_weights

    x = np.asarray(orders, dtype=np.float64)
    if x.ndim != 3 or x.shape[1] != 2 or x.shape[2] < 1:
        raise ParameterError(f"orders have shape {x.shape}; expected (n_samples, 2, N + 1)")
    if not np.all(np.isfinite(x)):
        raise ParameterError("orders hold NaN or infinite values")
    n_max = x.shape[2] - 1
    mics = np.atleast_1d(np.asarray(mic_theta_deg, dtype=np.float64))
    fs = float(model.sample_rate_hz)
    ir, _ = bank_orders(model, n_max)
    plan = Plan(projector(order_weights(n_max, mics)), ir, fs, mics.size, highpass_hz, n_fft)
    flat = x.reshape(x.shape[0], -1)
    return stream_to_array(plan, flat, lambda a, lo, hi: a[lo:hi], rational_ratio(load_rate_hz, fs))
