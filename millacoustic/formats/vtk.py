"""sim.h5 -> VTK for ParaView: the charge and the shell load as one time series each.

Writes, in an output folder, ``charge_NNNNN.vtu`` (the balls of each snapshot as points,
lab frame, m, with ``radius_m`` and, where sim.h5 has them, ``velocity_m_s``) and
``shell_NNNNN.vtu`` (one point per shell bin on the shell, at the lab angle of its
mill-frame bin at that time, with ``load_n``, the radial load of the nearest load sample),
and the collections ``charge.pvd`` and ``shell.pvd``: ParaView opens each ``.pvd`` as
one time series (File > Open, then the play button; show the balls with the Point
Gaussian representation scaled by ``radius_m``). Needs pyevtk (the ``formats`` extra).
"""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np
import yaml

from ..errors import ParameterError
from ..outfolder import check_folder, staged_folder
from ..schema import STAGE_SIMULATE, incomplete_inputs, open_stage_file


def _shell_radius(f: h5py.File, pos: np.ndarray, radius: np.ndarray | None) -> float:
    if "mill_diameter_m" in f.attrs:
        return float(f.attrs["mill_diameter_m"]) / 2
    cfg = f.attrs.get("config")
    if cfg is not None:
        try:
            d = yaml.safe_load(cfg.decode() if isinstance(cfg, bytes) else str(cfg))
            return float(d["mill"]["diameter_m"]) / 2
        except (yaml.YAMLError, KeyError, TypeError, ValueError):
            pass
    r = np.hypot(pos[..., 0], pos[..., 1])
    return float(r.max() + (radius.max() if radius is not None else 0.0))


def _check_arrays(sim, t, pos, radius, vel, load) -> None:
    """Refuse what would make empty, NaN or mismatched VTK files, naming the dataset."""
    if t.size == 0 or pos.shape[0] == 0:
        raise ParameterError(f"{sim}: /snapshots holds no snapshot; nothing to export")
    if pos.shape[0] != t.size or pos.ndim != 3 or pos.shape[2] not in (2, 3):
        raise ParameterError(
            f"{sim}: /snapshots/position_m has shape {pos.shape} for {t.size} times in "
            "/snapshots/t_s; expected (n_times, n_balls, 2 or 3)"
        )
    for name, a in (
        ("snapshots/t_s", t),
        ("snapshots/position_m", pos),
        ("balls/radius_m", radius),
        ("snapshots/velocity_m_s", vel),
        ("shell/load", load),
    ):
        if a is not None and not np.all(np.isfinite(a)):
            raise ParameterError(f"{sim}: /{name} holds NaN or infinite values")
    if radius is not None and radius.shape[0] != pos.shape[1]:
        raise ParameterError(
            f"{sim}: /balls/radius_m has {radius.shape[0]} balls, /snapshots/position_m "
            f"{pos.shape[1]}"
        )
    if vel is not None and vel.shape[:2] != pos.shape[:2]:
        raise ParameterError(
            f"{sim}: /snapshots/velocity_m_s has shape {vel.shape}, position_m {pos.shape}"
        )


def _present(out: Path) -> list[str]:
    """The files of an export already in ``out`` (none when it is not a folder yet)."""
    if not out.is_dir():
        return []
    pat = ("charge_*.vtu", "shell_*.vtu", "charge.pvd", "shell.pvd")
    return sorted({p.name for g in pat for p in out.glob(g)})


