"""LAMMPS / LIGGGHTS text dumps of a rotating drum -> ``sim.h5``.

A ``dump custom`` file is a sequence of frames, each::

    ITEM: TIMESTEP
    50000
    ITEM: NUMBER OF ATOMS
    12
    ITEM: BOX BOUNDS ff ff ff
    ...three lines...
    ITEM: ATOMS id type radius mass x y z vx vy vz fx fy fz f_shell[1] ... f_shell[8]
    1 1 0.01 0.010472 ...

(``ITEM: UNITS`` and ``ITEM: TIME`` come before ``ITEM: TIMESTEP`` with ``dump_modify
units yes time yes``; units must be ``si``; ``.gz`` files are read as well).
What the reader takes from the columns:

* ``id``, positions ``x y z`` (or unwrapped ``xu yu zu``): required, SI units (``units si``);
* the force of the shell on each atom and its contact point: the 8 columns of
  ``fix wall/gran/region ... contacts`` (LAMMPS: contact flag, force x y z, contact point
  x y z, radius), named ``f_ID[1]`` ... ``f_ID[8]`` for the fix ``ID`` (``wall_fix``), or
  LIGGGHTS' ``store_force yes`` force (``f_force_ID[1..3]``), whose contact point is taken
  where the line from the axis through the atom's centre meets the shell. A wall fix is
  known by its columns only (:func:`_wall_columns`): two dumped wall fixes are refused
  unless ``wall_fix`` names the shell's, no other per-atom vector is taken for a wall
  force, and a wall force that pushes atoms along the axis (the end walls summed in, as
  one LIGGGHTS ``fix wall/gran`` for all meshes stores it) is refused;
* ``radius`` (or ``diameter``) and ``mass``: ``/balls``; velocities ``vx vy vz``: the
  approach speed of ``/events``.

Geometry: the mill's axis is along ``axis`` (``x``, ``y`` or ``z``, with a sign: ``-z`` when
the drum turns clockwise about +z) through ``center_m`` (the two other coordinates, in axis
order), ``up`` is the direction against gravity. millac's lab frame has z along the axis,
y up and x = y cross z, so a drum turning counter-clockwise about +axis has a positive
speed. The mill-frame theta of a contact point at lab angle ``a`` (from the bottom,
counter-clockwise) and time ``t`` is ``a - omega t - phase_deg``: theta = 0 is at the bottom
at t = 0 (``TIMESTEP x dt``) unless ``phase_deg`` says where the mill stood then.

What is written (docs/schema.md): ``/shell/load`` (n_frames, n_bins) N, the radial outward
component of the force of the balls on the shell (minus the wall force on each atom),
binned by the mill-frame theta of the contact points, one sample per frame (instantaneous,
not interval means: dump often enough, docs/formats.md); ``/mill/torque_n_m`` and
``/mill/power_w`` from the same forces; ``/events`` where the contacts can be followed
(one row per run of consecutive frames in contact with the shell, with its peak, impulse
and duration at the dump's resolution; only with velocities); ``/snapshots`` (every
``snapshot_every`` frames) and ``/balls``.
"""

from __future__ import annotations

import gzip
import io
import itertools
import logging
import os
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import Output
from ..errors import SchemaError
from ..schema import (
    BALLS_MASS,
    BALLS_RADIUS,
    EVENT_BALL,
    EVENTS,
    MILL_POWER,
    MILL_TORQUE,
    SHELL_BIN_DEG,
    SHELL_LOAD,
    SNAP_POS,
    SNAP_T,
    STAGE_SIMULATE,
    stage_writer,
    write_dataset,
)
from .dump_events import contact_events

log = logging.getLogger("millac")

AXES = {"x": 0, "y": 1, "z": 2}


@dataclass
class DumpFrames:
    """The frames of a dump, atoms sorted by id.

    Attributes
    ----------
    timestep : ndarray of int, (n_frames,)
    time_s : ndarray, (n_frames,) or None
        From ``ITEM: TIME`` where the dump has it.
    ids : ndarray of int, (n_atoms,)
    columns : list of str
    data : ndarray, (n_frames, n_atoms, n_columns)
    """

    timestep: np.ndarray
    time_s: np.ndarray | None
    ids: np.ndarray
    columns: list[str]
    data: np.ndarray
    path: str = ""
    box: list = field(default_factory=list)

    def col(self, name: str) -> np.ndarray:
        """One column, (n_frames, n_atoms)."""
        return self.data[:, :, self.columns.index(name)]

    def has(self, *names: str) -> bool:
        return all(n in self.columns for n in names)


