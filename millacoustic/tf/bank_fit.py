"""Steps 5-9 of :func:`millacoustic.tf.stage.fit_bank`: the bank from the hits' spectra.

5. :func:`measured_responses`: each measured angle's regularised estimate (:mod:`.deconv`).
6. :func:`decide_symmetry`: apply ``G(phi) = G(360 - phi)`` or not (:mod:`.symmetry`).
7. :func:`bank_spectra`: the bank's angles (mirrored where the symmetry applies), their
   estimates and the noise per tap.
8. :func:`cut_responses`: the length, the causal fit and the fade-out (:mod:`.bank`).
9. :func:`angle_quality`: the quality datasets per bank angle and per hit.

Before them: :mod:`.fit_hits`; after them, between the positions: :mod:`.fit_between`.
Method and conventions: ``docs/fit_tf.md``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.fft

from ..errors import ParameterError
from . import deconv
from .bank import bank_angles, choose_length, fade_out
from .fit_hits import Band, HitSpectra
from .quality import snr_db
from .symmetry import SymmetryTest, symmetry_test

log = logging.getLogger("millac")

#: fraction of the IR length (and at least FADE_MIN_S) faded out at its end
FADE_FRACTION = 0.05
FADE_MIN_S = 2e-3
#: the "auto" bank is tapered to zero from band_hi to TAPER_RATIO * band_hi
TAPER_RATIO = 1.5
#: coherence is stored averaged over blocks of this many bins
COHERENCE_BLOCK = 16
#: the regularisation gain is stored averaged over blocks of this many bins
GAIN_BLOCK = 32


@dataclass(frozen=True)
class Measured:
    """Each measured angle's estimate (:func:`measured_responses`).

    Attributes
    ----------
    S_fp, S_ff : ndarray, (n_measured, n_freq)
        Summed cross- and auto-spectra of the used hits.
    have : ndarray of bool, (n_measured,)
        Angles with at least one used hit.
    phi_deg : ndarray, (n_ok,)
        Those angles.
    remap : ndarray of int, (n_ok,)
        Their rows in ``S_fp``, ``S_ff``, ``H`` and ``var``.
    H, var : ndarray, (n_measured, n_freq)
        The regularised estimate (Pa / (N s) per bin) and its noise variance.
    """

    S_fp: np.ndarray
    S_ff: np.ndarray
    have: np.ndarray
    phi_deg: np.ndarray
    remap: np.ndarray
    H: np.ndarray
    var: np.ndarray


@dataclass(frozen=True)
class Symmetry:
    """Whether the mirror symmetry is applied (:func:`decide_symmetry`)."""

    mode: str  #: "auto", "on" or "off", as asked
    applied: bool
    test: SymmetryTest
    summary: str


@dataclass(frozen=True)
class BankSpectra:
    """The bank's angles and their estimates (:func:`bank_spectra`).

    Attributes
    ----------
    phi_deg : ndarray, (n_bank,)
    sources, pairs : list
        Per bank angle: the indices into ``Measured.phi_deg`` pooled into it, and the
        mirrored pair it came from (None if none), as :func:`.bank.bank_angles`.
    S_ff, lam : ndarray, (n_bank, n_freq)
        Pooled force auto-spectra (N^2) and the regularisation.
    H : ndarray, (n_bank, n_freq) complex
        The estimate, tapered above the band (``"auto"``).
    taper : ndarray, (n_freq,)
    h_full : ndarray, (n_bank, n_fft)
        Its inverse FFT, circular (negative times at the end).
    acausal : ndarray, (n_bank,)
        Energy fraction at negative times.
    noise_tap : ndarray, (n_bank,)
        Noise variance per tap of the response (from the noise model).
    """

    phi_deg: np.ndarray
    sources: list
    pairs: list
    S_ff: np.ndarray
    lam: np.ndarray
    H: np.ndarray
    taper: np.ndarray
    h_full: np.ndarray
    acausal: np.ndarray
    noise_tap: np.ndarray


@dataclass(frozen=True)
class Responses:
    """The bank's responses, cut and faded (:func:`cut_responses`)."""

    ir: np.ndarray  #: (n_bank, n_taps), Pa per N s
    misfit: np.ndarray  #: (n_bank,) relative in-band misfit of the causal fit
    n_taps: int
    fade: np.ndarray  #: (n_taps,) the fade-out applied


