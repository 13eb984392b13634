"""bank.h5, written by ``millac fit-tf``."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ._core import (
    STAGE_FIT_TF,
    DatasetSpec,
    _fail,
    _finite,
    _specs,
    attr_float,
    open_stage_file,
    read_array,
    stage_writer,
    write_array,
    write_dataset,
)

# ----------------------------------------------------------------- fit-tf -> bank.h5
BANK_IR = DatasetSpec("bank/ir", "Pa/(N s)", 2, "f", (), "pressure for a unit impulse")
BANK_PHI = DatasetSpec("bank/phi_deg", "deg", 1, "f", (), "ascending, in [0, 360)")
BANK_BAND = DatasetSpec("bank/band_hz", "Hz", 1, "f", (), "trustworthy band [lo, hi]")
QUALITY_FIELDS = ("n_hits_used", "n_hits_rejected", "snr_db", "validation_error")
BANK = _specs(BANK_IR, BANK_PHI, BANK_BAND)
# the modal model (ext): the response at any angle, h(phi, t) = sum_i order_ir[i] shape_i(phi)
MODEL_ORDER = DatasetSpec("model/order", None, 1, "iu", (), "circumferential order n per term")
MODEL_KIND = DatasetSpec("model/kind", None, 1, "iu", (), "0: cos n phi, 1: sin n phi")
MODEL_IR = DatasetSpec("model/order_ir", "Pa/(N s)", 2, "f", (), "response of each term")
MODEL_POLE_HZ = DatasetSpec("model/pole_hz", "Hz", 1, "f", (), "identified poles")
MODEL_POLE_DAMPING = DatasetSpec("model/pole_damping", None, 1, "f", (), "damping ratio")
MODEL_POLE_ORDER = DatasetSpec("model/pole_order", None, 1, "iu", (), "order of each pole")
MODEL = _specs(MODEL_ORDER, MODEL_KIND, MODEL_IR)


@dataclass(frozen=True)
class ModalData:
    """The modal model of a bank (``/model`` of ``bank.h5``, an extension of schema 1)."""

    order: np.ndarray  #: (n_terms,) int, circumferential order n
    kind: np.ndarray  #: (n_terms,) uint8, 0 cos n phi, 1 sin n phi
    order_ir: np.ndarray  #: (n_terms, n_taps) Pa/(N s)
    pole_hz: np.ndarray | None = None  #: (n_poles,)
    pole_damping: np.ndarray | None = None  #: (n_poles,)
    pole_order: np.ndarray | None = None  #: (n_poles,)
    attrs: dict | None = None  #: method, grid_steps, delay_s, symmetric, ...


BANK_QUALITY = _specs(*(DatasetSpec(f"quality/{k}", None, 1) for k in QUALITY_FIELDS))


@dataclass(frozen=True)
class BankData:
    """An angular impulse-response bank (``bank.h5``)."""

    ir: np.ndarray  #: (n_angles, n_taps) Pa/(N s)
    phi_deg: np.ndarray  #: (n_angles,) ascending in [0, 360)
    band_hz: np.ndarray  #: (2,)
    sample_rate_hz: float
    path: str = ""
    model: ModalData | None = None  #: the modal model, when the bank holds one
    attrs: dict | None = None  #: root attributes (``fit_*``: how fit-tf made it)


def _read_model(f, path, n_taps: int) -> ModalData | None:
    """``/model`` of a bank file, validated; None when there is none."""
    if "model" not in f:
        return None
    for spec in MODEL.values():
        if spec.path not in f:
            raise _fail(path, f"/model has no /{spec.path}: the modal model is incomplete")
    order = read_array(f, MODEL_ORDER.path, path, np.int64)
    kind = read_array(f, MODEL_KIND.path, path, np.uint8)
    g = _finite(read_array(f, MODEL_IR.path, path, np.float64), path, MODEL_IR.path)
    if g.ndim != 2 or g.shape != (order.size, n_taps) or kind.shape != order.shape:
        raise _fail(
            path,
            f"/model/order_ir has shape {g.shape}, /model/order {order.shape}, /model/kind "
            f"{kind.shape}; expected ({order.size}, {n_taps}) as /bank/ir's taps",
        )
    if order.size == 0 or np.any(order < 0) or np.any(kind > 1):
        raise _fail(path, "/model/order must be >= 0 and /model/kind 0 (cos) or 1 (sin)")
    opt = {}
    for name, spec in (
        ("pole_hz", MODEL_POLE_HZ),
        ("pole_damping", MODEL_POLE_DAMPING),
        ("pole_order", MODEL_POLE_ORDER),
    ):
        opt[name] = read_array(f, spec.path, path) if spec.path in f else None
    return ModalData(order, kind, g, attrs=dict(f["model"].attrs), **opt)


def read_bank(path: str | os.PathLike) -> BankData:
    """Read and validate ``bank.h5``."""
    with open_stage_file(
        path,
        stages=(STAGE_FIT_TF,),
        required=BANK,
        root_attrs=("sample_rate_hz",),
        what="bank (from millac fit-tf)",
    ) as f:
        fs = attr_float(f, "sample_rate_hz", path, positive=True)
        ir = _finite(read_array(f, BANK_IR.path, path, np.float64), path, BANK_IR.path)
        phi = _finite(read_array(f, BANK_PHI.path, path, np.float64), path, BANK_PHI.path)
        band = _finite(read_array(f, BANK_BAND.path, path, np.float64), path, BANK_BAND.path)
        model = _read_model(f, path, ir.shape[1] if ir.ndim == 2 else 0)
        root = dict(f.attrs)
    if ir.shape[0] != phi.shape[0] or ir.shape[0] == 0 or ir.shape[1] == 0:
        raise _fail(
            path, f"/bank/ir has shape {ir.shape} for {phi.shape[0]} angles in /bank/phi_deg"
        )
    if np.any(np.diff(phi) <= 0) or phi[0] < 0 or phi[-1] >= 360:
        raise _fail(path, f"/bank/phi_deg = {phi.tolist()} must be strictly ascending in [0, 360)")
    if band.shape != (2,):
        raise _fail(path, f"/bank/band_hz has shape {band.shape}; expected (2,)")
    return BankData(ir, phi, band, fs, str(path), model, root)


def write_bank(
    path: str | os.PathLike,
    ir: np.ndarray,
    phi_deg: np.ndarray,
    band_hz,
    sample_rate_hz: float,
    *,
    quality: Mapping[str, np.ndarray],
    force: bool = False,
    inputs: Mapping[str, str | os.PathLike] | None = None,
    attrs: Mapping[str, object] | None = None,
    extra: Mapping[str, np.ndarray] | None = None,
    allow_incomplete: bool = False,
    model: ModalData | None = None,
) -> None:
    """Write ``bank.h5`` (``allow_incomplete`` as in :func:`stage_writer`). ``quality`` must
    hold at least :data:`QUALITY_FIELDS`; ``extra`` maps further dataset paths (e.g.
    ``quality/coherence``) to arrays; ``model`` is written to ``/model``."""
    missing = [q for q in QUALITY_FIELDS if q not in quality]
    if missing:
        raise ValueError(f"quality lacks {missing}")
    with stage_writer(
        path,
        STAGE_FIT_TF,
        force=force,
        inputs=inputs,
        allow_incomplete=allow_incomplete,
        attrs={"sample_rate_hz": float(sample_rate_hz), **(attrs or {})},
    ) as f:
        write_dataset(f, BANK_IR, np.asarray(ir, dtype=np.float64))
        write_dataset(f, BANK_PHI, np.asarray(phi_deg, dtype=np.float64))
        write_dataset(f, BANK_BAND, np.asarray(band_hz, dtype=np.float64))
        for k, v in quality.items():
            write_array(f, f"quality/{k}", np.asarray(v))
        for k, v in (extra or {}).items():
            write_array(f, k, np.asarray(v))
        if model is not None:
            write_dataset(f, MODEL_ORDER, np.asarray(model.order, dtype=np.int64))
            write_dataset(f, MODEL_KIND, np.asarray(model.kind, dtype=np.uint8))
            write_dataset(f, MODEL_IR, np.asarray(model.order_ir, dtype=np.float64))
            for spec, v in (
                (MODEL_POLE_HZ, model.pole_hz),
                (MODEL_POLE_DAMPING, model.pole_damping),
                (MODEL_POLE_ORDER, model.pole_order),
            ):
                if v is not None:
                    write_dataset(f, spec, np.asarray(v))
            for k, v in (model.attrs or {}).items():
                f["model"].attrs[k] = v