def _open_text(path: Path):
    if path.suffix == ".gz":
        return io.TextIOWrapper(gzip.open(path, "rb"))
    return open(path)


def read_dump(path: str | os.PathLike) -> DumpFrames:
    """Read a LAMMPS/LIGGGHTS ``dump custom`` text file (or ``.gz``).

    Every frame must hold the same atoms and columns (``dump_modify sort id`` is not
    needed: rows are sorted by ``id``). The header items may come in LAMMPS' order with
    ``dump_modify units yes time yes`` (``UNITS``, ``TIME``, then ``TIMESTEP``) or with
    ``TIME`` after ``TIMESTEP``; ``ITEM: UNITS`` must be ``si``.

    Raises
    ------
    SchemaError
        Not a text dump (binary, not gzip despite ``.gz``, cut off), frames that differ in
        atoms or columns, non-numeric values, units other than SI.
    """
    p = Path(path)
    if not p.exists():
        raise SchemaError(f"{p}: no such file (expected a LAMMPS dump)")
    if p.stat().st_size == 0:
        raise SchemaError(f"{p}: is empty (expected a LAMMPS text dump)")
    try:
        return _read_dump(p)
    except gzip.BadGzipFile:
        raise SchemaError(
            f"{p}: is not gzip-compressed although its name ends in .gz (rename it)"
        ) from None
    except (EOFError, zlib.error):
        raise SchemaError(
            f"{p}: the compressed file is cut off or damaged (a truncated copy? copy it again "
            "or check it with gzip -t)"
        ) from None
    except UnicodeDecodeError:
        raise SchemaError(
            f"{p}: is not a text dump (binary data); LAMMPS binary dumps are not read: "
            "write 'dump custom' as text (or .gz), or convert with LAMMPS' tools/binary2txt"
        ) from None


def _value(fh, p: Path, item: str, kind=int):
    line = fh.readline()
    try:
        return kind(line)
    except ValueError:
        raise SchemaError(
            f"{p}: ITEM: {item} is followed by {line.strip()[:40]!r}, not a number "
            "(a damaged or cut-off dump?)"
        ) from None


