"""How the stage files store their arrays: checksums, compression, units, dimension scales.

- Every array dataset is chunked with a Fletcher-32 checksum per chunk (HDF5's
  ``fletcher32`` filter), so that a flipped byte is an error on read, naming the file and
  the dataset, not a silently wrong number. Scalars are not checksummed.
- Arrays of more than :data:`COMPRESS_MIN_BYTES`, and every dataset that grows as a run
  goes, are compressed with :data:`COMPRESSION` (chosen from ``benchmarks/bench_io.py``;
  docs/benchmarks/io.md).
- Units go to the CF ``units`` attribute that xarray, netCDF and most tools read, and to
  the older ``unit`` that millac files have always carried.
- Every axis of every array is an HDF5 dimension scale (:func:`attach_dimension_scales`),
  laid out as netCDF-4 does it, so that
  ``xarray.open_dataset(path, group="shell", engine="h5netcdf")`` gives named dimensions
  and coordinates: an axis with a 1-D coordinate dataset of the same group (``bin_deg``,
  ``phi_deg``, ``mic_theta_deg``, ``t_s``) is labelled by it; the others (``time``, ``tap``,
  ``hit``, ``event``, ``ball``, ...) by a dimension-only scale, which takes no space.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping

import h5py
import numpy as np

#: filter of the big datasets (see the module docstring)
COMPRESSION: dict = {"compression": "gzip", "compression_opts": 1, "shuffle": True}
#: arrays at least this large are compressed, bytes
COMPRESS_MIN_BYTES = 64 * 1024
#: netCDF-4's marker of a dimension that has no coordinate values
NOT_A_VARIABLE = "This is a netCDF dimension but not a netCDF variable."

#: names of the axes of the datasets of docs/schema.md (path -> one name per axis)
DIMENSIONS: dict[str, tuple[str, ...]] = {
    "shell/load": ("time", "bin_deg"),
    "shell/bin_deg": ("bin_deg",),
    "mill/torque_n_m": ("time",),
    "mill/power_w": ("time",),
    "mill/power_arm_w": ("time",),
    "balls/radius_m": ("ball",),
    "balls/mass_kg": ("ball",),
    "snapshots/t_s": ("t_s",),
    "snapshots/position_m": ("t_s", "ball", "axis"),
    "snapshots/velocity_m_s": ("t_s", "ball", "axis"),
    "snapshots/angular_velocity_rad_s": ("t_s", "ball", "rotation_axis"),
    "microphones/theta_deg": ("theta_deg",),
    "hits/force_n": ("hit", "sample"),
    "hits/pressure_pa": ("hit", "sample"),
    "hits/phi_deg": ("hit",),
    "bank/ir": ("phi_deg", "tap"),
    "bank/phi_deg": ("phi_deg",),
    "bank/band_hz": ("edge",),
    "signal/pressure_pa": ("mic_theta_deg", "time"),
    "signal/mic_theta_deg": ("mic_theta_deg",),
}
#: axis names of the extension datasets (``fnmatch`` patterns of the path, first match;
#: ``*`` spans groups: ``*/orders/*`` is ``/a/orders/amplitude`` of compare.h5)
EXTENSION_DIMENSIONS: dict[str, tuple[str, ...]] = {
    # sim.h5
    "shell/orders_n": ("time", "cos_sin", "order"),
    "shell/orders_sustained_n": ("time", "cos_sin", "order"),
    "lifters/theta_deg": ("theta_deg",),
    "lifters/*": ("time", "theta_deg"),
    "end/*": ("time", "bin_deg"),
    # bank.h5
    "model/order": ("term",),
    "model/kind": ("term",),
    "model/order_ir": ("term", "tap"),
    "model/pole_*": ("pole",),
    "quality/coherence": ("angle", "coherence_freq_hz"),
    "quality/coherence_freq_hz": ("coherence_freq_hz",),
    "quality/regularisation_gain": ("angle", "regularisation_gain_freq_hz"),
    "quality/regularisation_gain_freq_hz": ("regularisation_gain_freq_hz",),
    # state.h5 and the library's runs
    "lab/*": ("angle_deg",),
    "observation/power_pa2": ("mic", "band", "angle_deg"),
    "observation/envelope": ("mic", "band", "angle_deg"),
    "observation/bands_hz": ("band", "edge"),
    # compare.h5 (/a, /b, /pair)
    "*/power/envelope*": ("envelope_sample",),
    "*/power/frame_power": ("frame",),
    "*/orders/*": ("order",),
    "*/harmonics/*": ("order",),
    "*/comb/*": ("frequency_hz",),
    "*/psd/*": ("freq_hz",),
    "*/bands/third_octave_*": ("third_octave_hz",),
    "*/bands/octave_*": ("octave_hz",),
    "*/sync/*": ("angle_deg",),
    "*/buzzer/pass_times_s": ("buzzer_pass",),
    "pair/*": ("order",),
}
#: the axis name of every 1-D dataset whose path starts with the key (first match)
GROUP_AXIS = {"events/": "event", "quality/hit_": "hit", "quality/": "angle"}
#: units of the numeric datasets their writers leave without (``fnmatch`` patterns, first
#: match): "1" is CF's dimensionless (indices, flags, counts and ratios)
DEFAULT_UNITS: dict[str, str] = {
    "events/*": "1",
    "model/*": "1",
    "quality/snr_db": "dB",
    "quality/*_hz": "Hz",
    "quality/*_deg": "deg",
    "quality/*": "1",
    "*/orders/*": "1",
    "*/harmonics/*": "1",
    "*/comb/statistic": "1",
    "*/sync/*": "1",
    "*/power/envelope_*_norm": "1",
    "pair/order": "1",
}


def storage(data_shape: tuple, itemsize: int, *, extendable: bool = False) -> dict:
    """Keyword arguments of ``create_dataset`` for an array of this shape (module doc)."""
    if len(data_shape) == 0:
        return {}
    kw: dict = {"fletcher32": True}
    nbytes = int(np.prod(data_shape)) * int(itemsize)
    if extendable or nbytes >= COMPRESS_MIN_BYTES:
        kw.update(COMPRESSION)
    return kw


def set_units(ds: h5py.Dataset, unit: str | None) -> None:
    """Write ``unit`` to the CF ``units`` attribute and to the older ``unit``."""
    if unit is not None:
        ds.attrs["units"] = unit
        ds.attrs["unit"] = unit


def dataset_unit(ds: h5py.Dataset) -> str | None:
    """The unit of a dataset: its ``units`` (CF) attribute, else its older ``unit``."""
    for k in ("units", "unit"):
        if k in ds.attrs:
            v = ds.attrs[k]
            return v.decode() if isinstance(v, bytes) else str(v)
    return None


def _match(table: Mapping[str, object], path: str, ok=lambda v: True):
    """The value of the first ``fnmatch`` pattern of ``table`` matching ``path`` (and ``ok``)."""
    for pattern, v in table.items():
        if fnmatch.fnmatchcase(path, pattern) and ok(v):
            return v
    return None


def fill_units(f: h5py.File) -> None:
    """Give every numeric dataset without ``units`` those of :data:`DEFAULT_UNITS`."""

    def visit(name, obj):
        if (
            isinstance(obj, h5py.Dataset)
            and obj.dtype.kind in "biuf"
            and "units" not in obj.attrs
            and "CLASS" not in obj.attrs
        ):
            u = obj.attrs.get("unit")
            u = (u.decode() if isinstance(u, bytes) else str(u)) if u is not None else None
            set_units(obj, u or _match(DEFAULT_UNITS, name))

    f.visititems(visit)


def _axis_names(ds: h5py.Dataset) -> tuple[str, ...]:
    path = ds.name.lstrip("/")
    if path in DIMENSIONS and len(DIMENSIONS[path]) == ds.ndim:
        return DIMENSIONS[path]
    ext = _match(EXTENSION_DIMENSIONS, path, lambda v: len(v) == ds.ndim)
    if ext is not None:
        return ext
    for prefix, name in GROUP_AXIS.items():
        if path.startswith(prefix) and ds.ndim == 1:
            return (name,)
    return tuple(f"dim{ax}_{n}" for ax, n in enumerate(ds.shape))


def attach_dimension_scales(f: h5py.File) -> None:
    """Label every axis of every array of ``f`` with an HDF5 dimension scale (module doc).

    Run once, when the file is complete (the lengths of growing datasets are final).
    Datasets that already carry scales are left as they are. Numeric datasets without
    units get those of :data:`DEFAULT_UNITS` first (:func:`fill_units`).
    """
    fill_units(f)
    arrays: list[h5py.Dataset] = []

    def visit(_name, obj):
        if isinstance(obj, h5py.Dataset) and obj.ndim > 0:
            if "CLASS" not in obj.attrs and "DIMENSION_LIST" not in obj.attrs:
                arrays.append(obj)

    f.visititems(visit)
    scales: dict[tuple[str, str], h5py.Dataset] = {}

    def scale(group: h5py.Group, name: str, length: int) -> h5py.Dataset | None:
        key = (group.name, name)
        if key in scales:
            return scales[key] if scales[key].shape[0] == length else None
        obj = group.get(name)
        if isinstance(obj, h5py.Dataset):
            if obj.ndim != 1 or obj.shape[0] != length:
                return None
            if not obj.is_scale:
                obj.make_scale(name)
        elif obj is None:
            obj = group.create_dataset(name, shape=(length,), dtype="f4")
            obj.make_scale(f"{NOT_A_VARIABLE}{length:10d}")
        else:
            return None
        scales[key] = obj
        return obj

    for ds in arrays:
        group = ds.parent
        names = _axis_names(ds)
        for ax, name in enumerate(names):
            sc = scale(group, name, ds.shape[ax])
            if sc is None:  # the name is taken by a dataset of another length
                sc = scale(group, f"{name}_{ds.shape[ax]}", ds.shape[ax])
            if sc is None or sc == ds:
                continue
            ds.dims[ax].attach_scale(sc)


def describe(f: h5py.File) -> Mapping[str, tuple]:
    """``{dataset path: (shape, dtype, units, axis names)}`` of a file, for docs and tests."""
    out: dict[str, tuple] = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            dims = tuple((d[0].name.split("/")[-1] if len(d) else "") for d in obj.dims)
            out[name] = (obj.shape, obj.dtype, dataset_unit(obj), dims)

    f.visititems(visit)
    return out
