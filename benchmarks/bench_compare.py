"""Benchmark of ``millac compare``: speed on two 60 s records at 25.6 kHz, and the
precision of the mill period and lifter order over independent synthetic records.

Run: ``python -m benchmarks.bench_compare [--quick]``.
"""

from __future__ import annotations

import argparse
import logging
import sys
import tempfile
from pathlib import Path

import numpy as np

from millacoustic import schema
from millacoustic.analysis import analyse
from millacoustic.analysis.pair import compare_pair
from millacoustic.analysis.stage import compare

from ._timing import best_of

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from synthetic import mill_like_pressure  # noqa: E402  (the tests' synthetic records)

log = logging.getLogger("millac")

FS = 25600.0
SPEED_TARGET_S = 3.0


def speed(quick: bool) -> list[tuple[str, str, str]]:
    """Rows (what, seconds, verdict) for two 60 s records at 25.6 kHz."""
    g = np.random.default_rng(0)
    pa = mill_like_pressure(g, duration_s=60, sample_rate_hz=FS, period_s=2.44).astype(np.float32)
    pb = mill_like_pressure(g, duration_s=60, sample_rate_hz=FS, period_s=2.50).astype(np.float32)

    def arrays():
        a = analyse(pa, FS, mill_speed_rpm=24, lifter_count=12)
        b = analyse(pb, FS, mill_speed_rpm=24, lifter_count=12)
        compare_pair(a, b)

    rows = []
    t_arr = best_of(arrays, 1 if quick else 3)
    rows.append(("analyse x2 + pair (arrays)", f"{t_arr:.2f}", _verdict(t_arr)))
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        for name, p in (("a", pa), ("b", pb)):
            schema.write_signal(
                d / f"{name}.h5", p, [7.5], FS, t0_s=0.0, mill_speed_rpm=24, lifter_count=12
            )
        for figs in (False, True):
            t = best_of(
                lambda figs=figs: compare(
                    d / "a.h5", d / "b.h5", d / "out", force=True, figures=figs
                ),
                1 if quick else 2,
            )
            what = "millac compare (files, h5, json" + (", 4 figures)" if figs else ")")
            rows.append((what, f"{t:.2f}", _verdict(t) if not figs else "-"))
    return rows


def _verdict(t: float) -> str:
    return f"{'meets' if t < SPEED_TARGET_S else 'MISSES'} < {SPEED_TARGET_S:g} s"


def precision(quick: bool) -> list[tuple]:
    """Rows per true period: rms and max relative error, z-score RMS, lifter error."""
    n = 8 if quick else 40
    rows = []
    for period in (2.44, 2.50):
        err, z, lift = [], [], []
        for seed in range(n):
            g = np.random.default_rng(10_000 + seed)
            p = mill_like_pressure(
                g,
                duration_s=30,
                sample_rate_hz=8000.0,
                period_s=period,
                kappa=1.0,
                lift=0.2,
                phase_rad=g.uniform(0, 2 * np.pi),
            )
            a = analyse(p, 8000.0, mill_speed_rpm=24, lifter_count=12)
            err.append(a.period_s / period - 1)
            z.append((a.period_s - period) / a.period_uncertainty_s)
            lift.append(a.lifter.order - 12)
        err, z, lift = map(np.asarray, (err, z, lift))
        bin_rel = (1 / 30) / (1 / period)  # FFT bin of 30 s relative to the mill frequency
        rows.append(
            (
                f"{period:.2f}",
                n,
                f"{100 * np.sqrt(np.mean(err**2)):.4f}",
                f"{100 * np.max(np.abs(err)):.4f}",
                f"{100 * bin_rel:.1f}",
                f"{np.sqrt(np.mean(z**2)):.2f}",
                f"{np.max(np.abs(lift)):.4f}",
            )
        )
    return rows


def false_alarms(quick: bool) -> tuple[int, int, float]:
    """(records called periodic, records, median confidence) for white noise."""
    n = 10 if quick else 50
    called, conf = 0, []
    for seed in range(n):
        g = np.random.default_rng(20_000 + seed)
        a = analyse(g.standard_normal(int(30 * 2000)), 2000.0, mill_speed_rpm=24, lifter_count=12)
        called += int(a.periodic)
        conf.append(a.confidence)
    return called, n, float(np.median(conf))


def main(quick: bool = False) -> str:
    """Run the benchmark; print and return a markdown report."""
    lines = [
        "## compare",
        "",
        "Speed: two 60 s records at 25.6 kHz (best of repeats).",
        "",
        "| what | s | target |",
        "|---|---|---|",
    ]
    lines += [f"| {w} | {t} | {v} |" for w, t, v in speed(quick)]
    lines += [
        "",
        "Precision over independent 30 s synthetic records (noise modulated once per "
        "turn and per lifter pass, 12 lifters, 24 rpm nominal):",
        "",
        "| true period (s) | records | rms error (%) | max error (%) | FFT bin (%) | "
        "rms(error / reported u) | max lifter-order error |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in precision(quick)]
    called, n, med = false_alarms(quick)
    lines += [
        "",
        f"White noise (30 s): {called} of {n} records called periodic; median "
        f"confidence {med:.2f}.",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    return text


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer records and repeats")
    main(quick=ap.parse_args().quick)
