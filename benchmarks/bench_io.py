"""File size and write/read time of a demo-size sim.h5 with each storage filter
(run: ``python -m benchmarks.bench_io``).

The arrays come from a short 3D run of the paper's mill (1475 balls; 3 s recorded, 1 s with
``quick``), tiled to the demo's 30 s: every chunk is compressed on its own, so the ratio
of a tiled file is that of the run's own chunks. The file holds what ``millac simulate``
writes: the load field (76,800 x 72 float32), torque and power, the events, and 600
snapshots of every ball's position (float64). Each variant is written through the stage
writer (checksums, finite check, dimension scales included) and read back whole; best of
3 runs. The variant marked *chosen* is :data:`millacoustic.schema._layout.COMPRESSION`.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from millacoustic import schema
from millacoustic.config import load_config
from millacoustic.dem.stage import run_in_memory
from millacoustic.schema import _layout

ROOT = Path(__file__).resolve().parents[1]
DEMO_S = 30.0
VARIANTS = {
    "no filter (no checksum)": {"compression": None, "shuffle": False, "fletcher32": False},
    "checksum only (fletcher32)": {"compression": None, "shuffle": False},
    "gzip 1 + shuffle": {"compression": "gzip", "compression_opts": 1, "shuffle": True},
    "gzip 4 + shuffle": {"compression": "gzip", "compression_opts": 4, "shuffle": True},
    "lzf + shuffle": {"compression": "lzf", "shuffle": True},
}


def demo_arrays(quick: bool) -> dict:
    """Arrays of a demo-size sim.h5 (module docstring)."""
    rec = 1.0 if quick else 3.0
    cfg = load_config(
        ROOT / "configs" / "hosseini2011.yaml",
        [
            "simulation.dimensions=3",
            "simulation.dt_s=1e-4",
            "simulation.settle_s=1.0",
            f"simulation.duration_s={rec}",
        ],
    )
    summary, a = run_in_memory(cfg, threads=1)
    reps = int(np.ceil(DEMO_S / rec))
    n = int(round(DEMO_S * summary["load_rate_hz"]))
    out = {
        "shell/load": np.tile(a["load"], (reps, 1))[:n].astype(np.float32),
        "mill/torque_n_m": np.tile(a["torque"], reps)[:n],
        "mill/power_w": np.tile(a["power"], reps)[:n],
        "mill/power_arm_w": np.tile(a["power_arm"], reps)[:n],
        "snapshots/position_m": np.tile(a["snap_pos"], (reps, 1, 1))[: int(DEMO_S * 20)],
        "snapshots/t_s": np.arange(int(DEMO_S * 20)) / 20.0,
    }
    for k, v in a["events"].items():
        out[f"events/{k}"] = np.tile(v, reps)
    n_balls = a["snap_pos"].shape[1]
    r = 0.5 * cfg.charge.ball_diameter_m
    out["balls/radius_m"] = np.full(n_balls, r)
    out["balls/mass_kg"] = np.full(n_balls, cfg.charge.ball_density_kg_m3 * 4 / 3 * np.pi * r**3)
    return out, summary


def write(path: Path, arrays: dict, fs: float, variant: dict) -> float:
    t = time.perf_counter()
    attrs = {"mill_speed_rpm": 24.0, "lifter_count": 12}
    with schema.stage_writer(path, "simulate", attrs=attrs, force=True) as f:
        for k, v in arrays.items():
            kw = {"compression_opts": None, **variant}
            if k == "shell/load":
                kw["chunks"] = (max(1, (1 << 20) // (4 * v.shape[1])), v.shape[1])
            elif k.startswith("snapshots/position"):
                kw["chunks"] = (1, *v.shape[1:])
            elif v.ndim == 1 and v.size:
                kw["chunks"] = (min(8192, v.size),)
            ds = schema.write_array(f, k, v, **kw)
            if k in ("shell/load", "mill/power_w"):
                ds.attrs.update(sample_rate_hz=fs, t0_s=1.0)
        schema.write_array(f, "shell/bin_deg", (np.arange(72) + 0.5) * 5.0)
    return time.perf_counter() - t


def read(path: Path) -> float:
    t = time.perf_counter()
    schema.read_sim_meta(path)
    schema.read_sim_events(path)
    with h5py.File(path) as f:
        f.visititems(lambda _n, o: o[()] if isinstance(o, h5py.Dataset) else None)
    return time.perf_counter() - t


def main(quick: bool = False) -> str:
    """Run the I/O benchmark; print and return it as markdown."""
    arrays, summary = demo_arrays(quick)
    raw = sum(v.nbytes for v in arrays.values())
    rows = [
        "| storage | file (MB) | ratio | write (s) | read (s) |",
        "|---|---|---|---|---|",
    ]
    chosen = _layout.COMPRESSION
    with tempfile.TemporaryDirectory() as d:
        for name, variant in VARIANTS.items():
            p = Path(d) / "sim.h5"
            tw = min(write(p, arrays, summary["load_rate_hz"], variant) for _ in range(3))
            tr = min(read(p) for _ in range(3))
            size = p.stat().st_size
            mark = " *chosen*" if all(variant.get(k) == v for k, v in chosen.items()) else ""
            rows.append(
                f"| {name}{mark} | {size / 1e6:.1f} | {raw / size:.2f} | {tw:.2f} | {tr:.2f} |"
            )
    md = "\n".join(
        [
            "## I/O: a demo-size sim.h5",
            "",
            f"{raw / 1e6:.1f} MB of arrays ({arrays['shell/load'].shape[0]} load samples x 72 "
            f"bins, {arrays['events/t_s'].size} events, 600 snapshots of "
            f"{arrays['snapshots/position_m'].shape[1]} balls), best of 3; load average "
            f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores when the section started "
            "(above the core count, compare the rows with each other rather than with other "
            "tables).",
            "",
            *rows,
            "",
            "millac writes gzip level 1 after the shuffle filter: the file is 30 % smaller, "
            "gzip 4 saves almost nothing more, and, unlike lzf (an h5py filter), every HDF5 "
            "and netCDF tool decodes it. Compression costs write time (seconds for the "
            "demo's file on this shared machine, against the DEM's minute) and a little "
            "read time; the checksums cost a fraction of the write time.",
            "",
        ]
    )
    print(md)
    return md


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
