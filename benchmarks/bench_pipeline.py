"""Pipeline-level speed against error: bank angular resolution and DEM dimension.

1. Bank angular resolution. The paper mill's load field (a short 3D DEM run, Hertz pulses
   from its events) is synthesised with the shell model's true response on a 2.5 degree
   grid (the reference) and with banks fitted from simulated hammer tests: 24 measured
   positions (every 15 degrees), 12 positions on one half (0-165 degrees) mirrored by
   G(phi) = G(360 - phi), 19 positions on one half every 10 degrees (the example test), 8
   and 6 positions; each with linear interpolation in phi (the contract's default) and
   with the nearest angle. Error: relative L2 of the pressure inside the bank's band.
2. DEM dimension. The paper's mill in 2D (slice scaled to the length) and in 3D: mean power
   after settling, the period of the synthesised sound and its uncertainty (what the
   comparison with a recording can resolve), throughput and wall time.

Run: ``python -m benchmarks.bench_pipeline [--quick]`` (or through ``make bench``).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.bench_fit_tf import REF_STEP_DEG, _band, _envelope
from millacoustic import schema
from millacoustic.analysis.analyse import analyse
from millacoustic.config import load_config
from millacoustic.dem.stage import simulate
from millacoustic.lab.experiment import VirtualExperiment, true_bank
from millacoustic.lab.shellmodel import ShellModel, simulate_hammer_test
from millacoustic.synthesis.stage import synth
from millacoustic.tf.stage import fit_bank

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "hosseini2011.yaml"
FS = 25600.0


def _sim(tmp: Path, name: str, *overrides: str) -> tuple[Path, dict]:
    cfg = load_config(PAPER, ["output.snapshot_rate_hz=0", *overrides])
    path = tmp / f"{name}.h5"
    s = simulate(cfg, path, progress=False, threads=1)
    return path, s


def _pressure(sim: Path, bank: Path, tmp: Path, **kw) -> tuple[np.ndarray, float]:
    out = tmp / "signal.h5"
    t0 = time.perf_counter()
    synth(sim, bank, out, pulse="hertz", quasi_static="remove", force=True, **kw)
    wall = time.perf_counter() - t0
    return schema.read_signal(out).pressure_pa[0].astype(np.float64), wall


def bank_resolution(quick: bool, tmp: Path) -> str:
    dur = 4.0 if quick else 10.0
    sim, _ = _sim(
        tmp,
        "sim3d",
        "simulation.dimensions=3",
        "simulation.dt_s=1e-4",
        "simulation.settle_s=2",
        f"simulation.duration_s={dur}",
    )
    ref_bank = true_bank(tmp / "true.h5", VirtualExperiment(bank_step_deg=REF_STEP_DEG))
    ref, _ = _pressure(sim, ref_bank, tmp)
    model = ShellModel()
    cases = [
        ("24 measured (15 deg)", np.arange(0, 360, 15.0)),
        ("12 on 0-165 deg + symmetry", np.arange(0, 180, 15.0)),
        ("19 on 0-180 deg (10 deg) + symmetry", np.arange(0, 181, 10.0)),
        ("8 measured (45 deg)", np.arange(0, 360, 45.0)),
        ("6 on 0-150 deg + symmetry", np.arange(0, 180, 30.0)),
    ]
    rng = np.random.default_rng(7)
    rows = []
    for name, phis in cases:
        data = simulate_hammer_test(model, phis, 5, sample_rate_hz=FS, rng=rng)
        t0 = time.perf_counter()
        fit = fit_bank(data)
        t_fit = time.perf_counter() - t0
        q = {k: fit.quality[k] for k in schema.QUALITY_FIELDS}
        bank = tmp / "bank.h5"
        schema.write_bank(bank, fit.ir, fit.phi_deg, fit.band_hz, FS, quality=q, force=True)
        for interp in ("linear", "nearest"):
            p, t_syn = _pressure(sim, bank, tmp, interp=interp)
            a, b = _band(p, fit.band_hz, FS), _band(ref, fit.band_hz, FS)
            err = np.linalg.norm(a - b) / np.linalg.norm(b)
            ea, eb = _envelope(a), _envelope(b)
            env_err = np.linalg.norm(ea - eb) / np.linalg.norm(eb - eb.mean())
            rows.append(
                f"| {name} | {interp} | {fit.phi_deg.size} | {fit.band_hz[0]:.0f}-"
                f"{fit.band_hz[1]:.0f} | {100 * err:.1f} | {100 * env_err:.1f} | {t_fit:.2f} | "
                f"{t_syn:.2f} |"
            )
    return "\n".join(
        [
            "### Bank angular resolution (signal error against the true response)",
            "",
            f"{dur:g} s of the 3D paper mill (Hertz pulses), microphone at 7.5 deg, 5 hits per "
            f"position at 40 dB SNR; reference: the true response every {REF_STEP_DEG:g} deg (the "
            "load at its exact angles, linear between the reference's); error = "
            "relative L2 of the pressure inside the bank's band (the waveform); envelope "
            "error = relative L2 of the 50 ms power envelope A^2 about its mean (what compare "
            "analyses).",
            "",
            "| hammer positions | interp | bank angles | band [Hz] | signal error % | "
            "envelope error % | fit wall [s] | synth wall [s] |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )


def dem_dimension(quick: bool, tmp: Path) -> str:
    dur, settle = (8.0, 2.0) if quick else (30.0, 5.0)
    bank = true_bank(tmp / "true5.h5", VirtualExperiment())
    rows = []
    res = {}
    for dims, dt in ((3, "1e-4"), (2, "1e-4"), (2, "auto")):
        t0 = time.perf_counter()
        sim, s = _sim(
            tmp,
            f"sim{dims}{dt}",
            f"simulation.dimensions={dims}",
            f"simulation.dt_s={dt}",
            f"simulation.settle_s={settle}",
            f"simulation.duration_s={dur}",
        )
        wall = time.perf_counter() - t0
        p, _ = _pressure(sim, bank, tmp)
        a = analyse(p, FS, mill_speed_rpm=24.0, lifter_count=12).summary()
        res[(dims, dt)] = (s, wall, a)
    p3 = res[(3, "1e-4")][0]["mean_power_w"]
    for (dims, _dt), (s, wall, a) in res.items():
        per, unc = a.get("period_s"), a.get("period_uncertainty_s")
        per_err = abs(per - 2.5) / 2.5 if per else float("nan")
        rows.append(
            f"| {dims}D | {s['balls']} | {s['dt_s']:.3g} | {s['mean_power_w']:.1f} | "
            f"{100 * abs(s['mean_power_w'] - p3) / p3:.1f} | "
            f"{per if per else float('nan'):.4f} | {100 * per_err:.3f} | "
            f"{100 * (unc or float('nan')) / 2.5:.3f} | {s['particle_steps_per_s']:.3g} | {wall:.1f} |"
        )
    return "\n".join(
        [
            "### DEM dimension: 2D slice against 3D",
            "",
            f"The paper's mill, {settle:g} s settling + {dur:g} s recorded; sound synthesised "
            "with the true response (Hertz pulses); rotation period 2.5 s. Power error relative "
            "to 3D.",
            "",
            "| model | balls | dt [s] | power [W] | power error % | period [s] | period error % | "
            "period uncertainty % | particle-steps/s | wall [s] |",
            "|---|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )


def main(quick: bool = False) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        md = "\n".join(
            ["## Pipeline", "", bank_resolution(quick, Path(tmp)), dem_dimension(quick, Path(tmp))]
        )
    print(md)
    return md


if __name__ == "__main__":
    import sys

    main(quick="--quick" in sys.argv)
