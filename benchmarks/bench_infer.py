"""Benchmark of the inverse (``millac library``, ``millac infer``).

1. The inversion alone on hand-made force distributions through the example shell (10 %
   damping) and a lightly damped one (1 %): toe/shoulder errors of the dynamic force power
   and the calibration of its uncertainty (RMS of error / sigma over the lab bins).
2. The library's model, held out: each state of a built library (``out/library`` of
   ``make infer``, or ``--library``) predicted by the model of the others (states between
   the remaining grid points, other seeds): errors of filling, toe, shoulder and power
   against the DEM's own values, and |error| / sigma.
3. The demo's recording (``out/infer/state.json``, a 3D virtual experiment with 20 dB of
   noise and the buzzer) against the virtual experiment's own values.
4. Library build time: the same tiny states serially and on a 2-worker LocalCluster.

Run: ``python -m benchmarks.bench_infer [--quick] [--library DIR]``.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
log = logging.getLogger("millac")

TARGETS = {"filling": 0.02, "toe_deg": 5.0, "shoulder_deg": 5.0, "power_w": 0.05}


def inversion_rows(quick: bool) -> list[str]:
    sys.path.insert(0, str(ROOT / "tests"))
    from test_infer import _bank, _hand_made, _invert_hand_made

    from millacoustic.analysis.charge import toe_and_shoulder

    rows = []
    for damping in (0.10, 0.01):
        for seed in range(1 if quick else 3):
            t = time.perf_counter()
            inv = _invert_hand_made(_bank(damping), np.random.default_rng(seed))
            wall = time.perf_counter() - t
            truth = 100.0 * _hand_made(inv.lab_deg)
            t_toe, t_sh = toe_and_shoulder(inv.lab_deg, truth)
            toe, sh = toe_and_shoulder(inv.lab_deg, inv.dynamic_n2)
            z = (inv.dynamic_n2 - truth) / inv.dynamic_sigma_n2
            rows.append(
                f"| {100 * damping:.0f} % | {seed} | {inv.resolution_deg:.0f} | "
                f"{toe - t_toe:+.1f} | {sh - t_sh:+.1f} | {np.sqrt(np.mean(z**2)):.2f} | "
                f"{wall:.1f} |"
            )
    return rows


def held_out_rows(library: Path) -> tuple[list[str], dict]:
    from millacoustic.inverse.library import load_runs
    from millacoustic.inverse.model import LibraryModel

    runs = load_runs(library)
    errs = {k: [] for k in TARGETS}
    zs = {k: [] for k in TARGETS}
    for i, r in enumerate(runs):
        others = runs[:i] + runs[i + 1 :]
        m = LibraryModel(others)
        p = m.predict(r.features)
        for k in TARGETS:
            truth = float(r.attrs[k])
            e = p[k].value - truth
            errs[k].append(e / truth if k == "power_w" else e)
            zs[k].append(e / p[k].sigma)
    rows = []
    ok = {}
    for k, tol in TARGETS.items():
        e, z = np.abs(errs[k]), np.abs(zs[k])
        unit = " (relative)" if k == "power_w" else ""
        ok[k] = float(np.mean(e <= tol))
        rows.append(
            f"| {k}{unit} | {np.median(e):.3g} | {np.max(e):.3g} | ±{tol:g} | "
            f"{100 * ok[k]:.0f} % | {np.sqrt(np.mean(np.square(zs[k]))):.2f} | "
            f"{np.median(z):.2f} |"
        )
    return rows, {"n": len(runs)}


def demo_rows() -> list[str]:
    from millacoustic import schema

    sj = ROOT / "out" / "infer" / "state.json"
    rec = ROOT / "data" / "measured.h5"
    if not sj.exists() or not rec.exists():
        return []
    doc = json.loads(sj.read_text())
    a = schema.read_signal(rec).attrs
    truth = {
        "speed_rpm": a.get("true_speed_rpm"),
        "filling": a.get("true_filling", 0.30),
        "toe_deg": a.get("true_toe_deg"),
        "shoulder_deg": a.get("true_shoulder_deg"),
        "power_w": a.get("mean_power_w"),
    }
    rows = []
    for k, t in truth.items():
        v, u = doc.get(k), doc.get(f"{k}_uncertainty")
        if v is None:
            continue
        t = None if t is None else float(t)
        err = "n/a" if t is None else f"{v - t:+.3g}"
        z = "n/a" if t is None or not u else f"{(v - t) / u:+.2f}"
        rows.append(
            f"| {k} | {v:.4g} ± {u:.2g} | {'n/a' if t is None else f'{t:.4g}'} | {err} | {z} |"
        )
    rows.append(f"| in_library | {doc.get('in_library')} | | | |")
    return rows


def build_time_rows(quick: bool) -> list[str]:
    from millacoustic import schema
    from millacoustic.inverse.library import build_library

    sys.path.insert(0, str(ROOT / "tests"))
    from test_infer import FS, _bank

    over = ["simulation.duration_s=2", "simulation.settle_s=0.5"]
    fills = [0.25, 0.35]
    speeds = [0.65] if quick else [0.6, 0.8]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        bank = Path(tmp) / "bank.h5"
        b = _bank(0.10)
        n = b.phi_deg.size
        q = {"n_hits_used": np.ones(n, int), "n_hits_rejected": np.zeros(n, int)}
        q |= {"snr_db": np.full(n, 40.0), "validation_error": np.zeros(n)}
        schema.write_bank(bank, b.ir, b.phi_deg, b.band_hz, FS, quality=q)
        for label, workers in (("serial (in process)", 0), ("LocalCluster, 2 workers", 2)):
            t = time.perf_counter()
            s = build_library(
                ROOT / "configs" / "hosseini2011.yaml",
                Path(tmp) / f"lib{workers}",
                bank=bank,
                fillings=fills,
                speed_fractions=speeds,
                overrides=over,
                workers=workers,
                progress=False,
            )
            wall = time.perf_counter() - t
            rows.append(
                f"| {label} | {s['built']} | {wall:.1f} | {wall / max(s['built'], 1):.1f} |"
            )
    return rows


def main(quick: bool = False, library: Path | None = None) -> str:
    """Run the benchmark; print and return a markdown report."""
    L = ["## The inverse (`millac library`, `millac infer`)", ""]
    L += [
        "Timings on a 2-core machine shared with other work (load average 8-9 while "
        "measured): read them as upper bounds.",
        "",
        "### The inversion alone: a hand-made distribution (toe -37.3°, shoulder 67.0°)",
        "",
        "| shell damping | seed | resolution [°] | toe error [°] | shoulder error [°] | "
        "RMS error/σ | wall [s] |",
        "|---|---|---|---|---|---|---|",
    ]
    L += inversion_rows(quick)
    lib = library or ROOT / "out" / "library"
    if (lib / "library.json").exists():
        rows, info = held_out_rows(lib)
        L += [
            "",
            f"### The library's model, each of its {info['n']} states held out",
            "",
            "| quantity | median abs error | max abs error | target | within target | "
            "RMS error/σ | median abs error/σ |",
            "|---|---|---|---|---|---|---|",
            *rows,
        ]
    rows = demo_rows()
    if rows:
        L += [
            "",
            "### The demo's recording (3D virtual experiment, 20 dB noise, buzzer)",
            "",
            "| quantity | inferred | truth | error | error/σ |",
            "|---|---|---|---|---|",
            *rows,
        ]
    L += [
        "",
        "### Library build time (tiny 2D states, 2 s recorded)",
        "",
        "| how | runs | wall [s] | per run [s] |",
        "|---|---|---|---|",
    ]
    L += build_time_rows(quick)
    md = "\n".join(L) + "\n"
    print(md)
    return md


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--library", type=Path, default=None)
    a = ap.parse_args()
    out = main(a.quick, a.library)
    (ROOT / "docs" / "benchmarks" / "infer.md").write_text(out)
