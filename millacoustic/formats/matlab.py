"""MATLAB ``.mat`` files (v4 to v7; v7.3 is HDF5), via :func:`scipy.io.loadmat`.

Variables are selected by name; a field of a struct is named ``struct.field``, and a field
of a struct array (or a cell array of structs), ``s(i).field`` in MATLAB, gives one record
per element. Where the default names (``force``, ``pressure``, ``phi_deg``, ``fs``) are
not variables of the file but the fields of one struct (or struct array), that struct is
read (and ``phi_deg`` of the struct that ``force`` is a field of, where the file has no
variable ``phi_deg``). The sample rate is a scalar variable (``fs`` by default; ``sample_rate_hz`` and
``Fs`` are tried too) or given.

Hammer tests (:func:`read_mat_hammer`): a force and a pressure variable (``force`` and
``pressure`` by default), each (n_samples,) for one position or (n_positions, n_samples)
(a (n_samples, n_positions) matrix is turned when ``phi_deg`` says there are
n_positions), one continuous record per position, and ``phi_deg`` (n_positions,). The
values are N and Pa, or volts with sensitivities (a .mat file carries no unit). Mill
recordings (:func:`read_mat_channels`): variables of (n_samples,) samples, Pa. Complex,
text and empty variables are refused.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import scipy.io

from ..errors import ParameterError, SchemaError
from .records import Channel

RATE_NAMES = ("fs", "sample_rate_hz", "Fs", "samplerate", "sampling_rate")
RATE_OPTION = "--sample-rate-hz"


def _load(path: Path) -> dict:
    from scipy.io.matlab import MatReadError

    if not path.exists():
        raise SchemaError(f"{path}: no such file (expected a MATLAB .mat file)")
    if path.stat().st_size == 0:
        raise SchemaError(f"{path}: is empty (expected a MATLAB .mat file)")
    try:
        return scipy.io.loadmat(path, squeeze_me=True, struct_as_record=False)
    except NotImplementedError:
        raise SchemaError(
            f"{path}: a MATLAB v7.3 file (HDF5); save it with save(..., '-v7') or read it with h5py"
        ) from None
    except (MatReadError, ValueError, OSError, TypeError, EOFError, KeyError, IndexError) as exc:
        # scipy's parser meets a damaged or foreign file with any of these
        raise SchemaError(
            f"{path}: is not a MATLAB .mat file or is cut off ({type(exc).__name__}: {exc}); "
            "save it from MATLAB with save(FILE, ..., '-v7')"
        ) from None


def _is_struct(v) -> bool:
    from scipy.io.matlab import mat_struct

    if isinstance(v, mat_struct):
        return True
    return (
        isinstance(v, np.ndarray)
        and v.dtype == object
        and v.size > 0
        and all(isinstance(x, mat_struct) for x in v.ravel())
    )


def _fields(v) -> list[str]:
    first = v if not isinstance(v, np.ndarray) else v.ravel()[0]
    return list(getattr(first, "_fieldnames", []))


def _field(v, name: str, where: str):
    """``v.name`` of a struct, or the list of ``v(i).name`` of a struct array."""
    if not _is_struct(v):
        raise ParameterError(f"{where} is not a struct; it has no field {name!r}")
    if name not in _fields(v):
        raise ParameterError(f"{where} has no field {name!r}; its fields are {_fields(v)}")
    if isinstance(v, np.ndarray):
        return [getattr(x, name) for x in v.ravel()]
    return getattr(v, name)


def _get(doc: dict, name: str, path: Path):
    head, *rest = name.split(".")
    if head not in doc:
        known = sorted(k for k in doc if not k.startswith("__"))
        raise ParameterError(f"{path}: no variable {head!r}; the file has {known}")
    v = doc[head]
    for k, r in enumerate(rest):
        v = _field(v, r, f"{path}: {'.'.join([head, *rest[:k]])}")
    return v


def _numeric(v, name: str, path: Path, *, ndim_max: int = 2) -> np.ndarray:
    """A real float array of a variable (a list of struct-array elements is stacked)."""
    if _is_struct(v):
        raise ParameterError(
            f"{path}: {name} is a struct with fields {_fields(v)}; name a field as {name}.FIELD"
        )
    if isinstance(v, list):  # one record per element of a struct array
        rows = [_numeric(x, f"{name}[{i}]", path, ndim_max=1) for i, x in enumerate(v)]
        sizes = sorted({r.size for r in rows})
        if len(sizes) > 1:
            raise ParameterError(
                f"{path}: the elements of {name} hold records of {sizes} samples; they "
                "must be of one length"
            )
        return np.stack(rows) if rows[0].ndim == 1 else np.array([r.item() for r in rows])
    a = np.asarray(v)
    if a.dtype.kind == "c":
        raise ParameterError(
            f"{path}: {name} holds complex values; a record is real (save real(x))"
        )
    if a.dtype.kind not in "fiub":
        raise ParameterError(
            f"{path}: {name} is not numeric (MATLAB class {a.dtype}); expected a real array"
        )
    if a.size == 0:
        raise ParameterError(f"{path}: {name} is empty")
    a = a.astype(np.float64)
    if a.ndim > ndim_max:
        raise ParameterError(f"{path}: {name} has shape {a.shape}; expected at most {ndim_max}-D")
    return a


def _rate(doc: dict, path: Path, rate_var: str | None, fs: float | None, prefix: str = "") -> float:
    if fs is not None:
        return float(fs)
    names = [rate_var] if rate_var else [prefix + n for n in RATE_NAMES] + list(RATE_NAMES)
    for n in names:
        try:
            v = float(np.asarray(_get(doc, n, path)).squeeze())
        except (ParameterError, TypeError, ValueError):
            continue
        if np.isfinite(v) and v > 0:
            return v
        raise ParameterError(f"{path}: {n}={v} is not a positive sample rate")
    raise ParameterError(
        f"{path}: no sample rate variable (tried {names}); give {RATE_OPTION} or save the "
        "rate as a variable fs"
    )


def _struct_prefix(doc: dict, names: list[str]) -> str:
    """``"s."`` where the named variables are not in the file but fields of one struct
    ``s`` (or struct array); "" otherwise."""
    if any(n.split(".")[0] in doc for n in names) or any("." in n for n in names):
        return ""
    hosts = [
        k
        for k, v in doc.items()
        if not k.startswith("__") and _is_struct(v) and all(n in _fields(v) for n in names)
    ]
    return f"{hosts[0]}." if len(hosts) == 1 else ""


def list_variables(path: str | os.PathLike) -> list[str]:
    """Names of the variables of a .mat file."""
    return sorted(k for k in _load(Path(path)) if not k.startswith("__"))


def read_mat_channels(
    path: str | os.PathLike, names, *, rate_var: str | None = None, fs: float | None = None
) -> list[Channel]:
    """1-D variables selected by name (all 1-D numeric variables if ``names`` is empty, or
    the 1-D fields of the file's one struct where it has no such variable)."""
    p = Path(path)
    doc = _load(p)

    def is_record(v) -> bool:
        return isinstance(v, np.ndarray) and v.ndim == 1 and v.dtype.kind in "fiu" and v.size > 1

    names = list(names)
    if not names:
        names = [k for k, v in doc.items() if not k.startswith("__") and is_record(v)]
    if not names:  # the records may be the fields of one struct: rec.mic1, rec.mic2, rec.fs
        hosts = [k for k, v in doc.items() if not k.startswith("__") and _is_struct(v)]
        hosts = [k for k in hosts if not isinstance(doc[k], np.ndarray)]
        if len(hosts) == 1:
            v = doc[hosts[0]]
            names = [f"{hosts[0]}.{n}" for n in _fields(v) if is_record(getattr(v, n))]
    prefix = names[0].rpartition(".")[0] + "." if names and "." in names[0] else ""
    rate = _rate(doc, p, rate_var, fs, prefix=prefix)
    out = []
    for n in names:
        a = _numeric(_get(doc, n, p), n, p).squeeze()
        if a.ndim != 1:
            raise ParameterError(f"{p}: {n} has shape {a.shape}; expected one record (n,)")
        out.append(Channel(n, a, rate, "Pa"))
    if not out:
        raise ParameterError(
            f"{p}: holds no 1-D numeric variable; the file has {list_variables(p)}"
        )
    return out


def read_mat_hammer(
    path: str | os.PathLike,
    *,
    force_var: str = "force",
    pressure_var: str = "pressure",
    phi_var: str = "phi_deg",
    rate_var: str | None = None,
    fs: float | None = None,
    unit: str = "",
) -> list[tuple[float, Channel, Channel]]:
    """(phi_deg, force, pressure) per position (see the module docstring).

    ``unit`` is that of both variables ("" = N and Pa, or volts where a sensitivity is
    given to :func:`~millacoustic.formats.records.hammer_from_records`).
    """
    p = Path(path)
    doc = _load(p)
    pre = _struct_prefix(doc, [force_var, pressure_var])
    force_var, pressure_var = pre + force_var, pre + pressure_var
    host = force_var.rpartition(".")[0]  # the struct the force is a field of, if any
    if host and phi_var.split(".")[0] not in doc:
        try:
            if phi_var in _fields(_get(doc, host, p)):
                phi_var = f"{host}.{phi_var}"
        except ParameterError:
            pass
    rate = _rate(doc, p, rate_var, fs, prefix=pre)
    f = np.atleast_2d(_numeric(_get(doc, force_var, p), force_var, p))
    pr = np.atleast_2d(_numeric(_get(doc, pressure_var, p), pressure_var, p))
    phi = np.atleast_1d(_numeric(_get(doc, phi_var, p), phi_var, p, ndim_max=1)).ravel()
    if f.shape != pr.shape:
        raise ParameterError(
            f"{p}: {force_var} has shape {f.shape}, {pressure_var} {pr.shape}; must be equal"
        )
    if f.shape[0] != phi.size and f.shape[1] == phi.size:
        f, pr = f.T, pr.T
    if f.shape[0] != phi.size:
        raise ParameterError(
            f"{p}: {phi_var} holds {phi.size} angles for {force_var} of shape {f.shape}"
        )
    return [
        (
            float(phi[i]),
            Channel(f"{force_var}[{i}]", f[i], rate, unit),
            Channel(f"{pressure_var}[{i}]", pr[i], rate, unit),
        )
        for i in range(phi.size)
    ]