def _read_dump(p: Path) -> DumpFrames:
    steps, times, frames, box = [], [], [], []
    columns: list[str] | None = None
    ids = None
    with _open_text(p) as fh:
        line = fh.readline()
        if not line.startswith("ITEM:"):
            raise SchemaError(f"{p}: does not start with 'ITEM:'; expected a LAMMPS text dump")
        n_atoms = None
        time_now = None  # the TIME item of the frame being read, before or after TIMESTEP
        while line:
            item = line[5:].strip()
            if item.startswith("TIMESTEP"):
                steps.append(_value(fh, p, item))
            elif item.startswith("TIME"):
                time_now = _value(fh, p, item, float)
            elif item.startswith("UNITS"):
                units = fh.readline().strip()
                if units.lower() != "si":
                    raise SchemaError(
                        f"{p}: the dump is in LAMMPS units {units!r}; the reader needs "
                        "'units si' (m, kg, s, N)"
                    )
            elif item.startswith("NUMBER OF ATOMS"):
                n_atoms = _value(fh, p, item)
            elif item.startswith("BOX BOUNDS"):
                b = [fh.readline().split() for _ in range(3)]
                if not box:
                    box = b
            elif item.startswith("ATOMS"):
                cols = item.split()[1:]
                if columns is None:
                    columns = cols
                elif cols != columns:
                    raise SchemaError(
                        f"{p}: frame {len(frames)} has columns {cols}; the first had {columns}"
                    )
                if n_atoms is None:
                    raise SchemaError(f"{p}: ITEM: ATOMS before ITEM: NUMBER OF ATOMS")
                if len(steps) != len(frames) + 1:
                    raise SchemaError(
                        f"{p}: frame {len(frames)} has {len(steps) - len(frames)} ITEM: "
                        "TIMESTEP; expected one per frame"
                    )
                try:
                    a = np.loadtxt(itertools.islice(fh, n_atoms), ndmin=2, dtype=np.float64)
                except ValueError as exc:
                    raise SchemaError(f"{p}: frame {len(frames)}: {exc}") from None
                if a.shape != (n_atoms, len(columns)):
                    raise SchemaError(
                        f"{p}: frame {len(frames)} holds {a.shape[0]} rows of "
                        f"{a.shape[1] if a.ndim == 2 else 0} values; expected {n_atoms} of "
                        f"{len(columns)} (a truncated dump?)"
                    )
                if "id" not in columns:
                    raise SchemaError(f"{p}: the dump has no 'id' column; add it to dump custom")
                order = np.argsort(a[:, columns.index("id")], kind="stable")
                a = a[order]
                fid = a[:, columns.index("id")].astype(np.int64)
                if ids is None:
                    ids = fid
                elif fid.shape != ids.shape or np.any(fid != ids):
                    raise SchemaError(
                        f"{p}: frame {len(frames)} holds other atoms than the first; "
                        "atoms inserted or lost during the dump are not supported"
                    )
                frames.append(a)
                times.append(time_now)
                time_now = None
            line = fh.readline()
    if not frames:
        raise SchemaError(f"{p}: holds no ITEM: ATOMS frame")
    if len(steps) != len(frames):
        raise SchemaError(f"{p}: its last frame has a header but no atoms (a truncated dump?)")
    t = None if any(x is None for x in times) else np.asarray(times, np.float64)
    return DumpFrames(np.asarray(steps), t, ids, list(columns), np.stack(frames), str(p), box)


@dataclass(frozen=True)
class MillGeometry:
    """Where the drum is in the dump's coordinates, and how it turns."""

    speed_rpm: float  #: counter-clockwise about +axis
    diameter_m: float
    axis: str = "z"  #: "x", "y", "z", optionally with "-"
    center_m: tuple[float, float] = (0.0, 0.0)
    up: str = "y"
    phase_deg: float = 0.0
    lifter_count: int = 0

    def basis(self) -> np.ndarray:
        """Rows e_x, e_y, e_z of millac's lab frame in dump coordinates, (3, 3)."""
        ax = self.axis.strip().lower()
        sign = -1.0 if ax.startswith("-") else 1.0
        ax = ax.lstrip("+-")
        up = self.up.strip().lower().lstrip("+")
        if ax not in AXES or up.lstrip("-") not in AXES or up.lstrip("-") == ax:
            raise SchemaError(
                f"axis={self.axis!r}, up={self.up!r}: expected axis and up among x, y, z "
                "(with an optional '-'), and up not along the axis"
            )
        ez = np.zeros(3)
        ez[AXES[ax]] = sign
        ey = np.zeros(3)
        ey[AXES[up.lstrip("-")]] = -1.0 if up.startswith("-") else 1.0
        return np.stack([np.cross(ey, ez), ey, ez])

    def origin(self) -> np.ndarray:
        ax = self.axis.strip().lower().lstrip("+-")
        o = np.zeros(3)
        others = [i for i in range(3) if i != AXES[ax]]
        o[others[0]], o[others[1]] = self.center_m
        return o


#: the share of the wall force on atoms pushed mostly along the axis above which a dump's
#: wall force is taken to hold another wall's (the end walls) and is refused
AXIAL_SHARE_MAX = 0.05
WALL_DOC = (
    "LAMMPS: f_ID[1] ... f_ID[8] of 'fix ID all wall/gran/region ... contacts'; LIGGGHTS: "
    "f_force_ID[1..3] of 'fix ID all wall/gran ... store_force yes', one fix per mesh "
    "(docs/formats.md)"
)


