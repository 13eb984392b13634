"""What the lifter's profile does to the sound: orders 12, 24 and 36 of the acoustic power
against profile x height x speed, two seeds each, in the DEM's shell force and in the
synthesised sound (docs/dem.md, "Lifter profiles").

The 2D paper mill (223 balls, 12 lifters) with each profile; the shell force is the sum of
the radial load over the shell (``/shell/load``), the sound ``synth``'s pressure at the
config's microphone through the example shell's true response (``--quasi-static
remove``); both read by :func:`millacoustic.analysis.lifter_orders.order_shares`. The
default grid takes a few minutes; ``MILLAC_BENCH_LIFTERS=full`` runs heights 25, 50 and
75 mm, 20 s records and the 3D mill (dt = 1e-4 s, as the demo) at 70 % of critical;
``MILLAC_BENCH_LIFTERS_LAMMPS=1`` adds the round and square bars from LAMMPS
(``--engine lammps``) beside millac (:func:`lammps_section`, about 15 CPU-minutes).

Run: ``python -m benchmarks.bench_lifters [--quick]``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "hosseini2011.yaml"
ORDERS = (12, 24, 36)
#: the profiles compared, as config overrides (height filled in per run)
PROFILES = {
    "plate 12 mm (demo)": lambda h: ["mill.lifters.thickness_m=0.012"],
    "square bar": lambda h: [f"mill.lifters.thickness_m={h:g}"],
    "round bar": lambda h: ["mill.lifters.profile=round"],
    "trapezoid 60 deg": lambda h: [
        "mill.lifters.profile=trapezoid",
        "mill.lifters.angle_deg=60",
        f"mill.lifters.thickness_m={h / 2:g}",
    ],
}
FIGURE = ROOT / "docs" / "img" / "lifter_orders.png"


def _grid(quick: bool) -> dict:
    full = os.environ.get("MILLAC_BENCH_LIFTERS", "") == "full"
    if full:
        return dict(
            heights=(0.025, 0.05, 0.075), fracs=(0.6, 0.7, 0.8), settle=2.0, dur=20.0, dims=(2, 3)
        )
    if quick:
        return dict(heights=(0.05,), fracs=(0.7,), settle=1.0, dur=6.0, dims=(2,))
    return dict(heights=(0.05,), fracs=(0.6, 0.7, 0.8), settle=1.5, dur=10.0, dims=(2,))


def shell_force_orders(sim: Path, f_mill_hz: float) -> dict:
    """Order shares and levels (:func:`~millacoustic.analysis.lifter_orders.order_shares`)
    of the radial shell force of a sim.h5, summed over the shell's bins."""
    from millacoustic.analysis.lifter_orders import order_shares

    with h5py.File(sim) as f:
        ds = f["shell/load"]
        force = ds[...].astype(np.float64).sum(axis=1)
        fs = float(ds.attrs["sample_rate_hz"])
    return order_shares(force, fs, f_mill_hz, ORDERS)


def run_case(profile: str, height: float, frac: float, seed: int, settle: float, dur: float,
             tmp: Path, bank: Path | None, dims: int = 2) -> dict:  # fmt: skip
    """One run (2D, or 3D at the demo's dt = 1e-4 s): order shares and levels of the shell
    force (and of the sound, with a bank), CPU seconds."""
    from millacoustic import schema
    from millacoustic.analysis.lifter_orders import order_shares
    from millacoustic.config import critical_speed_rpm, load_config
    from millacoustic.dem.stage import simulate
    from millacoustic.synthesis.stage import synth

    rpm = frac * critical_speed_rpm(1.524, 0.0506)
    cfg = load_config(
        PAPER,
        [
            f"mill.speed_rpm={rpm:.6g}",
            f"mill.lifters.height_m={height:g}",
            *PROFILES[profile](height),
            f"simulation.settle_s={settle:g}",
            f"simulation.duration_s={dur:g}",
            f"simulation.seed={seed}",
            "output.snapshot_rate_hz=0",
            *([f"simulation.dimensions={dims}", "simulation.dt_s=1e-4"] if dims == 3 else []),
        ],
    )
    sim = tmp / "sim.h5"
    c0 = time.process_time()
    simulate(cfg, sim, progress=False, force=True)
    cpu = time.process_time() - c0
    f_mill = rpm / 60.0
    out = {"dem": shell_force_orders(sim, f_mill), "cpu_s": cpu}
    if bank is not None:
        sig = tmp / "signal.h5"
        synth(sim, bank, sig, quasi_static="remove", force=True)
        s = schema.read_signal(sig)
        p = np.asarray(s.pressure_pa[0], dtype=np.float64)
        out["sound"] = order_shares(p, float(s.sample_rate_hz), f_mill, ORDERS)
    return out


