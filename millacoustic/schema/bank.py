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
BANK_QUALITY = _specs(*(DatasetSpec(f"quality/{k}", None, 1) for k in QUALITY_FIELDS))


@dataclass(frozen=True)
class BankData:
    """An angular impulse-response bank (``bank.h5``)."""

    ir: np.ndarray  #: (n_angles, n_taps) Pa/(N s)
    phi_deg: np.ndarray  #: (n_angles,) ascending in [0, 360)
    band_hz: np.ndarray  #: (2,)
    sample_rate_hz: float
    path: str = ""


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
    if ir.shape[0] != phi.shape[0] or ir.shape[0] == 0 or ir.shape[1] == 0:
        raise _fail(
            path, f"/bank/ir has shape {ir.shape} for {phi.shape[0]} angles in /bank/phi_deg"
        )
    if np.any(np.diff(phi) <= 0) or phi[0] < 0 or phi[-1] >= 360:
        raise _fail(path, f"/bank/phi_deg = {phi.tolist()} must be strictly ascending in [0, 360)")
    if band.shape != (2,):
        raise _fail(path, f"/bank/band_hz has shape {band.shape}; expected (2,)")
    return BankData(ir, phi, band, fs, str(path))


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
) -> None:
    """Write ``bank.h5`` (``allow_incomplete`` as in :func:`stage_writer`). ``quality`` must hold at least :data:`QUALITY_FIELDS`;
    ``extra`` maps further dataset paths (e.g. ``quality/coherence``) to arrays."""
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
