"""Mill orders: the periodicity of the power envelope.

The *mill frequency* is the fundamental ``f`` of the periodic part of the power envelope
``e[n]`` (the microphone turns with the shell, so its power repeats once per turn). It is
found by harmonic combs: with the Hann-windowed, detrended envelope ``x[n] w[n]`` and its
discrete-time Fourier transform ``X(nu)``, ::

    S_K(f) = sum_{k=1..K} |X(k f)|^2 / N(k f)

where ``N(nu)`` is the noise floor of the periodogram (a running median over three
orders, divided by ln 2, the median of an exponential variable). ``S_K`` is the
log-likelihood of a periodic signal with ``K`` harmonics in locally white Gaussian noise;
harmonic ``k`` pins ``k f``, i.e. ``f`` to ``1 / k`` of its own error, so the maximiser
resolves ``f`` to a small fraction of the FFT bin ``1 / T``.

1. Search: ``S_K`` on a grid (step ``1 / (6 N T)``, zero-padded periodogram) over
   ``nominal * (1 +- window)`` for ``K`` in :func:`comb_sets` (1, 2, 4, 8, N).
2. Significance: each comb's grid maximum against a Monte Carlo null for the record's own
   length, rate, orders and window (white-noise envelopes through the same spectrum,
   floor and grid; the floor, estimated from a few tens of bins, fattens the tail far
   beyond a Gamma law), a Gumbel law fitted by moments, Bonferroni over the combs:
   ``confidence = 1 - FAP``.
3. Coarse estimate: the most significant comb's maximum, refined with the exact DTFT.
4. Harmonic ladder (:func:`harmonic_ladder`): each harmonic standing ``SNR_USE`` times
   above the floor confines ``f`` to its main lobe ``(nu_k +- h_k) / k``; the bracket
   narrows with ``k`` (strong lines first, then the weak ones) and the comb over those
   harmonics is maximised inside it (bounded Brent, weights fixed).
5. Uncertainty: :func:`comb_uncertainty`, a sandwich variance with the envelope's
   cyclostationary noise (:func:`residual_variance`).

:func:`frequency_uncertainty` is the white-noise bound used for a single line (the lifter
peak): for a sinusoid of amplitude ``A`` in white noise of variance ``sigma^2`` and window
``w`` (centred sample index ``m``)
``var(omega) = (sigma^2 / A^2) * 2 sum(w^2 m^2) / (sum(w m^2))^2`` (rad/sample)^2, which
for the rectangular window is the Cramer-Rao bound ``24 sigma^2 / (A^2 N^3)``, with
``A^2 / sigma^2 = 4 R sum(w^2) / sum(w)^2`` and ``R`` the peak-to-floor ratio.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numba
import numpy as np
from scipy import fft as spfft
from scipy import ndimage, optimize
from scipy import signal as sps

from .._numba import njit_opts
from ..defaults import SEARCH_WINDOW
from ..errors import ParameterError

#: a harmonic "stands out" when its periodogram exceeds the floor by this factor
SNR_USE = 10.0
#: half-width (in orders) of the search for each harmonic's own peak
LOCAL_ORDERS = 0.3
#: a line confines ``f`` to its main lobe, or to this many of its own standard
#: uncertainties where that is wider (a weak line's peak wanders with the noise)
LOBE_SIGMAS = 5.0
#: a line this far above the floor sits well inside half a bin of its harmonic: such lines
#: set the ladder's bracket before the weaker ones are looked for
SNR_LADDER = 10.0 * SNR_USE
#: confidence at or above which the signal is called periodic (FAP <= 1e-3)
CONFIDENCE_PERIODIC = 0.999
#: seed of the Monte Carlo null when no generator is given
NULL_SEED = 20110811


@dataclass(frozen=True)
class Spectrum:
    """Hann-windowed periodogram of a detrended envelope, with its noise floor.

    Attributes
    ----------
    xw : ndarray (n,)
        Windowed, detrended envelope (the DTFT is taken of this).
    x, w : ndarray (n,)
        Detrended envelope and the Hann window.
    rate_hz : float
        Sampling rate of the envelope, Hz.
    freq_hz : ndarray (m,)
        Frequencies of the zero-padded periodogram, Hz.
    power : ndarray (m,)
        ``|X(freq)|^2``, (Pa^2)^2 (zero padding does not change ``|X|`` at a frequency).
    floor_freq_hz, floor : ndarray (m0,)
        Noise floor of ``power`` on the unpadded bins.
    mean_level : float
        Mean of the envelope (Pa^2), for relative harmonic amplitudes.
    window_sum, window_sq_sum : float
        ``sum(w)``, ``sum(w^2)``.
    """

    xw: np.ndarray
    x: np.ndarray
    w: np.ndarray
    rate_hz: float
    freq_hz: np.ndarray
    power: np.ndarray
    floor_freq_hz: np.ndarray
    floor: np.ndarray
    mean_level: float
    window_sum: float
    window_sq_sum: float
    gain: float  #: 2 sum(w^2 m^2) / (sum(w m^2))^2, see the module docstring
    floor_width_hz: float = 0.0  #: width of the running median

    @property
    def duration_s(self) -> float:
        return self.xw.size / self.rate_hz

    def floor_at(self, f_hz) -> np.ndarray:
        """Noise floor at ``f_hz`` (linear interpolation)."""
        return np.interp(f_hz, self.floor_freq_hz, self.floor)

    def power_interp(self, f_hz) -> np.ndarray:
        """``|X(f)|^2`` interpolated on the zero-padded periodogram."""
        return np.interp(f_hz, self.freq_hz, self.power)

    def power_exact(self, f_hz) -> np.ndarray:
        """``|X(f)|^2`` by direct DTFT, shape of ``f_hz``."""
        return np.abs(dtft(self.xw, np.atleast_1d(f_hz), self.rate_hz)) ** 2

    def relative_amplitude(self, p) -> np.ndarray:
        """Sinusoid amplitude for periodogram value(s) ``p``, relative to the mean level."""
        a = 2.0 * np.sqrt(np.asarray(p)) / self.window_sum
        return a / self.mean_level if self.mean_level > 0 else a * np.nan


@numba.njit(**njit_opts)
def _dtft_kernel(x: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``X[j] = sum_n x[n] exp(-i omega[j] n)``; ``omega`` in rad/sample, ``x`` float64."""
    out = np.empty(omega.size, dtype=np.complex128)
    for j in range(omega.size):
        re = 0.0
        im = 0.0
        w = omega[j]
        for n in range(x.size):
            re += x[n] * np.cos(w * n)
            im -= x[n] * np.sin(w * n)
        out[j] = re + 1j * im
    return out