def _vectors(cols: list[str]) -> dict[str, int]:
    """Per-atom vectors of fixes among the columns: ``f_NAME[1..n]`` -> n."""
    out: dict[str, int] = {}
    for c in cols:
        if c.startswith("f_") and c.endswith("]") and "[" in c:
            name, _, k = c[2:-1].partition("[")
            if k.isdigit():
                out[name] = max(out.get(name, 0), int(k))
    return {n: k for n, k in out.items() if all(f"f_{n}[{i}]" in cols for i in range(1, k + 1))}


def _is_contacts(frames: DumpFrames, name: str) -> bool:
    """Whether ``f_NAME[1..8]`` looks like wall/gran/region's contacts array: a contact
    flag of 0 or 1, no force without contact, the atom's radius in column 8."""
    flag = frames.col(f"f_{name}[1]")
    if not np.all((flag == 0) | (flag == 1)):
        return False
    f = np.stack([frames.col(f"f_{name}[{k}]") for k in (2, 3, 4)], axis=-1)
    if np.any(f[flag == 0] != 0):
        return False
    rad = frames.col("radius") if frames.has("radius") else None
    if rad is None and frames.has("diameter"):
        rad = frames.col("diameter") / 2
    if rad is not None and np.any(flag == 1):
        r8 = frames.col(f"f_{name}[8]")[flag == 1]
        if not np.allclose(r8, rad[flag == 1], rtol=1e-4, atol=0.0):
            return False
    return True


def _wall_columns(
    frames: DumpFrames, wall_fix: str | None
) -> tuple[str, list[str], list[str] | None]:
    """(fix ID, force x, y, z column names, contact point x, y, z names or None).

    Without ``wall_fix``, the dump's wall fixes are those whose columns identify them:
    an 8-vector that is wall/gran/region's contacts array (:func:`_is_contacts`) or a
    LIGGGHTS ``store_force`` vector ``f_force_ID[1..3]``. None or several: refused (no
    guessing among several, no other per-atom vector taken as a wall force).
    """
    vec = _vectors(frames.columns)
    where = frames.path
    if wall_fix:
        fid = wall_fix[6:] if wall_fix.startswith("force_") else wall_fix
        if vec.get(fid, 0) >= 8:
            if not _is_contacts(frames, fid):
                raise SchemaError(
                    f"{where}: f_{fid}[1..8] is not a wall/gran/region contacts array (its "
                    "column 1 is not a 0/1 contact flag, or a force is set without contact)"
                )
            n8 = [f"f_{fid}[{k}]" for k in range(1, 9)]
            return fid, n8[1:4], n8[4:7]
        for name in (f"force_{fid}", fid):
            if vec.get(name, 0) >= 3:
                return fid, [f"f_{name}[{k}]" for k in range(1, 4)], None
        raise SchemaError(
            f"{where}: no columns of wall fix {wall_fix!r}; the dump's per-atom fix vectors "
            f"are {sorted(f'f_{n}[1..{k}]' for n, k in vec.items()) or 'none'} ({WALL_DOC})"
        )
    walls = {n: "contacts" for n, k in vec.items() if k == 8 and _is_contacts(frames, n)}
    walls.update(
        {n[6:]: "store_force" for n, k in vec.items() if n.startswith("force_") and k == 3}
    )
    if len(walls) == 1:
        fid, how = walls.popitem()
        return _wall_columns(frames, fid)
    if len(walls) > 1:
        listed = ", ".join(
            f"{n} (f_{n}[1..8])" if h == "contacts" else f"{n} (f_force_{n}[1..3])"
            for n, h in sorted(walls.items())
        )
        raise SchemaError(
            f"{where}: the dump holds the forces of {len(walls)} wall fixes: {listed}; name "
            "the shell's with --wall-fix ID"
        )
    others = sorted(f"f_{n}[1..{k}]" for n, k in vec.items())
    raise SchemaError(
        f"{where}: no wall-force columns that the reader can identify"
        + (
            f" (per-atom vectors {others} are not a wall fix's force by their names or "
            "values; if one is the shell's force on each atom, name its fix with --wall-fix)"
            if others
            else f" among {frames.columns}"
        )
        + f"; dump {WALL_DOC}"
    )


