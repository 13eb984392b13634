"""Run a written scene through the ``lammps`` Python package and sample its wall contacts.

``python -m millacoustic.engines.lammps.runner FOLDER`` (started by
:func:`~millacoustic.engines.lammps.run_lammps`, under ``mpiexec -n N`` for ``--mpi N``)
reads ``FOLDER/in.lmp``, ``FOLDER/schedule.json`` and ``FOLDER/steps.npy`` (the steps of
settling and of each load sample), runs them, and writes ``FOLDER/samples.npz`` from rank
0: per load sample the radial wall force per mill-frame bin (shell and lifters), the
contact torque of the walls on the charge and the torque-arm ``M g x_cm``, all sampled at
the sample's end (point samples, not box averages), and the snapshots.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

TWO_PI = 2.0 * math.pi


def open_lammps(cmdargs=("-log", "none", "-screen", "none", "-nocite")):
    """A ``lammps.lammps`` instance; the MPI library of the ``mpich`` wheel is loaded first
    (it lives in the environment's ``lib``, which the loader does not search)."""
    for lib in ("libmpi.so.12", "libmpi.so"):
        path = os.path.join(sys.prefix, "lib", lib)
        if os.path.exists(path):
            ctypes.CDLL(path, ctypes.RTLD_GLOBAL)
            break
    from lammps import lammps

    return lammps(cmdargs=list(cmdargs))


def _gather(lmp, name: str, n: int, cols: int) -> np.ndarray:
    a = lmp.gather(name, 1, cols)
    return np.ctypeslib.as_array(a).reshape(-1, cols)[:n]


def radial_load(contact: np.ndarray, phi: float, n_bins: int) -> np.ndarray:
    """Radial outward force (N) per mill-frame bin of the contacts in a LAMMPS wall record.

    Parameters
    ----------
    contact : (n, 8) array
        ``fix wall/gran ... contacts`` rows: flag, force on the ball (3), contact point (3),
        radius.
    phi : float
        Mill rotation angle ``omega t``, rad.
    n_bins : int
        Mill-frame bins over 360 degrees.
    """
    on = contact[:, 0] > 0
    c = contact[on]
    rho = np.hypot(c[:, 4], c[:, 5])
    fr = -(c[:, 1] * c[:, 4] + c[:, 2] * c[:, 5]) / rho
    theta = np.mod(np.arctan2(c[:, 4], -c[:, 5]) - phi, TWO_PI)
    b = np.minimum((theta * n_bins / TWO_PI).astype(np.int64), n_bins - 1)
    return np.bincount(b, weights=fr, minlength=n_bins)


def main(folder: str) -> int:
    folder = Path(folder)
    sch = json.loads((folder / "schedule.json").read_text())
    steps = np.load(folder / "steps.npy")
    os.chdir(folder)
    lmp = open_lammps()
    rank = lmp.extract_setting("world_rank")
    lmp.file("in.lmp")
    n, n_bins, om, dt = sch["n_balls"], sch["n_bins"], sch["omega"], sch["dt"]
    walls = sch["load_fixes"]
    snap_every = int(sch["snapshot_every"])
    t0 = time.perf_counter()
    g = int(sch["settle_steps"])
    lmp.command(f"run {g} pre yes post no")
    m = steps.shape[0]
    load = np.zeros((m, n_bins))
    torque = np.zeros(m)
    arm = np.zeros(m)
    snap_t, snap_pos = [], []
    for k in range(m):
        if snap_every > 0 and k % snap_every == 0:
            x = _gather(lmp, "x", n, 3)
            if rank == 0:
                snap_t.append(g * dt)
                snap_pos.append(x.copy())
        lmp.command(f"run {int(steps[k])} pre no post no")
        g += int(steps[k])
        torque[k] = lmp.extract_variable("torque")
        arm[k] = lmp.extract_variable("arm")
        for f in walls:
            rec = _gather(lmp, f"f_{f}", n, 8)
            if rank == 0:
                load[k] += radial_load(rec, om * g * dt, n_bins)
    wall = time.perf_counter() - t0
    if rank == 0:
        np.savez(
            folder / "samples.npz",
            load=load,
            torque=torque,
            arm=arm,
            snap_t=np.asarray(snap_t, np.float64),
            snap_pos=np.asarray(snap_pos, np.float64).reshape(-1, n, 3),
            n_steps=g,
            wall_time_s=wall,
            procs=lmp.extract_setting("world_size"),
        )
    lmp.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1]))
