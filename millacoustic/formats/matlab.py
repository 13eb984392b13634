"""MATLAB ``.mat`` files (v4 to v7; v7.3 is HDF5), via :func:`scipy.io.loadmat`.

Variables are selected by name; a field of a struct is named ``struct.field``. The sample
rate is a scalar variable (``fs`` by default; ``sample_rate_hz`` and ``Fs`` are tried
too) or given.

Hammer tests (:func:`read_mat_hammer`): a force and a pressure variable (``force`` and
``pressure`` by default), each (n_samples,) for one position or (n_positions, n_samples)
(a (n_samples, n_positions) matrix is turned when ``phi_deg`` says there are
n_positions), one continuous record per position, and ``phi_deg`` (n_positions,). The
values are N and Pa (or volts, with sensitivities). Mill recordings
(:func:`read_mat_channels`): variables of (n_samples,) samples, Pa.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import scipy.io

from ..errors import ParameterError, SchemaError
from .records import Channel

RATE_NAMES = ("fs", "sample_rate_hz", "Fs", "samplerate", "sampling_rate")


def _load(path: Path) -> dict:
    if not path.exists():
        raise SchemaError(f"{path}: no such file (expected a MATLAB .mat file)")
    try:
        return scipy.io.loadmat(path, squeeze_me=True, struct_as_record=False)
    except NotImplementedError:
        raise SchemaError(
            f"{path}: a MATLAB v7.3 file (HDF5); save it with save(..., '-v7') or read it with h5py"
        ) from None
    except (ValueError, OSError, TypeError) as exc:
        raise SchemaError(f"{path}: cannot be read as a .mat file ({exc})") from None


def _get(doc: dict, name: str, path: Path):
    head, *rest = name.split(".")
    if head not in doc:
        known = sorted(k for k in doc if not k.startswith("__"))
        raise ParameterError(f"{path}: no variable {head!r}; the file has {known}")
    v = doc[head]
    for r in rest:
        if not hasattr(v, r):
            raise ParameterError(f"{path}: {head} has no field {r!r}")
        v = getattr(v, r)
    return v


def _rate(doc: dict, path: Path, rate_var: str | None, fs: float | None) -> float:
    if fs is not None:
        return float(fs)
    for n in [rate_var] if rate_var else RATE_NAMES:
        try:
            v = float(np.asarray(_get(doc, n, path)).squeeze())
        except ParameterError:
            continue
        if np.isfinite(v) and v > 0:
            return v
        raise ParameterError(f"{path}: {n}={v} is not a positive sample rate")
    raise ParameterError(
        f"{path}: no sample rate variable (tried {list(RATE_NAMES) if not rate_var else rate_var}); "
        "give --sample-rate-hz or --rate-var"
    )


def list_variables(path: str | os.PathLike) -> list[str]:
    """Names of the variables of a .mat file."""
    return sorted(k for k in _load(Path(path)) if not k.startswith("__"))


def read_mat_channels(
    path: str | os.PathLike, names, *, rate_var: str | None = None, fs: float | None = None
) -> list[Channel]:
    """1-D variables selected by name (all 1-D numeric variables if ``names`` is empty)."""
    p = Path(path)
    doc = _load(p)
    rate = _rate(doc, p, rate_var, fs)
    if not names:
        names = [
            k
            for k, v in doc.items()
            if not k.startswith("__")
            and isinstance(v, np.ndarray)
            and v.ndim == 1
            and v.dtype.kind in "fiu"
            and v.size > 1
        ]
    out = []
    for n in names:
        a = np.asarray(_get(doc, n, p), dtype=np.float64).squeeze()
        if a.ndim != 1:
            raise ParameterError(f"{p}: {n} has shape {a.shape}; expected one record (n,)")
        out.append(Channel(n, a, rate, "Pa"))
    if not out:
        raise ParameterError(f"{p}: holds no 1-D numeric variable")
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
    """(phi_deg, force, pressure) per position (see the module docstring)."""
    p = Path(path)
    doc = _load(p)
    rate = _rate(doc, p, rate_var, fs)
    f = np.atleast_2d(np.asarray(_get(doc, force_var, p), dtype=np.float64))
    pr = np.atleast_2d(np.asarray(_get(doc, pressure_var, p), dtype=np.float64))
    phi = np.atleast_1d(np.asarray(_get(doc, phi_var, p), dtype=np.float64)).ravel()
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
            Channel(f"{force_var}[{i}]", f[i], rate, unit or "N"),
            Channel(f"{pressure_var}[{i}]", pr[i], rate, unit or "Pa"),
        )
        for i in range(phi.size)
    ]
