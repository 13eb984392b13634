"""LAMMPS samples (:mod:`.runner`) -> sim.h5, the same layout as millac's own run.

The load field and the contact torque are point samples at each sample's end (millac's
own run writes box averages over the sample); ``/events`` is written empty (LAMMPS keeps
no per-contact event record here), so ``synth`` works with its default load-field pulse
but not with ``--pulse impulse|hertz``. Root attribute ``engine = "lammps"``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ... import schema as S
from ...config import Config
from ...dem.recorder import EVENT_KEYS, H5Recorder
from ...dem.scene import Setup, build
from ...dem.stage import mill_attrs


def write_sim(
    cfg: Config, setup: Setup, samples: dict, output: Path, *, force: bool = False
) -> dict:
    """Write ``output`` (sim.h5) from the samples of a LAMMPS run; return the summary."""
    sc = setup.scene
    nb = cfg.output.shell_bins
    om = sc.omega
    tq, arm = samples["torque"], samples["arm"]
    n_steps = int(samples["n_steps"])
    wall = float(samples["wall_time_s"])
    summary = {
        "engine": "lammps",
        "procs": int(samples["procs"]),
        "balls": sc.n,
        "dimensions": sc.dims,
        "mill_speed_rpm": cfg.speed_rpm,
        "fraction_critical": cfg.fraction_critical,
        "dt_s": sc.dt,
        "n_steps": n_steps,
        "simulated_s": n_steps * sc.dt,
        "wall_time_s": wall,
        "particle_steps_per_s": n_steps * sc.n / wall if wall > 0 else float("nan"),
        "load_rate_hz": setup.load_rate_hz,
        "load_samples": int(tq.shape[0]),
        "events": 0,
        "mean_power_w": float(np.mean(tq) * om),
        "mean_power_arm_w": float(np.mean(arm) * om),
    }
    attrs = {
        **mill_attrs(cfg, sc.dims, sc.dt),
        "n_steps": n_steps,
        "wall_time_s": wall,
        "mean_power_w": summary["mean_power_w"],
        "mean_power_arm_w": summary["mean_power_arm_w"],
        "particle_steps_per_s": summary["particle_steps_per_s"],
        "engine": "lammps",
    }
    with S.stage_writer(
        output, S.STAGE_SIMULATE, force=force, config_text=cfg.text, attrs=attrs
    ) as f:
        S.write_dataset(f, S.BALLS_RADIUS, sc.radius)
        S.write_dataset(f, S.BALLS_MASS, sc.mass)
        S.write_dataset(f, S.MIC_THETA, np.asarray(cfg.microphones.theta_deg, np.float64))
        rec = H5Recorder(
            f,
            n_bins=nb,
            bin_deg=(np.arange(nb) + 0.5) * 360.0 / nb,
            load_rate_hz=setup.load_rate_hz,
            t0_s=cfg.simulation.settle_s,
            n_balls=sc.n,
            dims=sc.dims,
            trajectories=False,
        )
        for t, p in zip(samples["snap_t"], samples["snap_pos"], strict=True):
            rec.append_snapshot(float(t), p[:, : sc.dims])
        rec.append_load(samples["load"], tq, tq * om, arm * om)
        rec.append_events({k: np.zeros(0) for k in EVENT_KEYS})
    summary["output"] = str(output)
    return summary


def simulate_lammps(cfg: Config, output: Path, *, force: bool = False, mpi: int = 1) -> dict:
    """``millac simulate --engine lammps``: build the scene, run LAMMPS, write ``output``."""
    from . import run_lammps

    setup = build(cfg, np.random.default_rng(cfg.simulation.seed))
    S.check_output(output, force)  # refuse an existing output before the long run
    samples = run_lammps(cfg, setup, mpi=mpi)
    return write_sim(cfg, setup, samples, output, force=force)