#: the profiles of the LAMMPS comparison (those the LAMMPS input writes: sharp radial bars
#: as turning block regions, round bars as turning cylinder regions)
LAMMPS_PROFILES = ("round bar", "square bar")


def lammps_case(profile: str, engine: str, seed: int, settle: float, dur: float,
                out: Path) -> dict:  # fmt: skip
    """One run of the 3D paper mill (its 24 rpm, dt = 1e-4 s, 50 mm lifters of ``profile``)
    with ``engine`` (``"millac"`` on one thread or ``"lammps"`` on one process, written to
    ``out``): order shares and levels of the radial shell force, CPU seconds."""
    import resource

    from millacoustic.config import load_config
    from millacoustic.dem.stage import simulate
    from millacoustic.engines.lammps.reader import simulate_lammps

    cfg = load_config(
        PAPER,
        [
            *PROFILES[profile](0.05),
            "simulation.dimensions=3",
            "simulation.dt_s=1e-4",
            f"simulation.settle_s={settle:g}",
            f"simulation.duration_s={dur:g}",
            f"simulation.seed={seed}",
            "output.snapshot_rate_hz=0",
        ],
    )
    c0 = time.process_time()
    ch0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if engine == "lammps":
        simulate_lammps(cfg, out, force=True)
    else:
        simulate(cfg, out, progress=False, force=True, no_limits=True, threads=1)
    ch1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = time.process_time() - c0 + (ch1.ru_utime + ch1.ru_stime) - (ch0.ru_utime + ch0.ru_stime)
    return {"dem": shell_force_orders(out, cfg.speed_rpm / 60.0), "cpu_s": cpu}


def lammps_rows(results: dict) -> list[str]:
    """Table rows of ``{(profile, engine): lammps_case(...)}``."""
    rows = []
    for (prof, engine), r in results.items():
        lv = r["dem"]["level_db"]
        rows.append(
            f"| {prof} | {engine} | "
            + " | ".join(f"{lv[k]:.1f}" for k in ORDERS)
            + f" | {100 * r['dem']['share'][12]:.1f} | {r['cpu_s']:.0f} |"
        )
    return rows


def lammps_section(settle: float = 2.0, dur: float = 6.0, seed: int = 0) -> str:
    """Orders 12, 24 and 36 of the shell force from LAMMPS (``--engine lammps``) and from
    millac, round bars and square bars, the same 3D scene and seed; the markdown section.

    About 6 CPU-minutes per LAMMPS run (its lifters are turning region walls, the slow
    path) at the defaults; ``MILLAC_BENCH_LIFTERS_LAMMPS=1`` adds it to :func:`main`."""
    from millacoustic.engines.lammps import available

    head = "### The same orders from LAMMPS (3D paper mill, round and square bars)"
    if not available():
        return f"{head}\n\nLAMMPS is not installed (pip install 'millacoustic[lammps]').\n"
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for prof in LAMMPS_PROFILES:
            for engine in ("LAMMPS", "millac"):
                out = Path(tmp) / f"{engine}.h5"
                results[prof, engine] = lammps_case(prof, engine.lower(), seed, settle, dur, out)
    return "\n".join(
        [
            head,
            "",
            f"1475 balls, 24 rpm, dt = 1e-4 s, {settle:g} s settling + {dur:g} s recorded, "
            f"seed {seed}, the same initial state in both engines; levels as above (the "
            "radial shell force summed over the shell). LAMMPS: each lifter a turning region "
            "wall (`fix wall/gran/region`, block or cylinder), its force sampled at each "
            "load sample's end; millac: one thread, box averages.",
            "",
            "| profile | engine | o12 [dB] | o24 [dB] | o36 [dB] | o12 share [%] | CPU [s] |",
            "|---|---|---|---|---|---|---|",
            *lammps_rows(results),
            "",
        ]
    )


