"""Benchmark: ``millac calibrate`` on virtual experiments whose parameters it does not know.

The smallest scene that runs on a shared 2-core machine (CPU is scarce): the paper's mill
scaled to 0.6 m, 2D, 0.3 s settling and 2 s recorded (1.3 turns), filling 0.30 at 70 % of
critical, heard through the thin-ring shell's true response (as tests/test_infer.py).
Recordings made with linear contacts at friction/damping values unknown to calibrate, and
with Hertz-Mindlin contacts (another contact law than the calibration's linear one: its
damping ratio has no true value there). Each is calibrated over contact.friction 0.2:0.8
and contact.normal_damping_ratio 0.1:0.6 from 8 + 1 x 2 runs (and the two check runs).
Reported: each key's value, 90 % interval, whether the truth is inside, identifiable; the
simulations and the wall time.

Run: ``python -m benchmarks.bench_calibrate [--work DIR] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "hosseini2011.yaml"
BASE = ["mill.diameter_m=0.6", "simulation.duration_s=2.0", "simulation.settle_s=0.3"]
STATE = ["charge.filling=0.3", "mill.speed_fraction_critical=0.7"]
HERTZ = [
    "contact.model=hertz_mindlin",
    "contact.youngs_modulus_pa=1.0e7",
    "contact.poisson_ratio=0.3",
    "contact.restitution=0.4",
]
VARY = ["contact.friction=0.2:0.8", "contact.normal_damping_ratio=0.1:0.6"]
#: (label, overrides of the recording, truth per key: None where the key has none)
CASES = (
    (
        "linear, friction 0.35, damping 0.45",
        ["contact.friction=0.35", "contact.normal_damping_ratio=0.45"],
        {"contact.friction": 0.35, "contact.normal_damping_ratio": 0.45},
    ),
    (
        "linear, friction 0.65, damping 0.2",
        ["contact.friction=0.65", "contact.normal_damping_ratio=0.2"],
        {"contact.friction": 0.65, "contact.normal_damping_ratio": 0.2},
    ),
    (
        "Hertz-Mindlin, friction 0.5, restitution 0.4",
        [*HERTZ, "contact.friction=0.5"],
        {"contact.friction": 0.5, "contact.normal_damping_ratio": None},
    ),
)


def _bank(path: Path) -> Path:
    from millacoustic import schema
    from millacoustic.lab.shellmodel import ShellModel

    if path.exists():
        return path
    fs = 8000.0
    phi = np.arange(0.0, 360.0, 5.0)
    ir = ShellModel(lowpass_hz=3000.0, damping_ratio=0.10).impulse_response(phi, fs, 800)
    n = phi.size
    q = {"n_hits_used": np.ones(n, int), "n_hits_rejected": np.zeros(n, int)}
    q |= {"snr_db": np.full(n, 40.0), "validation_error": np.zeros(n)}
    schema.write_bank(path, ir, phi, np.array([20.0, 3000.0]), fs, quality=q)
    return path


def run(work: Path, workers: int = 2, cases=None) -> list[dict]:
    from millacoustic.config import load_config
    from millacoustic.dem.stage import simulate
    from millacoustic.inverse.calibrate import calibrate
    from millacoustic.synthesis.stage import synth

    work.mkdir(parents=True, exist_ok=True)
    bank = _bank(work / "bank.h5")
    rows = []
    for i, (label, over, truth) in enumerate(CASES):
        if cases is not None and i not in cases:
            continue
        d = work / f"case{i}"
        d.mkdir(exist_ok=True)
        rec = d / "rec.h5"
        if not rec.exists():
            cfg = load_config(PAPER, [*BASE, *over, *STATE, "simulation.seed=4242"])
            simulate(cfg, d / "sim.h5", progress=False)
            synth(d / "sim.h5", bank, rec, pulse="hertz", quasi_static="remove", force=True)
        t0 = time.perf_counter()
        calibrate(
            rec,
            bank=bank,
            mill=PAPER,
            outdir=d / "cal",
            vary=VARY,
            filling=0.3,
            overrides=BASE,
            n_initial=8,
            rounds=1,
            batch=2,
            workers=workers,
            progress=False,
        )
        wall = time.perf_counter() - t0
        doc = json.loads((d / "cal" / "calibration.json").read_text())
        for k, v in doc["keys"].items():
            t = truth.get(k)
            a, b = v["interval"]
            rows.append(
                {
                    "case": label,
                    "key": k,
                    "truth": t,
                    "value": v["value"],
                    "interval": [a, b],
                    "error": None if t is None else v["value"] - t,
                    "covered": None if t is None else bool(a <= t <= b),
                    "identifiable": v["identifiable"],
                    "simulations": doc["simulations"]["total"] + 2,
                    "tempering": doc["tempering"],
                    "check_misfit": [
                        doc["comparison"][k]["feature_misfit"]
                        for k in ("calibrated", "uncalibrated")
                    ],
                    "check_improved": doc.get("check_improved"),
                    "calibrated_from": doc.get("calibrated_from"),
                    "calibrated_value": v.get("calibrated_value"),
                    "check_worst": _worst(doc.get("check_features", [])),
                    "wall_s": wall,
                }
            )
    return rows


def _worst(rows: list[dict]) -> str:
    """The feature of the calibrated check run that misses the recording most, with its z
    and the uncalibrated run's."""
    if not rows:
        return "n/a"
    r = max(rows, key=lambda r: abs(r.get("z_calibrated") or 0.0))
    return f"{r['feature']} {r['z_calibrated']:+.1f}/{r['z_uncalibrated']:+.1f}"


