"""``millac fit-tf``: impact-hammer tests -> angular impulse-response bank (bank.h5).

:func:`fit_bank` fits a bank in memory from a :class:`~millacoustic.schema.HammerData`;
:func:`fit_tf` is the stage: it reads ``hammer.h5`` (or a YAML manifest of WAV/CSV files),
fits and writes ``bank.h5`` with its quality group. Method and conventions:
``docs/fit_tf.md``; the pieces live in :mod:`millacoustic.tf`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.fft

from ..defaults import REGULARISATION, SYMMETRY
from ..errors import ParameterError
from ..schema import HammerData, read_hammer, write_bank
from . import deconv
from .bank import bank_angles, choose_length, fade_out, interpolate_bank, unique_angles
from .between import between_quality
from .gating import GateSettings, gate_hits
from .modal_fit import ModalFit, fit_modal, split_grid
from .modal_loo import loo_angle_errors, overall
from .quality import band_mask, snr_db, valid_band
from .symmetry import SymmetryTest, symmetry_test

__all__ = ["BankFit", "fit_bank", "fit_tf", "interpolate_bank"]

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
#: a hit is an outlier when its held-out error exceeds this many times the median
OUTLIER_RATIO = 3.0
#: ``--symmetry``: test it, apply it, or fit the full circle
SYMMETRIES = ("auto", "on", "off")


@dataclass(frozen=True)
class BankFit:
    """A fitted bank and how far to trust it.

    Attributes
    ----------
    ir : ndarray, (n_angles, n_taps)
        Pa per N s; tap 0 is the instant of the impulse.
    phi_deg : ndarray, (n_angles,)
        Ascending in [0, 360).
    band_hz : ndarray, (2,)
        The valid band.
    sample_rate_hz : float
    quality : dict of str to ndarray
        Per angle: ``n_hits_used``, ``n_hits_rejected``, ``snr_db``, ``validation_error``,
        ``acausal_energy_fraction``, ``mirror_asymmetry`` (NaN where the pair was not both
        measured), ``coherence_available``; per hit: ``hit_phi_deg``, ``hit_used``,
        ``hit_reason``; and ``coherence`` (n_angles, n_coh) at ``coherence_freq_hz``.
    attrs : dict
        ``regularisation``, ``noise_source`` (pre-trigger, record tail, or scatter across
        hits), ``noise_scatter_ratio`` (in-band noise from the scatter of the hits about
        their fit over the noise model: about 1 when the model holds), ``ir_length_s``,
        ``href_pa_per_n_s`` ...
    """

    ir: np.ndarray
    phi_deg: np.ndarray
    band_hz: np.ndarray
    sample_rate_hz: float
    quality: dict = field(default_factory=dict)
    attrs: dict = field(default_factory=dict)
    model: ModalFit | None = None
    symmetry: SymmetryTest | None = None

    def summary(self) -> dict:
        """The one-paragraph summary the command line prints."""
        q = self.quality
        reasons = [r for r in q["hit_reason"] if r]
        kinds = sorted({r.split(" (")[0] for r in reasons})
        counts = {k: sum(r.startswith(k) for r in reasons) for k in kinds}
        ve = q["validation_error"]
        return {
            "angles": f"{self.phi_deg.size} ({self.attrs['measured_angles']} measured"
            + (
                f"; {self.attrs['off_grid_angles']} off the grid, held out to test the model)"
                if self.attrs.get("off_grid_angles")
                else ")"
            ),
            "hits used": int(np.sum(q["hit_used"])),
            "hits rejected": ", ".join(f"{v} {k}" for k, v in counts.items()) or "0",
            "band_hz": f"{self.band_hz[0]:.4g} - {self.band_hz[1]:.4g}",
            "ir_length_s": float(self.ir.shape[1] / self.sample_rate_hz),
            "regularisation": self.attrs["regularisation"],
            "snr_db (min)": float(np.min(q["snr_db"])),
            "mean validation error": float(np.nanmean(ve)) if np.any(np.isfinite(ve)) else "n/a",
            "max acausal energy fraction": float(np.max(q["acausal_energy_fraction"])),
            "noise": f"{self.attrs['noise_source']} (scatter across hits / that = "
            f"{self.attrs['noise_scatter_ratio']:.3g})",
            "symmetry": self.attrs["symmetry_summary"],
            "between positions": self.attrs["between_summary"],
        }


def _blocks(a: np.ndarray, block: int) -> np.ndarray:
    """Mean over consecutive blocks of ``block`` columns (the last one may be shorter)."""
    n = a.shape[1]
    n_out = -(-n // block)
    pad = np.full((a.shape[0], n_out * block - n), np.nan)
    return np.nanmean(np.concatenate([a, pad], axis=1).reshape(a.shape[0], n_out, block), axis=2)


def _check(data: HammerData) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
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


def fit_bank(
    data: HammerData,
    *,
    ir_length_s: float | None = None,
    regularisation: str = REGULARISATION,
    symmetric: bool | str = SYMMETRY,
    gate: GateSettings | None = None,
    modal: bool = True,
    alias_method: str = "joint",
) -> BankFit:
    """Fit an angular impulse-response bank to impact-hammer recordings.

    Gates the hits (:mod:`millacoustic.tf.gating`), estimates the noise from the data,
    deconvolves each angle's hits by regularised least squares
    (:mod:`millacoustic.tf.deconv`), rejects held-out outliers, applies the mirror symmetry,
    chooses the length and fades the responses out (:mod:`millacoustic.tf.bank`).

    Parameters
    ----------
    data : HammerData
        ``force_n``, ``pressure_pa`` (n_hits, n_samples) in N and Pa, ``phi_deg`` (n_hits,).
    ir_length_s : float, optional
        Length of the responses (s); default: where they sink into the noise floor.
    regularisation : {"auto", "fixed", "none"}
        See :mod:`millacoustic.tf.deconv`.
    symmetric : bool or {"auto", "on", "off"}
        Apply ``G(phi) = G(360 - phi)`` (True, "on"), fit the full circle (False, "off"),
        or test whether the mirrored pairs agree within the hit-to-hit scatter and apply it
        if they do ("auto", :mod:`millacoustic.tf.symmetry`; the default, as ``millac
        fit-tf``).
    gate : GateSettings, optional
    modal : bool
        Also identify the modal model (:mod:`millacoustic.tf.modal_fit`) when the bank's
        angles lie on a regular grid, and the leave-one-angle-out errors. Hits at angles
        off the grid (:func:`~millacoustic.tf.modal_fit.split_grid`) are then kept out
        of the bank and the model: they decide the poles whose order is in doubt and
        measure the error between positions (:mod:`millacoustic.tf.between`).
    alias_method : {"joint", "strongest"}
        :func:`~millacoustic.tf.modal_fit.fit_modal`'s.

    Returns
    -------
    BankFit

    Raises
    ------
    ParameterError
        Mismatched shapes, NaN, angles outside [0, 360), fewer than two distinct angles
        with usable hits, or no usable hit at all.
    """
    if regularisation not in deconv.REGULARISATIONS:
        raise ParameterError(
            f"regularisation={regularisation!r} must be one of {list(deconv.REGULARISATIONS)}"
        )
    where = data.path or "hammer data"
    mode = {True: "on", False: "off"}.get(symmetric, symmetric)
    if mode not in SYMMETRIES:
        raise ParameterError(f"symmetry={symmetric!r} must be one of {list(SYMMETRIES)}")
    force, pressure, phi, fs = _check(data)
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

    def sums(hit_mask_by_angle):
        S_fp = np.zeros((measured.size, freq.size), complex)
        S_ff = np.zeros((measured.size, freq.size))
        for a in range(measured.size):
            m = hit_mask_by_angle & (inv == a)
            S_fp[a] = np.sum(np.conj(F[m]) * P[m], axis=0)
            S_ff[a] = np.sum(np.abs(F[m]) ** 2, axis=0)
        return S_fp, S_ff

    # the scatter of the hits about their fit: a check of the noise model, and the noise
    # itself when the records have no quiet segment
    groups = [np.flatnonzero(used & (inv == a)) for a in range(measured.size)]
    scatter = deconv.scatter_noise(F, P, groups)
    if scatter is not None and noise_source == "quietest samples":
        noise_rec, noise_source = np.maximum(scatter, noise_rec * 1e-6), "scatter across hits"

    S_fp, S_ff = sums(used)
    have = S_ff.max(axis=1) > 0
    # reference response level: a first estimate where the force is within 20 dB of its peak
    lam0 = deconv.NONE_LAMBDA * S_ff.max(axis=1, keepdims=True) + 1e-300
    H0 = deconv.solve(S_fp, S_ff, lam0, fs)
    strong = (S_ff >= 1e-2 * S_ff.max(axis=1, keepdims=True)) & have[:, None]
    strong[:, 0] = False
    href2 = float(np.mean(np.abs(H0[strong]) ** 2)) if strong.any() else 1.0
    band = valid_band(freq, S_ff[have], noise_rec, href2, fs, n)
    bm = band_mask(freq, band)
    if bm.sum() < 2:
        raise ParameterError(
            f"{where}: no valid band: the force spectrum is below the noise at every frequency"
        )

    # held-out outliers, per measured angle
    lam_all = deconv.regularisation(regularisation, S_ff, noise_rec, href2, fs)
    for a in range(measured.size):
        idx = np.flatnonzero(used & (inv == a))
        if idx.size < 3:
            continue
        e = deconv.loo_errors(F[idx], P[idx], lam_all[a], bm, fs)
        worst = int(np.argmax(e))
        rest = np.delete(e, worst)
        if e[worst] > OUTLIER_RATIO * np.median(rest) and e[worst] > 0.05:
            i = int(idx[worst])
            used[i] = False
            reasons[i] = (
                f"outlier (held-out error {e[worst]:.3g}, "
                f"{e[worst] / np.median(rest):.1f} x the median of the others)"
            )
    S_fp, S_ff = sums(used)
    have = S_ff.max(axis=1) > 0
    if int(np.sum(have)) < 2:
        ok = measured[have].tolist()
        raise ParameterError(
            f"{where}: usable hits at {len(ok)} distinct angle(s) phi_deg={ok}; "
            "a bank needs at least two (measure more positions)"
        )
    measured_ok = measured[have]
    if measured_ok.size < measured.size:
        log.warning(
            "%s: no usable hit at phi_deg=%s; left out of the bank", where, measured[~have].tolist()
        )
    remap = np.flatnonzero(have)

    lam_m = deconv.regularisation(regularisation, S_ff, noise_rec, href2, fs)
    H_meas = deconv.solve(S_fp, S_ff, lam_m, fs)
    var_meas = fs**2 * noise_rec[None, :] * S_ff / (S_ff + lam_m) ** 2
    sym = symmetry_test(measured_ok, H_meas[remap], var_meas[remap], bm)
    symmetric = mode == "on" or (mode == "auto" and sym.supported)
    sym_summary = ("on" if symmetric else "off") + (
        f" (auto: {sym.describe()})" if mode == "auto" else f" (asked; {sym.describe()})"
    )
    if mode == "auto" and not symmetric:
        log.warning("%s: %s; fitting the full circle without the symmetry", where, sym.describe())
    elif mode == "on" and not sym.supported:
        log.warning("%s: %s; the symmetry is applied as asked", where, sym.describe())

    phi_bank, sources, pairs = bank_angles(measured_ok, symmetric)
    nb = phi_bank.size
    S_fp_b = np.stack([S_fp[remap[src]].sum(0) for src in sources])
    S_ff_b = np.stack([S_ff[remap[src]].sum(0) for src in sources])
    lam = deconv.regularisation(regularisation, S_ff_b, noise_rec, href2, fs)
    H = deconv.solve(S_fp_b, S_ff_b, lam, fs)
    if regularisation == "auto":
        f_hi = band[1]
        f_end = min(TAPER_RATIO * f_hi, fs / 2)
        x = np.clip((freq - f_hi) / max(f_end - f_hi, 1e-12), 0, 1)
        taper = 0.5 + 0.5 * np.cos(np.pi * x)
        H = H * taper
    else:
        taper = np.ones_like(freq)
    h_full = scipy.fft.irfft(H, n_fft, axis=-1)
    energy = np.sum(h_full**2, axis=1)
    acausal = np.sum(h_full[:, n:] ** 2, axis=1) / np.maximum(energy, 1e-300)

    # noise per tap of each estimate, from the noise model
    w2 = np.full(freq.size, 2.0)
    w2[0] = 1.0
    w2[-1] = 1.0
    var_H = fs**2 * noise_rec[None, :] * S_ff_b / (S_ff_b + lam) ** 2 * taper**2
    # the records' noise maps onto the n lags after each pulse, not onto all n_fft taps
    noise_tap = np.sum(w2 * var_H, axis=1) / (n_fft * n)
    if ir_length_s is not None:
        if not (np.isfinite(ir_length_s) and ir_length_s > 0):
            raise ParameterError(f"ir_length_s={ir_length_s} must be a positive number of s")
        n_taps = int(round(ir_length_s * fs))
        if n_taps > n:
            raise ParameterError(
                f"ir_length_s={ir_length_s} exceeds the record length {n / fs:.4g} s of {where}"
            )
        n_taps = max(n_taps, 1)
    else:
        n_taps = choose_length(h_full[:, :n], noise_tap, fs, n)
    fade = fade_out(n_taps, max(int(FADE_FRACTION * n_taps), int(FADE_MIN_S * fs)))
    if regularisation == "auto":
        ir, misfit = deconv.causal_fit(h_full, band, fs, n_taps)
    else:
        ir = h_full[:, :n_taps]
        misfit = np.linalg.norm(scipy.fft.rfft(ir, n_fft)[:, bm] - H[:, bm], axis=1) / (
            np.maximum(np.linalg.norm(H[:, bm], axis=1), 1e-300)
        )
    ir = ir * fade[None, :]

    # quality per bank angle
    n_used = np.zeros(nb, np.int64)
    n_rej = np.zeros(nb, np.int64)
    snr = np.zeros(nb)
    val = np.full(nb, np.nan)
    coh = []
    asym = np.full(nb, np.nan)
    for b, src in enumerate(sources):
        hit_mask = np.isin(inv, remap[src])
        idx = np.flatnonzero(hit_mask & used)
        n_used[b] = idx.size
        n_rej[b] = int(np.sum(hit_mask & ~used))
        snr[b] = snr_db(P[idx], noise_rec)
        e = deconv.loo_errors(F[idx], P[idx], lam[b], bm, fs)
        val[b] = float(np.mean(e)) if idx.size >= 2 else np.nan
        coh.append(deconv.coherence(F[idx][:, bm], P[idx][:, bm], COHERENCE_BLOCK))
        if pairs[b] is not None:
            i, j = remap[pairs[b][0]], remap[pairs[b][1]]
            d = H_meas[i, bm] - H_meas[j, bm]
            avg = 0.5 * (H_meas[i, bm] + H_meas[j, bm])
            asym[b] = float(np.linalg.norm(d) / max(np.linalg.norm(avg), 1e-300))
    coh_f = freq[bm][::COHERENCE_BLOCK][: len(coh[0])]
    quality = {
        "n_hits_used": n_used,
        "n_hits_rejected": n_rej,
        "snr_db": snr,
        "validation_error": val,
        "acausal_energy_fraction": acausal,
        "causal_misfit": misfit,
        "mirror_asymmetry": asym,
        "coherence": np.stack(coh).astype(np.float32),
        "coherence_freq_hz": coh_f,
        "coherence_available": n_used >= 2,
        # the regularisation used: the gain S_ff / (S_ff + lambda) (1 = unregularised),
        # averaged over blocks of GAIN_BLOCK bins
        "regularisation_gain": _blocks(S_ff_b / (S_ff_b + lam), GAIN_BLOCK).astype(np.float32),
        "regularisation_gain_freq_hz": freq[::GAIN_BLOCK],
        "hit_phi_deg": phi,
        "hit_used": used,
        "hit_reason": np.array(reasons, dtype=object),
    }
    if not np.all(np.isfinite(ir)):  # never write NaN; this is a bug if it happens
        raise ParameterError(f"{where}: the fitted bank is not finite (please report this)")

    # the bank between positions: the modal model and the leave-one-angle-out errors.
    # Angles off the hammer grid (validation hits) are kept out of the bank and the model,
    # and test them: they decide the poles in doubt and measure the error between positions.
    off = _off_grid_rows(phi_bank, measured_ok, sources) if modal else None
    full = (ir, phi_bank, quality)
    if off is not None:
        ir, phi_bank, quality, off_ir, off_phi = _split_off_grid(ir, phi_bank, quality, off)
        off_measured = ~split_grid(measured_ok)
        quality["hit_off_grid"] = np.isin(inv, np.flatnonzero(have)[off_measured])
    else:
        off_ir = off_phi = None
    model, why = (
        (None, "not asked")
        if not modal
        else fit_modal(
            ir,
            phi_bank,
            fs,
            band,
            symmetric=symmetric,
            alias_method=alias_method,
            off_phi=off_phi,
            off_ir=off_ir,
        )
    )
    if model is not None and not np.all(np.isfinite(model.order_ir)):
        model, why = None, "the modal fit is not finite"
    if model is None and modal:
        log.warning("%s: no modal model: %s; synth interpolates linearly", where, why)
        if off is not None:  # no model to test: the off-grid angles join the bank again
            ir, phi_bank, quality = full
            off_ir = off_phi = None
    if model is not None:
        loo_modal, loo_lin = loo_angle_errors(model, ir, phi_bank, fs, band, symmetric=symmetric)
        quality["loo_angle_error_modal"] = loo_modal
    else:
        from .modal_fit import mirror_fold

        loo_modal = None
        loo_lin = _loo_linear(
            ir, phi_bank, fs, band, mirror_fold(phi_bank) if symmetric else phi_bank
        )
    quality["loo_angle_error_linear"] = loo_lin
    quality["loo_angle_error"] = loo_modal if loo_modal is not None else loo_lin
    off_noise = (
        quality["off_grid_validation_error"]
        / np.sqrt(np.maximum(quality["off_grid_n_hits_used"], 1))
        if off_phi is not None
        else None
    )
    between_attrs, between_q = between_quality(
        model,
        ir,
        phi_bank,
        fs,
        band,
        off_phi,
        off_ir,
        loo_modal,
        loo_lin,
        where,
        off_noise,
        quality["validation_error"] / np.sqrt(np.maximum(quality["n_hits_used"], 1)),
        hits_per_angle=int(np.median(np.unique(quality["hit_phi_deg"], return_counts=True)[1])),
    )
    quality.update(between_q)
    between = (
        f"modal model ({model.order.size} order terms, {360 / model.grid_steps:g} deg grid); "
        f"leave-one-angle-out error {100 * overall(loo_modal):.3g} % "
        f"(linear interpolation: {100 * overall(loo_lin):.3g} %); "
        + between_attrs["between_summary_alias"]
        if model is not None
        else f"linear interpolation ({why}); leave-one-angle-out error "
        f"{100 * overall(loo_lin):.3g} %"
    )
    scatter_ratio = (
        float(np.mean(scatter[bm]) / np.mean(noise_rec[bm]))
        if scatter is not None
        else float("nan")
    )
    attrs = {
        "regularisation": regularisation,
        "noise_scatter_ratio": scatter_ratio,
        "symmetric": bool(symmetric),
        "noise_source": noise_source,
        "href_pa_per_n_s": float(np.sqrt(href2)),
        "ir_length_s": float(n_taps / fs),
        "fade_taps": int(np.sum(fade < 1)),
        "measured_angles": int(measured_ok.size),
        "off_grid_angles": int(np.sum(~split_grid(measured_ok))) if off_phi is not None else 0,
        "n_fft": int(n_fft),
        "symmetry": mode,
        "symmetry_pairs": int(sym.n_pairs),
        "symmetry_ratio": float(sym.ratio),
        "symmetry_relative": float(sym.relative),
        "symmetry_summary": sym_summary,
        "between_summary": between,
        "loo_angle_error": overall(quality["loo_angle_error"]),
        "loo_angle_error_linear": overall(loo_lin),
        "interp_default": "modal" if model is not None else "linear",
        **{k: v for k, v in between_attrs.items() if k != "between_summary_alias"},
    }
    return BankFit(ir, phi_bank, band, fs, quality, attrs, model, sym)


#: the quality datasets with one value (or row) per bank angle
PER_ANGLE = (
    "n_hits_used",
    "n_hits_rejected",
    "snr_db",
    "validation_error",
    "acausal_energy_fraction",
    "causal_misfit",
    "mirror_asymmetry",
    "coherence",
    "coherence_available",
    "regularisation_gain",
)


def _off_grid_rows(phi_bank, measured, sources) -> np.ndarray | None:
    """Bank rows fed only by measured angles off the hammer grid (None: none, or no grid)."""
    on = split_grid(measured)
    if on is None or on.all():
        return None
    off = np.array([not np.any(on[src]) for src in sources])
    return off if off.any() and (~off).sum() >= 3 else None


def _split_off_grid(ir, phi_bank, quality, off):
    """The bank without its off-grid rows; those rows' responses and angles apart."""
    q = dict(quality)
    for k in PER_ANGLE:
        q[f"off_grid_{k}"] = np.asarray(quality[k])[off]
        q[k] = np.asarray(quality[k])[~off]
    return ir[~off], phi_bank[~off], q, ir[off], phi_bank[off]


