"""Other tools' files, written by the formats' own libraries, for the reader tests and
benchmarks/bench_formats.py: UFF58 by pyuff, TDMS by npTDMS, .mat by scipy.io, LAMMPS and
LIGGGHTS dumps as those programs write them (LAMMPS' own files come from LAMMPS itself in
tests/data/lammps and in the test that runs it).

Each writer makes one case of docs/formats.md, good or bad: shuffled UFF records, an
accelerance FRF, two microphones, a dump with ``dump_modify units yes time yes``, two wall
fixes, one LIGGGHTS file per timestep, and the damaged files (:func:`truncate`,
:func:`bad_files`).
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

#: the microphone's node in the UFF files (a response node, not an angle)
MIC_NODE = 900


# ------------------------------------------------------------------------------ UFF58
def _uff58(**kw) -> dict:
    import pyuff

    base = dict(
        binary=1, ver_num=0, load_case_id=0, rsp_dir=3, ref_dir=3, abscissa_spacing=1,
        z_axis_value=0.0, orddenom_spec_data_type=0, z_axis_spec_data_type=0,
        abscissa_len_unit_exp=0, abscissa_force_unit_exp=0, abscissa_temp_unit_exp=0,
        ordinate_len_unit_exp=0, ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0,
    )  # fmt: skip
    base.update(kw)
    return pyuff.prepare_58(**base)


def write_uff58_time(
    path,
    records,
    fs: float,
    *,
    order=None,
    mic_nodes=(MIC_NODE,),
    binary: int = 1,
    by_load_case: bool = False,
) -> Path:
    """Write ``records`` [(phi_deg, force_n, pressure_pa), ...] as UFF58 time records
    (pyuff), as an analyser writes a roving-hammer test: per position a force record
    (type 13, N, ``rsp_node = ref_node`` = the point hit = phi) and, per microphone of
    ``mic_nodes``, a pressure record (type 15, Pa, ``rsp_node`` = the microphone,
    ``ref_node`` = the point hit). The forces come first in position order, then the
    pressures in the order of ``order`` (a permutation of the positions; position order
    if None): the file order alone pairs them wrongly when ``order`` is shuffled. The
    second microphone's pressure is the first's times 2. With ``by_load_case`` the
    pressure records carry no reference (``ref_node = ref_dir = 0``) and each position is
    its own load case (``load_case_id`` = position index + 1), as some analysers export
    time data."""
    import pyuff

    u = pyuff.UFF(str(path))
    order = range(len(records)) if order is None else order
    x = None
    for i, (phi, f, _) in enumerate(records):
        x = np.arange(f.size) / fs
        u.write_sets(
            _uff58(
                binary=binary,
                func_type=1,
                rsp_node=int(phi),
                ref_node=int(phi),
                load_case_id=i + 1 if by_load_case else 0,
                id1="hammer",
                num_pts=x.size,
                abscissa_min=0.0,
                abscissa_inc=1 / fs,
                abscissa_spec_data_type=17,
                ordinate_spec_data_type=13,
                ordinate_axis_units_lab="N",
                data=f,
                x=x,
            ),  # fmt: skip
            "add",
        )
    for m, node in enumerate(mic_nodes):
        for k in order:
            phi, _, p = records[k]
            # without a reference the load case names the hit
            ref = dict(ref_node=0, ref_dir=0, load_case_id=k + 1) if by_load_case else {}
            u.write_sets(
                _uff58(
                    **({"ref_node": int(phi)} | ref),
                    binary=binary,
                    func_type=1,
                    rsp_node=int(node),
                    id1=f"mic{m + 1}",
                    num_pts=p.size,
                    abscissa_min=0.0,
                    abscissa_inc=1 / fs,
                    abscissa_spec_data_type=17,
                    ordinate_spec_data_type=15,
                    ordinate_axis_units_lab="Pa",
                    data=(m + 1) * p,
                    x=np.arange(p.size) / fs,
                ),  # fmt: skip
                "add",
            )
    return Path(path)


def write_uff58_frf(
    path,
    phis,
    H,
    f,
    *,
    binary: int = 0,
    numerator: int = 15,
    denominator: int = 13,
    unit: str = "Pa",
    unit_den: str = "N",
    mic_nodes=(MIC_NODE,),
) -> Path:
    """Write FRFs ``H`` (n_positions, n_freq; Pa/N at frequencies ``f`` from 0 Hz) as UFF58
    records (pyuff), one per hammer position ``phis`` (degrees, the reference node) and
    microphone (``rsp_node``; the k-th microphone's FRF is ``(k + 1) H``), from ``f[1]`` on
    as an analyser gives them (no 0 Hz line). ``numerator=12, unit="m/s^2"`` makes an
    accelerance (acceleration per force)."""
    import pyuff

    u = pyuff.UFF(str(path))
    for m, node in enumerate(mic_nodes):
        for a, phi in enumerate(phis):
            u.write_sets(
                _uff58(
                    binary=binary,
                    func_type=4,
                    rsp_node=int(node),
                    rsp_dir=1,
                    ref_node=int(phi),
                    id1="frf",
                    num_pts=f.size - 1,
                    abscissa_min=float(f[1]),
                    abscissa_inc=float(f[1] - f[0]),
                    abscissa_spec_data_type=18,
                    ordinate_spec_data_type=numerator,
                    ordinate_axis_units_lab=unit,
                    orddenom_spec_data_type=denominator,
                    orddenom_axis_units_lab=unit_den,
                    data=(m + 1) * H[a, 1:],
                    x=f[1:],
                ),  # fmt: skip
                "add",
            )
    return Path(path)


# ------------------------------------------------------------------------------- TDMS
def write_tdms_hammer(path, records, fs: float, *, units=("N", "Pa"), scale=(1.0, 1.0),
                      names=("force", "pressure")) -> Path:  # fmt: skip
    """One group per position (``phi_deg`` property) with a force and a pressure channel
    of ``unit_string`` ``units`` ("" writes none), the values multiplied by ``scale``
    (V per N and V per Pa for volt channels)."""
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    with TdmsWriter(path) as w:
        for phi, f, p in records:
            g = f"pos{int(phi):03d}"
            objs = [GroupObject(g, properties={"phi_deg": float(phi)})]
            for name, x, unit, k in zip(names, (f, p), units, scale, strict=True):
                props = {"wf_increment": 1 / fs}
                if unit:
                    props["unit_string"] = unit
                objs.append(ChannelObject(g, name, np.asarray(x) * k, properties=props))
            w.write_segment(objs)
    return Path(path)


def write_tdms_recording(path, channels: dict, fs: float, *, units: dict | None = None) -> Path:
    """Microphone channels ``{name: samples}`` in group ``mill``, ``unit_string`` by name."""
    from nptdms import ChannelObject, TdmsWriter

    units = units or {}
    with TdmsWriter(path) as w:
        objs = []
        for name, x in channels.items():
            props = {"wf_increment": 1 / fs}
            if units.get(name):
                props["unit_string"] = units[name]
            objs.append(ChannelObject("mill", name, np.asarray(x), properties=props))
        w.write_segment(objs)
    return Path(path)


# -------------------------------------------------------------------------------- MAT
def write_mat_struct_array(path, records, fs: float, *, name: str = "test") -> Path:
    """A MATLAB struct array ``test(i).force``, ``.pressure``, ``.phi_deg``, with ``test``'s
    sample rate as the top-level variable ``fs`` (scipy.io.savemat)."""
    import scipy.io

    a = np.zeros(len(records), dtype=[("force", "O"), ("pressure", "O"), ("phi_deg", "O")])
    for i, (phi, f, p) in enumerate(records):
        a[i] = (np.asarray(f), np.asarray(p), float(phi))
    scipy.io.savemat(path, {name: a, "fs": fs})
    return Path(path)


# ------------------------------------------------------------------------ LAMMPS dumps
def dump_frame(
    step: int,
    columns: list[str],
    rows: np.ndarray,
    *,
    time_s: float | None = None,
    units: str | None = None,
    box=((-1, 1), (-1, 1), (0, 1)),
) -> str:
    """One frame of ``dump custom`` text as LAMMPS writes it: ``ITEM: UNITS`` and
    ``ITEM: TIME`` (``dump_modify units yes time yes``) come before ``ITEM: TIMESTEP``."""
    head = ""
    if units is not None:
        head += f"ITEM: UNITS\n{units}\n"
    if time_s is not None:
        head += f"ITEM: TIME\n{time_s:.16g}\n"
    head += f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{rows.shape[0]}\n"
    head += "ITEM: BOX BOUNDS ff ff ff\n" + "".join(f"{a:g} {b:g}\n" for a, b in box)
    head += "ITEM: ATOMS " + " ".join(columns) + "\n"
    return head + "".join(" ".join(f"{v:.10g}" for v in r) + "\n" for r in rows)


def drum_frames(n_frames: int = 6, *, rpm: float = 30.0, dt: float = 1e-5, every: int = 100):
    """Two atoms of radius 0.01 m in a drum of radius 1 m about z: atom 1 rests on the
    shell at the bottom (the shell pushes it up with 2 N), atom 2 on the end wall z = 0
    (pushed along +z with 3 N) and atom 3 free. Returns (steps, times, positions (3, 3),
    shell force on each atom (3, 3), end-wall force (3, 3))."""
    steps = np.arange(n_frames) * every
    pos = np.array([[0.0, -0.99, 0.5], [0.3, -0.5, 0.01], [0.0, 0.2, 0.5]])
    f_shell = np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    f_end = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 3.0], [0.0, 0.0, 0.0]])
    return steps, steps * dt, pos, f_shell, f_end


def _contacts(f: np.ndarray, pos: np.ndarray, radius: float, contact_r: float | None):
    """wall/gran/region's 8 columns: flag, force, contact point, atom radius."""
    flag = np.any(f != 0, axis=1).astype(float)
    cp = pos.copy()
    if contact_r is not None:  # the point on the cylinder under the atom
        rr = np.hypot(pos[:, 0], pos[:, 1])
        cp[:, :2] = pos[:, :2] * (contact_r / rr)[:, None]
    cp[flag == 0] = 0.0
    return np.column_stack([flag, f, cp, np.where(flag > 0, radius, 0.0)])


def write_lammps_dump(path, *, walls=("shell",), time_yes: bool = True, units: bool = True,
                      extra_vector: str | None = None, n_frames: int = 6) -> Path:  # fmt: skip
    """A LAMMPS ``dump custom`` of :func:`drum_frames` with each wall of ``walls`` dumped as
    ``f_ID[1..8]`` of ``wall/gran/region ... contacts`` ("shell" holds the shell's force,
    any other the end wall's), in LAMMPS' header order with ``dump_modify units yes time
    yes``; ``extra_vector="avgv"`` adds ``f_avgv[1..3]``, a per-atom 3-vector of
    velocities (``fix ave/atom``), which is no wall force."""
    steps, times, pos, f_shell, f_end = drum_frames(n_frames)
    cols = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz"]
    blocks = [np.arange(1, 4)[:, None], np.ones((3, 1)), np.full((3, 1), 0.01),
              np.full((3, 1), 0.01), pos, np.zeros((3, 3))]  # fmt: skip
    for w in walls:
        cols += [f"f_{w}[{k}]" for k in range(1, 9)]
        if w == "shell":
            blocks.append(_contacts(f_shell, pos, 0.01, 1.0))
        else:
            blocks.append(_contacts(f_end, pos * [1, 1, 0], 0.01, None))
    if extra_vector:
        cols += [f"f_{extra_vector}[{k}]" for k in range(1, 4)]
        blocks.append(np.tile([0.1, -0.2, 0.05], (3, 1)))
    rows = np.hstack(blocks)
    text = "".join(
        dump_frame(int(s), cols, rows, time_s=float(t) if time_yes else None,
                   units="si" if units else None)
        for s, t in zip(steps, times, strict=True)
    )  # fmt: skip
    path = Path(path)
    if path.suffix == ".gz":
        with gzip.open(path, "wt") as fh:
            fh.write(text)
    else:
        path.write_text(text)
    return path


def write_liggghts_dumps(folder, *, one_fix_for_all: bool = False, n_frames: int = 12,
                         every: int = 1000) -> list[Path]:  # fmt: skip
    """LIGGGHTS' ``dump d all custom 1000 dump*.liggghts id type radius mass x y z vx vy vz
    f_force_shell[1] ...``: one file per timestep (dump0, dump1000, ...), no ITEM: TIME,
    the wall force as ``store_force yes`` stores it (``f_force_ID[1..3]``). With one
    ``fix wall/gran`` per mesh (``shell`` and ``ends``) both are dumped; with
    ``one_fix_for_all``, one fix ``walls`` stores the sum of the shell's and the end
    walls' force. Returns the files in timestep order."""
    folder = Path(folder)
    steps, _, pos, f_shell, f_end = drum_frames(n_frames, every=every)
    cols = ["id", "type", "radius", "mass", "x", "y", "z", "vx", "vy", "vz"]
    base = np.hstack([np.arange(1, 4)[:, None], np.ones((3, 1)), np.full((3, 2), 0.01), pos,
                      np.zeros((3, 3))])  # fmt: skip
    if one_fix_for_all:
        cols += [f"f_force_walls[{k}]" for k in (1, 2, 3)]
        rows = np.hstack([base, f_shell + f_end])
    else:
        cols += [f"f_force_shell[{k}]" for k in (1, 2, 3)]
        cols += [f"f_force_ends[{k}]" for k in (1, 2, 3)]
        rows = np.hstack([base, f_shell, f_end])
    out = []
    for s in steps:
        p = folder / f"dump{int(s)}.liggghts"
        p.write_text(dump_frame(int(s), cols, rows))
        out.append(p)
    return out


# ------------------------------------------------------------------ damaged files
def truncate(src, dst, fraction: float = 0.6) -> Path:
    """The first ``fraction`` of ``src``'s bytes (a copy cut off)."""
    b = Path(src).read_bytes()
    Path(dst).write_bytes(b[: int(len(b) * fraction)])
    return Path(dst)


def bad_files(folder, suffix: str) -> dict[str, Path]:
    """An empty file, a text file and random bytes, each named ``*suffix``."""
    folder = Path(folder)
    rng = np.random.default_rng(7)
    out = {
        "empty": folder / f"empty{suffix}",
        "text": folder / f"text{suffix}",
        "binary": folder / f"binary{suffix}",
    }
    out["empty"].write_bytes(b"")
    out["text"].write_text("time,force\n0.0,1.0\n0.1,2.0\n")
    out["binary"].write_bytes(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
    return out


def write_gz(src, dst) -> Path:
    with open(src, "rb") as a, gzip.open(dst, "wb") as b:
        b.write(a.read())
    return Path(dst)
