"""The stage-file contract: names, units, shapes and attributes of every HDF5 file.

This module is the only place that knows the layout of ``../shared/STAGES.md`` (drawn as a
tree in ``docs/schema.md``). Stage code writes through :func:`stage_writer` and the
``write_*`` helpers, and reads through the ``read_*`` helpers, which validate the file and
raise :class:`~millacoustic.errors.SchemaError` naming the file and the dataset.

Layout version 1::

    sim.h5      /shell/load (n_samples, n_bins) N, /shell/bin_deg, /events/*, /mill/*,
                /balls/*, /snapshots/*
    hammer.h5   /hits/force_n, /hits/pressure_pa (n_hits, n_samples), /hits/phi_deg
    bank.h5     /bank/ir (n_angles, n_taps) Pa/(N s), /bank/phi_deg, /bank/band_hz, /quality/*
    signal.h5   /signal/pressure_pa (n_mics, n_samples) Pa, /signal/mic_theta_deg

Every file carries root attributes ``stage``, ``schema``, ``millac_version``, ``created``,
``creator``, ``versions`` (JSON) and, where the stage read other files, ``inputs`` (JSON
mapping of file name to SHA-256).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import os
import platform
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ._version import __version__
from .errors import OutputExistsError, SchemaError

SCHEMA_VERSION = 1
KNOWN_SCHEMAS = (1,)
CREATOR = "millac"

STAGE_SIMULATE = "simulate"
STAGE_FIT_TF = "fit-tf"
STAGE_SYNTH = "synth"
STAGE_COMPARE = "compare"
STAGE_RECORDING = "recording"
STAGES = (STAGE_SIMULATE, STAGE_FIT_TF, STAGE_SYNTH, STAGE_COMPARE, STAGE_RECORDING)

#: kinds of wall in ``/events/kind``
EVENT_KIND_SHELL = 1
EVENT_KIND_LIFTER = 2
EVENT_KIND_END_WALL = 3


@dataclass(frozen=True)
class DatasetSpec:
    """One dataset of the contract.

    Attributes
    ----------
    path : str
        Path inside the file, without leading slash.
    unit : str or None
        SI unit written to the dataset's ``unit`` attribute.
    ndim : int
        Number of dimensions.
    kind : str
        numpy dtype kinds accepted, e.g. ``"f"`` float, ``"fiu"`` any number.
    attrs : tuple of str
        Attributes the dataset must carry.
    """

    path: str
    unit: str | None
    ndim: int
    kind: str = "fiu"
    attrs: tuple[str, ...] = ()
    doc: str = ""


def _specs(*items: DatasetSpec) -> dict[str, DatasetSpec]:
    return {s.path: s for s in items}


# ---------------------------------------------------------------- simulate -> sim.h5
SHELL_LOAD = DatasetSpec(
    "shell/load",
    "N",
    2,
    "f",
    ("sample_rate_hz", "t0_s"),
    "radial outward force of the balls on shell and lifters, per mill-frame theta bin",
)
SHELL_BIN_DEG = DatasetSpec("shell/bin_deg", "deg", 1, "f", (), "bin-centre theta")
EVENT_FIELDS = {
    "t_s": ("s", "f"),
    "theta_deg": ("deg", "f"),
    "impulse_n_s": ("N s", "f"),
    "peak_force_n": ("N", "f"),
    "duration_s": ("s", "f"),
    "normal_speed_m_s": ("m/s", "f"),
    "kind": (None, "iu"),
}
EVENTS = _specs(*(DatasetSpec(f"events/{k}", u, 1, kd) for k, (u, kd) in EVENT_FIELDS.items()))
MILL_TORQUE = DatasetSpec("mill/torque_n_m", "N m", 1, "f")
MILL_POWER = DatasetSpec("mill/power_w", "W", 1, "f", ("sample_rate_hz",))
BALLS_RADIUS = DatasetSpec("balls/radius_m", "m", 1, "f")
BALLS_MASS = DatasetSpec("balls/mass_kg", "kg", 1, "f")
SNAP_T = DatasetSpec("snapshots/t_s", "s", 1, "f")
SNAP_POS = DatasetSpec("snapshots/position_m", "m", 3, "f")
#: extensions of sim.h5 written by millac simulate (beyond STAGES.md)
MILL_POWER_ARM = DatasetSpec(
    "mill/power_arm_w",
    "W",
    1,
    "f",
    ("sample_rate_hz",),
    "torque-arm estimate M g omega x_cm of the power",
)
EVENT_BALL = DatasetSpec("events/ball", None, 1, "iu", (), "ball index of each event")
MIC_THETA = DatasetSpec("microphones/theta_deg", "deg", 1, "fiu", (), "mill-frame mic theta")
SNAP_VEL = DatasetSpec("snapshots/velocity_m_s", "m/s", 3, "f", (), "with --trajectories")
SNAP_ANGVEL = DatasetSpec(
    "snapshots/angular_velocity_rad_s", "rad/s", 3, "f", (), "with --trajectories"
)
SIM_ROOT_ATTRS = (
    "mill_speed_rpm",
    "lifter_count",
    "dimensions",
    "dt_s",
    "n_steps",
    "wall_time_s",
    "complete",
)
#: what synth needs of a sim.h5 (a file from another DEM code may carry only this)
SIM_FOR_SYNTH = _specs(SHELL_LOAD, SHELL_BIN_DEG)
SIM_ALL = _specs(
    SHELL_LOAD,
    SHELL_BIN_DEG,
    *EVENTS.values(),
    MILL_TORQUE,
    MILL_POWER,
    BALLS_RADIUS,
    BALLS_MASS,
    SNAP_T,
    SNAP_POS,
)

# ----------------------------------------------------------------- hammer.h5 (recording)
HITS_FORCE = DatasetSpec("hits/force_n", "N", 2, "fiu", (), "hammer force, one row per hit")
HITS_PRESSURE = DatasetSpec("hits/pressure_pa", "Pa", 2, "fiu", (), "microphone pressure")
HITS_PHI = DatasetSpec("hits/phi_deg", "deg", 1, "fiu", (), "hit angle relative to the mic")
HAMMER = _specs(HITS_FORCE, HITS_PRESSURE, HITS_PHI)

# ----------------------------------------------------------------- fit-tf -> bank.h5
BANK_IR = DatasetSpec("bank/ir", "Pa/(N s)", 2, "f", (), "pressure for a unit impulse")
BANK_PHI = DatasetSpec("bank/phi_deg", "deg", 1, "f", (), "ascending, in [0, 360)")
BANK_BAND = DatasetSpec("bank/band_hz", "Hz", 1, "f", (), "trustworthy band [lo, hi]")
QUALITY_FIELDS = ("n_hits_used", "n_hits_rejected", "snr_db", "validation_error")
BANK = _specs(BANK_IR, BANK_PHI, BANK_BAND)
BANK_QUALITY = _specs(*(DatasetSpec(f"quality/{k}", None, 1) for k in QUALITY_FIELDS))

# ----------------------------------------------------------------- synth -> signal.h5
SIGNAL_PRESSURE = DatasetSpec("signal/pressure_pa", "Pa", 2, "fiu", (), "(n_mics, n_samples)")
SIGNAL_MIC = DatasetSpec("signal/mic_theta_deg", "deg", 1, "fiu", (), "mill-frame mic theta")
SIGNAL = _specs(SIGNAL_PRESSURE, SIGNAL_MIC)
SIGNAL_ROOT_ATTRS = ("sample_rate_hz", "mill_speed_rpm", "lifter_count")


# ============================================================================ provenance
def sha256_file(path: str | os.PathLike, chunk: int = 1 << 20) -> str:
    """SHA-256 of a file's bytes, as lowercase hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


