"""``millac fit-tf``: impact-hammer tests -> angular impulse-response bank (bank.h5).

:func:`fit_bank` fits a bank in memory from a :class:`~millacoustic.schema.HammerData`;
:func:`fit_tf` is the stage: it reads ``hammer.h5`` (or a YAML manifest of WAV/CSV files),
fits and writes ``bank.h5`` with its quality group. Method and conventions:
``docs/fit_tf.md``; the pieces live in :mod:`millacoustic.tf`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._blas import one_blas_thread
from ..defaults import REGULARISATION, SYMMETRY
from ..schema import HammerData, read_hammer, write_bank
from . import bank_fit, fit_between, fit_hits
from .bank import interpolate_bank
from .bank_fit import (  # noqa: F401  (the fit's constants, importable from here as before)
    COHERENCE_BLOCK,
    FADE_FRACTION,
    FADE_MIN_S,
    GAIN_BLOCK,
    TAPER_RATIO,
)
from .fit_between import PER_ANGLE  # noqa: F401
from .fit_hits import OUTLIER_RATIO, SYMMETRIES  # noqa: F401
from .gating import GateSettings
from .modal_fit import ModalFit
from .symmetry import SymmetryTest

__all__ = ["BankFit", "fit_bank", "fit_tf", "interpolate_bank"]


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
    chooses the length and fades the responses out (:mod:`millacoustic.tf.bank`), and
    identifies the modal model. The body is the sequence of the steps of
    :mod:`millacoustic.tf.fit_hits` (the hits), :mod:`millacoustic.tf.bank_fit` (the bank
    at its angles) and :mod:`millacoustic.tf.fit_between` (between them), each
    documented there.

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
    mode = fit_hits.check_options(regularisation, symmetric)
    force, pressure, phi, fs = fit_hits.check_records(data)
    where = data.path or "hammer data"
    # one BLAS thread: the fit makes thousands of small products and solves (_blas.py)
    with one_blas_thread():
        # the hits: gate, spectra, noise, band, outliers (tf/fit_hits.py)
        sp = fit_hits.hit_spectra(force, pressure, phi, fs, gate, where)
        sums = sp.sums()
        band = fit_hits.valid_band_of(sp, sums)
        sp = fit_hits.reject_outliers(sp, sums[1], regularisation, band)
        # the bank at its angles (tf/bank_fit.py)
        meas = bank_fit.measured_responses(sp, regularisation, band)
        sym = bank_fit.decide_symmetry(mode, meas, band, where)
        bs = bank_fit.bank_spectra(sp, meas, sym.applied, regularisation, band)
        resp = bank_fit.cut_responses(sp, bs, regularisation, band, ir_length_s)
        quality = bank_fit.angle_quality(sp, meas, bs, resp, band, phi)
        # the bank between them: the modal model, its errors (tf/fit_between.py)
        gb = fit_between.hold_out_off_grid(sp, meas, bs, resp.ir, quality, modal)
        model, why, gb = fit_between.fit_model(
            gb, fs, band, sym.applied, modal, alias_method, where
        )
        between = fit_between.between_errors(model, why, gb, fs, band, sym.applied, where)
        attrs = fit_between.fit_attrs(sp, band, meas, sym, resp, gb, between, model, regularisation)
    return BankFit(gb.ir, gb.phi_deg, band.hz, fs, gb.quality, attrs, model, sym.test)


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
