"""Steps 1-4 of :func:`millacoustic.tf.stage.fit_bank`: from the hammer records to the
gated hits' spectra, the noise, the valid band and the outliers rejected.

1. :func:`check_options`, :func:`check_records`: the options, and the shapes, NaN,
   angles and sample rate of the hammer data.
2. :func:`hit_spectra`: the gate (:mod:`.gating`), the records' spectra and the noise of
   the microphone, from the data (:mod:`.deconv`).
3. :func:`valid_band_of`: a first estimate's reference level and the valid band
   (:mod:`.quality`).
4. :func:`reject_outliers`: per measured angle, the hit whose held-out error stands out.

The bank from them: :mod:`.bank_fit`; between the positions: :mod:`.fit_between`.
Method and conventions: ``docs/fit_tf.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError
from ..schema import HammerData
from . import deconv
from .bank import unique_angles
from .gating import GatedHits, GateSettings, gate_hits
from .quality import band_mask, valid_band

#: a hit is an outlier when its held-out error exceeds this many times the median
OUTLIER_RATIO = 3.0
#: ``--symmetry``: test it, apply it, or fit the full circle
SYMMETRIES = ("auto", "on", "off")


@dataclass(frozen=True)
class HitSpectra:
    """The gated hits, their spectra and the noise (:func:`hit_spectra`).

    Attributes
    ----------
    gated : GatedHits
    used : ndarray of bool, (n_hits,)
        Hits kept so far (the gate's, less the outliers once rejected).
    reasons : list of str
        Why each hit was rejected ("" if used).
    n_samples, n_fft : int
        Record length; the zero-padded FFT length (at least ``2 n_samples``).
    freq : ndarray, (n_freq,)
        Hz of the rfft bins.
    F, P : ndarray, (n_hits, n_freq) complex
        Spectra of the gated force (N) and the pressure (Pa).
    noise_rec : ndarray, (n_freq,)
        Noise variance of one record's DFT bin (Pa^2).
    noise_source : str
    scatter : ndarray, (n_freq,), or None
        The same from the scatter of the hits about their fit (None: no angle has two).
    measured : ndarray, (n_measured,)
        The distinct measured angles (deg), ascending.
    inv : ndarray of int, (n_hits,)
        Each hit's index in ``measured``.
    fs : float
    where : str
        The data's name, for messages.
    """

    gated: GatedHits
    used: np.ndarray
    reasons: list
    n_samples: int
    n_fft: int
    freq: np.ndarray
    F: np.ndarray
    P: np.ndarray
    noise_rec: np.ndarray
    noise_source: str
    scatter: np.ndarray | None
    measured: np.ndarray
    inv: np.ndarray
    fs: float
    where: str

    def sums(self, used: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``sum conj(F) P`` and ``sum |F|^2`` over each measured angle's ``used`` hits:
        (n_measured, n_freq) each."""
        used = self.used if used is None else used
        S_fp = np.zeros((self.measured.size, self.freq.size), complex)
        S_ff = np.zeros((self.measured.size, self.freq.size))
        for a in range(self.measured.size):
            m = used & (self.inv == a)
            S_fp[a] = np.sum(np.conj(self.F[m]) * self.P[m], axis=0)
            S_ff[a] = np.sum(np.abs(self.F[m]) ** 2, axis=0)
        return S_fp, S_ff


@dataclass(frozen=True)
class Band:
    """The valid band (:func:`valid_band_of`).

    Attributes
    ----------
    hz : ndarray, (2,)
    mask : ndarray of bool, (n_freq,)
        The rfft bins inside it.
    href2 : float
        Squared reference magnitude of the response, (Pa / (N s))^2.
    """

    hz: np.ndarray
    mask: np.ndarray
    href2: float


def check_options(regularisation: str, symmetric: bool | str) -> str:
    """The symmetry mode ("auto", "on", "off") of ``symmetric``; refuses unknown options.

    Raises
    ------
    ParameterError
        ``regularisation`` not one of :data:`.deconv.REGULARISATIONS`, ``symmetric`` not a
        bool or one of :data:`SYMMETRIES`.
    """
    if regularisation not in deconv.REGULARISATIONS:
        raise ParameterError(
            f"regularisation={regularisation!r} must be one of {list(deconv.REGULARISATIONS)}"
        )
    mode = {True: "on", False: "off"}.get(symmetric, symmetric)
    if mode not in SYMMETRIES:
        raise ParameterError(f"symmetry={symmetric!r} must be one of {list(SYMMETRIES)}")
    return mode


def check_records(data: HammerData) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The hammer data's force (N), pressure (Pa), angles (deg) and sample rate (Hz).

    Returns
    -------
    force, pressure : ndarray, (n_hits, n_samples) float64
    phi : ndarray, (n_hits,) float64
    fs : float

    Raises
    ------
    ParameterError
        A sample rate that is not finite and positive, mismatched shapes, records under
        256 samples, NaN or infinite values, angles outside [0, 360).
    """
    where = data.path or "hammer data"
    f = np.asarray(data.force_n)
    p = np.asarray(data.pressure_pa)
    phi = np.asarray(data.phi_deg, np.float64)
    fs = float(data.sample_rate_hz)
    if not (np.isfinite(fs) and fs > 0):
        raise ParameterError(f"{where}: sample_rate_hz={fs} must be a finite positive number")
    if f.ndim != 2 or f.shape != p.shape:
        raise ParameterError(
            f"{where}: force_n has shape {f.shape} and pressure_pa {p.shape}; "
            "they must be equal (n_hits, n_samples)"
        )
    if phi.shape != (f.shape[0],):
        raise ParameterError(f"{where}: phi_deg has shape {phi.shape} for {f.shape[0]} hits")
    if f.shape[1] < 256:
        raise ParameterError(
            f"{where}: records of {f.shape[1]} samples are too short; need at least 256"
        )
    for name, a in (("force_n", f), ("pressure_pa", p), ("phi_deg", phi)):
        if not np.all(np.isfinite(a)):
            raise ParameterError(
                f"{where}: {name} holds {int(np.sum(~np.isfinite(a)))} NaN or infinite values"
            )
    bad = (phi < 0) | (phi >= 360)
    if bad.any():
        raise ParameterError(f"{where}: phi_deg={phi[bad][0]} is outside [0, 360)")
    return f.astype(np.float64), p.astype(np.float64), phi, fs


def hit_spectra(
    force: np.ndarray,
    pressure: np.ndarray,
    phi: np.ndarray,
    fs: float,
    gate: GateSettings | None,
    where: str,
) -> HitSpectra:
    """Gate the hits, take their spectra and estimate the microphone's noise.

    The noise spectrum comes from the quiet segments of the records
    (:func:`.deconv.noise_spectrum`); the scatter of the hits about their fit checks it,
    and replaces it when the records have no quiet segment.

    Parameters
    ----------
    force, pressure : ndarray, (n_hits, n_samples)
        N and Pa, as :func:`check_records` returns them.
    phi : ndarray, (n_hits,)
        Deg.
    fs : float
        Hz.
    gate : GateSettings or None
    where : str
        The data's name, for messages.

    Returns
    -------
    HitSpectra

    Raises
    ------
    ParameterError
        No usable hit.
    """
    n_hits, n = force.shape
    g = gate_hits(force, pressure, fs, gate)
    used = g.used.copy()
    reasons = list(g.reasons)
    if not used.any():
        raise ParameterError(f"{where}: no usable hit among {n_hits}: first reason: {reasons[0]}")
    n_fft = deconv.n_fft_for(n)
    freq = np.fft.rfftfreq(n_fft, 1 / fs)
    F = deconv.spectra(g.force_n, n_fft)
    P = deconv.spectra(g.pressure_pa, n_fft)
    s, noise_source = deconv.noise_spectrum(g.pressure_pa[used], g.pulse_start[used], n_fft)
    s = np.maximum(s, (1e-9 * np.sqrt(np.mean(g.pressure_pa[used] ** 2))) ** 2)
    noise_rec = n * s
    measured, inv = unique_angles(phi)
    # the scatter of the hits about their fit: a check of the noise model, and the noise
    # itself when the records have no quiet segment
    groups = [np.flatnonzero(used & (inv == a)) for a in range(measured.size)]
    scatter = deconv.scatter_noise(F, P, groups)
    if scatter is not None and noise_source == "quietest samples":
        noise_rec, noise_source = np.maximum(scatter, noise_rec * 1e-6), "scatter across hits"
    return HitSpectra(
        g,
        used,
        reasons,
        n,
        n_fft,
        freq,
        F,
        P,
        noise_rec,
        noise_source,
        scatter,
        measured,
        inv,
        fs,
        where,
    )


def valid_band_of(sp: HitSpectra, sums: tuple[np.ndarray, np.ndarray]) -> Band:
    """The valid band, from a first estimate's reference level (:func:`.quality.valid_band`).

    The reference level ``H_ref`` is the RMS of an unregularised estimate where the force
    is within 20 dB of its peak.

    Parameters
    ----------
    sp : HitSpectra
    sums : (S_fp, S_ff)
        ``sp.sums()``.

    Raises
    ------
    ParameterError
        The force spectrum is below the noise at every frequency.
    """
    S_fp, S_ff = sums
    have = S_ff.max(axis=1) > 0
    # reference response level: a first estimate where the force is within 20 dB of its peak
    lam0 = deconv.NONE_LAMBDA * S_ff.max(axis=1, keepdims=True) + 1e-300
    H0 = deconv.solve(S_fp, S_ff, lam0, sp.fs)
    strong = (S_ff >= 1e-2 * S_ff.max(axis=1, keepdims=True)) & have[:, None]
    strong[:, 0] = False
    href2 = float(np.mean(np.abs(H0[strong]) ** 2)) if strong.any() else 1.0
    band = valid_band(sp.freq, S_ff[have], sp.noise_rec, href2, sp.fs, sp.n_samples)
    bm = band_mask(sp.freq, band)
    if bm.sum() < 2:
        raise ParameterError(
            f"{sp.where}: no valid band: the force spectrum is below the noise at every frequency"
        )
    return Band(band, bm, href2)


def reject_outliers(
    sp: HitSpectra, S_ff: np.ndarray, regularisation: str, band: Band
) -> HitSpectra:
    """Reject, per measured angle of three or more hits, the hit predicted worst by the
    others (:func:`.deconv.loo_errors`) when its error is over :data:`OUTLIER_RATIO` x the
    median of theirs and over 5 %.

    Parameters
    ----------
    sp : HitSpectra
    S_ff : ndarray, (n_measured, n_freq)
        ``sp.sums()[1]``: the regularisation of each angle's estimate.
    regularisation : str
    band : Band

    Returns
    -------
    HitSpectra
        ``sp`` with ``used`` and ``reasons`` updated.
    """
    used = sp.used.copy()
    reasons = list(sp.reasons)
    bm = band.mask
    # on the band's bins only, sliced once
    Fb, Pb = sp.F[:, bm], sp.P[:, bm]
    lam_all = deconv.regularisation(regularisation, S_ff, sp.noise_rec, band.href2, sp.fs)
    for a in range(sp.measured.size):
        idx = np.flatnonzero(used & (sp.inv == a))
        if idx.size < 3:
            continue
        e = deconv.loo_errors(Fb[idx], Pb[idx], lam_all[a][bm], None, sp.fs)
        worst = int(np.argmax(e))
        rest = np.delete(e, worst)
        if e[worst] > OUTLIER_RATIO * np.median(rest) and e[worst] > 0.05:
            i = int(idx[worst])
            used[i] = False
            reasons[i] = (
                f"outlier (held-out error {e[worst]:.3g}, "
                f"{e[worst] / np.median(rest):.1f} x the median of the others)"
            )
    return replace(sp, used=used, reasons=reasons)
