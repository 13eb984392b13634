"""What the lifters do to the sound: the mill orders of a signal's acoustic power.

A force or pressure ``x(t)`` is high-passed (4th-order Butterworth, ``highpass_hz``,
forwards and backwards) to keep its acoustic part, squared and averaged in frames of
``frame_s`` (the power envelope ``e``). The envelope's periodogram (Hann window, mean
removed) is read in mill orders ``k = f / f_mill``:

* the **share** of order ``k``: the periodogram's power within ``+- half_width`` orders of
  ``k`` over its power from order 0.5 to ``max_order`` (a fraction; a lifter count of 12
  with no lifter effect gives about ``2 half_width / max_order``);
* the **level** of order ``k``: the periodogram's largest value within that band over its
  median from order 3 to 30 (the floor), dB of power.

The lifter passage is order ``count``; a charge that answers each lifter twice a passage
puts its power at ``2 count`` (docs/dem.md, "Lifter profiles").
"""

from __future__ import annotations

import numpy as np


def power_envelope(
    x: np.ndarray, rate_hz: float, *, highpass_hz: float = 100.0, frame_s: float = 0.005
) -> tuple[np.ndarray, float]:
    """The acoustic power envelope of ``x`` and its frame rate.

    Parameters
    ----------
    x : (n,) array
        Signal (a force in N or a pressure in Pa) at ``rate_hz``.
    rate_hz : float
        Sample rate, Hz; above ``2 highpass_hz``.
    highpass_hz, frame_s : float
        High-pass corner (Hz) and frame length (s) of the envelope.

    Returns
    -------
    envelope : (m,) array
        Mean of the squared high-passed signal per frame (unit of x squared).
    frame_rate_hz : float
    """
    import scipy.signal

    if rate_hz <= 2.0 * highpass_hz:
        raise ValueError(f"rate_hz={rate_hz} must exceed twice highpass_hz={highpass_hz}")
    sos = scipy.signal.butter(4, highpass_hz, "highpass", fs=rate_hz, output="sos")
    a = scipy.signal.sosfiltfilt(sos, np.asarray(x, dtype=np.float64))
    m = max(1, int(round(frame_s * rate_hz)))
    env = np.mean(a[: a.size // m * m].reshape(-1, m) ** 2, axis=1)
    return env, rate_hz / m


def order_spectrum(env: np.ndarray, frame_rate_hz: float, f_mill_hz: float):
    """``(orders, power)``: the Hann periodogram of the mean-removed envelope in mill orders."""
    e = np.asarray(env, dtype=np.float64)
    spec = np.abs(np.fft.rfft((e - e.mean()) * np.hanning(e.size))) ** 2
    return np.fft.rfftfreq(e.size, 1.0 / frame_rate_hz) / f_mill_hz, spec


def order_shares(
    x: np.ndarray,
    rate_hz: float,
    f_mill_hz: float,
    orders=(12, 24, 36),
    *,
    half_width: float = 0.5,
    max_order: float = 60.0,
    highpass_hz: float = 100.0,
) -> dict:
    """Share and level of each of ``orders`` in the acoustic power of ``x`` (module doc).

    Returns
    -------
    dict
        ``{"share": {k: fraction}, "level_db": {k: dB above the floor}}``.
    """
    env, fr = power_envelope(x, rate_hz, highpass_hz=highpass_hz)
    order, spec = order_spectrum(env, fr, f_mill_hz)
    if order[-1] < max(orders) + half_width:
        raise ValueError(f"frame rate {fr:g} Hz does not reach order {max(orders)}")
    total = spec[(order >= 0.5) & (order <= max_order)].sum()
    floor = np.median(spec[(order >= 3) & (order <= 30)])
    share, level = {}, {}
    for k in orders:
        band = np.abs(order - k) <= max(half_width, order[1])
        share[k] = float(spec[band].sum() / total) if total > 0 else 0.0
        level[k] = float(10 * np.log10(spec[band].max() / floor)) if floor > 0 else 0.0
    return {"share": share, "level_db": level}
