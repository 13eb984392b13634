"""sim.h5, written by ``millac simulate`` (or by another DEM code)."""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass

import h5py
import numpy as np

from ..errors import SchemaError
from ._core import (
    STAGE_SIMULATE,
    DatasetSpec,
    _attr_bool,
    _attr_str,
    _fail,
    _finite,
    _h5_reason,
    _specs,
    attr_float,
    check_dataset,
    open_stage_file,
    read_array,
)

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
#: extensions of sim.h5 written by millac simulate (beyond docs/schema.md)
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
#: collision part of each event (first touch until the rebound ends), extensions
EVENT_COLLISION_FIELDS = {
    "collision_t_s": ("s", "centroid time of the collision's normal force"),
    "collision_theta_deg": ("deg", "mill-frame theta at the collision's peak force"),
    "collision_impulse_n_s": ("N s", "impulse of the collision (the rest is sustained)"),
    "collision_duration_s": ("s", "first touch to the end of the rebound"),
    "collision_peak_force_n": ("N", "peak normal force of the collision"),
    "collision_radial_impulse_n_s": ("N s", "lifter events: radial impulse at the foot"),
    "collision_face_impulse_n_s": ("N s", "lifter events: face-normal impulse"),
}
EVENT_LIFTER = DatasetSpec("events/lifter", None, 1, "iu", (), "lifter index, -1 other walls")
EVENT_COLLISION = _specs(
    *(DatasetSpec(f"events/{k}", u, 1, "f", (), d) for k, (u, d) in EVENT_COLLISION_FIELDS.items()),
    EVENT_LIFTER,
)
#: the exact-angle load (extensions): circumferential orders of the radial force on the
#: shell proper, per-lifter forces at the foot, axial end-wall force per bin; each also as
#: its sustained part (contacts after their collision)
_RATE = ("sample_rate_hz", "t0_s")
SHELL_ORDERS = DatasetSpec(
    "shell/orders_n",
    "N",
    3,
    "f",
    _RATE,
    "(n_samples, 2, N + 1): sum f cos(n theta) and sum f sin(n theta) of the radial force "
    "on the shell (not the lifters) at each contact's exact theta",
)
SHELL_ORDERS_SUSTAINED = DatasetSpec(
    "shell/orders_sustained_n", "N", 3, "f", _RATE, "the sustained part of /shell/orders_n"
)
LIFTER_THETA = DatasetSpec("lifters/theta_deg", "deg", 1, "f", (), "mill-frame theta of each foot")
LIFTER_CHANNELS = {
    "radial_n": ("N", "outward radial force on each lifter at its foot"),
    "face_n": ("N", "force on each lifter along its face normal (against the rotation)"),
    "moment_n_m": ("N m", "moment of the force on each lifter about its foot centre"),
}


def _sustained_name(name: str) -> str:
    """``lifters/face_n`` -> ``lifters/face_sustained_n`` (the unit suffix stays last)."""
    for unit in ("_n_m", "_n"):
        if name.endswith(unit):
            return name[: -len(unit)] + "_sustained" + unit
    raise ValueError(name)