def _blocks(a: np.ndarray, block: int) -> np.ndarray:
    """Mean over consecutive blocks of ``block`` columns (the last one may be shorter)."""
    n = a.shape[1]
    n_out = -(-n // block)
    pad = np.full((a.shape[0], n_out * block - n), np.nan)
    return np.nanmean(np.concatenate([a, pad], axis=1).reshape(a.shape[0], n_out, block), axis=2)


def measured_responses(sp: HitSpectra, regularisation: str, band: Band) -> Measured:
    """Each measured angle's regularised estimate and its noise variance.

    Raises
    ------
    ParameterError
        Fewer than two distinct angles with a usable hit.
    """
    S_fp, S_ff = sp.sums()
    have = S_ff.max(axis=1) > 0
    if int(np.sum(have)) < 2:
        ok = sp.measured[have].tolist()
        raise ParameterError(
            f"{sp.where}: usable hits at {len(ok)} distinct angle(s) phi_deg={ok}; "
            "a bank needs at least two (measure more positions)"
        )
    measured_ok = sp.measured[have]
    if measured_ok.size < sp.measured.size:
        log.warning(
            "%s: no usable hit at phi_deg=%s; left out of the bank",
            sp.where,
            sp.measured[~have].tolist(),
        )
    lam_m = deconv.regularisation(regularisation, S_ff, sp.noise_rec, band.href2, sp.fs)
    H_meas = deconv.solve(S_fp, S_ff, lam_m, sp.fs)
    var_meas = sp.fs**2 * sp.noise_rec[None, :] * S_ff / (S_ff + lam_m) ** 2
    return Measured(S_fp, S_ff, have, measured_ok, np.flatnonzero(have), H_meas, var_meas)


def decide_symmetry(mode: str, meas: Measured, band: Band, where: str) -> Symmetry:
    """Test the mirror symmetry (:func:`.symmetry.symmetry_test`) and decide: "on" applies
    it, "off" does not, "auto" applies it when the mirrored pairs agree within the
    hit-to-hit scatter. A warning when "auto" finds it fails or "on" is asked against it.
    """
    r = meas.remap
    sym = symmetry_test(meas.phi_deg, meas.H[r], meas.var[r], band.mask)
    applied = mode == "on" or (mode == "auto" and sym.supported)
    summary = ("on" if applied else "off") + (
        f" (auto: {sym.describe()})" if mode == "auto" else f" (asked; {sym.describe()})"
    )
    if mode == "auto" and not applied:
        log.warning("%s: %s; fitting the full circle without the symmetry", where, sym.describe())
    elif mode == "on" and not sym.supported:
        log.warning("%s: %s; the symmetry is applied as asked", where, sym.describe())
    return Symmetry(mode, bool(applied), sym, summary)


def bank_spectra(
    sp: HitSpectra, meas: Measured, symmetric: bool, regularisation: str, band: Band
) -> BankSpectra:
    """The bank's angles (:func:`.bank.bank_angles`), their pooled estimates, tapered to
    zero from the band's top to :data:`TAPER_RATIO` x it (``"auto"``), their impulse
    responses and the noise per tap."""
    fs, freq, n_fft = sp.fs, sp.freq, sp.n_fft
    phi_bank, sources, pairs = bank_angles(meas.phi_deg, symmetric)
    S_fp_b = np.stack([meas.S_fp[meas.remap[src]].sum(0) for src in sources])
    S_ff_b = np.stack([meas.S_ff[meas.remap[src]].sum(0) for src in sources])
    lam = deconv.regularisation(regularisation, S_ff_b, sp.noise_rec, band.href2, fs)
    H = deconv.solve(S_fp_b, S_ff_b, lam, fs)
    if regularisation == "auto":
        f_hi = band.hz[1]
        f_end = min(TAPER_RATIO * f_hi, fs / 2)
        x = np.clip((freq - f_hi) / max(f_end - f_hi, 1e-12), 0, 1)
        taper = 0.5 + 0.5 * np.cos(np.pi * x)
        H = H * taper
    else:
        taper = np.ones_like(freq)
    h_full = scipy.fft.irfft(H, n_fft, axis=-1)
    n = sp.n_samples
    energy = np.sum(h_full**2, axis=1)
    acausal = np.sum(h_full[:, n:] ** 2, axis=1) / np.maximum(energy, 1e-300)
    # noise per tap of each estimate, from the noise model
    w2 = np.full(freq.size, 2.0)
    w2[0] = 1.0
    w2[-1] = 1.0
    var_H = fs**2 * sp.noise_rec[None, :] * S_ff_b / (S_ff_b + lam) ** 2 * taper**2
    # the records' noise maps onto the n lags after each pulse, not onto all n_fft taps
    noise_tap = np.sum(w2 * var_H, axis=1) / (n_fft * n)
    return BankSpectra(phi_bank, sources, pairs, S_ff_b, lam, H, taper, h_full, acausal, noise_tap)


def cut_responses(
    sp: HitSpectra, bs: BankSpectra, regularisation: str, band: Band, ir_length_s: float | None
) -> Responses:
    """Cut the responses to their length, causally (``"auto"``: :func:`.deconv.causal_fit`),
    and fade their ends out.

    The length is ``ir_length_s`` or, by default, where the responses sink into the noise
    floor (:func:`.bank.choose_length`).

    Raises
    ------
    ParameterError
        ``ir_length_s`` not positive, or longer than the records.
    """
    fs, n = sp.fs, sp.n_samples
    if ir_length_s is not None:
        if not (np.isfinite(ir_length_s) and ir_length_s > 0):
            raise ParameterError(f"ir_length_s={ir_length_s} must be a positive number of s")
        n_taps = int(round(ir_length_s * fs))
        if n_taps > n:
            raise ParameterError(
                f"ir_length_s={ir_length_s} exceeds the record length {n / fs:.4g} s of {sp.where}"
            )
        n_taps = max(n_taps, 1)
    else:
        n_taps = choose_length(bs.h_full[:, :n], bs.noise_tap, fs, n)
    fade = fade_out(n_taps, max(int(FADE_FRACTION * n_taps), int(FADE_MIN_S * fs)))
    bm = band.mask
    if regularisation == "auto":
        ir, misfit = deconv.causal_fit(bs.h_full, band.hz, fs, n_taps)
    else:
        ir = bs.h_full[:, :n_taps]
        misfit = np.linalg.norm(scipy.fft.rfft(ir, sp.n_fft)[:, bm] - bs.H[:, bm], axis=1) / (
            np.maximum(np.linalg.norm(bs.H[:, bm], axis=1), 1e-300)
        )
    return Responses(ir * fade[None, :], misfit, n_taps, fade)


def angle_quality(
    sp: HitSpectra, meas: Measured, bs: BankSpectra, resp: Responses, band: Band, phi: np.ndarray
) -> dict:
    """The quality datasets per bank angle and per hit (see
    :class:`~millacoustic.tf.stage.BankFit`'s ``quality``).

    Parameters
    ----------
    phi : ndarray, (n_hits,)
        Each hit's angle (deg).

    Raises
    ------
    ParameterError
        The responses are not finite (a bug if it happens: never written).
    """
    nb = bs.phi_deg.size
    bm, fs, inv, remap = band.mask, sp.fs, sp.inv, meas.remap
    Fb, Pb = sp.F[:, bm], sp.P[:, bm]
    n_used = np.zeros(nb, np.int64)
    n_rej = np.zeros(nb, np.int64)
    snr = np.zeros(nb)
    val = np.full(nb, np.nan)
    coh = []
    asym = np.full(nb, np.nan)
    for b, src in enumerate(bs.sources):
        hit_mask = np.isin(inv, remap[src])
        idx = np.flatnonzero(hit_mask & sp.used)
        n_used[b] = idx.size
        n_rej[b] = int(np.sum(hit_mask & ~sp.used))
        snr[b] = snr_db(sp.P[idx], sp.noise_rec)
        e = deconv.loo_errors(Fb[idx], Pb[idx], bs.lam[b][bm], None, fs)
        val[b] = float(np.mean(e)) if idx.size >= 2 else np.nan
        coh.append(deconv.coherence(Fb[idx], Pb[idx], COHERENCE_BLOCK))
        if bs.pairs[b] is not None:
            i, j = remap[bs.pairs[b][0]], remap[bs.pairs[b][1]]
            d = meas.H[i, bm] - meas.H[j, bm]
            avg = 0.5 * (meas.H[i, bm] + meas.H[j, bm])
            asym[b] = float(np.linalg.norm(d) / max(np.linalg.norm(avg), 1e-300))
    coh_f = sp.freq[bm][::COHERENCE_BLOCK][: len(coh[0])]
    quality = {
        "n_hits_used": n_used,
        "n_hits_rejected": n_rej,
        "snr_db": snr,
        "validation_error": val,
        "acausal_energy_fraction": bs.acausal,
        "causal_misfit": resp.misfit,
        "mirror_asymmetry": asym,
        "coherence": np.stack(coh).astype(np.float32),
        "coherence_freq_hz": coh_f,
        "coherence_available": n_used >= 2,
        # the regularisation used: the gain S_ff / (S_ff + lambda) (1 = unregularised),
        # averaged over blocks of GAIN_BLOCK bins
        "regularisation_gain": _blocks(bs.S_ff / (bs.S_ff + bs.lam), GAIN_BLOCK).astype(np.float32),
        "regularisation_gain_freq_hz": sp.freq[::GAIN_BLOCK],
        "hit_phi_deg": phi,
        "hit_used": sp.used,
        "hit_reason": np.array(sp.reasons, dtype=object),
    }
    if not np.all(np.isfinite(resp.ir)):  # never write NaN; this is a bug if it happens
        raise ParameterError(f"{sp.where}: the fitted bank is not finite (please report this)")
    return quality
