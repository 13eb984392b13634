"""Benchmark: infer on recordings whose DEM or shell is not the library's (issue 27).

The smallest library that shows the effect (CPU is scarce): the paper's mill scaled to
0.6 m, 2D (a slice of a few tens of disks), 0.3 s settling and 2 s recorded, fillings
0.25/0.30/0.35 x speeds 0.65/0.75 of critical, one seed; once with the paper's friction
0.5 alone (``plain``) and once with ``--vary contact.friction=0.3,0.5,0.7`` (``vary``).
Held-out recordings (another seed, filling and speed between the grid's points) made with
another friction inside and outside the range, Hertz-Mindlin contacts, and heard through
another shell than the library's bank. Each is inferred three ways: the plain library with
the model before 2026-12-20 (no tempering, no floors), the plain library with it, and the
nuisance-aware library with it. Errors against the DEM's own values and |error| / sigma.

Run: ``python -m benchmarks.bench_infer_nuisance [--work DIR]`` (about 25 short 2D runs).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "hosseini2011.yaml"
BASE = ["mill.diameter_m=0.6", "simulation.duration_s=2.0", "simulation.settle_s=0.3"]
FILLINGS = [0.25, 0.30, 0.35]
SPEEDS = [0.65, 0.75]
FRICTIONS = [0.3, 0.5, 0.7]
HERTZ = [
    "contact.model=hertz_mindlin",
    "contact.youngs_modulus_pa=1.0e7",
    "contact.poisson_ratio=0.3",
    "contact.restitution=0.4",
]
#: (label, filling, speed fraction, overrides, bank: "lib" or "other")
CASES = (
    ("friction 0.5 (the library's)", 0.30, 0.70, ["contact.friction=0.5"], "lib"),
    ("friction 0.4", 0.28, 0.70, ["contact.friction=0.4"], "lib"),
    ("friction 0.6", 0.32, 0.70, ["contact.friction=0.6"], "lib"),
    ("friction 0.85 (beyond the range)", 0.30, 0.70, ["contact.friction=0.85"], "lib"),
    ("Hertz-Mindlin contacts", 0.30, 0.70, HERTZ, "lib"),
    ("another shell (4 % damping)", 0.30, 0.70, ["contact.friction=0.5"], "other"),
)
KEYS = ("filling", "toe_deg", "shoulder_deg", "power_w")
HELD_OUT_SEED = 7


def _bank(path: Path, damping: float) -> Path:
    """The thin-ring shell's true response (tests/io_helpers.true_bank_file), 8 kHz,
    5-degree steps; kept when it exists."""
    if path.exists():
        return path
    sys.path.insert(0, str(ROOT / "tests"))
    from io_helpers import true_bank_file

    return true_bank_file(path, damping, fs=8000.0)


def _held_out(work: Path, bank: Path, other: Path) -> list:
    """The held-out recordings as library-run files (their truth and features), made as
    tasks; the other shell's recording reuses the library shell's simulation."""
    from millacoustic import schema
    from millacoustic.inverse.library import library_run, run_is_complete
    from millacoustic.tasks import Task, run_tasks

    d = work / "heldout"
    d.mkdir(parents=True, exist_ok=True)
    tasks, paths = [], []
    for i, (label, f, s, over, which) in enumerate(CASES):
        sub = d / ("other" if which == "other" else "lib")
        sub.mkdir(exist_ok=True)
        p = sub / f"case{i if which == 'lib' else 0}.h5"
        paths.append(p)
        if run_is_complete(p):
            continue
        b = other if which == "other" else bank
        args = (str(PAPER), [*BASE, *over], str(b), str(p), f, s, HELD_OUT_SEED, str(d / "sims"))
        tasks.append(Task(f"case{i}", library_run, args, {"case": label}))
    lib = [t for t in tasks if "/other/" not in t.args[3]]
    run_tasks(lib, progress=False, desc="held out")
    # then the other shell's, which hears the simulation of case 0 (kept in sims)
    run_tasks([t for t in tasks if t not in lib], workers=0, progress=False, desc="held out")
    return [schema.read_lab(p) for p in paths]


def _library(work: Path, bank: Path) -> tuple[Path, float]:
    from millacoustic.inverse.library import build_library

    t0 = time.perf_counter()
    kw = dict(fillings=FILLINGS, speed_fractions=SPEEDS, seeds=1, progress=False, profile="config")
    vary = work / "library_vary"
    build_library(
        PAPER, vary, bank=bank, overrides=BASE, vary={"contact.friction": FRICTIONS}, **kw
    )
    return vary, time.perf_counter() - t0


def _models(vary: Path):
    """The plain library (the friction-0.5 runs of the varied one, without their nuisance)
    under the old and the new model, and the nuisance-aware one."""
    import dataclasses

    from millacoustic.inverse.library import load_runs
    from millacoustic.inverse.model import LibraryModel, run_nuisance

    runs = load_runs(vary)
    plain = []
    for r in runs:
        if abs(run_nuisance(r)["contact.friction"] - 0.5) < 1e-9:
            attrs = {k: v for k, v in r.attrs.items() if k != "nuisance"}
            plain.append(dataclasses.replace(r, attrs=attrs))
    return {
        "plain, model before": LibraryModel(plain, robust=False),
        "plain": LibraryModel(plain),
        "vary friction": LibraryModel(runs),
    }


def nuisance_rows(work: Path) -> tuple[list[str], dict]:
    """The tables of this benchmark (markdown lines) and a summary."""
    from millacoustic.inverse.library import run_features

    work.mkdir(parents=True, exist_ok=True)
    bank = _bank(work / "bank.h5", 0.10)
    other = _bank(work / "bank_other.h5", 0.04)
    t0 = time.perf_counter()
    vary, lib_wall = _library(work, bank)
    held = _held_out(work, bank, other)
    wall = time.perf_counter() - t0
    models = _models(vary)
    rows, z = [], {m: {k: [] for k in KEYS} for m in models}
    err = {m: {k: [] for k in KEYS} for m in models}
    for (label, *_), rec in zip(CASES, held, strict=True):
        feats = run_features(rec)
        truth = {k: float(rec.attrs[k]) for k in KEYS}
        for name, model in models.items():
            a = model.assess(feats)
            cells = []
            for k in KEYS:
                p = a.predictions[k]
                e = p.value - truth[k]
                e_rel = e / truth[k] if k == "power_w" else e
                err[name][k].append(e_rel)
                z[name][k].append(e / p.sigma)
                fmt = ".3f" if k == "filling" else ".1f"
                cells.append(
                    f"{e_rel:+{fmt}}"
                    + (" rel" if k == "power_w" else "")
                    + f" ({abs(e) / p.sigma:.1f})"
                )
            edge = f", edge {a.at_edge}" if a.at_edge else ""
            rows.append(
                f"| {label} | {name} | {' | '.join(cells)} | "
                f"{str(not a.reasons).lower()}{edge} | {a.posterior.tau:.1f} |"
            )
    summary = []
    for name in models:
        cells = []
        for k in KEYS:
            e, zz = np.array(err[name][k]), np.array(z[name][k])
            cells.append(f"{np.sqrt(np.mean(e**2)):.3g} / {np.sqrt(np.mean(zz**2)):.2f}")
        summary.append(f"| {name} | {' | '.join(cells)} |")
    sens = models["vary friction"].sensitivity()
    return rows + [""] + [
        "RMS over the recordings, error / (|error| / σ) (the power's error relative):",
        "",
        "| library, model | filling | toe [°] | shoulder [°] | power |",
        "|---|---|---|---|---|",
        *summary,
        "",
        "Sensitivity of the filling's features to the friction (change across 0.3-0.7 over "
        "the change across the fillings): "
        + ", ".join(f"`{k}` {v:.2f}" for k, v in sens.items())
        + ".",
    ], {"wall_s": wall, "library_wall_s": lib_wall, "load": os.getloadavg()[0]}


def main(work: Path | None = None) -> str:
    work = work or ROOT / "out" / "bench_infer_nuisance"
    rows, info = nuisance_rows(work)
    L = [
        "### A DEM or shell that is not the library's (2D, 0.6 m mill, 2 s runs)",
        "",
        f"`benchmarks.bench_infer_nuisance` ({len(FILLINGS) * len(SPEEDS) * len(FRICTIONS)} "
        f"library runs and {len(CASES)} held-out recordings in {info['wall_s']:.0f} s, "
        f"load average {info['load']:.1f} on 2 cores). Cells: error (|error| / σ); "
        "`in_library`; the likelihood's tempering τ.",
        "",
        "| recording | library, model | filling | toe [°] | shoulder [°] | power | "
        "in_library | τ |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
    ]
    md = "\n".join(L) + "\n"
    print(md)
    return md


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--work", type=Path, default=None)
    a = ap.parse_args()
    out = main(a.work)
    (ROOT / "out").mkdir(exist_ok=True)
    (ROOT / "out" / "bench_infer_nuisance.md").write_text(out)
    print(json.dumps({"written": "out/bench_infer_nuisance.md"}))