def _loo_linear(ir, phi_bank, fs, band, key) -> np.ndarray:
    """Leave-one-angle-out error of linear interpolation (with the mirror left out too)."""
    from .quality import band_error

    key = np.round(key, 6)
    out = np.full(phi_bank.size, np.nan)
    for k in np.unique(key):
        o = key == k
        if np.sum(~o) >= 2:
            lin = interpolate_bank(ir[~o], phi_bank[~o], phi_bank[o])
            out[o] = band_error(lin, ir[o], fs, band, 2 * ir.shape[1])
    return out


def modal_data(model: ModalFit | None):
    """The :class:`~millacoustic.schema.ModalData` written to ``/model`` (None: none)."""
    from ..schema import ModalData

    if model is None:
        return None
    return ModalData(
        model.order,
        model.kind,
        model.order_ir,
        model.pole_hz,
        model.pole_damping,
        model.pole_order,
        attrs={
            "method": "modal",
            "grid_steps": int(model.grid_steps),
            "grid_step_deg": 360.0 / model.grid_steps,
            "delay_s": float(model.delay_s),
            "dispersion_alpha": float(model.dispersion[0]),
            "dispersion_beta": float(model.dispersion[1]),
            **{
                k: v
                for k, v in model.quality.items()
                if k in ("alias_method", "alias_margin", "alias_law_residual", "alias_decided_by")
            },
        },
    )