def _check_one_wall(f_lab: np.ndarray, fid: str, where: str) -> None:
    """Refuse a wall force that holds the end walls' (or a wrong axis): contacts pushed
    mostly along the axis carry more than :data:`AXIAL_SHARE_MAX` of the force."""
    mag = np.linalg.norm(f_lab, axis=-1)
    total = float(mag.sum())
    if total == 0:
        return
    axial = np.abs(f_lab[..., 2]) > np.hypot(f_lab[..., 0], f_lab[..., 1])
    share = float(mag[axial].sum()) / total
    if share > AXIAL_SHARE_MAX:
        raise SchemaError(
            f"{where}: {share:.0%} of the force of wall fix {fid!r} is on atoms pushed along "
            f"the mill's axis ({int(axial.sum())} atom-frames): it holds end walls as well as "
            "the shell (LIGGGHTS' store_force sums every mesh of one fix wall/gran, which "
            "would add the end walls' force to the shell's and raise the power), or --axis "
            "is not the mill's axis. Write one fix wall/gran per mesh (docs/formats.md) and "
            "name the shell's with --wall-fix"
        )


def _position_columns(frames: DumpFrames) -> list[str]:
    for names in (("x", "y", "z"), ("xu", "yu", "zu")):
        if frames.has(*names):
            return list(names)
    raise SchemaError(f"{frames.path}: the dump has no x y z (or xu yu zu) columns")


@dataclass
class DumpSim:
    """A dump converted to the arrays of sim.h5 (before writing)."""

    load: np.ndarray  #: (n_frames, n_bins) N
    bin_deg: np.ndarray
    t_s: np.ndarray  #: (n_frames,)
    torque_n_m: np.ndarray
    power_w: np.ndarray
    position_m: np.ndarray  #: (n_frames, n_atoms, 3) lab frame
    radius_m: np.ndarray | None
    mass_kg: np.ndarray | None
    events: dict | None
    event_ball: np.ndarray | None
    attrs: dict


