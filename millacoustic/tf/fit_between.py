"""Steps 10-13 of :func:`millacoustic.tf.stage.fit_bank`: the bank between the positions.

10. :func:`hold_out_off_grid`: the angles off the hammer grid kept apart to test the model.
11. :func:`fit_model`: the modal model (:mod:`.modal_fit`), or why none.
12. :func:`between_errors`: the leave-one-angle-out errors (:mod:`.modal_loo`) and the
    error between positions (:mod:`.between`).
13. :func:`fit_attrs`: the attributes written to ``bank.h5`` (``fit_*``).

Before them: :mod:`.fit_hits`, :mod:`.bank_fit`. Method and conventions:
``docs/fit_tf.md``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .bank import interpolate_bank
from .bank_fit import BankSpectra, Measured, Responses, Symmetry
from .between import between_quality
from .fit_hits import Band, HitSpectra
from .modal_fit import ModalFit, fit_modal, mirror_fold, split_grid
from .modal_loo import loo_angle_errors, overall
from .quality import band_error

log = logging.getLogger("millac")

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


@dataclass(frozen=True)
class GridBank:
    """The bank on the hammer grid, and the off-grid angles held out of it
    (:func:`hold_out_off_grid`).

    Attributes
    ----------
    ir : ndarray, (n_bank, n_taps)
    phi_deg : ndarray, (n_bank,)
    quality : dict
        As :class:`~millacoustic.tf.stage.BankFit`'s, with ``off_grid_*`` entries for the
        rows held out.
    off_ir, off_phi : ndarray or None
        The held-out rows' responses and angles (None: none held out).
    full : tuple or None
        ``(ir, phi_deg, quality)`` with the off-grid rows in (None: none held out): the
        bank when no model can use them.
    """

    ir: np.ndarray
    phi_deg: np.ndarray
    quality: dict
    off_ir: np.ndarray | None = None
    off_phi: np.ndarray | None = None
    full: tuple | None = None


@dataclass(frozen=True)
class Between:
    """The errors between the positions (:func:`between_errors`)."""

    loo_modal: np.ndarray | None  #: (n_bank,) leave-one-angle-out error of the model
    loo_linear: np.ndarray  #: (n_bank,) ... of linear interpolation
    attrs: dict  #: :func:`.between.between_quality`'s attributes
    summary: str  #: the "between positions" line of the summary


def hold_out_off_grid(
    sp: HitSpectra, meas: Measured, bs: BankSpectra, ir: np.ndarray, quality: dict, modal: bool
) -> GridBank:
    """Keep the bank rows fed only by angles off the hammer grid (validation hits) out of
    the bank and the model: they decide the poles in doubt and measure the error between
    positions. Nothing is held out without ``modal``, without a grid, or when fewer than
    three rows would stay on it."""
    off = _off_grid_rows(bs.phi_deg, meas.phi_deg, bs.sources) if modal else None
    if off is None:
        return GridBank(ir, bs.phi_deg, quality)
    q = dict(quality)
    for k in PER_ANGLE:
        q[f"off_grid_{k}"] = np.asarray(quality[k])[off]
        q[k] = np.asarray(quality[k])[~off]
    off_measured = ~split_grid(meas.phi_deg)
    q["hit_off_grid"] = np.isin(sp.inv, np.flatnonzero(meas.have)[off_measured])
    return GridBank(
        ir[~off], bs.phi_deg[~off], q, ir[off], bs.phi_deg[off], (ir, bs.phi_deg, quality)
    )


def fit_model(
    gb: GridBank,
    fs: float,
    band: Band,
    symmetric: bool,
    modal: bool,
    alias_method: str,
    where: str,
) -> tuple[ModalFit | None, str, GridBank]:
    """The modal model of the bank on the grid (:func:`.modal_fit.fit_modal`), or why none.

    Without a model, a warning says so (synth then interpolates linearly), and the
    off-grid angles held out join the bank again.

    Returns
    -------
    model : ModalFit or None
    why : str
        Why none ("not asked" without ``modal``), else "".
    GridBank
        ``gb``, or the whole bank again.
    """
    if not modal:
        return None, "not asked", gb
    model, why = fit_modal(
        gb.ir,
        gb.phi_deg,
        fs,
        band.hz,
        symmetric=symmetric,
        alias_method=alias_method,
        off_phi=gb.off_phi,
        off_ir=gb.off_ir,
    )
    if model is not None and not np.all(np.isfinite(model.order_ir)):
        model, why = None, "the modal fit is not finite"
    if model is None:
        log.warning("%s: no modal model: %s; synth interpolates linearly", where, why)
        if gb.full is not None:  # no model to test: the off-grid angles join the bank again
            gb = GridBank(*gb.full)
    return model, why, gb


def between_errors(
    model: ModalFit | None,
    why: str,
    gb: GridBank,
    fs: float,
    band: Band,
    symmetric: bool,
    where: str,
) -> Between:
    """The leave-one-angle-out errors of the model and of linear interpolation
    (:func:`.modal_loo.loo_angle_errors`), and the error between positions with how sure
    the order assignment is (:func:`.between.between_quality`); adds their datasets to
    ``gb.quality``."""
    quality, ir, phi_bank = gb.quality, gb.ir, gb.phi_deg
    if model is not None:
        loo_modal, loo_lin = loo_angle_errors(model, ir, phi_bank, fs, band.hz, symmetric=symmetric)
        quality["loo_angle_error_modal"] = loo_modal
    else:
        loo_modal = None
        loo_lin = _loo_linear(
            ir, phi_bank, fs, band.hz, mirror_fold(phi_bank) if symmetric else phi_bank
        )
    quality["loo_angle_error_linear"] = loo_lin
    quality["loo_angle_error"] = loo_modal if loo_modal is not None else loo_lin
    off_noise = (
        quality["off_grid_validation_error"]
        / np.sqrt(np.maximum(quality["off_grid_n_hits_used"], 1))
        if gb.off_phi is not None
        else None
    )
    between_attrs, between_q = between_quality(
        model,
        ir,
        phi_bank,
        fs,
        band.hz,
        gb.off_phi,
        gb.off_ir,
        loo_modal,
        loo_lin,
        where,
        off_noise,
        quality["validation_error"] / np.sqrt(np.maximum(quality["n_hits_used"], 1)),
        hits_per_angle=int(np.median(np.unique(quality["hit_phi_deg"], return_counts=True)[1])),
    )
    quality.update(between_q)
    summary = (
        f"modal model ({model.order.size} order terms, {360 / model.grid_steps:g} deg grid); "
        f"leave-one-angle-out error {100 * overall(loo_modal):.3g} % "
        f"(linear interpolation: {100 * overall(loo_lin):.3g} %); "
        + between_attrs["between_summary_alias"]
        if model is not None
        else f"linear interpolation ({why}); leave-one-angle-out error "
        f"{100 * overall(loo_lin):.3g} %"
    )
    return Between(loo_modal, loo_lin, between_attrs, summary)


def fit_attrs(
    sp: HitSpectra,
    band: Band,
    meas: Measured,
    sym: Symmetry,
    resp: Responses,
    gb: GridBank,
    between: Between,
    model: ModalFit | None,
    regularisation: str,
) -> dict:
    """The fit's attributes (``bank.h5``'s ``fit_*``; see
    :class:`~millacoustic.tf.stage.BankFit`)."""
    bm = band.mask
    scatter_ratio = (
        float(np.mean(sp.scatter[bm]) / np.mean(sp.noise_rec[bm]))
        if sp.scatter is not None
        else float("nan")
    )
    return {
        "regularisation": regularisation,
        "noise_scatter_ratio": scatter_ratio,
        "symmetric": bool(sym.applied),
        "noise_source": sp.noise_source,
        "href_pa_per_n_s": float(np.sqrt(band.href2)),
        "ir_length_s": float(resp.n_taps / sp.fs),
        "fade_taps": int(np.sum(resp.fade < 1)),
        "measured_angles": int(meas.phi_deg.size),
        "off_grid_angles": int(np.sum(~split_grid(meas.phi_deg))) if gb.off_phi is not None else 0,
        "n_fft": int(sp.n_fft),
        "symmetry": sym.mode,
        "symmetry_pairs": int(sym.test.n_pairs),
        "symmetry_ratio": float(sym.test.ratio),
        "symmetry_relative": float(sym.test.relative),
        "symmetry_summary": sym.summary,
        "between_summary": between.summary,
        "loo_angle_error": overall(gb.quality["loo_angle_error"]),
        "loo_angle_error_linear": overall(between.loo_linear),
        "interp_default": "modal" if model is not None else "linear",
        **{k: v for k, v in between.attrs.items() if k != "between_summary_alias"},
    }


def _off_grid_rows(phi_bank, measured, sources) -> np.ndarray | None:
    """Bank rows fed only by measured angles off the hammer grid (None: none, or no grid)."""
    on = split_grid(measured)
    if on is None or on.all():
        return None
    off = np.array([not np.any(on[src]) for src in sources])
    return off if off.any() and (~off).sum() >= 3 else None


def _loo_linear(ir, phi_bank, fs, band, key) -> np.ndarray:
    """Leave-one-angle-out error of linear interpolation (with the mirror left out too)."""
    key = np.round(key, 6)
    out = np.full(phi_bank.size, np.nan)
    for k in np.unique(key):
        o = key == k
        if np.sum(~o) >= 2:
            lin = interpolate_bank(ir[~o], phi_bank[~o], phi_bank[o])
            out[o] = band_error(lin, ir[o], fs, band, 2 * ir.shape[1])
    return out
