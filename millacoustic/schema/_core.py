"""What every stage file shares: identity, provenance, atomic writes and validated reads."""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import logging
import os
import platform
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from .._version import __version__
from ..errors import InvalidOutputError, MillacError, SchemaError
from ._contained import check_self_contained
from ._files import (
    GuardedFile,
    check_output,
    is_write_error,
    make_temp,
    partial_path,
    replace,
    write_error,
)
from ._layout import (
    attach_dimension_scales,
    set_units,
    storage,
)
from ._same import refuse_output_onto_input

log = logging.getLogger("millac")

SCHEMA_VERSION = 1
KNOWN_SCHEMAS = (1,)
#: HDF5 object versions: from 1.10 on, every object header carries a checksum
LIBVER = ("v110", "latest")
CREATOR = "millac"

STAGE_SIMULATE = "simulate"
STAGE_FIT_TF = "fit-tf"
STAGE_SYNTH = "synth"
STAGE_COMPARE = "compare"
STAGE_RECORDING = "recording"
STAGE_LIBRARY = "library"  # one run of ``millac library``
STAGE_INFER = "infer"  # state.h5 of ``millac infer``
STAGES = (
    STAGE_SIMULATE,
    STAGE_FIT_TF,
    STAGE_SYNTH,
    STAGE_COMPARE,
    STAGE_RECORDING,
    STAGE_LIBRARY,
    STAGE_INFER,
)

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


def _dist_version(name: str) -> str:
    """An installed distribution's version, from its metadata: importing numba only to read
    its version took 0.5-0.7 s of each ``millac fit-tf`` run, which uses no kernel."""
    import importlib.metadata

    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:  # not installed as a distribution
        return str(getattr(importlib.import_module(name), "__version__", "unknown"))


def software_versions() -> dict[str, str]:
    """Versions of Python and the numerical libraries, for provenance."""
    return {
        "millac": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": _dist_version("scipy"),
        "numba": _dist_version("numba"),
        "h5py": h5py.__version__,
        "hdf5": h5py.version.hdf5_version,
    }