def _mean(runs: list[dict], where: str, what: str, k: int) -> float:
    return float(np.mean([r[where][what][k] for r in runs]))


def main(quick: bool = False) -> str:
    """Run the grid, print and return the markdown section; draw the figure."""
    from .bench_synth import true_bank_file

    g = _grid(quick)
    rows, fig_rows = [], []
    c_all = time.process_time()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bank = true_bank_file(tmp / "true_bank.h5")
        cases = [(2, h, frac) for h in g["heights"] for frac in g["fracs"]]
        if 3 in g["dims"]:  # the full mill at the demo's dt, 50 mm lifters, 70 % of critical
            cases += [(3, 0.05, 0.7)]
        for dims, h, frac in cases:
            for prof in PROFILES:
                runs = [
                    run_case(prof, h, frac, seed, g["settle"], g["dur"], tmp, bank, dims)
                    for seed in (0, 1)
                ]
                cells = []
                for where in ("dem", "sound"):
                    for k in ORDERS:
                        lv = [r[where]["level_db"][k] for r in runs]
                        cells.append(f"{np.mean(lv):.1f} ({min(lv):.1f}-{max(lv):.1f})")
                share12 = [r["dem"]["share"][12] for r in runs]
                rows.append(
                    f"| {prof} | {dims}D | {1e3 * h:.0f} | {100 * frac:.0f} | "
                    + " | ".join(cells)
                    + f" | {100 * np.mean(share12):.1f} | "
                    f"{np.mean([r['cpu_s'] for r in runs]):.1f} |"
                )
                if dims == 3:
                    continue
                fig_rows.append(
                    {
                        "profile": prof,
                        "height_mm": 1e3 * h,
                        "fraction_critical": frac,
                        **{
                            f"{w}_{k}": _mean(runs, w, "level_db", k)
                            for w in ("dem", "sound")
                            for k in ORDERS
                        },
                    }
                )
    cpu = time.process_time() - c_all
    try:
        from millacoustic.plotting import lifter_orders_figure

        FIGURE.parent.mkdir(parents=True, exist_ok=True)
        lifter_orders_figure(fig_rows, FIGURE)
        fig_note = f"Figure: `{FIGURE.relative_to(ROOT)}`."
    except OSError as exc:  # a read-only checkout still prints the table
        fig_note = f"(figure not written: {exc})"
    md = "\n".join(
        [
            "## Lifter profiles and the mill orders",
            "",
            f"The paper mill (2D; 3D at dt = 1e-4 s where the row says so), 12 lifters, "
            f"{g['settle']:g} s settling + {g['dur']:g} s "
            "recorded, seeds 0 and 1 (mean and range). Order levels: dB of power above the "
            "floor (median over orders 3-30) of the acoustic power envelope (high-passed at "
            "100 Hz, 5 ms frames); DEM: the radial shell force summed over the shell; "
            "sound: synth's pressure through the example shell's true response. "
            "Order-12 share: the order 11.5-12.5 part of the DEM force's envelope power "
            f"over orders 0.5-60. Whole grid {cpu:.0f} s of CPU. {fig_note}",
            "",
            "| profile | dims | height [mm] | speed [% crit.] | DEM o12 [dB] | DEM o24 [dB] | "
            "DEM o36 [dB] | sound o12 [dB] | sound o24 [dB] | sound o36 [dB] | "
            "o12 share [%] | CPU per run [s] |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )
    if os.environ.get("MILLAC_BENCH_LIFTERS_LAMMPS", "") == "1":
        md += "\n" + lammps_section()
    print(md)
    return md


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
