"""DEM speed and speed against error.

1. Throughput of the 3D paper mill (1475 balls, 12 lifters, dt = 1e-4 s): cold start (a
   fresh process with an empty numba cache: import, compilation and the first 0.2 s
   simulated) and warm (after 1 s of settling, 0.5 s of charge motion). Particle-steps per
   second are given per CPU second of this process (single core) and per wall second.
2. dt against error: auto dt x 0.25, 0.5, 1, 2; restitution error of a head-on ball-ball
   collision (worst over five onset phases, clamped law, paper contact parameters); the
   2D paper mill's mean power (2 s settling, 2 s averaged) relative to the smallest dt;
   wall time of that run.
3. (not with ``quick``) the full 3D paper config at dt = 1e-4 s: 5 s settling + 30 s.

Run: ``python -m benchmarks.bench_dem [--quick]``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "hosseini2011.yaml"

_THROUGHPUT = r"""
import json, sys, time
t_import = time.perf_counter()
import numpy as np
from millacoustic.config import load_config
from millacoustic.dem.engine import Engine
from millacoustic.dem.scene import build
cfg = load_config(sys.argv[1], ["simulation.dimensions=3", "simulation.dt_s=0.0001"])
st = build(cfg, np.random.default_rng(0))
eng = Engine(st.scene, st.pos, st.vel)
w0, c0 = time.perf_counter(), time.process_time()
eng.step(2000)
cold_wall, cold_cpu = time.perf_counter() - w0, time.process_time() - c0
eng.step(8000)
w0, c0 = time.perf_counter(), time.process_time()
eng.step(5000)
warm_wall, warm_cpu = time.perf_counter() - w0, time.process_time() - c0
n = eng.scene.n
print(json.dumps({"n": n, "import_s": w0 - t_import, "cold_wall": cold_wall,
                  "cold_cpu": cold_cpu, "cold_ps_cpu": 2000 * n / cold_cpu,
                  "warm_ps_cpu": 5000 * n / warm_cpu, "warm_ps_wall": 5000 * n / warm_wall}))
"""


def _subprocess(code: str, *args: str, cache_dir: str | None = None) -> dict:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run(
        [sys.executable, "-c", code, *args],
        env=env,
        check=True,
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def throughput() -> str:
    with tempfile.TemporaryDirectory() as cache:
        t0 = time.perf_counter()
        cold = _subprocess(_THROUGHPUT, str(PAPER), cache_dir=cache)
        cold_total = time.perf_counter() - t0
        warm = _subprocess(_THROUGHPUT, str(PAPER), cache_dir=cache)  # cache now filled
    rows = [
        f"| cold (empty numba cache) | {cold_total:.1f} | {cold['cold_wall']:.2f} | "
        f"{cold['cold_ps_cpu']:.3g} |",
        f"| cached compile, first 0.2 s | - | {warm['cold_wall']:.2f} | "
        f"{warm['cold_ps_cpu']:.3g} |",
        f"| warm (charge in motion), per CPU s | - | - | {warm['warm_ps_cpu']:.3g} |",
        f"| warm, per wall s | - | - | {warm['warm_ps_wall']:.3g} |",
    ]
    return "\n".join(
        [
            "### DEM throughput: 3D paper mill",
            "",
            f"{warm['n']} balls, 12 lifters, dt = 1e-4 s, one core. Target 1e7 particle-steps/s "
            "(at least 3.5e6).",
            "",
            "| case | process wall [s] | first 2000 steps wall [s] | particle-steps/s |",
            "|---|---|---|---|",
            *rows,
            "",
        ]
    )


def dt_table(quick: bool) -> str:
    from millacoustic.config import load_config
    from millacoustic.dem.analytic import restitution
    from millacoustic.dem.probe import M_BALL, head_on_collision
    from millacoustic.dem.timestep import choose_dt, contact_scales
    from millacoustic.simulate import run_in_memory

    dt_auto = choose_dt(contact_scales(1e4, 2e4, 0.3, 0.4, M_BALL), "auto", 0.01)
    e0 = restitution(0.3, True)
    settle, dur = (1.0, 1.0) if quick else (2.0, 2.0)
    res = {}
    for f in (0.25, 0.5, 1.0, 2.0):
        dt = f * dt_auto
        err = max(
            abs(head_on_collision("pair", dt=dt, zeta=0.3, clamp=True, phase=p)[0] / e0 - 1)
            for p in (0.1, 0.3, 0.5, 0.7, 0.9)
        )
        cfg = load_config(
            PAPER,
            [
                f"simulation.dt_s={dt!r}",
                f"simulation.settle_s={settle}",
                f"simulation.duration_s={dur}",
                "output.snapshot_rate_hz=0",
            ],
        )
        t0 = time.perf_counter()
        s, _ = run_in_memory(cfg)
        res[f] = (dt, err, s["mean_power_w"], time.perf_counter() - t0)
    p_ref = res[0.25][2]
    rows = [
        f"| auto x {f:g} | {dt:.3g} | {100 * err:.2f} | {p:.1f} | "
        f"{100 * (p - p_ref) / p_ref:+.2f} | {wall:.1f} |"
        for f, (dt, err, p, wall) in res.items()
    ]
    return "\n".join(
        [
            "### DEM time step against error",
            "",
            f"Restitution: worst of five onset phases, ball-ball, clamped, zeta = 0.3 (closed form "
            f"e = {e0:.4f}). Power: 2D paper mill, {settle:g} s settling + {dur:g} s averaged, "
            "relative to auto x 0.25.",
            "",
            "| dt | dt [s] | restitution error % | power [W] | power change % | wall [s] |",
            "|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )


def full_paper_3d() -> str:
    from millacoustic.config import load_config
    from millacoustic.simulate import run_in_memory

    cfg = load_config(
        PAPER, ["simulation.dimensions=3", "simulation.dt_s=0.0001", "output.snapshot_rate_hz=0"]
    )
    t0 = time.perf_counter()
    c0 = time.process_time()
    s, arr = run_in_memory(cfg)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return "\n".join(
        [
            "### Full 3D paper config (5 s settling + 30 s, dt = 1e-4 s)",
            "",
            "| balls | steps | wall [s] | CPU [s] | particle-steps/s (wall) | power [W] | "
            "power, torque arm [W] |",
            "|---|---|---|---|---|---|---|",
            f"| {s['balls']} | {s['n_steps']} | {wall:.1f} | {cpu:.1f} | "
            f"{s['particle_steps_per_s']:.3g} | {s['mean_power_w']:.1f} | "
            f"{s['mean_power_arm_w']:.1f} |",
            "",
        ]
    )


def main(quick: bool = False) -> str:
    """Run the DEM benchmarks, print and return the markdown section."""
    parts = ["## DEM", "", throughput(), dt_table(quick)]
    if not quick:
        parts.append(full_paper_3d())
    md = "\n".join(parts)
    print(md)
    return md


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