def software_versions() -> dict[str, str]:
    """Versions of Python and the numerical libraries, for provenance."""
    import numba
    import scipy

    return {
        "millac": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "h5py": h5py.__version__,
        "hdf5": h5py.version.hdf5_version,
    }


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _make_temp(p: Path, suffix: str) -> Path:
    """A new empty file beside ``p``, with the permissions of a normally created file."""
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=suffix + ".part", dir=p.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())
    return Path(tmp)


def check_output(path: str | os.PathLike, force: bool) -> Path:
    """Refuse to overwrite ``path`` unless ``force``; check that its folder exists.

    Returns
    -------
    pathlib.Path
        The output path.
    """
    p = Path(path)
    if p.exists() and not force:
        raise OutputExistsError(f"{p}: output exists; pass --force to overwrite it")
    if not p.parent.exists():
        raise OutputExistsError(f"{p}: folder {p.parent} does not exist; create it first")
    if p.is_dir():
        raise OutputExistsError(f"{p}: is a folder, expected a file name")
    return p


@contextlib.contextmanager
def atomic_path(
    path: str | os.PathLike, *, force: bool = False, suffix: str = ""
) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` when the block succeeds.

    On an exception the temporary file is removed and ``path`` is left as it was.
    """
    p = check_output(path, force)
    tmp_p = _make_temp(p, suffix)
    try:
        yield tmp_p
        os.replace(tmp_p, p)
    finally:
        if tmp_p.exists():
            tmp_p.unlink()


@contextlib.contextmanager
def stage_writer(
    path: str | os.PathLike,
    stage: str,
    *,
    force: bool = False,
    inputs: Mapping[str, str | os.PathLike] | None = None,
    config_text: str | None = None,
    attrs: Mapping[str, object] | None = None,
    keep_partial: bool = False,
) -> Iterator[h5py.File]:
    """Open a stage file for writing, atomically, stamped with provenance.

    The file is written under a temporary name in the output's folder and renamed to
    ``path`` when the block ends without error. If the block raises, the temporary file is
    removed, unless ``keep_partial`` is true: then it is closed, keeps the root attribute
    ``complete = False`` and is renamed to ``path`` so that what was computed stays
    readable (used by ``simulate`` on Ctrl-C).

    Parameters
    ----------
    path : path-like
        Output file.
    stage : str
        One of :data:`STAGES`.
    force : bool
        Overwrite an existing ``path``.
    inputs : mapping of str to path, optional
        Files this stage read; their SHA-256 go into the ``inputs`` attribute.
    config_text : str, optional
        The configuration (YAML text) that produced the file.
    attrs : mapping, optional
        Further root attributes.
    keep_partial : bool
        See above.
    """
    if stage not in STAGES:
        raise ValueError(f"stage={stage!r} is not one of {STAGES}")
    p = check_output(path, force)
    tmp_p = _make_temp(p, "")
    f = h5py.File(tmp_p, "w")
    committed = False
    try:
        f.attrs["stage"] = stage
        f.attrs["schema"] = SCHEMA_VERSION
        f.attrs["millac_version"] = __version__
        f.attrs["creator"] = CREATOR
        f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        f.attrs["versions"] = json.dumps(software_versions())
        if inputs:
            f.attrs["inputs"] = json.dumps({Path(v).name: sha256_file(v) for v in inputs.values()})
            f.attrs["input_paths"] = json.dumps({k: str(v) for k, v in inputs.items()})
        if config_text is not None:
            f.attrs["config"] = config_text
        f.attrs["complete"] = False
        for k, v in (attrs or {}).items():
            f.attrs[k] = v
        yield f
        f.attrs["complete"] = True
        f.close()
        os.replace(tmp_p, p)
        committed = True
    except BaseException:
        if keep_partial and f.id.valid:
            f.attrs["complete"] = False
            f.close()
            os.replace(tmp_p, p)
            committed = True
        raise
    finally:
        if f.id.valid:
            f.close()
        if not committed and tmp_p.exists():
            tmp_p.unlink()


def write_dataset(
    group: h5py.Group,
    spec: DatasetSpec,
    data,
    *,
    attrs: Mapping[str, object] | None = None,
    **kwargs,
) -> h5py.Dataset:
    """Write ``data`` at ``spec.path`` with its ``unit`` attribute (and ``attrs``).

    ``kwargs`` go to :meth:`h5py.Group.create_dataset` (``maxshape``, ``chunks``, ...).
    """
    ds = group.create_dataset(spec.path, data=data, **kwargs)
    if spec.unit is not None:
        ds.attrs["unit"] = spec.unit
    for k, v in (attrs or {}).items():
        ds.attrs[k] = v
    return ds


# ============================================================================ reading
def _fail(path, what: str) -> SchemaError:
    return SchemaError(f"{path}: {what}")


@contextlib.contextmanager
def open_stage_file(
    path: str | os.PathLike,
    *,
    stages: Sequence[str] | None,
    required: Mapping[str, DatasetSpec] | Sequence[DatasetSpec] = (),
    root_attrs: Sequence[str] = (),
    what: str = "stage file",
) -> Iterator[h5py.File]:
    """Open and validate a stage file for reading.

    Checks that the file exists and is HDF5, that its ``schema`` is known, that its
    ``stage`` is one of ``stages`` (``None`` accepts any), and that each required dataset
    exists with the right number of dimensions, a numeric dtype and its attributes.

    Raises
    ------
    SchemaError
        Naming the file and the first problem found.
    """
    p = Path(path)
    if not p.exists():
        raise _fail(p, f"no such file (expected a {what})")
    if not h5py.is_hdf5(p):
        raise _fail(p, f"is not an HDF5 file (expected a {what} as in docs/schema.md)")
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise _fail(p, f"cannot be opened as HDF5 ({exc})") from None
    with f:
        schema = f.attrs.get("schema")
        if schema is None:
            raise _fail(
                p, f"root attribute 'schema' is missing; expected schema = {SCHEMA_VERSION}"
            )
        try:
            schema_i = int(np.asarray(schema).item())
        except (TypeError, ValueError):
            raise _fail(p, f"root attribute schema={schema!r} is not an integer") from None
        if schema_i not in KNOWN_SCHEMAS:
            raise _fail(
                p,
                f"schema={schema_i} is not known to millac {__version__}; "
                f"expected one of {list(KNOWN_SCHEMAS)}",
            )
        stage = _attr_str(f.attrs.get("stage"))
        if stages is not None and stage not in stages:
            raise _fail(p, f"root attribute stage={stage!r}; expected one of {list(stages)}")
        for name in root_attrs:
            if name not in f.attrs:
                raise _fail(p, f"root attribute {name!r} is missing")
        specs = required.values() if isinstance(required, Mapping) else required
        for spec in specs:
            check_dataset(f, spec, p)
        yield f


def check_dataset(f: h5py.File, spec: DatasetSpec, path) -> h5py.Dataset:
    """Validate one dataset of ``f`` against ``spec``; return it."""
    if spec.path not in f:
        raise _fail(path, f"dataset /{spec.path} is missing ({spec.doc or 'see docs/schema.md'})")
    ds = f[spec.path]
    if not isinstance(ds, h5py.Dataset):
        raise _fail(path, f"/{spec.path} is a group, expected a dataset")
    if ds.ndim != spec.ndim:
        raise _fail(
            path, f"dataset /{spec.path} has shape {ds.shape}; expected {spec.ndim} dimensions"
        )
    if ds.dtype.kind not in spec.kind and not (ds.dtype.kind == "b" and "u" in spec.kind):
        raise _fail(path, f"dataset /{spec.path} has dtype {ds.dtype}; expected a numeric type")
    for a in spec.attrs:
        if a not in ds.attrs:
            raise _fail(path, f"dataset /{spec.path} lacks attribute {a!r}")
    return ds


def _attr_str(v) -> str | None:
    if v is None:
        return None
    if isinstance(v, bytes):
        return v.decode()
    return str(v)


def attr_float(f: h5py.File | h5py.Dataset, name: str, path, *, positive: bool = False) -> float:
    """Read a scalar attribute as float, with a clear error if missing or invalid."""
    if name not in f.attrs:
        where = "root" if isinstance(f, h5py.File) else f"/{f.name.lstrip('/')}"
        raise _fail(path, f"{where} attribute {name!r} is missing")
    try:
        v = float(np.asarray(f.attrs[name]).item())
    except (TypeError, ValueError):
        raise _fail(path, f"attribute {name}={f.attrs[name]!r} is not a number") from None
    if not np.isfinite(v) or (positive and v <= 0):
        raise _fail(
            path, f"attribute {name}={v} must be a finite{' positive' if positive else ''} number"
        )
    return v


def _finite(a: np.ndarray, path, dsname: str) -> np.ndarray:
    if a.size and not np.all(np.isfinite(a)):
        n = int(np.count_nonzero(~np.isfinite(a)))
        raise _fail(path, f"dataset /{dsname} holds {n} NaN or infinite values")
    return a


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
        force = _finite(np.asarray(f[HITS_FORCE.path], dtype=np.float64), path, HITS_FORCE.path)
        pres = _finite(
            np.asarray(f[HITS_PRESSURE.path], dtype=np.float64), path, HITS_PRESSURE.path
        )
        phi = _finite(np.asarray(f[HITS_PHI.path], dtype=np.float64), path, HITS_PHI.path)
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
        ir = _finite(np.asarray(f[BANK_IR.path], dtype=np.float64), path, BANK_IR.path)
        phi = _finite(np.asarray(f[BANK_PHI.path], dtype=np.float64), path, BANK_PHI.path)
        band = _finite(np.asarray(f[BANK_BAND.path], dtype=np.float64), path, BANK_BAND.path)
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
) -> None:
    """Write ``bank.h5``. ``quality`` must hold at least :data:`QUALITY_FIELDS`;
    ``extra`` maps further dataset paths (e.g. ``quality/coherence``) to arrays."""
    missing = [q for q in QUALITY_FIELDS if q not in quality]
    if missing:
        raise ValueError(f"quality lacks {missing}")
    with stage_writer(
        path,
        STAGE_FIT_TF,
        force=force,
        inputs=inputs,
        attrs={"sample_rate_hz": float(sample_rate_hz), **(attrs or {})},
    ) as f:
        write_dataset(f, BANK_IR, np.asarray(ir, dtype=np.float64))
        write_dataset(f, BANK_PHI, np.asarray(phi_deg, dtype=np.float64))
        write_dataset(f, BANK_BAND, np.asarray(band_hz, dtype=np.float64))
        for k, v in quality.items():
            f.create_dataset(f"quality/{k}", data=np.asarray(v))
        for k, v in (extra or {}).items():
            f.create_dataset(k, data=np.asarray(v))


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
            f.create_dataset(k, data=np.asarray(v))


@dataclass(frozen=True)
class SignalData:
    """On-shell microphone signals (``signal.h5`` or a measured recording)."""

    pressure_pa: np.ndarray  #: (n_mics, n_samples) Pa
    mic_theta_deg: np.ndarray  #: (n_mics,)
    sample_rate_hz: float
    t0_s: float
    mill_speed_rpm: float
    lifter_count: int
    path: str = ""
    attrs: dict = field(default_factory=dict)


def read_signal(path: str | os.PathLike) -> SignalData:
    """Read and validate a signal file (``stage`` = ``synth`` or ``recording``)."""
    with open_stage_file(
        path,
        stages=(STAGE_SYNTH, STAGE_RECORDING),
        required=SIGNAL,
        root_attrs=SIGNAL_ROOT_ATTRS,
        what="signal file",
    ) as f:
        fs = attr_float(f, "sample_rate_hz", path, positive=True)
        rpm = attr_float(f, "mill_speed_rpm", path, positive=True)
        lifters = int(attr_float(f, "lifter_count", path))
        p = np.asarray(f[SIGNAL_PRESSURE.path])
        p = _finite(p if p.dtype.kind == "f" else p.astype(np.float64), path, SIGNAL_PRESSURE.path)
        mic = _finite(np.asarray(f[SIGNAL_MIC.path], dtype=np.float64), path, SIGNAL_MIC.path)
        t0 = float(f["signal"].attrs.get("t0_s", 0.0))
        attrs = {k: f.attrs[k] for k in f.attrs}
    if mic.shape[0] != p.shape[0]:
        raise _fail(
            path,
            f"/signal/pressure_pa has {p.shape[0]} rows for {mic.shape[0]} "
            "microphones in /signal/mic_theta_deg",
        )
    if lifters < 0:
        raise _fail(path, f"root attribute lifter_count={lifters} must be >= 0")
    return SignalData(p, mic, fs, t0, rpm, lifters, str(path), attrs)


def write_signal(
    path: str | os.PathLike,
    pressure_pa: np.ndarray,
    mic_theta_deg,
    sample_rate_hz: float,
    *,
    t0_s: float,
    mill_speed_rpm: float,
    lifter_count: int,
    stage: str = STAGE_SYNTH,
    force: bool = False,
    inputs: Mapping[str, str | os.PathLike] | None = None,
    config_text: str | None = None,
    attrs: Mapping[str, object] | None = None,
    extra: Mapping[str, np.ndarray] | None = None,
) -> None:
    """Write a whole signal file at once (``stage="recording"`` for measured data).

    A wrapper around :func:`signal_writer`; ``pressure_pa`` is (n_mics, n_samples) or
    (n_samples,) Pa, stored as float32; ``extra`` maps further dataset paths to arrays.
    """
    p = np.asarray(pressure_pa, dtype=np.float32)
    if p.ndim == 1:
        p = p[None, :]
    with signal_writer(
        path,
        p.shape[0],
        p.shape[1],
        mic_theta_deg,
        sample_rate_hz,
        t0_s=t0_s,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        stage=stage,
        force=force,
        inputs=inputs,
        config_text=config_text,
        attrs=attrs,
    ) as (f, ds):
        if p.size:
            ds[...] = p
        for k, v in (extra or {}).items():
            f.create_dataset(k, data=np.asarray(v))


@dataclass(frozen=True)
class SimMeta:
    """Root attributes of a ``sim.h5`` that later stages use."""

    mill_speed_rpm: float
    lifter_count: int
    sample_rate_hz: float  #: of /shell/load
    t0_s: float
    n_samples: int
    bin_deg: np.ndarray
    mic_theta_deg: np.ndarray | None  #: from the config, if the file carries it
    complete: bool
    path: str = ""


def read_sim_meta(path: str | os.PathLike, *, required=SIM_FOR_SYNTH) -> SimMeta:
    """Validate a ``sim.h5`` for its load field and read its metadata (not the load itself)."""
    with open_stage_file(
        path,
        stages=(STAGE_SIMULATE,),
        required=required,
        root_attrs=("mill_speed_rpm", "lifter_count"),
        what="simulation (from millac simulate)",
    ) as f:
        load = f[SHELL_LOAD.path]
        fs = attr_float(load, "sample_rate_hz", path, positive=True)
        t0 = attr_float(load, "t0_s", path)
        bins = _finite(
            np.asarray(f[SHELL_BIN_DEG.path], dtype=np.float64), path, SHELL_BIN_DEG.path
        )
        if bins.shape[0] != load.shape[1]:
            raise _fail(
                path,
                f"/shell/bin_deg has {bins.shape[0]} entries for {load.shape[1]} "
                "columns of /shell/load",
            )
        mic = None
        if "microphones/theta_deg" in f:
            mic = np.atleast_1d(np.asarray(f["microphones/theta_deg"], dtype=np.float64))
        return SimMeta(
            mill_speed_rpm=attr_float(f, "mill_speed_rpm", path, positive=True),
            lifter_count=int(attr_float(f, "lifter_count", path)),
            sample_rate_hz=fs,
            t0_s=t0,
            n_samples=int(load.shape[0]),
            bin_deg=bins,
            mic_theta_deg=mic,
            complete=bool(f.attrs.get("complete", True)),
            path=str(path),
        )


# ============================================================================ synth I/O
@contextlib.contextmanager
def open_sim_load(path: str | os.PathLike) -> Iterator[h5py.Dataset]:
    """Open ``sim.h5`` and yield its validated ``/shell/load`` dataset, to read in blocks.

    Rows are read with :func:`read_load_rows`; use :func:`read_sim_meta` for the metadata.
    """
    with open_stage_file(
        path,
        stages=(STAGE_SIMULATE,),
        required=SIM_FOR_SYNTH,
        what="simulation (from millac simulate)",
    ) as f:
        yield f[SHELL_LOAD.path]


def read_load_rows(ds: h5py.Dataset, start: int, stop: int, path) -> np.ndarray:
    """Rows ``[start, stop)`` of ``/shell/load`` as float64 (n, n_bins); NaN is a SchemaError."""
    rows = np.asarray(ds[start:stop], dtype=np.float64)
    if rows.size and not np.all(np.isfinite(rows)):
        bad = int(np.argwhere(~np.isfinite(rows))[0, 0]) + start
        raise _fail(path, f"dataset /{SHELL_LOAD.path} holds NaN or infinite values (row {bad})")
    return rows


@dataclass(frozen=True)
class SimEvents:
    """The ``/events`` table of a ``sim.h5`` (1-D arrays of equal length) and ball data."""

    fields: dict  #: name (:data:`EVENT_FIELDS`) -> ndarray (n_events,)
    ball: np.ndarray | None  #: (n_events,) int, or None when the file lacks /events/ball
    radius_m: np.ndarray | None  #: /balls/radius_m (n_balls,), or None
    mass_kg: np.ndarray | None  #: /balls/mass_kg (n_balls,), or None
    path: str = ""


def read_sim_events(path: str | os.PathLike) -> SimEvents:
    """Read and validate ``/events/*`` (and ``/balls/*``, ``/events/ball`` where present)."""
    with open_stage_file(
        path, stages=(STAGE_SIMULATE,), required=EVENTS, what="simulation (from millac simulate)"
    ) as f:
        fields = {}
        for name, spec in EVENTS.items():
            a = np.asarray(f[name])
            fields[spec.path.split("/")[-1]] = _finite(
                a.astype(np.float64) if a.dtype.kind == "f" else a, path, name
            )
        n = {k: v.shape[0] for k, v in fields.items()}
        if len(set(n.values())) > 1:
            raise _fail(
                path, f"the /events datasets have different lengths {n}; they must be equal"
            )
        n_ev = fields["t_s"].shape[0]
        ball = None
        if EVENT_BALL.path in f:
            ball = np.asarray(check_dataset(f, EVENT_BALL, path)).astype(np.int64)
            if ball.shape[0] != n_ev:
                raise _fail(
                    path,
                    f"dataset /{EVENT_BALL.path} has {ball.shape[0]} entries for {n_ev} events",
                )
        balls = {}
        for spec in (BALLS_RADIUS, BALLS_MASS):
            if spec.path in f:
                balls[spec.path] = _finite(
                    np.asarray(check_dataset(f, spec, path), dtype=np.float64), path, spec.path
                )
        if ball is not None and ball.size:
            n_balls = min((v.shape[0] for v in balls.values()), default=0)
            if ball.min() < 0 or ball.max() >= n_balls:
                raise _fail(
                    path,
                    f"dataset /{EVENT_BALL.path} holds index {int(ball.max())} "
                    f"(or {int(ball.min())}); /balls/* hold {n_balls} balls",
                )
    return SimEvents(
        fields, ball, balls.get(BALLS_RADIUS.path), balls.get(BALLS_MASS.path), str(path)
    )


def read_sim_config_text(path: str | os.PathLike) -> str | None:
    """The root attribute ``config`` (YAML text of the simulate config) of a sim.h5, or None."""
    with open_stage_file(path, stages=(STAGE_SIMULATE,), what="simulation") as f:
        return _attr_str(f.attrs.get("config"))


@contextlib.contextmanager
def signal_writer(
    path: str | os.PathLike,
    n_mics: int,
    n_samples: int,
    mic_theta_deg,
    sample_rate_hz: float,
    *,
    t0_s: float,
    mill_speed_rpm: float,
    lifter_count: int,
    stage: str = STAGE_SYNTH,
    force: bool = False,
    inputs: Mapping[str, str | os.PathLike] | None = None,
    config_text: str | None = None,
    attrs: Mapping[str, object] | None = None,
    chunk: int = 1 << 16,
) -> Iterator[tuple[h5py.File, h5py.Dataset]]:
    """Write a signal file block by block: yields the file and ``/signal/pressure_pa``.

    The dataset is float32 (n_mics, n_samples), chunked along time, filled with zeros
    until written (``ds[:, k0:k1] = block``). Atomic and stamped as :func:`stage_writer`;
    ``stage="recording"`` for measured data.
    """
    with stage_writer(
        path,
        stage,
        force=force,
        inputs=inputs,
        config_text=config_text,
        attrs={
            "sample_rate_hz": float(sample_rate_hz),
            "mill_speed_rpm": float(mill_speed_rpm),
            "lifter_count": int(lifter_count),
            **(attrs or {}),
        },
    ) as f:
        shape = (int(n_mics), int(n_samples))
        chunks = (1, max(1, min(int(chunk), shape[1]))) if shape[1] > 0 else None
        ds = f.create_dataset(
            SIGNAL_PRESSURE.path, shape=shape, dtype=np.float32, chunks=chunks, fillvalue=0.0
        )
        ds.attrs["unit"] = SIGNAL_PRESSURE.unit
        write_dataset(f, SIGNAL_MIC, np.atleast_1d(np.asarray(mic_theta_deg, dtype=np.float64)))
        f["signal"].attrs["t0_s"] = float(t0_s)
        yield f, ds


# ============================================================================ compare
#: keys every signal's entry of compare.json holds (STAGES.md), and those of the pair
COMPARE_JSON_SIGNAL_KEYS = ("mill_frequency_hz", "period_s", "lifter_order", "harmonics")
COMPARE_JSON_PAIR_KEYS = ("period_discrepancy", "spectral_correlation")
COMPARE_JSON_NAMES = ("a", "b")

#: datasets of compare.h5, relative to each signal's group (/a, /b)
COMPARE_SIGNAL = _specs(
    DatasetSpec(
        "power/envelope",
        "Pa^2",
        1,
        "f",
        ("sample_rate_hz", "t0_s"),
        "power A^2 = p^2, low-pass filtered and decimated",
    ),
    DatasetSpec(
        "power/envelope_max_norm",
        None,
        1,
        "f",
        ("sample_rate_hz", "t0_s"),
        "envelope / max (Fig. 10)",
    ),
    DatasetSpec(
        "power/envelope_robust_norm", None, 1, "f", ("sample_rate_hz", "t0_s"), "envelope / median"
    ),
    DatasetSpec(
        "power/frame_power",
        "Pa^2",
        1,
        "f",
        ("sample_rate_hz", "t0_s"),
        "mean of p^2 over ~1 ms frames",
    ),
    DatasetSpec("orders/order", None, 1, "f", (), "mill order nu / f_mill"),
    DatasetSpec("orders/amplitude", None, 1, "f", (), "power's sinusoid amplitude / mean power"),
    DatasetSpec("harmonics/order", None, 1, "iu", (), "orders 1..N"),
    DatasetSpec("harmonics/amplitude", None, 1, "f", (), "amplitude / mean power"),
    DatasetSpec("harmonics/snr_db", "dB", 1, "f", (), "periodogram over noise floor"),
    DatasetSpec("comb/frequency_hz", "Hz", 1, "f", (), "search grid"),
    DatasetSpec("comb/statistic", None, 1, "f", (), "comb S(f); mean N under noise"),
    DatasetSpec("psd/freq_hz", "Hz", 1, "f"),
    DatasetSpec("psd/psd_pa2_hz", "Pa^2/Hz", 1, "f", (), "Welch PSD of the pressure"),
    DatasetSpec("bands/third_octave_hz", "Hz", 1, "f", (), "exact base-10 mid-band"),
    DatasetSpec("bands/third_octave_db", "dB re 20 uPa", 1, "f"),
    DatasetSpec("bands/octave_hz", "Hz", 1, "f"),
    DatasetSpec("bands/octave_db", "dB re 20 uPa", 1, "f"),
    DatasetSpec("sync/angle_deg", "deg", 1, "f", (), "lab angle, 0 = bottom, counter-clockwise"),
    DatasetSpec("sync/power", None, 1, "f", (), "revolution-synchronous power / mean"),
    DatasetSpec("sync/count", None, 1, "iu", (), "frames per angle bin"),
)
COMPARE_BUZZER_PASSES = DatasetSpec(
    "buzzer/pass_times_s", "s", 1, "f", (), "buzzer onsets, from the first sample"
)
COMPARE_PAIR = _specs(
    DatasetSpec("pair/order", None, 1, "f", (), "common order grid"),
    DatasetSpec("pair/a_db", "dB", 1, "f", (), "order spectrum of a on the grid"),
    DatasetSpec("pair/b_db", "dB", 1, "f", (), "order spectrum of b on the grid"),
)


def validate_compare_json(data: Mapping, path: str | os.PathLike = "compare.json") -> None:
    """Check that a compare.json mapping holds the keys of STAGES.md.

    Raises
    ------
    SchemaError
        Naming the first missing key.
    """
    for name in COMPARE_JSON_NAMES:
        entry = data.get(name)
        if not isinstance(entry, Mapping):
            raise _fail(path, f"key {name!r} is missing or not an object")
        for k in COMPARE_JSON_SIGNAL_KEYS:
            if k not in entry:
                raise _fail(path, f"key {name}.{k} is missing")
        if not isinstance(entry["harmonics"], list):
            raise _fail(path, f"key {name}.harmonics must be a list")
    for k in COMPARE_JSON_PAIR_KEYS:
        if k not in data:
            raise _fail(path, f"key {k!r} is missing")