def dtft(x: np.ndarray, freq_hz: np.ndarray, rate_hz: float) -> np.ndarray:
    """Discrete-time Fourier transform ``X(f) = sum_n x[n] exp(-2 pi i f n / rate)``.

    A wrapper around the compiled kernel ``_dtft_kernel`` (its twin is
    ``tests/naive_compare.naive_dtft``).

    Parameters
    ----------
    x : ndarray (n,)
        Samples.
    freq_hz : array_like (m,)
        Frequencies, Hz (any, not only FFT bins).
    rate_hz : float
        Sampling rate, Hz.

    Returns
    -------
    ndarray (m,) complex
    """
    f = np.asarray(freq_hz, dtype=np.float64).ravel()
    xf = np.ascontiguousarray(x, dtype=np.float64)
    return _dtft_kernel(xf, f * (2.0 * np.pi / rate_hz))


def envelope_spectrum(
    envelope: np.ndarray, rate_hz: float, *, floor_width_hz: float, pad: int = 8
) -> Spectrum:
    """Periodogram of the linearly detrended, Hann-windowed envelope and its noise floor.

    Parameters
    ----------
    envelope : ndarray (n,)
        Power envelope, Pa^2.
    rate_hz : float
        Its rate, Hz.
    floor_width_hz : float
        Width of the running median that gives the noise floor, Hz (three mill orders).
    pad : int
        Zero-padding factor of the periodogram used for the coarse search.
    """
    e = np.asarray(envelope, dtype=np.float64)
    n = e.size
    w = sps.windows.hann(n, sym=False)
    x = sps.detrend(e, type="linear")
    xw = x * w
    nfft = spfft.next_fast_len(pad * n)
    power = np.abs(spfft.rfft(xw, nfft)) ** 2
    freq = spfft.rfftfreq(nfft, 1.0 / rate_hz)
    p0 = np.abs(spfft.rfft(xw)) ** 2
    f0 = spfft.rfftfreq(n, 1.0 / rate_hz)
    width = max(9, int(round(floor_width_hz * n / rate_hz)) | 1)
    floor = ndimage.median_filter(p0, size=width, mode="nearest") / np.log(2.0)
    floor = np.maximum(floor, np.finfo(float).tiny + 1e-300)
    m = np.arange(n) - (n - 1) / 2.0
    gain = 2.0 * np.sum(w**2 * m**2) / np.sum(w * m**2) ** 2
    return Spectrum(
        xw,
        x,
        w,
        float(rate_hz),
        freq,
        power,
        f0,
        floor,
        float(e.mean()),
        float(w.sum()),
        float(np.sum(w**2)),
        float(gain),
        float(floor_width_hz),
    )


