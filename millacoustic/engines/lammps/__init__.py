"""LAMMPS as the DEM engine of ``millac simulate --engine lammps [--mpi N]``.

:mod:`.writer` writes the scene as a LAMMPS input (no LAMMPS needed), :mod:`.runner` runs
it through the ``lammps`` Python package (optional extra ``millacoustic[lammps]``:
``pip install 'millacoustic[lammps]'``; LAMMPS with the GRANULAR package and MPICH) and
samples its wall contacts, :mod:`.reader` turns the samples into the same sim.h5 as
millac's own run.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from ...config import Config
from ...dem.scene import Setup, build
from ...dem.stage import _sample_of_step, _steps_before
from ...errors import ParameterError, SimulationError


def available() -> bool:
    """Whether the ``lammps`` Python package is installed."""
    return importlib.util.find_spec("lammps") is not None


def schedule(cfg: Config, setup: Setup) -> tuple[int, np.ndarray]:
    """Settling steps and the steps of each load sample, as in millac's own run."""
    dt, fs = setup.scene.dt, setup.load_rate_hz
    t0 = float(cfg.simulation.settle_s)
    n_samples = max(1, int(round(cfg.simulation.duration_s * fs)))
    g_settle = _steps_before(0, dt, t0, fs, 0)
    g = np.arange(g_settle + 1, _steps_before(n_samples, dt, t0, fs, g_settle) + 1)
    k = _sample_of_step(g, dt, t0, fs)
    steps = np.bincount(k, minlength=n_samples)[:n_samples]
    return g_settle, steps.astype(np.int64)


def run_lammps(
    cfg: Config, setup: Setup | None = None, *, mpi: int = 1, folder: Path | None = None
) -> dict:
    """Write the scene, run it in LAMMPS (``mpi`` processes) and return the samples.

    Returns
    -------
    dict
        ``load (n_samples, n_bins)``, ``torque``, ``arm`` (n_samples,), ``snap_t``,
        ``snap_pos``, ``n_steps``, ``wall_time_s``, ``procs`` (:mod:`.runner`).

    Raises
    ------
    ParameterError
        LAMMPS is not installed, or ``mpi > 1`` without ``mpiexec``.
    SimulationError
        LAMMPS stopped with an error (its message is quoted).
    """
    from .writer import WALL_FIXES, data_text, input_text

    if not available():
        raise ParameterError(
            "--engine lammps needs the lammps Python package: pip install 'millacoustic[lammps]'"
        )
    if setup is None:
        setup = build(cfg, np.random.default_rng(cfg.simulation.seed))
    sc = setup.scene
    tmp = None
    if folder is None:
        tmp = tempfile.TemporaryDirectory(prefix="millac-lammps-")
        folder = Path(tmp.name)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        (folder / "in.lmp").write_text(input_text(setup, cfg))
        (folder / "balls.data").write_text(data_text(setup))
        g_settle, steps = schedule(cfg, setup)
        np.save(folder / "steps.npy", steps)
        snap_hz = cfg.output.snapshot_rate_hz
        every = max(1, int(round(setup.load_rate_hz / snap_hz))) if snap_hz > 0 else 0
        lifts = cfg.mill.lifters.count > 0
        (folder / "schedule.json").write_text(
            json.dumps(
                {
                    "n_balls": sc.n,
                    "n_bins": sc.n_bins,
                    "omega": sc.omega,
                    "dt": sc.dt,
                    "settle_steps": int(g_settle),
                    "snapshot_every": every,
                    "load_fixes": [WALL_FIXES[0], WALL_FIXES[2]] if lifts else [WALL_FIXES[0]],
                }
            )
        )
        cmd = [sys.executable, "-m", "millacoustic.engines.lammps.runner", str(folder)]
        if mpi > 1:
            mpiexec = Path(sys.prefix) / "bin" / "mpiexec"
            exe = str(mpiexec) if mpiexec.exists() else shutil.which("mpiexec")
            if exe is None:
                raise ParameterError(f"--mpi {mpi} needs mpiexec (pip install mpich)")
            cmd = [exe, "-n", str(mpi), *cmd]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0 or not (folder / "samples.npz").exists():
            tail = "\n".join((res.stderr or res.stdout).strip().splitlines()[-5:])
            raise SimulationError(f"LAMMPS run failed (exit {res.returncode}): {tail}")
        with np.load(folder / "samples.npz") as z:
            return {k: z[k] for k in z.files}
    finally:
        if tmp is not None:
            tmp.cleanup()
