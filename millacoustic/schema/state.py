"""state.h5 of ``millac infer`` and the run files of ``millac library`` (the same /lab group).

Both hold, against the lab angle (degrees from the bottom, counter-clockwise, bin centres in
[0, 360)): the revolution-averaged radial shell load, its uncertainty, and the power of the
fluctuating force as the inversion through the bank recovers it. A library run also holds
the state of its simulation (root attributes) and the features of its synthesised sound
(``features``, JSON).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ._core import (
    STAGE_LIBRARY,
    DatasetSpec,
    _attr_str,
    _fail,
    _specs,
    open_stage_file,
    stage_writer,
    write_dataset,
)

LAB_ANGLE = DatasetSpec("lab/angle_deg", "deg", 1, "f", (), "lab-bin centres, from the bottom, CCW")
LAB_LOAD = DatasetSpec("lab/load_n", "N", 1, "f", (), "revolution-averaged radial shell load")
LAB_LOAD_UNC = DatasetSpec("lab/load_uncertainty_n", "N", 1, "f", (), "one standard deviation")
LAB_DYNAMIC = DatasetSpec("lab/dynamic_n2", "N^2", 1, "f", (), "fluctuating force power")
LAB_DYNAMIC_UNC = DatasetSpec("lab/dynamic_uncertainty_n2", "N^2", 1, "f", (), "its 1 sigma")
#: a library run's observation of its own sound (optional): the revolution-averaged band power
#: against the lab angle per microphone, from which the features are recomputed when the
#: library is loaded (so that a library outlives a change of the feature set)
OBS_POWER = DatasetSpec(
    "observation/power_pa2", "Pa^2", 3, "f", (), "band power per (mic, band, lab bin)"
)
OBS_BANDS = DatasetSpec("observation/bands_hz", "Hz", 2, "f", (), "band edges (n_bands, 2)")
#: the revolution-synchronous mean of the compressed band envelope (the band power on 2 ms
#: frames to the power 0.1) per (mic, band, lab bin): the unit is Pa^0.2
OBS_ENVELOPE = DatasetSpec(
    "observation/envelope",
    "Pa^0.2",
    3,
    "f",
    (),
    "compressed band envelope per (mic, band, lab bin)",
)
STATE = _specs(LAB_ANGLE, LAB_LOAD, LAB_LOAD_UNC, LAB_DYNAMIC)
LIBRARY_RUN = _specs(LAB_ANGLE, LAB_LOAD, LAB_DYNAMIC)
#: root attributes of a library run: its parameters and the simulation's own values
LIBRARY_RUN_ATTRS = (
    "filling",
    "speed_fraction_critical",
    "speed_rpm",
    "seed",
    "power_w",
    "toe_deg",
    "shoulder_deg",
    "features",
)


def write_lab(
    path: str | os.PathLike,
    stage: str,
    lab: Mapping[str, np.ndarray],
    *,
    attrs: Mapping[str, object] | None = None,
    inputs: Mapping[str, str | os.PathLike] | None = None,
    config_text: str | None = None,
    force: bool = False,
) -> None:
    """Write a state.h5 (``stage = "infer"``) or a library run (``"library"``).

    ``lab`` maps dataset paths (:data:`LAB_ANGLE`, ...) to 1-D arrays of equal length.
    """
    with stage_writer(
        path, stage, force=force, inputs=inputs, config_text=config_text, attrs=attrs
    ) as f:
        for spec in (LAB_ANGLE, LAB_LOAD, LAB_LOAD_UNC, LAB_DYNAMIC, LAB_DYNAMIC_UNC):
            if spec.path in lab:
                write_dataset(f, spec, np.asarray(lab[spec.path], dtype=np.float64))
        for spec in (OBS_POWER, OBS_BANDS, OBS_ENVELOPE):
            if spec.path in lab:
                write_dataset(f, spec, np.asarray(lab[spec.path], dtype=np.float64))


@dataclass(frozen=True)
class LabData:
    """The /lab group and the root attributes of a state.h5 or a library run."""

    angle_deg: np.ndarray
    load_n: np.ndarray
    dynamic_n2: np.ndarray
    load_uncertainty_n: np.ndarray | None = None
    attrs: dict = field(default_factory=dict)
    features: dict = field(default_factory=dict)
    #: (n_mics, n_bands, n) revolution-averaged band power, Pa^2 (library runs; or None)
    observed_pa2: np.ndarray | None = None
    #: (n_bands, 2) its band edges, Hz
    bands_hz: np.ndarray | None = None
    #: (n_mics, n_bands, n) revolution-averaged compressed band envelope (library runs; or
    #: None: a run of a millac before 2026-12-20)
    envelope: np.ndarray | None = None


def read_lab(path: str | os.PathLike, *, stage: str = STAGE_LIBRARY) -> LabData:
    """Read a library run (``stage="library"``) or a state.h5 (``stage="infer"``).

    Raises
    ------
    SchemaError
        Naming the file: not that stage, marked incomplete, or a dataset or attribute
        missing.
    """
    required = LIBRARY_RUN if stage == STAGE_LIBRARY else STATE
    root = LIBRARY_RUN_ATTRS if stage == STAGE_LIBRARY else ()
    with open_stage_file(
        path, stages=(stage,), required=required, root_attrs=root, what=f"{stage} file"
    ) as f:
        if not bool(f.attrs.get("complete", False)):
            raise _fail(path, "is marked incomplete (complete = False); rebuild it")
        d = {k: np.asarray(f[s.path], dtype=np.float64) for k, s in required.items()}
        unc = np.asarray(f[LAB_LOAD_UNC.path]) if LAB_LOAD_UNC.path in f else None
        obs = np.asarray(f[OBS_POWER.path], np.float64) if OBS_POWER.path in f else None
        bands = np.asarray(f[OBS_BANDS.path], np.float64) if OBS_BANDS.path in f else None
        env = np.asarray(f[OBS_ENVELOPE.path], np.float64) if OBS_ENVELOPE.path in f else None
        attrs = {}
        for k, v in f.attrs.items():
            s = _attr_str(v) if isinstance(v, (str, bytes)) else None
            attrs[k] = s if s is not None else (v.item() if hasattr(v, "item") else v)
    n = d[LAB_ANGLE.path].size
    if any(a.shape != (n,) for a in d.values()):
        raise _fail(path, f"the /lab datasets must all have shape ({n},)")
    feats = json.loads(attrs.get("features", "{}")) if stage == STAGE_LIBRARY else {}
    if obs is not None and (obs.ndim != 3 or obs.shape[2] != n or bands is None):
        raise _fail(
            path,
            f"/{OBS_POWER.path} must have shape (n_mics, n_bands, {n}) with "
            f"/{OBS_BANDS.path} beside it",
        )
    if env is not None and (env.ndim != 3 or env.shape[2] != n):
        raise _fail(path, f"/{OBS_ENVELOPE.path} must have shape (n_mics, n_bands, {n})")
    return LabData(
        d[LAB_ANGLE.path],
        d[LAB_LOAD.path],
        d[LAB_DYNAMIC.path],
        unc,
        attrs,
        feats,
        obs,
        bands,
        env,
    )