@contextlib.contextmanager
def atomic_path(
    path: str | os.PathLike, *, force: bool = False, suffix: str = ""
) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` when the block succeeds.

    On an exception (Ctrl-C and SIGTERM included) the temporary file is removed and
    ``path`` is left as it was; a write error becomes an
    :class:`~millacoustic.errors.OutputWriteError` naming ``path``.
    """
    p = check_output(path, force)
    tmp_p = make_temp(p, suffix)
    try:
        try:
            yield tmp_p
        except OSError as exc:
            if is_write_error(exc):
                raise write_error(p, exc) from None
            raise
        replace(tmp_p, p)
    finally:
        if tmp_p.exists():
            tmp_p.unlink()


def _stamp(f: h5py.File, stage, inputs, config_text, attrs, incomplete: list[str]) -> None:
    f.attrs["stage"] = stage
    f.attrs["schema"] = SCHEMA_VERSION
    f.attrs["millac_version"] = __version__
    f.attrs["creator"] = CREATOR
    f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    f.attrs["versions"] = json.dumps(software_versions())
    if inputs:
        f.attrs["inputs"] = json.dumps({Path(v).name: sha256_file(v) for v in inputs.values()})
        f.attrs["input_paths"] = json.dumps({k: str(v) for k, v in inputs.items()})
        if incomplete:
            f.attrs["incomplete_inputs"] = json.dumps(incomplete)
    if config_text is not None:
        f.attrs["config"] = config_text
    f.attrs["complete"] = False
    for k, v in (attrs or {}).items():
        f.attrs[k] = v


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
    allow_incomplete: bool = False,
) -> Iterator[h5py.File]:
    """Open a stage file for writing, atomically, stamped with provenance.

    The file is written under a temporary name in the output's folder and renamed to
    ``path`` when the block ends without error; on the way every array gets its
    dimension scales (:func:`attach_dimension_scales`). If the block raises, ``path`` is
    left as it was and the temporary file is removed, unless ``keep_partial`` is true:
    then what was computed is kept, closed and readable, with the root attribute
    ``complete = False``, at :func:`partial_path` (``sim.h5`` -> ``sim.partial.h5``), and
    a warning says where (used by ``simulate`` on Ctrl-C and blow-ups). A write error
    (full disk, quota, size limit) keeps nothing and raises
    :class:`~millacoustic.errors.OutputWriteError` naming ``path``.

    Parameters
    ----------
    path : path-like
        Output file.
    stage : str
        One of :data:`STAGES`.
    force : bool
        Overwrite an existing ``path``.
    inputs : mapping of str to path, optional
        Files this stage read; their SHA-256 go into the ``inputs`` attribute. An input
        marked ``complete = False`` is refused unless ``allow_incomplete``; then its name
        goes into the root attribute ``incomplete_inputs`` (JSON list).
    config_text : str, optional
        The configuration (YAML text) that produced the file.
    attrs : mapping, optional
        Further root attributes.
    keep_partial : bool
        See above.
    allow_incomplete : bool
        See ``inputs``.
    """
    if stage not in STAGES:
        raise ValueError(f"stage={stage!r} is not one of {STAGES}")
    refuse_output_onto_input({"output": path}, dict(inputs or {}))
    p = check_output(path, force)
    bad = incomplete_inputs(inputs or {}, allow_incomplete=allow_incomplete)  # before work
    tmp_p = make_temp(p, "")
    guard = GuardedFile(tmp_p, p)
    f = None
    committed = False
    try:
        try:
            f = h5py.File(guard, "w", libver=LIBVER)
            f._millac_guard = guard  # for check_writable
            _stamp(f, stage, inputs, config_text, attrs, bad)
            yield f
            guard.check()
            check_written_finite(f, p)
            attach_dimension_scales(f)
            f.attrs["complete"] = True
            f.close()
            guard.check()
        except BaseException as exc:
            if guard.error is not None or (isinstance(exc, OSError) and is_write_error(exc)):
                raise write_error(p, guard.error or exc) from None
            if guard.pending is not None and not isinstance(exc, KeyboardInterrupt):
                raise guard.pending from None  # Ctrl-C held back during a write
            raise
        guard.close()
        replace(tmp_p, p)
        committed = True
    except BaseException as exc:
        guard.pending = None
        if keep_partial and f is not None and f.id.valid and guard.error is None:
            _keep_partial(f, guard, tmp_p, p, exc)
            committed = True
        raise
    finally:
        if f is not None and f.id.valid:
            with contextlib.suppress(Exception):
                f.close()
        with contextlib.suppress(Exception):
            guard.close()
        if not committed and tmp_p.exists():
            tmp_p.unlink()


def check_writable(f: h5py.File) -> None:
    """Raise :class:`~millacoustic.errors.OutputWriteError` if a write to ``f`` has failed
    (a full disk ...); call it after each block a long run writes. Files not opened by
    :func:`stage_writer` pass."""
    guard = getattr(f, "_millac_guard", None)
    if guard is not None:
        guard.check()


def _keep_partial(f: h5py.File, guard, tmp_p: Path, p: Path, exc: BaseException) -> None:
    """Close an interrupted stage file and move it to ``partial_path(p)``; say so."""
    part = partial_path(p)
    try:
        f.attrs["complete"] = False
        f.attrs["interrupted_by"] = type(exc).__name__
        attach_dimension_scales(f)
        f.close()
        guard.close()
        replace(tmp_p, part)
    except Exception as err:  # nothing worth keeping: leave only the message
        log.warning("%s: the partial output could not be kept (%s)", p, err)
        if tmp_p.exists():
            tmp_p.unlink()
        return
    what = f"{p} was left as it was" if p.exists() else f"{p} was not written"
    log.warning(
        "%s; what was computed before the %s is in %s (complete = False)",
        what,
        "interruption" if isinstance(exc, KeyboardInterrupt) else "error",
        part,
    )


def incomplete_inputs(
    inputs: Mapping[str, str | os.PathLike], *, allow_incomplete: bool = False
) -> list[str]:
    """Names of the HDF5 inputs marked ``complete = False``; refused unless allowed.

    Files without the attribute (made by other tools) count as complete.

    Raises
    ------
    SchemaError
        An incomplete input without ``allow_incomplete``, naming it and the option.
    """
    bad = []
    for v in inputs.values():
        pv = Path(v)
        try:
            if not pv.is_file() or not h5py.is_hdf5(pv):
                continue
            with h5py.File(pv, "r") as f:
                c = np.asarray(f.attrs.get("complete", True))
                complete = bool(c.item()) if c.size == 1 else True
        except (OSError, TypeError, ValueError, KeyError, RuntimeError):
            continue  # a damaged file: its reader says so
        if not complete:
            if not allow_incomplete:
                raise _fail(
                    pv,
                    "is marked incomplete (complete = False: the run that made it was "
                    "interrupted or failed); rerun that stage, or pass --allow-incomplete "
                    "to use what it holds",
                )
            log.warning("%s: marked incomplete; used as --allow-incomplete asks", pv)
            bad.append(pv.name)
    return bad


def write_array(group: h5py.Group, path: str, data, *, unit: str | None = None, **kwargs):
    """Create dataset ``path`` from ``data`` with the file's storage rules (``_layout``).

    Arrays are chunked with a Fletcher-32 checksum and, when large or growing, compressed;
    ``unit`` goes to ``units`` and ``unit``; ``kwargs`` go to
    :meth:`h5py.Group.create_dataset` and take precedence.
    """
    if "data" in kwargs:
        data = kwargs.pop("data")
    if data is not None:
        data = np.asarray(data)
        shape, itemsize = data.shape, data.dtype.itemsize
        if data.dtype.kind == "O":  # variable-length strings: stored as they come
            itemsize = 0
    else:
        shape = tuple(kwargs["shape"])
        itemsize = np.dtype(kwargs.get("dtype", "f4")).itemsize
    kw = storage(shape, itemsize, extendable=kwargs.get("maxshape") is not None)
    if (data is not None and data.dtype.kind == "O") or kwargs.get("scaleoffset") is not None:
        kw.pop("fletcher32", None)  # HDF5 allows no checksum with these (lossy scale-offset)
    kw.update(kwargs)
    ds = group.create_dataset(path, data=data, **kw)
    set_units(ds, unit)
    return ds


def write_dataset(
    group: h5py.Group,
    spec: DatasetSpec,
    data,
    *,
    attrs: Mapping[str, object] | None = None,
    **kwargs,
) -> h5py.Dataset:
    """Write ``data`` at ``spec.path`` with its ``units``/``unit`` attributes (and ``attrs``).

    A wrapper around :func:`write_array`; ``kwargs`` go to
    :meth:`h5py.Group.create_dataset` (``maxshape``, ``chunks``, ...).
    """
    ds = write_array(group, spec.path, data, unit=spec.unit, **kwargs)
    for k, v in (attrs or {}).items():
        ds.attrs[k] = v
    return ds


#: datasets whose values must be finite for a file to be complete
FINITE_ON_WRITE = (
    "shell/load",
    "shell/bin_deg",
    "mill/torque_n_m",
    "mill/power_w",
    "mill/power_arm_w",
    "events/t_s",
    "events/theta_deg",
    "events/impulse_n_s",
    "events/peak_force_n",
    "signal/pressure_pa",
    "signal/mic_theta_deg",
    "bank/ir",
    "bank/phi_deg",
    "bank/band_hz",
    "hits/force_n",
    "hits/pressure_pa",
    "hits/phi_deg",
)
#: elements read at a time by :func:`check_written_finite`
_FINITE_BLOCK = 1 << 22


def check_written_finite(f: h5py.File, path) -> None:
    """Refuse to complete a file whose main arrays hold NaN or infinite values.

    Raises
    ------
    InvalidOutputError
        Naming the file, the dataset, how many values and the first row.
    """
    for name in FINITE_ON_WRITE:
        ds = f.get(name)
        if not isinstance(ds, h5py.Dataset) or ds.dtype.kind != "f" or ds.size == 0:
            continue
        axis = 1 if name == "signal/pressure_pa" else 0
        n_ax = ds.shape[axis] if ds.ndim else 1
        row = max(1, _FINITE_BLOCK // max(1, ds.size // max(1, n_ax)))
        for k0 in range(0, n_ax, row):
            if ds.ndim == 0:
                block = np.asarray(ds[()])
            elif axis == 0:
                block = ds[k0 : k0 + row]
            else:
                block = ds[:, k0 : k0 + row]
            bad = ~np.isfinite(block)
            if bad.any():
                first = k0 + int(np.argwhere(bad)[0][axis if ds.ndim > 1 else 0])
                raise InvalidOutputError(
                    f"{path}: /{name} holds NaN or infinite values (the first at "
                    f"{'sample' if axis else 'row'} {first}); the output was not written. "
                    "Check the inputs' magnitudes (values beyond the float range)"
                )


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
    except (OSError, RuntimeError, KeyError, ValueError) as exc:
        raise _fail(p, f"cannot be opened as HDF5 ({exc})") from None
    with f:
        try:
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
            check_self_contained(f, p)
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
        except (OSError, RuntimeError, KeyError, ValueError) as exc:  # HDF5 refused a read
            if isinstance(exc, MillacError) or not _is_h5_read_error(exc):
                raise
            raise _fail(p, f"cannot be read ({_h5_reason(exc)}); the file is damaged") from None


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


def _is_h5_read_error(exc: BaseException) -> bool:
    text = str(exc)
    keys = ("Can't", "Unable to", "read failed", "checksum", "filter", "precision")
    return any(k in text for k in keys)


def _h5_reason(exc: BaseException) -> str:
    text = str(exc)
    if "checksum" in text or "Fletcher" in text or "filter" in text:
        return "a checksum does not match"
    return text.split("(")[0].strip() or type(exc).__name__


def read_array(f: h5py.File, name: str, path, dtype=None) -> np.ndarray:
    """All of dataset ``name``, verifying its checksums; a damaged one is a SchemaError.

    Raises
    ------
    SchemaError
        Naming the file and the dataset: a checksum that does not match (flipped bytes),
        a read the HDF5 library refuses, or values that do not convert to ``dtype``.
    """
    name = name.lstrip("/")
    try:
        a = f[name][()]
    except (OSError, RuntimeError, KeyError) as exc:
        if not _is_h5_read_error(exc):
            raise
        raise _fail(
            path, f"dataset /{name} cannot be read ({_h5_reason(exc)}); the file is damaged"
        ) from None
    try:
        return np.asarray(a, dtype=dtype) if dtype is not None else np.asarray(a)
    except (TypeError, ValueError):
        raise _fail(
            path, f"dataset /{name} has dtype {np.asarray(a).dtype}; expected numbers"
        ) from None


def _attr_bool(v) -> bool:
    """A boolean attribute (HDF5 enum, integer or string); unreadable counts as true."""
    try:
        a = np.asarray(v)
        if a.dtype.kind in "SU":
            return str(
                a.item().decode() if isinstance(a.item(), bytes) else a.item()
            ).lower() not in (
                "false",
                "0",
                "no",
            )
        return bool(a.item()) if a.size == 1 else True
    except (TypeError, ValueError):
        return True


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