def convert_dump(
    frames: DumpFrames,
    geometry: MillGeometry,
    *,
    dt_s: float | None = None,
    n_bins: int = Output.shell_bins,
    wall_fix: str | None = None,
) -> DumpSim:
    """The load field, torque, events and snapshots of a dump (see the module docstring).

    Parameters
    ----------
    frames : DumpFrames
    geometry : MillGeometry
    dt_s : float, optional
        The LAMMPS time step (s); required unless the dump has ``ITEM: TIME``.
    n_bins : int
        Angular bins of ``/shell/load`` (72 = 5 degrees).
    wall_fix : str, optional
        ID of the wall fix whose columns to use [default: the only one in the dump].
    """
    where = frames.path
    if frames.time_s is not None:
        t = frames.time_s
    elif dt_s is None or not (np.isfinite(dt_s) and dt_s > 0):
        raise SchemaError(
            f"{where}: the dump has no ITEM: TIME (LIGGGHTS never writes it; LAMMPS does with "
            "'dump_modify ID time yes'): give the run's time step with --dt-s (the value of "
            "the input's timestep command, s)"
        )
    else:
        t = frames.timestep * float(dt_s)
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise SchemaError(f"{where}: needs at least 2 frames at increasing times")
    step = np.diff(t)
    if np.ptp(step) > 1e-6 * step.mean():
        raise SchemaError(
            f"{where}: frames are {step.min():.6g} to {step.max():.6g} s apart; "
            "/shell/load needs a constant dump interval"
        )
    if not (n_bins >= 1):
        raise SchemaError(f"n_bins={n_bins} must be >= 1")
    fs = 1.0 / float(step.mean())
    E = geometry.basis()
    o = geometry.origin()
    pos = (
        frames.data[:, :, [frames.columns.index(c) for c in _position_columns(frames)]] - o
    ) @ E.T
    fid, fcols, ccols = _wall_columns(frames, wall_fix)
    used = _position_columns(frames) + fcols + (ccols or [])
    for c in used:
        bad = ~np.isfinite(frames.col(c))
        if bad.any():
            k = int(np.argwhere(bad)[0][0])
            raise SchemaError(
                f"{where}: column {c} holds NaN or infinite values ({int(bad.sum())} of them, "
                f"the first in frame {k}, timestep {int(frames.timestep[k])}): a blown-up run?"
            )
    f_atom = frames.data[:, :, [frames.columns.index(c) for c in fcols]] @ E.T  # wall on atom
    _check_one_wall(f_atom, fid, where)
    R = geometry.diameter_m / 2
    if ccols is not None:
        cp = (frames.data[:, :, [frames.columns.index(c) for c in ccols]] - o) @ E.T
    else:
        rr = np.hypot(pos[..., 0], pos[..., 1])
        cp = pos * (R / np.maximum(rr, 1e-300))[..., None]
    touching = np.any(f_atom != 0, axis=2)
    if ccols is not None:
        flag_col = ccols[0].replace("[5]", "[1]")
        if flag_col in frames.columns:
            touching &= frames.col(flag_col) > 0
    rc = np.hypot(cp[..., 0], cp[..., 1])
    rhat = np.where(touching[..., None], cp[..., :2] / np.maximum(rc, 1e-300)[..., None], 0.0)
    f_shell = -f_atom  # the balls' force on the shell
    radial = np.where(touching, np.sum(f_shell[..., :2] * rhat, axis=2), 0.0)
    omega_deg_s = 6.0 * geometry.speed_rpm
    lab_deg = np.degrees(np.arctan2(cp[..., 0], -cp[..., 1]))
    theta = (lab_deg - omega_deg_s * t[:, None] - geometry.phase_deg) % 360.0
    bins = np.minimum((theta * n_bins / 360.0).astype(np.int64), n_bins - 1)
    load = np.zeros((t.size, n_bins))
    rows = np.broadcast_to(np.arange(t.size)[:, None], bins.shape)
    np.add.at(load, (rows[touching], bins[touching]), radial[touching])
    # torque of the charge on the shell about +z; resisting the rotation = positive
    tz = np.where(touching, cp[..., 0] * f_shell[..., 1] - cp[..., 1] * f_shell[..., 0], 0.0)
    torque = -np.sum(tz, axis=1) * np.sign(geometry.speed_rpm or 1.0)
    power = torque * abs(np.radians(omega_deg_s))
    radius = None
    if frames.has("radius"):
        radius = frames.col("radius")[0]
    elif frames.has("diameter"):
        radius = frames.col("diameter")[0] / 2
    mass = frames.col("mass")[0] if frames.has("mass") else None
    events, ball = None, None
    if frames.has("vx", "vy", "vz"):
        vel = frames.data[:, :, [frames.columns.index(c) for c in ("vx", "vy", "vz")]] @ E.T
        events, ball = contact_events(t, touching, radial, theta, vel, rhat)
    else:
        log.info("%s: no vx vy vz columns: /events not written", where)
    return DumpSim(
        load=load,
        bin_deg=(np.arange(n_bins) + 0.5) * 360.0 / n_bins,
        t_s=t,
        torque_n_m=torque,
        power_w=power,
        position_m=pos,
        radius_m=radius,
        mass_kg=mass,
        events=events,
        event_ball=ball,
        attrs={
            "mill_speed_rpm": float(abs(geometry.speed_rpm)),
            "lifter_count": int(geometry.lifter_count),
            "dimensions": 3,
            "dt_s": float(dt_s) if dt_s else float(step.mean()),
            "n_steps": int(frames.timestep[-1]),
            "wall_time_s": 0.0,
            "mill_diameter_m": float(geometry.diameter_m),
            "source": "lammps dump",
            "wall_fix": fid,
            "source_file": str(where),
            "load_sampling": "instantaneous, one sample per dump frame",
            "sample_rate_hz": fs,
        },
    )