def table(rows: list[dict]) -> str:
    out = [
        "| recording | key | truth | calibrated (90 % interval) | error | covered | "
        "identifiable | simulations | check misfit cal./uncal. | worst check feature, z "
        "cal./uncal. | calibrated.yaml (from) | wall time [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        t = "n/a" if r["truth"] is None else f"{r['truth']:.2f}"
        e = "n/a" if r["error"] is None else f"{r['error']:+.3f}"
        c = "n/a" if r["covered"] is None else ("yes" if r["covered"] else "no")
        out.append(
            f"| {r['case']} | `{r['key']}` | {t} | {r['value']:.3f} "
            f"({r['interval'][0]:.3f}..{r['interval'][1]:.3f}) | {e} | {c} | "
            f"{'yes' if r['identifiable'] else 'no'} | {r['simulations']} | "
            f"{r['check_misfit'][0]:.1f}/{r['check_misfit'][1]:.1f} | "
            f"{r.get('check_worst', 'n/a')} | {_handed_on(r)} | {r['wall_s']:.0f} |"
        )
    return "\n".join(out)


def _handed_on(r: dict) -> str:
    v = r.get("calibrated_value")
    return f"{'n/a' if v is None else f'{v:.3f}'} ({r.get('calibrated_from') or 'n/a'})"


def section(work: Path, workers: int = 2) -> str:
    """The markdown section of ``bench_infer``'s full run."""
    t0 = time.perf_counter()
    rows = run(work, workers)
    return "\n".join(
        [
            "### calibrate on virtual experiments of unknown contacts",
            "",
            "A 0.6 m 2D slice of the paper's mill, 2 s recorded (1.3 turns) at filling 0.30 "
            "and 70 % of critical; contact.friction 0.2:0.8 and contact.normal_damping_ratio "
            f"0.1:0.6 from 8 + 3 replicate + 2 runs and 2 check runs, {workers} workers "
            f"({time.perf_counter() - t0:.0f} s in all; `python -m benchmarks.bench_calibrate`).",
            "",
            table(rows),
        ]
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, default=ROOT / "out" / "bench_calibrate")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--case", type=int, action="append", help="run only this case (0-2; repeatable)"
    )
    args = ap.parse_args(argv)
    rows = run(args.work, args.workers, args.case)
    print(table(rows))
    (args.work / "bench_calibrate.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
