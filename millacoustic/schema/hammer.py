"""hammer.h5, the impact-hammer test that ``millac fit-tf`` reads."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ._core import (
    STAGE_RECORDING,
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

# ----------------------------------------------------------------- hammer.h5 (recording)
HITS_FORCE = DatasetSpec("hits/force_n", "N", 2, "fiu", (), "hammer force, one row per hit")
HITS_PRESSURE = DatasetSpec("hits/pressure_pa", "Pa", 2, "fiu", (), "microphone pressure")
HITS_PHI = DatasetSpec("hits/phi_deg", "deg", 1, "fiu", (), "hit angle relative to the mic")
HAMMER = _specs(HITS_FORCE, HITS_PRESSURE, HITS_PHI)


@dataclass(frozen=True)
class HammerData:
    """Impact-hammer recordings (``hammer.h5``)."""

    force_n: np.ndarray  #: (n_hits, n_samples) N
    pressure_pa: np.ndarray  #: (n_hits, n_samples) Pa
    phi_deg: np.ndarray  #: (n_hits,) deg
    sample_rate_hz: float
    path: str = ""
    attrs: dict = field(default_factory=dict)


def read_hammer(path: str | os.PathLike) -> HammerData:
    """Read and validate ``hammer.h5``.

    Raises
    ------
    SchemaError
        Missing datasets, mismatched shapes, NaN values, or a missing sample rate.
    """
    with open_stage_file(
        path, stages=(STAGE_RECORDING,), required=HAMMER, what="hammer recording"
    ) as f:
        fs = attr_float(f, "sample_rate_hz", path, positive=True)
        force = _finite(read_array(f, HITS_FORCE.path, path, np.float64), path, HITS_FORCE.path)
        pres = _finite(
            read_array(f, HITS_PRESSURE.path, path, np.float64), path, HITS_PRESSURE.path
        )
        phi = _finite(read_array(f, HITS_PHI.path, path, np.float64), path, HITS_PHI.path)
        attrs = {k: f.attrs[k] for k in f.attrs}
    if force.shape != pres.shape:
        raise _fail(
            path,
            f"/hits/force_n has shape {force.shape} but /hits/pressure_pa has "
            f"{pres.shape}; they must be equal (n_hits, n_samples)",
        )
    if phi.shape[0] != force.shape[0]:
        raise _fail(path, f"/hits/phi_deg has {phi.shape[0]} entries for {force.shape[0]} hits")
    if force.shape[0] == 0 or force.shape[1] < 2:
        raise _fail(
            path, f"/hits/force_n has shape {force.shape}; need at least one hit of 2 samples"
        )
    bad = (phi < 0) | (phi >= 360)
    if bad.any():
        raise _fail(path, f"/hits/phi_deg holds {phi[bad][0]}; angles must be in [0, 360)")
    return HammerData(force, pres, phi, fs, str(path), attrs)


def write_hammer(
    path: str | os.PathLike,
    force_n: np.ndarray,
    pressure_pa: np.ndarray,
    phi_deg: np.ndarray,
    sample_rate_hz: float,
    *,
    force: bool = False,
    attrs: Mapping[str, object] | None = None,
    extra: Mapping[str, np.ndarray] | None = None,
    storage: Mapping[str, Mapping[str, object]] | None = None,
) -> None:
    """Write a hammer recording (``stage = "recording"``).

    ``storage`` maps ``"force_n"`` / ``"pressure_pa"`` to keyword arguments of
    :meth:`h5py.Group.create_dataset` (``compression``, ``scaleoffset``, ``chunks``, ...).
    """
    st = storage or {}
    with stage_writer(
        path,
        STAGE_RECORDING,
        force=force,
        attrs={"sample_rate_hz": float(sample_rate_hz), **(attrs or {})},
    ) as f:
        write_dataset(
            f, HITS_FORCE, np.asarray(force_n, dtype=np.float64), **dict(st.get("force_n", {}))
        )
        write_dataset(
            f,
            HITS_PRESSURE,
            np.asarray(pressure_pa, dtype=np.float64),
            **dict(st.get("pressure_pa", {})),
        )
        write_dataset(f, HITS_PHI, np.asarray(phi_deg, dtype=np.float64))
        for k, v in (extra or {}).items():
            write_array(f, k, np.asarray(v))
