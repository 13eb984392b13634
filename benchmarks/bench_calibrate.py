"""Benchmark: ``millac calibrate`` on virtual experiments whose parameters it does not know.

The smallest scene that runs on a shared 2-core machine (CPU is scarce): the paper's mill
scaled to 0.6 m, 2D, 0.3 s settling and 2 s recorded (1.3 turns), filling 0.30 at 70 % of
critical, heard through the thin-ring shell's true response (as tests/test_infer.py).
Recordings made with linear contacts at friction/damping values unknown to calibrate, and
with Hertz-Mindlin contacts (another contact law than the calibration's linear one: its
damping ratio has no true value there). Each is calibrated over contact.friction 0.2:0.8
and contact.normal_damping_ratio 0.1:0.6 from 8 + 1 x 2 runs (and the two check runs).
A second Hertz-Mindlin recording (friction 0.3, restitution 0.6, E 20 MPa) makes two of the
five of another contact law; the fifth is made with round lifters and calibrates the lifter
profile too (``--vary mill.lifters.profile=rectangular,round``: each profile calibrated on
its own, then compared). Reported: each key's value, 90 % interval, whether the truth is
inside, identifiable; the simulations and the wall time.

With ``--scene 3d``: the paper's mill at full scale (1475 balls, 3D, dt 1e-4 s), as a user
would calibrate it: virtual recordings (``millac example-data``'s experiment: the demo's
true shell, 20 dB noise, the buzzer) at friction 0.4 and damping 0.35 (linear contacts), and
of Hertz-Mindlin contacts at friction 0.35 and restitution 0.5 (``--case 1``), filling 0.30,
24 rpm, seed 5, 3 s settling + 10 s recorded, heard by calibrate through the demo's fitted bank
(``fit-tf`` of the example hammer test); calibrate at its defaults (20 + 3 replicate +
2 x 4 runs and 2 check runs), every run 3 s settling + 3 s recorded (docs/benchmarks/infer.md:
within 1.4 degrees and 2 % of 8 s runs; after only 1 s of settling the first seconds' sound
is not yet steady, and both calibrations came out at the friction range's low edge: see
:func:`millacoustic.inverse.library.settle_warning`). About an hour of this shared 2-core
machine;
``--filling-sigma 0.02`` carries the filling as a nuisance (10 more runs).

Run: ``python -m benchmarks.bench_calibrate [--work DIR] [--workers 2] [--scene 2d|3d]`` (the
default, 2d, is what ``make bench`` runs).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "hosseini2011.yaml"
WORK = ROOT / "out" / "bench_calibrate"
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
    (
        "Hertz-Mindlin, friction 0.3, restitution 0.6, E 20 MPa",
        [
            "contact.model=hertz_mindlin",
            "contact.youngs_modulus_pa=2.0e7",
            "contact.poisson_ratio=0.3",
            "contact.restitution=0.6",
            "contact.friction=0.3",
        ],
        {"contact.friction": 0.3, "contact.normal_damping_ratio": None},
    ),
    (
        "linear, round lifters, friction 0.4, damping 0.3",
        ["mill.lifters.profile=round", "contact.friction=0.4"],
        {"contact.friction": 0.4, "contact.normal_damping_ratio": 0.3},
        # the lifter profile calibrated too, as a choice between its categories
        ["mill.lifters.profile=rectangular,round"],
    ),
)
#: the full-scale scene (``--scene 3d``): every calibration run's length (``--set``)
BASE_3D = [
    "simulation.dimensions=3",
    "simulation.dt_s=1e-4",
    "simulation.settle_s=3",
    "simulation.duration_s=3",
]
#: its recordings: (label, overrides, truth per key, sub-folder of WORK). The first (linear
#: contacts) keeps the folder's top level; the second is made with Hertz-Mindlin contacts at
#: their automatic step (another contact law than the calibration's linear one: the damping
#: ratio has no true value there; its restitution 0.5 is that of a linear contact of damping
#: ratio 0.215, given as a reference, not a truth)
CASES_3D = (
    (
        "3D paper mill, linear, friction 0.4, damping 0.35",
        ["contact.friction=0.4", "contact.normal_damping_ratio=0.35", "charge.filling=0.30"],
        {"contact.friction": 0.4, "contact.normal_damping_ratio": 0.35},
        "",
    ),
    (
        "3D paper mill, Hertz-Mindlin, friction 0.35, restitution 0.5",
        [
            "contact.model=hertz_mindlin",
            "contact.youngs_modulus_pa=1.0e7",
            "contact.poisson_ratio=0.3",
            "contact.restitution=0.5",
            "contact.friction=0.35",
            "simulation.dt_s=auto",
            "charge.filling=0.30",
        ],
        {"contact.friction": 0.35, "contact.normal_damping_ratio": None},
        "hertz",
    ),
)
SEED_3D, SETTLE_3D_S, RECORD_3D_S = 5, 3.0, 10.0


def _base_3d(run_s: float | None) -> list[str]:
    """BASE_3D, every run ``run_s`` seconds recorded (None: its own)."""
    if run_s is None:
        return list(BASE_3D)
    keep = [o for o in BASE_3D if not o.startswith("simulation.duration_s=")]
    return [*keep, f"simulation.duration_s={run_s:g}"]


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


def _demo_bank(work: Path) -> Path:
    """The demo's bank: ``fit-tf`` of ``millac example-data``'s hammer test (kept when it
    exists)."""
    from millacoustic.lab.experiment import make_example_data
    from millacoustic.tf.stage import fit_tf

    bank = work / "bank.h5"
    if not bank.exists():
        make_example_data(work, only="hammer", force=True)
        fit_tf(work / "hammer.h5", bank, force=True)
    return bank


def run_3d(
    work: Path,
    workers: int = 2,
    filling_sigma: float | None = None,
    cases=None,
    record_s: float = RECORD_3D_S,
    run_s: float | None = None,
) -> list[dict]:
    """The full-scale scene: virtual recordings of the 3D paper mill (:data:`CASES_3D`, or
    those of index in ``cases``), each calibrated at calibrate's defaults (the filling
    exact, or carried with ``filling_sigma``); ``record_s`` seconds recorded, every run
    ``run_s`` recorded [default: BASE_3D's 3 s]."""
    from millacoustic.inverse.calibrate import calibrate
    from millacoustic.lab.experiment import VirtualExperiment, make_measured_recording

    work.mkdir(parents=True, exist_ok=True)
    bank = _demo_bank(work)
    rows = []
    for i, (label, over, truth, sub) in enumerate(CASES_3D):
        if cases is not None and i not in cases:
            continue
        d = work / sub
        d.mkdir(exist_ok=True)
        rec = d / "rec.h5"
        if not rec.exists():
            vx = VirtualExperiment(
                nominal_speed_rpm=24.0,
                true_speed_rpm=24.0,
                seed=SEED_3D,
                duration_s=record_s,
                settle_s=SETTLE_3D_S,
            )
            t0 = time.perf_counter()
            make_measured_recording(rec, vx=vx, overrides=over, keep_sim=d / "recsim.h5")
            print(f"{label}: recording made in {time.perf_counter() - t0:.0f} s", flush=True)
        filling = "0.30" if filling_sigma is None else f"0.30+-{filling_sigma}"
        out = d / ("cal" if filling_sigma is None else "cal_sigma")
        t0 = time.perf_counter()
        calibrate(
            rec,
            bank=bank,
            mill=PAPER,
            outdir=out,
            vary=VARY,
            filling=filling,
            overrides=_base_3d(run_s),
            workers=workers,
            progress=False,
        )
        wall = time.perf_counter() - t0
        if filling_sigma is not None:
            label += f", filling 0.30 ± {filling_sigma}"
        rows += _rows(json.loads((out / "calibration.json").read_text()), label, truth, wall)
    return rows


def run(work: Path, workers: int = 2, cases=None) -> list[dict]:
    from millacoustic.config import load_config
    from millacoustic.dem.stage import simulate
    from millacoustic.inverse.calibrate import calibrate
    from millacoustic.synthesis.stage import synth

    work.mkdir(parents=True, exist_ok=True)
    bank = _bank(work / "bank.h5")
    from millacoustic.inverse.calchoice import calibrate_categories

    rows = []
    for i, (label, over, truth, *extra) in enumerate(CASES):
        if cases is not None and i not in cases:
            continue
        extra = extra[0] if extra else []
        d = work / f"case{i}"
        d.mkdir(exist_ok=True)
        rec = d / "rec.h5"
        if not rec.exists():
            cfg = load_config(PAPER, [*BASE, *over, *STATE, "simulation.seed=4242"])
            simulate(cfg, d / "sim.h5", progress=False)
            synth(d / "sim.h5", bank, rec, pulse="hertz", quasi_static="remove", force=True)
        t0 = time.perf_counter()
        (calibrate_categories if extra else calibrate)(
            rec,
            bank=bank,
            mill=PAPER,
            outdir=d / "cal",
            vary=[*VARY, *extra],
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
        if extra:  # the category handed on, and the numeric keys of its calibration
            label += " → " + _choice_note(doc, over)
            chosen = next(c for c in doc["combinations"] if c["values"] == doc["chosen"])
            doc = json.loads((d / "cal" / chosen["folder"] / "calibration.json").read_text())
        rows += _rows(doc, label, truth, wall)
    return rows


def _choice_note(doc: dict, over: list[str]) -> str:
    """The category a calibration over categories handed on, against the recording's."""
    true = dict(o.split("=", 1) for o in over)
    parts = []
    for k, v in doc["chosen"].items():
        truth = true.get(k, doc["keys"][k]["configuration"])
        how = "the configuration's, kept" if not doc["determined"] else "chosen"
        parts.append(f"{k.rsplit('.', 1)[-1]} {v} ({how}; truth {truth})")
    misfits = ", ".join(
        f"{'/'.join(c['values'].values())} {c['handed_on_misfit']:.1f}" for c in doc["combinations"]
    )
    return f"{', '.join(parts)}; misfits {misfits}"


def _rows(doc: dict, label: str, truth: dict, wall: float) -> list[dict]:
    """One table row per varied key of a calibration.json ``doc``, against ``truth``."""
    rows = []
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
                    doc["comparison"][k]["feature_misfit"] for k in ("calibrated", "uncalibrated")
                ],
                "check_improved": doc.get("check_improved"),
                "check_test": (doc.get("predictive_check") or {}).get("passed"),
                "determined": v.get("determined"),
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
        "cal./uncal. | check test | calibrated.yaml (from) | wall time [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        t = "n/a" if r["truth"] is None else f"{r['truth']:.2f}"
        e = "n/a" if r["error"] is None else f"{r['error']:+.3f}"
        c = "n/a" if r["covered"] is None else ("yes" if r["covered"] else "no")
        out.append(
            f"| {r['case']} | `{r['key']}` | {t} | {r['value']:.3f} "
            f"({r['interval'][0]:.3f}..{r['interval'][1]:.3f}) | {e} | {c} | "
            f"{_identifiable(r)} | {r['simulations']} | "
            f"{r['check_misfit'][0]:.1f}/{r['check_misfit'][1]:.1f} | "
            f"{r.get('check_worst', 'n/a')} | {_check_test(r)} | {_handed_on(r)} | "
            f"{r['wall_s']:.0f} |"
        )
    return "\n".join(out)


def _identifiable(r: dict) -> str:
    if r["identifiable"]:
        return "yes"
    return "no (after the check)" if r.get("check_test") is False else "no"


def _check_test(r: dict) -> str:
    """The check runs' predictive test (docs/calibrate.md step 9): passed, failed or n/a."""
    t = r.get("check_test")
    return "n/a" if t is None else ("passed" if t else "**failed**")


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
    ap.add_argument("--work", type=Path, default=WORK)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--case",
        type=int,
        action="append",
        help="run only this case (2d: 0-4, 3d: 0-1; repeatable)",
    )
    ap.add_argument(
        "--scene",
        choices=("2d", "3d"),
        default="2d",
        help="2d: the 0.6 m slice's five cases (default, make bench); 3d: the paper's mill "
        "at full scale, two recordings (about an hour each on a shared 2-core machine)",
    )
    ap.add_argument(
        "--filling-sigma",
        type=float,
        default=None,
        help="3d only: carry the filling as 0.30 +- this (a nuisance) [default: exact]",
    )
    ap.add_argument(
        "--record-s",
        type=float,
        default=RECORD_3D_S,
        help="3d only: seconds of the recordings [default: %(default)s]",
    )
    ap.add_argument(
        "--run-s",
        type=float,
        default=None,
        help="3d only: seconds every calibration run records [default: 3]",
    )
    args = ap.parse_args(argv)
    if args.scene == "3d":
        work = args.work if args.work != WORK else WORK.with_name("bench_calibrate_3d")
        rows = run_3d(work, args.workers, args.filling_sigma, args.case, args.record_s, args.run_s)
        print(table(rows))
        name = "bench_calibrate_3d" + ("" if args.filling_sigma is None else "_sigma")
        name += "".join(f"_case{i}" for i in sorted(args.case or []))
        (work / f"{name}.json").write_text(json.dumps(rows, indent=2) + "\n")
        return 0
    rows = run(args.work, args.workers, args.case)
    print(table(rows))
    (args.work / "bench_calibrate.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
