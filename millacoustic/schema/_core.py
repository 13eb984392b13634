"""What every stage file shares: identity, provenance, atomic writes and validated reads."""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import os
import platform
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from .._version import __version__
from ..errors import OutputExistsError, SchemaError

SCHEMA_VERSION = 1
KNOWN_SCHEMAS = (1,)
CREATOR = "millac"

STAGE_SIMULATE = "simulate"
STAGE_FIT_TF = "fit-tf"
STAGE_SYNTH = "synth"
STAGE_COMPARE = "compare"
STAGE_RECORDING = "recording"
STAGE_LIBRARY = "library"  # one run of ``millac library``
STAGE_INFER = "infer"  # state.h5 of ``millac infer``
STAGES = (STAGE_SIMULATE, STAGE_FIT_TF, STAGE_SYNTH, STAGE_COMPARE, STAGE_RECORDING)
STAGES = (*STAGES, STAGE_LIBRARY, STAGE_INFER)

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