def load_hammer(path: str | Path) -> HammerData:
    """A hammer test from ``hammer.h5``, a ``.yaml``/``.yml`` manifest of WAV/CSV files, or
    (by the suffix) a ``.uff``/``.unv``, ``.tdms`` or ``.mat`` file (:mod:`millacoustic.formats`)."""
    p = Path(path)
    if p.suffix.lower() in (".yaml", ".yml"):
        from .manifest import read_manifest

        return read_manifest(p)
    from ..formats import HAMMER_SUFFIXES

    if p.suffix.lower() in HAMMER_SUFFIXES:
        from ..formats import load_hammer as load_other

        return load_other(p)
    return read_hammer(p)


def fit_tf(
    hammer: Path,
    output: Path,
    *,
    force: bool = False,
    ir_length_s: float | None = None,
    regularisation: str = REGULARISATION,
    plot: Path | None = None,
    allow_incomplete: bool = False,
    symmetry: str = SYMMETRY,
) -> dict:
    """The ``fit-tf`` stage: hammer test -> ``bank.h5`` (and a quality plot on request).

    Parameters
    ----------
    hammer : path
        ``hammer.h5`` (docs/schema.md) or a YAML manifest (:mod:`millacoustic.tf.manifest`).
    output : path
        ``bank.h5``; refused if it exists, unless ``force``.
    ir_length_s, regularisation
        See :func:`fit_bank`.
    symmetry : {"auto", "on", "off"}
        :func:`fit_bank`'s ``symmetric``.
    plot : path, optional
        PNG of the bank and its quality; an existing one is replaced only with ``force``.
    allow_incomplete : bool
        Use a hammer.h5 marked ``complete = False`` (refused otherwise).

    Returns
    -------
    dict
        The summary printed by the command line.
    """
    from ..schema import atomic_path, check_output, incomplete_inputs

    check_output(output, force)
    if plot is not None:
        check_output(plot, force)
    incomplete_inputs({"hammer": hammer}, allow_incomplete=allow_incomplete)
    data = load_hammer(hammer)
    fit = fit_bank(data, ir_length_s=ir_length_s, regularisation=regularisation, symmetric=symmetry)
    q = dict(fit.quality)
    q["hit_reason"] = np.array([r.encode() for r in q["hit_reason"]], dtype="S")

    def write():
        write_bank(
            output,
            fit.ir,
            fit.phi_deg,
            fit.band_hz,
            fit.sample_rate_hz,
            quality=q,
            force=force,
            inputs={"hammer": hammer},
            attrs={f"fit_{k}": v for k, v in fit.attrs.items()},
            allow_incomplete=allow_incomplete,
            model=modal_data(fit.model),
        )

    if plot is None:
        write()
    else:
        from ..plotting import plot_bank

        # the plot is drawn first and the bank written inside its block: the two are
        # renamed into place one right after the other, so an interrupt while drawing
        # leaves the old bank and the old plot together
        with atomic_path(plot, force=force, suffix=Path(plot).suffix or ".png") as tmp_plot:
            plot_bank(
                tmp_plot,
                fit.ir,
                fit.phi_deg,
                fit.band_hz,
                fit.sample_rate_hz,
                snr_db=fit.quality["snr_db"],
                validation_error=fit.quality["validation_error"],
                loo_angle_error=fit.quality["loo_angle_error"],
                loo_label="modal" if fit.model is not None else "linear",
            )
            write()
    summary = fit.summary()
    summary["output"] = str(output)
    return summary