@dataclass(frozen=True)
class CombFit:
    """Result of the harmonic-comb fit.

    Attributes
    ----------
    frequency_hz, uncertainty_hz : float
        Mill frequency and its standard uncertainty, Hz (NaN when not periodic).
    confidence : float
        ``1 - false_alarm_probability``, in [0, 1].
    periodic : bool
        ``confidence >= CONFIDENCE_PERIODIC``.
    statistic : float
        Grid maximum of the most significant comb ``S_K`` (about ``K`` under noise alone).
    n_orders : int
        Harmonics in the longest comb, 1..n_orders.
    comb_orders : int
        ``K`` of the most significant comb (one of :func:`comb_sets`).
    used_orders : ndarray of int
        Harmonics that stood out and refined the estimate.
    peak_hz : float
        The maximiser of ``S`` whether or not it is significant, Hz.
    grid_hz, grid_statistic : ndarray
        The coarse search of the most significant comb, for plots.
    """

    frequency_hz: float
    uncertainty_hz: float
    confidence: float
    false_alarm_probability: float
    periodic: bool
    statistic: float
    n_orders: int
    comb_orders: int
    used_orders: np.ndarray
    peak_hz: float
    grid_hz: np.ndarray
    grid_statistic: np.ndarray


def _comb(
    spec: Spectrum,
    f: np.ndarray,
    orders: np.ndarray,
    exact: bool,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """``S(f)``; with ``weights`` (one per order) instead of ``1 / N(k f)``."""
    kf = np.outer(np.atleast_1d(f), orders)
    p = spec.power_exact(kf.ravel()).reshape(kf.shape) if exact else spec.power_interp(kf)
    if weights is None:
        return np.sum(p / spec.floor_at(kf), axis=1)
    return p @ weights


def comb_sets(n_orders: int) -> tuple[int, ...]:
    """Sizes ``K`` of the combs ``1..K`` that are tried: 1, 2, 4, 8, ... and ``n_orders``.

    A mill whose power has one or two strong harmonics is found by the short combs; one
    with many (sharp impacts, lifters) by the long one.
    """
    ks = [k for k in (1, 2, 4, 8) if k < n_orders]
    return (*ks, n_orders)


def _grid(duration_s: float, nominal_hz: float, n_orders: int, window: float):
    """Search grid over ``nominal * (1 +- window)`` with step ``1 / (6 K T)``."""
    step = 1.0 / (6.0 * n_orders * duration_s)
    grid = np.arange(nominal_hz * (1 - window), nominal_hz * (1 + window) + step, step)
    return grid, step


def _comb_sets_on_grid(spec: Spectrum, grid: np.ndarray, n_orders: int, ksets) -> np.ndarray:
    """``S_K(f)`` on the grid for each ``K`` of ``ksets`` (interpolated periodogram),
    shape (n_grid, n_sets)."""
    kf = np.outer(grid, np.arange(1, n_orders + 1))
    terms = spec.power_interp(kf) / spec.floor_at(kf)
    cum = np.cumsum(terms, axis=1)
    return cum[:, [k - 1 for k in ksets]]


def comb_fit(
    spec: Spectrum,
    *,
    nominal_hz: float,
    n_orders: int,
    window: float = SEARCH_WINDOW,
    rng: np.random.Generator | None = None,
    n_surrogates: int = 64,
) -> CombFit:
    """Harmonic-comb estimate of the mill frequency (see the module docstring).

    Parameters
    ----------
    spec : Spectrum
        From :func:`envelope_spectrum`.
    nominal_hz : float
        Nominal mill frequency (mill speed / 60), Hz; the search covers
        ``nominal_hz * (1 +- window)``.
    n_orders : int
        Harmonics 1..n_orders in the comb; ``n_orders * nominal_hz * (1 + window)`` must be
        below the envelope's Nyquist frequency.
    window : float
        Relative half-width of the search window (0.15 = +-15 %).
    rng : numpy.random.Generator, optional
        Source of the Monte Carlo null [default: seeded with :data:`NULL_SEED`, so the
        confidence of a record is reproducible].
    n_surrogates : int
        Noise records in the null (64: about 0.1 s for 30 s at 100 Hz).

    Notes
    -----
    The refinement holds the weights ``1 / N(k f)`` at their values at the grid maximum:
    the floor is a noisy running median, and letting it vary with ``f`` would pull the
    maximiser along its slope.
    """
    if not 0 < window < 0.5:
        raise ParameterError(f"search window={window} must be in (0, 0.5)")
    orders = np.arange(1, n_orders + 1, dtype=np.float64)
    T = spec.duration_s
    lo, hi = nominal_hz * (1 - window), nominal_hz * (1 + window)
    grid, step = _grid(T, nominal_hz, n_orders, window)
    ksets = comb_sets(n_orders)
    s_sets = _comb_sets_on_grid(spec, grid, n_orders, ksets)  # (n_grid, n_sets)
    # Significance: each comb 1..K_j against its Monte Carlo null, Bonferroni over the sets.
    null_args = (
        spec.xw.size,
        spec.rate_hz,
        nominal_hz,
        n_orders,
        window,
        spec.floor_width_hz,
        n_surrogates,
    )
    if rng is None:
        null = _default_null(*null_args)
    else:
        null = null_grid_maxima(*null_args, rng=rng)
    stat_sets = s_sets.max(axis=0)
    fap_sets = np.array([gumbel_sf(float(stat_sets[j]), null[:, j]) for j in range(len(ksets))])
    best = int(np.argmin(fap_sets))
    fap = float(min(1.0, len(ksets) * fap_sets[best]))
    confidence = 1.0 - fap
    k_best = ksets[best]
    s_grid = s_sets[:, best]
    stat = float(stat_sets[best])
    # Coarse estimate: the most significant comb's maximum, refined (exact DTFT, bounded
    # Brent within +-3 steps = +-1/(2 K T), inside the main lobe of its highest harmonic),
    # weights held at the grid point.
    i = int(np.argmax(s_grid))
    a, b = max(grid[i] - 3 * step, lo), min(grid[i] + 3 * step, hi)
    first = orders[:k_best]
    wts = 1.0 / spec.floor_at(orders * grid[i])
    res = optimize.minimize_scalar(
        lambda f: -_comb(spec, np.array([f]), first, True, wts[:k_best])[0],
        bounds=(a, b),
        method="bounded",
        options={"xatol": 1e-9 * nominal_hz},
    )
    f_hat = float(res.x)
    # The harmonics that stand out give the estimate and its uncertainty, found by the
    # harmonic ladder (:func:`harmonic_ladder`): the strongest identifiable lines first.
    sel, lo_b, hi_b, f_cur = harmonic_ladder(spec, orders, f_hat, lo, hi)
    used = orders[sel]
    if used.size:
        wts = 1.0 / spec.floor_at(orders * f_cur)
        res = optimize.minimize_scalar(
            lambda f: -_comb(spec, np.array([f]), used, True, wts[sel])[0],
            bounds=(lo_b, hi_b),
            method="bounded",
            options={"xatol": 1e-9 * nominal_hz},
        )
        f_hat = float(res.x)
    if used.size:
        var_n = residual_variance(spec, f_hat, n_orders)
        unc = comb_uncertainty(spec, f_hat, used, wts[sel], var_n)
    else:
        unc = float("nan")
    periodic = confidence >= CONFIDENCE_PERIODIC
    return CombFit(
        frequency_hz=f_hat if periodic else float("nan"),
        uncertainty_hz=unc if periodic else float("nan"),
        confidence=confidence,
        false_alarm_probability=fap,
        periodic=bool(periodic),
        statistic=stat,
        n_orders=int(n_orders),
        comb_orders=int(k_best),
        used_orders=used.astype(int),
        peak_hz=f_hat,
        grid_hz=grid,
        grid_statistic=s_grid,
    )


def _window_peak(spec: Spectrum, lo_hz: float, hi_hz: float) -> int:
    """Index (zero-padded periodogram) of the highest local maximum strictly inside
    ``[lo_hz, hi_hz]`` (the skirt of a line outside it is no peak); -1 if none."""
    i0 = int(np.searchsorted(spec.freq_hz, lo_hz, side="left"))
    i1 = int(np.searchsorted(spec.freq_hz, hi_hz, side="right"))
    if i1 - i0 < 3:
        return -1
    pw = spec.power
    inner = np.arange(i0 + 1, i1 - 1)
    peaks = inner[(pw[inner] > pw[inner - 1]) & (pw[inner] >= pw[inner + 1])]
    if peaks.size == 0:
        return -1
    return int(peaks[int(np.argmax(pw[peaks]))])


def harmonic_ladder(
    spec: Spectrum, orders: np.ndarray, f_start: float, lo_hz: float, hi_hz: float
) -> tuple[np.ndarray, float, float, float]:
    """The harmonics that stand out, and the bracket of ``f`` that they allow.

    Harmonic ``k`` is looked for within ``k f +- reach_k``, ``reach_k = k * (half the
    bracket) + 1 / (2 T)`` (at most ``LOCAL_ORDERS`` orders), ``f`` the bracket's
    midpoint. Its peak ``nu_k``, standing ``SNR_USE`` times above the floor, confines
    ``f`` to its main lobe ``(nu_k +- h_k) / k``, ``h_k = max(1 / (2 T), LOBE_SIGMAS
    u_k)`` (``u_k`` the line's own white-noise uncertainty, see
    :func:`frequency_uncertainty`), and the bracket is the intersection; it narrows as
    ``k`` grows. A line whose lobe falls outside the bracket of the lines before it is not
    a harmonic of the same ``f`` and is left out.

    The ladder is climbed twice: first with the strong lines alone (``SNR_LADDER``), whose
    peaks sit well inside half a bin of ``k f``, then again over the orders left, with
    every line that stands out. A weak harmonic's peak wanders with the noise (and a noise
    peak may pass ``SNR_USE``); climbed in one go, such a line would narrow the bracket
    onto a wrong lobe and then shut out a strong line further up.

    Parameters
    ----------
    spec : Spectrum
    orders : ndarray of float
        Harmonics 1..K that may be used.
    f_start : float
        The coarse estimate, Hz.
    lo_hz, hi_hz : float
        The search window, Hz (the initial bracket).

    Returns
    -------
    sel : ndarray of bool (K,)
        Harmonics taken.
    lo_b, hi_b : float
        The bracket, Hz.
    f_cur : float
        Its midpoint (``f_start`` if no harmonic stood out), Hz.
    """
    T = spec.duration_s
    half = 0.5 / T
    nyq = 0.5 * spec.rate_hz
    lo_b, hi_b, f_cur = lo_hz, hi_hz, f_start
    sel = np.zeros(orders.size, dtype=bool)
    for threshold in (SNR_LADDER, SNR_USE):
        for j, k in enumerate(orders):
            if sel[j]:
                continue
            reach = min(LOCAL_ORDERS * f_cur, k * 0.5 * (hi_b - lo_b) + half)
            lo_k, hi_k = k * f_cur - reach, k * f_cur + reach
            if hi_k >= nyq:
                break
            i = _window_peak(spec, lo_k, hi_k)
            if i < 0 or not spec.power[i] / float(spec.floor_at(spec.freq_hz[i])) > threshold / 2:
                continue  # nothing near the threshold on the padded periodogram
            nu, pk = refine_peak(spec, lo_k, hi_k)
            r = pk / float(spec.floor_at(nu))
            if not r > threshold:
                continue
            u = frequency_uncertainty(spec, np.array([1.0]), np.array([r]))
            h = max(half, LOBE_SIGMAS * u) if np.isfinite(u) else half
            new_lo, new_hi = max(lo_b, (nu - h) / k), min(hi_b, (nu + h) / k)
            if new_lo >= new_hi:
                continue
            lo_b, hi_b = new_lo, new_hi
            f_cur = 0.5 * (lo_b + hi_b)
            sel[j] = True
    return sel, lo_b, hi_b, f_cur


def null_grid_maxima(
    n: int,
    rate_hz: float,
    nominal_hz: float,
    n_orders: int,
    window: float,
    floor_width_hz: float,
    n_surrogates: int = 64,
    *,
    rng: np.random.Generator,
) -> np.ndarray:
    """Grid maxima of the comb ``S`` for white-noise envelopes of ``n`` samples.

    Each surrogate goes through :func:`envelope_spectrum` and the coarse grid of
    :func:`comb_fit` exactly as a record does.

    Returns
    -------
    ndarray (n_surrogates, n_sets)
        One column per comb of :func:`comb_sets`.
    """
    T = n / rate_hz
    grid, _ = _grid(T, nominal_hz, n_orders, window)
    ksets = comb_sets(n_orders)
    out = np.empty((n_surrogates, len(ksets)))
    for i in range(n_surrogates):
        sp = envelope_spectrum(1.0 + rng.standard_normal(n), rate_hz, floor_width_hz=floor_width_hz)
        out[i] = _comb_sets_on_grid(sp, grid, n_orders, ksets).max(axis=0)
    return out


@functools.lru_cache(maxsize=16)
def _default_null(*args) -> np.ndarray:
    """:func:`null_grid_maxima` from the fixed seed :data:`NULL_SEED`, kept per parameters
    (two records of one comparison usually share them)."""
    out = null_grid_maxima(*args, rng=np.random.default_rng(NULL_SEED))
    out.flags.writeable = False
    return out


def gumbel_sf(x: float, maxima: np.ndarray) -> float:
    """``P(max > x)`` for a Gumbel law fitted to ``maxima`` by moments."""
    beta = float(np.std(maxima)) * np.sqrt(6.0) / np.pi
    mu = float(np.mean(maxima)) - np.euler_gamma * beta
    if not beta > 0:
        return float(x <= mu)
    return float(-np.expm1(-np.exp(-(x - mu) / beta)))


def frequency_uncertainty(spec: Spectrum, orders: np.ndarray, ratio: np.ndarray) -> float:
    """Standard uncertainty of the fundamental from harmonics ``orders`` (Hz).

    ``ratio`` is each harmonic's periodogram over the floor; its signal part ``ratio - 1``
    gives ``A^2 / sigma^2`` (module docstring). NaN if no harmonic stands out.
    """
    r = np.asarray(ratio, dtype=np.float64) - 1.0
    k = np.asarray(orders, dtype=np.float64)
    ok = r > 0
    if not np.any(ok):
        return float("nan")
    a2_s2 = 4.0 * r[ok] * spec.window_sq_sum / spec.window_sum**2
    var_omega_k = spec.gain / a2_s2  # (rad / sample)^2, of k * omega
    inv = np.sum(k[ok] ** 2 / var_omega_k)
    return float(np.sqrt(1.0 / inv) * spec.rate_hz / (2.0 * np.pi))


def residual_variance(
    spec: Spectrum, f_hz: float, n_orders: int, *, n_phase_bins: int = 48
) -> np.ndarray:
    """Variance of the envelope's noise at each sample, as it varies over the revolution.

    The envelope's noise is cyclostationary (its level follows the power), so it is the
    residual of a least-squares fit of harmonics ``0..n_orders`` of ``f_hz``, squared and
    averaged in ``n_phase_bins`` bins of the revolution phase.

    Returns
    -------
    ndarray (n,)
        (Pa^2)^2 per sample.
    """
    n = spec.x.size
    t = np.arange(n) / spec.rate_hz
    k = np.arange(1, n_orders + 1)
    k = k[k * f_hz < 0.5 * spec.rate_hz]
    ph = 2 * np.pi * f_hz * np.outer(t, k)
    A = np.column_stack([np.ones(n), np.cos(ph), np.sin(ph)])
    coef = np.linalg.solve(A.T @ A, A.T @ spec.x)  # near-orthogonal columns: well posed
    r2 = (spec.x - A @ coef) ** 2
    b = np.minimum((np.mod(f_hz * t, 1.0) * n_phase_bins).astype(np.int64), n_phase_bins - 1)
    cnt = np.bincount(b, minlength=n_phase_bins)
    var_b = np.bincount(b, weights=r2, minlength=n_phase_bins) / np.maximum(cnt, 1)
    dof = n / max(n - A.shape[1], 1)  # the fit absorbed A.shape[1] degrees of freedom
    return var_b[b] * dof


def comb_uncertainty(
    spec: Spectrum, f_hz: float, orders: np.ndarray, weights: np.ndarray, noise_var: np.ndarray
) -> float:
    """Standard uncertainty (Hz) of the maximiser of the comb over ``orders`` (sandwich).

    To first order the estimate moves by ``-g / F''``, with ``F(f) = sum_k W_k |X(kf)|^2``
    and ``g = dF/df`` linear in the noise: ``g = sum_n c_n r_n``. With independent noise of
    variance ``noise_var[n]`` (cyclostationary: its level follows the revolution),
    ``var(f) = sum_n c_n^2 noise_var[n] / F''^2``. Unlike the white-noise bound
    (:func:`frequency_uncertainty`) this counts that the noise at the harmonics is correlated
    when the noise level itself turns with the mill.
    """
    k = np.asarray(orders, dtype=np.float64)
    n = np.arange(spec.x.size)
    fs = spec.rate_hz
    c = np.zeros(n.size)
    tn = -2j * np.pi * n / fs
    for kk, wk in zip(k, weights, strict=True):
        e = spec.w * np.exp(-2j * np.pi * kk * f_hz * n / fs)  # E_k[n]
        X = np.dot(spec.x, e)
        D = np.dot(spec.x, tn * e)
        c += (2.0 * kk * wk) * np.real(np.conj(e) * D + np.conj(X) * tn * e)
    var_g = float(np.sum(c**2 * noise_var))

    def F(f):
        return _comb(spec, np.array([f]), k, True, weights)[0]

    h = 1e-3 / (k.max() * spec.duration_s)
    f2 = (F(f_hz + h) - 2.0 * F(f_hz) + F(f_hz - h)) / h**2
    if not f2 < 0:
        return float("nan")
    return float(np.sqrt(var_g) / abs(f2))


def refine_peak(spec: Spectrum, lo_hz: float, hi_hz: float) -> tuple[float, float]:
    """Frequency (Hz) and ``|X|^2`` of the highest periodogram peak in ``[lo_hz, hi_hz]``.

    The highest local maximum of the zero-padded periodogram strictly inside the interval
    (the skirt of a line outside it is no peak), refined with the exact DTFT. NaN, NaN if
    there is none.
    """
    i = _window_peak(spec, lo_hz, hi_hz)
    if i < 0:
        return float("nan"), float("nan")
    df = spec.freq_hz[1] - spec.freq_hz[0]
    a, b = max(spec.freq_hz[i] - df, lo_hz), min(spec.freq_hz[i] + df, hi_hz)
    res = optimize.minimize_scalar(
        lambda f: -spec.power_exact(f)[0],
        bounds=(a, b),
        method="bounded",
        options={"xatol": 1e-10 * hi_hz},
    )
    return float(res.x), float(-res.fun)


@dataclass(frozen=True)
class LifterPeak:
    """The lifter peak: the highest line within half an order of ``lifter_count``."""

    order: float  #: mill order of the peak (NaN without lifters or mill frequency)
    uncertainty: float  #: standard uncertainty of ``order``
    frequency_hz: float
    snr_db: float  #: peak over the noise floor
    detected: bool  #: snr_db > 10 log10(SNR_USE)


def lifter_peak(
    spec: Spectrum, *, mill_hz: float, mill_unc_hz: float, lifter_count: int
) -> LifterPeak:
    """Order of the lifter peak (near ``lifter_count`` times the mill frequency)."""
    nan = float("nan")
    if lifter_count <= 0 or not np.isfinite(mill_hz):
        return LifterPeak(nan, nan, nan, nan, False)
    lo, hi = (lifter_count - 0.5) * mill_hz, (lifter_count + 0.5) * mill_hz
    if hi >= spec.rate_hz / 2:
        return LifterPeak(nan, nan, nan, nan, False)
    f, p = refine_peak(spec, lo, hi)
    ratio = p / float(spec.floor_at(f))
    unc_f = frequency_uncertainty(spec, np.array([1.0]), np.array([ratio]))
    order = f / mill_hz
    unc = order * np.hypot(unc_f / f, mill_unc_hz / mill_hz) if np.isfinite(unc_f) else nan
    snr_db = 10 * np.log10(ratio)
    return LifterPeak(
        float(order), float(unc), f, float(snr_db), bool(snr_db > 10 * np.log10(SNR_USE))
    )


@dataclass(frozen=True)
class HarmonicTable:
    """Orders 1..N of the mill frequency: relative amplitude and SNR."""

    orders: np.ndarray  #: (N,) int
    amplitude: np.ndarray  #: (N,) sinusoid amplitude / mean power (modulation depth)
    snr_db: np.ndarray  #: (N,) periodogram over the noise floor, dB


def harmonic_table(spec: Spectrum, mill_hz: float, n_orders: int) -> HarmonicTable:
    """Amplitudes of orders ``1..n_orders`` at the exact harmonics of ``mill_hz``."""
    k = np.arange(1, n_orders + 1)
    if not np.isfinite(mill_hz):
        nan = np.full(n_orders, np.nan)
        return HarmonicTable(k, nan, nan.copy())
    f = k * mill_hz
    ok = f < spec.rate_hz / 2
    p = np.full(n_orders, np.nan)
    p[ok] = spec.power_exact(f[ok])
    amp = spec.relative_amplitude(p)
    snr = 10 * np.log10(p / spec.floor_at(f))
    return HarmonicTable(k, amp, snr)


def order_spectrum(
    spec: Spectrum, mill_hz: float, max_order: float
) -> tuple[np.ndarray, np.ndarray]:
    """Relative amplitude spectrum against mill order ``nu / mill_hz`` up to ``max_order``.

    Returns
    -------
    order : ndarray (m,)
        Mill orders of the zero-padded periodogram bins.
    amplitude : ndarray (m,)
        Sinusoid amplitude / mean power at each bin (the paper's Fig. 11 normalises this
        to its maximum).
    """
    sel = spec.freq_hz <= max_order * mill_hz
    return spec.freq_hz[sel] / mill_hz, spec.relative_amplitude(spec.power[sel])


@dataclass(frozen=True)
class AcfPeriod:
    """Autocorrelation cross-check of the period."""

    period_s: float  #: NaN if no peak in the window
    peak: float  #: normalised autocorrelation at the period (1 = perfectly periodic)
    n_multiples: int  #: multiples of the period summed


def acf_period(
    envelope: np.ndarray,
    rate_hz: float,
    *,
    nominal_hz: float,
    window: float = SEARCH_WINDOW,
    period_hint_s: float | None = None,
) -> AcfPeriod:
    """Period from the autocorrelation of the envelope, all multiples at once.

    With ``r`` the unbiased, normalised autocorrelation, the period maximises
    ``A(tau) = sum_{m=1..M} r(m tau)`` (``M tau`` up to half the record, ``r`` interpolated
    linearly) on a fine grid, refined by a parabola through the grid maximum. Summing the
    multiples keeps a broad, noisy first peak from deciding alone.

    Parameters
    ----------
    envelope : ndarray (n,)
        Power envelope, Pa^2.
    rate_hz : float
        Its rate, Hz.
    nominal_hz, window : float
        Search ``1 / (nominal_hz (1 +- window))``.
    period_hint_s : float, optional
        Search within +-5 % of this period instead (the comb's).
    """
    nan = AcfPeriod(float("nan"), float("nan"), 0)
    x = np.asarray(envelope, dtype=np.float64) - np.mean(envelope)
    n = x.size
    spec = spfft.rfft(x, spfft.next_fast_len(2 * n))
    r = spfft.irfft(np.abs(spec) ** 2)[:n]
    r = r / (n - np.arange(n))  # unbiased
    if r[0] <= 0:
        return nan
    r = r / r[0]
    if period_hint_s is not None and np.isfinite(period_hint_s):
        lag_lo, lag_hi = 0.95 * period_hint_s * rate_hz, 1.05 * period_hint_s * rate_hz
    else:
        lag_lo = rate_hz / (nominal_hz * (1 + window))
        lag_hi = rate_hz / (nominal_hz * (1 - window))
    n_mult = int((n / 2) // lag_hi)
    if n_mult < 1 or lag_lo < 2:
        return nan
    taus = np.linspace(lag_lo, lag_hi, 1201)
    lags = np.arange(n, dtype=np.float64)
    m = np.arange(1, n_mult + 1)
    score = np.interp(np.outer(taus, m), lags, r).sum(axis=1)
    j = int(np.argmax(score))
    if j in (0, taus.size - 1):
        return nan  # no maximum inside the window
    y0, y1, y2 = score[j - 1], score[j], score[j + 1]
    den = y0 - 2 * y1 + y2
    d = 0.5 * (y0 - y2) / den if den < 0 else 0.0
    tau = taus[j] + float(np.clip(d, -0.5, 0.5)) * (taus[1] - taus[0])
    return AcfPeriod(float(tau / rate_hz), float(np.interp(tau, lags, r)), n_mult)