LIFTERS = _specs(
    *(DatasetSpec(f"lifters/{k}", u, 2, "f", _RATE, d) for k, (u, d) in LIFTER_CHANNELS.items()),
    *(
        DatasetSpec(f"lifters/{_sustained_name(k)}", u, 2, "f", _RATE, d + ", sustained part")
        for k, (u, d) in LIFTER_CHANNELS.items()
    ),
)
END_LOAD = DatasetSpec(
    "end/load_n", "N", 2, "f", _RATE, "outward axial force on both end walls per theta bin"
)
END_LOAD_SUSTAINED = DatasetSpec(
    "end/load_sustained_n", "N", 2, "f", _RATE, "the sustained part of /end/load_n"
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
            read_array(f, SHELL_BIN_DEG.path, path, np.float64), path, SHELL_BIN_DEG.path
        )
        if bins.shape[0] != load.shape[1]:
            raise _fail(
                path,
                f"/shell/bin_deg has {bins.shape[0]} entries for {load.shape[1]} "
                "columns of /shell/load",
            )
        mic = None
        if "microphones/theta_deg" in f:
            mic = np.atleast_1d(read_array(f, "microphones/theta_deg", path, np.float64))
            mic = _finite(mic, path, "microphones/theta_deg")
        return SimMeta(
            mill_speed_rpm=attr_float(f, "mill_speed_rpm", path, positive=True),
            lifter_count=int(attr_float(f, "lifter_count", path)),
            sample_rate_hz=fs,
            t0_s=t0,
            n_samples=int(load.shape[0]),
            bin_deg=bins,
            mic_theta_deg=mic,
            complete=_attr_bool(f.attrs.get("complete", True)),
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
    try:
        rows = np.asarray(ds[start:stop], dtype=np.float64)
    except (OSError, RuntimeError) as exc:
        raise _fail(
            path,
            f"dataset /{SHELL_LOAD.path} cannot be read at rows {start}..{stop} "
            f"({_h5_reason(exc)}); the file is damaged",
        ) from None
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
            a = read_array(f, name, path)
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
            check_dataset(f, EVENT_BALL, path)
            ball = read_array(f, EVENT_BALL.path, path).astype(np.int64)
            if ball.shape[0] != n_ev:
                raise _fail(
                    path,
                    f"dataset /{EVENT_BALL.path} has {ball.shape[0]} entries for {n_ev} events",
                )
        balls = {}
        for spec in (BALLS_RADIUS, BALLS_MASS):
            if spec.path in f:
                check_dataset(f, spec, path)
                balls[spec.path] = _finite(
                    read_array(f, spec.path, path, np.float64), path, spec.path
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


def read_slice_scale(path: str | os.PathLike) -> float:
    """The root attribute ``slice_scale`` of a ``sim.h5`` (1 when absent).

    Raises
    ------
    SchemaError
        Not a positive finite number.
    """
    with h5py.File(path, "r") as f:
        if "slice_scale" not in f.attrs:
            return 1.0
        try:
            s = float(np.asarray(f.attrs["slice_scale"]).item())
        except (TypeError, ValueError):
            s = float("nan")
    if not (math.isfinite(s) and s > 0):
        raise SchemaError(
            f"{path}: root attribute slice_scale = {s} must be a positive number "
            "(the number of 2D slices the mill's length holds; 1 = none)"
        )
    return s


def read_sim_config_text(path: str | os.PathLike) -> str | None:
    """The root attribute ``config`` (YAML text of the simulate config) of a sim.h5, or None."""
    with open_stage_file(path, stages=(STAGE_SIMULATE,), what="simulation") as f:
        return _attr_str(f.attrs.get("config"))


# ============================================================ exact-angle load (ext)
@dataclass(frozen=True)
class SimExact:
    """What a ``sim.h5`` holds of the exact-angle recording (:data:`SHELL_ORDERS` etc.)."""

    n_orders: int  #: highest order N of /shell/orders_n
    lifter_theta_deg: np.ndarray  #: (n_lifters,), empty without lifter channels
    has_end: bool  #: /end/load_n present
    has_collisions: bool  #: /events/collision_* present
    path: str = ""


def read_sim_exact(path: str | os.PathLike, meta: SimMeta) -> SimExact | None:
    """The exact-angle datasets of a sim.h5, validated against its ``/shell/load``; None
    when the file has none (a file of the earlier layout, or of another DEM code)."""
    with open_stage_file(path, stages=(STAGE_SIMULATE,), what="simulation") as f:
        if SHELL_ORDERS.path not in f:
            return None
        n = meta.n_samples
        need = [SHELL_ORDERS, SHELL_ORDERS_SUSTAINED]
        lifters = np.zeros(0)
        if LIFTER_THETA.path in f:
            lifters = _finite(np.asarray(f[LIFTER_THETA.path], np.float64), path, "lifters")
            need += list(LIFTERS.values())
        has_end = END_LOAD.path in f
        if has_end:
            need += [END_LOAD, END_LOAD_SUSTAINED]
        for spec in need:
            ds = check_dataset(f, spec, path)
            if ds.shape[0] != n:
                raise _fail(
                    path, f"dataset /{spec.path} has {ds.shape[0]} rows for {n} of /shell/load"
                )
            for a in _RATE:
                v = attr_float(ds, a, path)
                if v != {"sample_rate_hz": meta.sample_rate_hz, "t0_s": meta.t0_s}[a]:
                    raise _fail(path, f"/{spec.path} attribute {a}={v} differs from /shell/load's")
        ords = f[SHELL_ORDERS.path]
        if ords.shape[1] != 2 or ords.shape[2] < 1:
            raise _fail(
                path, f"/{SHELL_ORDERS.path} has shape {ords.shape}; expected (n, 2, N + 1)"
            )
        if lifters.size and f[f"lifters/{next(iter(LIFTER_CHANNELS))}"].shape[1] != lifters.size:
            raise _fail(path, "the /lifters datasets do not have one column per /lifters/theta_deg")
        if has_end and f[END_LOAD.path].shape[1] != meta.bin_deg.size:
            raise _fail(path, f"/{END_LOAD.path} does not have one column per /shell/bin_deg")
        coll = all(spec.path in f for spec in EVENT_COLLISION.values())
        return SimExact(int(ords.shape[2]) - 1, lifters, has_end, coll, str(path))


@contextlib.contextmanager
def open_sim_datasets(path: str | os.PathLike, names) -> Iterator[dict]:
    """Open ``sim.h5`` and yield ``{name: h5py.Dataset}`` for the dataset paths ``names``."""
    with open_stage_file(path, stages=(STAGE_SIMULATE,), what="simulation") as f:
        yield {k: f[k] for k in names}


def read_sim_collisions(path: str | os.PathLike) -> dict:
    """``/events/collision_*``, ``/events/lifter``, ``kind`` and ``impulse_n_s`` (n_events,)."""
    names = [*EVENT_COLLISION, "events/kind", "events/impulse_n_s", "events/t_s"]
    with open_stage_file(path, stages=(STAGE_SIMULATE,), what="simulation") as f:
        out = {}
        for k in names:
            a = np.asarray(f[k])
            out[k.split("/")[-1]] = _finite(a, path, k)
    n = {k: v.shape[0] for k, v in out.items()}
    if len(set(n.values())) > 1:
        raise _fail(path, f"the /events datasets have different lengths {n}; they must be equal")
    return out