def write_dump_sim(
    path: str | os.PathLike,
    sim: DumpSim,
    *,
    snapshot_every: int = 1,
    force: bool = False,
    inputs: dict | None = None,
) -> None:
    """Write a :class:`DumpSim` as ``sim.h5`` (docs/schema.md)."""
    fs = sim.attrs["sample_rate_hz"]
    attrs = {k: v for k, v in sim.attrs.items() if k != "sample_rate_hz"}
    with stage_writer(path, STAGE_SIMULATE, force=force, inputs=inputs, attrs=attrs) as f:
        write_dataset(
            f,
            SHELL_LOAD,
            sim.load.astype(np.float32),
            attrs={"sample_rate_hz": fs, "t0_s": float(sim.t_s[0])},
        )
        write_dataset(f, SHELL_BIN_DEG, sim.bin_deg)
        write_dataset(f, MILL_TORQUE, sim.torque_n_m)
        write_dataset(f, MILL_POWER, sim.power_w, attrs={"sample_rate_hz": fs})
        k = max(1, int(snapshot_every))
        write_dataset(f, SNAP_T, sim.t_s[::k])
        write_dataset(f, SNAP_POS, sim.position_m[::k])
        if sim.radius_m is not None:
            write_dataset(f, BALLS_RADIUS, sim.radius_m)
        if sim.mass_kg is not None:
            write_dataset(f, BALLS_MASS, sim.mass_kg)
        if sim.events is not None:
            for spec in EVENTS.values():
                write_dataset(f, spec, sim.events[spec.path.split("/")[-1]])
            write_dataset(f, EVENT_BALL, sim.event_ball)


def _expand(inputs) -> list[Path]:
    out = []
    for x in inputs:
        p = Path(x)
        if not p.exists() and any(c in str(x) for c in "*?["):
            hits = sorted(p.parent.glob(p.name))
            if not hits:
                raise SchemaError(f"{x}: no file matches this pattern")
            out += hits
        else:
            out.append(p)
    if not out:
        raise SchemaError("no dump file given")
    return out


def import_lammps(
    inputs,
    output: str | os.PathLike,
    geometry: MillGeometry,
    *,
    dt_s: float | None = None,
    n_bins: int = Output.shell_bins,
    wall_fix: str | None = None,
    snapshot_every: int = 1,
    force: bool = False,
) -> dict:
    """Dump file(s) -> ``sim.h5``; several files are frames of one run.

    Several files (a restart's, or LIGGGHTS' one file per timestep, ``dump*.liggghts``)
    are put in timestep order, whatever the order given (a shell expands ``dump*`` as
    dump0, dump1000, dump10000, dump2000 ...); a frame repeated at a restart is kept once.
    An input with ``*``, ``?`` or ``[`` that is no file is expanded here (a quoted glob).
    Files that overlap in time are refused.
    """
    paths = _expand(inputs)
    parts = sorted((read_dump(p) for p in paths), key=lambda q: int(q.timestep[0]))
    fr = parts[0]
    if len(parts) > 1:
        for q in parts[1:]:
            if q.columns != fr.columns or q.ids.shape != fr.ids.shape or np.any(q.ids != fr.ids):
                raise SchemaError(f"{q.path}: other atoms or columns than {fr.path}")
        for a, b in itertools.pairwise(parts):
            if b.timestep[0] < a.timestep[-1]:
                raise SchemaError(
                    f"{b.path}: starts at timestep {int(b.timestep[0])}, before {a.path} ends "
                    f"({int(a.timestep[-1])}): the files overlap; give the files of one run"
                )
        ts = np.concatenate([q.timestep for q in parts])
        keep = np.concatenate([[True], np.diff(ts) > 0])  # a restart repeats its first frame
        tt = None
        if all(q.time_s is not None for q in parts):
            tt = np.concatenate([q.time_s for q in parts])[keep]
        fr = DumpFrames(
            ts[keep],
            tt,
            fr.ids,
            fr.columns,
            np.concatenate([q.data for q in parts])[keep],
            f"{fr.path} ... {parts[-1].path} ({len(parts)} files)",
            fr.box,
        )
    sim = convert_dump(fr, geometry, dt_s=dt_s, n_bins=n_bins, wall_fix=wall_fix)
    write_dump_sim(
        output,
        sim,
        snapshot_every=snapshot_every,
        force=force,
        inputs={f"dump{i}": p for i, p in enumerate(paths)},
    )
    return {
        "output": str(output),
        "frames": int(sim.t_s.size),
        "atoms": int(sim.position_m.shape[1]),
        "sample_rate_hz": float(sim.attrs["sample_rate_hz"]),
        "events": 0 if sim.events is None else int(sim.events["t_s"].size),
        "mean_power_w": float(np.mean(sim.power_w)),
    }
