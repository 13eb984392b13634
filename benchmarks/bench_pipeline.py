"""Pipeline-level speed against error: bank angular resolution and DEM dimension.

1. Bank angular resolution. A load field from a short 2D DEM run of the paper's mill is
   synthesised with the shell model's true response (the reference) and with banks fitted
   from simulated hammer tests: 24 measured positions (every 15 degrees), 12 positions on
   one half (0-165 degrees) mirrored by G(phi) = G(360 - phi), 8 and 6 positions. Error:
   relative L2 of the synthesised pressure inside the bank's band, against the reference.
2. DEM dimension. The paper's mill in 2D (slice scaled to the length) and in 3D: mean power
   (contact torque) after settling, throughput and wall time; error of the power relative
   to the 3D run.

Run: ``python -m benchmarks.bench_pipeline`` (or through ``make bench``).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import scipy.signal

from millacoustic.config import load_config
from millacoustic.fit_tf import fit_bank
from millacoustic.shellmodel import ShellModel, simulate_hammer_test
from millacoustic.simulate import run_in_memory
from millacoustic.synthesis.engine import synthesize

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "hosseini2011.yaml"
FS = 25600.0


def _band(x: np.ndarray, band_hz, fs: float) -> np.ndarray:
    sos = scipy.signal.butter(
        6, [max(band_hz[0], 1.0), min(band_hz[1], 0.45 * fs)], "bandpass", fs=fs, output="sos"
    )
    return scipy.signal.sosfiltfilt(sos, x, axis=-1)


def bank_resolution(quick: bool) -> str:
    dur = 4.0 if quick else 10.0
    cfg = load_config(
        PAPER,
        [f"simulation.duration_s={dur}", "simulation.settle_s=2", "output.snapshot_rate_hz=0"],
    )
    summary, arr = run_in_memory(cfg)
    load, fs_load = arr["load"], summary["load_rate_hz"]
    bins = (np.arange(load.shape[1]) + 0.5) * 360.0 / load.shape[1]
    mic = cfg.microphones.theta_deg[0]
    model = ShellModel()
    n_taps = int(0.25 * FS)
    phi_ref = np.arange(0.0, 360.0, 2.5)
    ref = synthesize(
        load,
        bins,
        fs_load,
        model.impulse_response(phi_ref, FS, n_taps),
        phi_ref,
        FS,
        mic,
        highpass_hz=20.0,
    )[0]
    rows = []
    cases = [
        ("24 measured (15 deg)", np.arange(0, 360, 15.0)),
        ("12 on 0-165 deg + symmetry", np.arange(0, 180, 15.0)),
        ("8 measured (45 deg)", np.arange(0, 360, 45.0)),
        ("6 on 0-150 deg + symmetry", np.arange(0, 180, 30.0)),
    ]
    rng = np.random.default_rng(7)
    for name, phis in cases:
        data = simulate_hammer_test(model, phis, 5, sample_rate_hz=FS, rng=rng)
        t0 = time.perf_counter()
        fit = fit_bank(data)
        t_fit = time.perf_counter() - t0
        t0 = time.perf_counter()
        p = synthesize(load, bins, fs_load, fit.ir, fit.phi_deg, FS, mic, highpass_hz=20.0)[0]
        t_syn = time.perf_counter() - t0
        band = fit.band_hz
        a, b = _band(p, band, FS), _band(ref, band, FS)
        err = np.linalg.norm(a - b) / np.linalg.norm(b)
        rows.append(
            f"| {name} | {fit.phi_deg.size} | {band[0]:.0f}-{band[1]:.0f} | "
            f"{100 * err:.2f} | {t_fit:.2f} | {t_syn:.2f} |"
        )
    return "\n".join(
        [
            "### Bank angular resolution (signal error against the true response)",
            "",
            f"{dur:g} s of the 2D paper mill's load field, microphone at {mic} deg, 5 hits per "
            "position at 40 dB SNR; error = relative L2 of the pressure inside the bank's band.",
            "",
            "| hammer positions | bank angles | band [Hz] | signal error % | fit wall [s] | synth wall [s] |",
            "|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )


def dem_dimension(quick: bool) -> str:
    dur, settle = (1.0, 2.0) if quick else (5.0, 3.0)
    rows = []
    res = {}
    for dims in (3, 2):
        cfg = load_config(
            PAPER,
            [
                f"simulation.dimensions={dims}",
                f"simulation.duration_s={dur}",
                f"simulation.settle_s={settle}",
                "output.snapshot_rate_hz=0",
            ],
        )
        t0 = time.perf_counter()
        s, _ = run_in_memory(cfg)
        wall = time.perf_counter() - t0
        res[dims] = (s, wall)
    p3 = res[3][0]["mean_power_w"]
    for dims in (3, 2):
        s, wall = res[dims]
        err = abs(s["mean_power_w"] - p3) / p3
        rows.append(
            f"| {dims}D | {s['balls']} | {s['dt_s']:.3g} | {s['mean_power_w']:.1f} | "
            f"{s['mean_power_arm_w']:.1f} | {100 * err:.2f} | "
            f"{s['particle_steps_per_s']:.3g} | {wall:.1f} |"
        )
    return "\n".join(
        [
            "### DEM dimension: 2D slice against 3D",
            "",
            f"The paper's mill, {settle:g} s settling + {dur:g} s averaged. Power error relative to 3D.",
            "",
            "| model | balls | dt [s] | power (torque) [W] | power (torque arm) [W] | power error % | "
            "particle-steps/s | wall [s] |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )


def main(quick: bool = False) -> str:
    md = "\n".join(["## Pipeline", "", bank_resolution(quick), dem_dimension(quick)])
    print(md)
    return md


if __name__ == "__main__":
    import sys

    main(quick="--quick" in sys.argv)