def export_vtk(
    sim: str | os.PathLike,
    outdir: str | os.PathLike,
    *,
    every: int = 1,
    force: bool = False,
) -> dict:
    """Write the VTK time series of ``sim`` (see the module docstring) into ``outdir``.

    Parameters
    ----------
    sim : path
        A sim.h5 with ``/snapshots`` (and ``/shell/load`` for the shell series).
    outdir : path
        Created; refused if it holds a charge.pvd, unless ``force``.
    every : int
        Write every ``every``-th snapshot.
    """
    try:
        from pyevtk.hl import pointsToVTK
        from pyevtk.vtk import VtkGroup
    except ImportError:  # pragma: no cover - the formats extra is installed for tests
        raise ParameterError(
            "VTK export needs pyevtk: pip install 'millacoustic[formats]'"
        ) from None
    out = Path(outdir)
    check_folder(out, _present(out), force=force)  # an earlier export's files
    incomplete_inputs({"sim": sim})  # an interrupted run's file is refused, by name
    with open_stage_file(sim, stages=(STAGE_SIMULATE,), what="simulation") as f:
        if "snapshots/position_m" not in f:
            raise ParameterError(
                f"{sim}: has no /snapshots (simulate with output.snapshot_rate_hz > 0)"
            )
        k = max(1, int(every))
        t = np.asarray(f["snapshots/t_s"])[::k]
        pos = np.asarray(f["snapshots/position_m"])[::k]
        radius = np.asarray(f["balls/radius_m"]) if "balls/radius_m" in f else None
        vel = (
            np.asarray(f["snapshots/velocity_m_s"])[::k] if "snapshots/velocity_m_s" in f else None
        )
        rpm = float(f.attrs.get("mill_speed_rpm", 0.0))
        R = _shell_radius(f, pos, radius)
        load = bins = None
        if "shell/load" in f:
            ds = f["shell/load"]
            fs, t0 = float(ds.attrs["sample_rate_hz"]), float(ds.attrs["t0_s"])
            idx = np.clip(np.rint((t - t0) * fs).astype(np.int64), 0, ds.shape[0] - 1)
            load = np.asarray(ds[np.unique(idx)], np.float64)[np.searchsorted(np.unique(idx), idx)]
            bins = np.asarray(f["shell/bin_deg"], np.float64)
    _check_arrays(sim, t, pos, radius, vel, load)
    names = [f"charge_{i:05d}.vtu" for i in range(t.size)] + ["charge.pvd"]
    if load is not None:
        names += [f"shell_{i:05d}.vtu" for i in range(t.size)] + ["shell.pvd"]
    own = sorted(set(names) | set(_present(out)))
    # every file of the export commits as a whole, charge.pvd last; files of an earlier,
    # longer export are removed; none is replaced without force (millacoustic.outfolder)
    with staged_folder(out, own, marker="charge.pvd", force=force) as tmp:
        charge = VtkGroup(str(tmp / "charge"))
        shell = VtkGroup(str(tmp / "shell")) if load is not None else None
        z_mid = float(np.mean(pos[0, :, 2])) if pos.shape[2] == 3 else 0.0
        for i, ti in enumerate(t):
            p = np.ascontiguousarray(pos[i], np.float64)
            x, y = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
            z = np.ascontiguousarray(p[:, 2]) if p.shape[1] == 3 else np.zeros(p.shape[0])
            data = {}
            if radius is not None:
                data["radius_m"] = np.ascontiguousarray(radius, np.float64)
            if vel is not None:
                v = np.ascontiguousarray(vel[i], np.float64)
                data["velocity_m_s"] = tuple(
                    np.ascontiguousarray(v[:, j]) if j < v.shape[1] else np.zeros(v.shape[0])
                    for j in range(3)
                )
            name = f"charge_{i:05d}"
            pointsToVTK(str(tmp / name), x, y, z, data=data or None)
            charge.addFile(str(tmp / f"{name}.vtu"), sim_time=float(ti))
            if shell is not None:
                a = np.radians(bins + 6.0 * rpm * ti)
                sname = f"shell_{i:05d}"
                pointsToVTK(
                    str(tmp / sname),
                    np.ascontiguousarray(R * np.sin(a)),
                    np.ascontiguousarray(-R * np.cos(a)),
                    np.full(bins.size, z_mid),
                    data={"load_n": np.ascontiguousarray(load[i]), "theta_deg": bins.copy()},
                )
                shell.addFile(str(tmp / f"{sname}.vtu"), sim_time=float(ti))
        charge.save()
        if shell is not None:
            shell.save()
    return {
        "output": str(out),
        "snapshots": int(t.size),
        "balls": int(pos.shape[1]),
        "series": "charge.pvd" + (", shell.pvd" if load is not None else ""),
    }
