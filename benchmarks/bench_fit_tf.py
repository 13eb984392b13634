"""Benchmark of ``fit-tf``: wall time of a full hammer test, and error against wall time
for the regularisation choices at 50, 30 and 20 dB SNR.

The hammer tests come from the shell model (:mod:`millacoustic.lab.shellmodel`): 24 angles
x 5 hits x 0.5 s at 25.6 kHz, soft tip. Error: relative L2 error of the frequency
response inside the valid band (:func:`millacoustic.tf.quality.band_error`), max and
mean over the angles; "above 2 x band" is the largest ``|H|`` above twice the band's
upper edge relative to the largest true ``|H|`` (a bank that blows up shows it here).

Second section, the bank between hammer positions: the paper mill's sound (a short 3D
DEM run, Hertz pulses from its events) synthesised through banks fitted from hammer tests
on grids of 30, 15, 10 and 5 degrees (the half circle, mirrored) with each interpolation
(nearest, linear, modal), on both example shells, against the true response.

Run: ``python -m benchmarks.bench_fit_tf [--quick]`` (``--timing``: the first section alone).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.signal

from millacoustic import schema
from millacoustic.config import load_config
from millacoustic.lab.shellmodel import (
    EXAMPLE_SHELLS,
    EXAMPLE_TIPS,
    ShellModel,
    simulate_hammer_test,
)
from millacoustic.tf.modal_loo import overall
from millacoustic.tf.quality import band_error
from millacoustic.tf.stage import fit_bank, modal_data

ROOT = Path(__file__).resolve().parents[1]

FS = 25600.0
N = 12800
TARGET_S = 2.0


def _case(snr_db: float, seed: int):
    model = ShellModel()
    phi = np.arange(0.0, 360.0, 15.0)
    data = simulate_hammer_test(model, phi, 5, snr_db=snr_db, rng=np.random.default_rng(seed))
    return data, model.impulse_response(phi, FS, N)


def _timed(data, **kw):
    t, c = time.perf_counter(), time.process_time()
    fit = fit_bank(data, **kw)
    return fit, time.perf_counter() - t, time.process_time() - c


def timing_section(quick: bool = False) -> list[str]:
    """The ``## fit-tf`` section: time of a full hammer test (wall and process CPU: on a
    shared machine only the CPU time means anything), and error against time for the
    regularisation choices (``python -m benchmarks.bench_fit_tf --timing`` runs it alone)."""
    repeats = 1 if quick else 3
    data, h = _case(40.0, 0)
    fit_bank(data)  # warm the FFT plans
    runs = [_timed(data)[1:] for _ in range(repeats)]
    wall, cpu = min(r[0] for r in runs), min(r[1] for r in runs)
    lines = [
        "## fit-tf",
        "",
        "24 angles x 5 hits x 0.5 s at 25.6 kHz (shell model, soft tip, 40 dB), "
        f"regularisation auto; target < {TARGET_S:g} s.",
        "",
        f"| case | wall time (s, best of {repeats}) | CPU time (s, best of {repeats}) "
        "| target met |",
        "|---|---|---|---|",
        f"| 24 x 5 x 0.5 s | {wall:.3f} | {cpu:.3f} | {'yes' if cpu < TARGET_S else 'NO'} |",
        "",
        "Error inside the valid band against wall time:",
        "",
        "| SNR (dB) | regularisation | band (Hz) | IR length (s) | max error | mean error "
        "| max abs H above 2 x band / max abs H_true | wall time (s) | CPU time (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    snrs = (50.0, 20.0) if quick else (50.0, 30.0, 20.0)
    for snr in snrs:
        data, h = _case(snr, 1)
        Ht = np.abs(np.fft.rfft(h, 2 * N, axis=1)).max()
        f = np.fft.rfftfreq(2 * N, 1 / FS)
        for reg in ("none", "fixed", "auto"):
            fit, dt, dc = _timed(data, regularisation=reg)
            e = band_error(fit.ir, h, FS, fit.band_hz, n_fft=2 * N)
            Hb = np.abs(np.fft.rfft(fit.ir, 2 * N, axis=1))[:, f > 2 * fit.band_hz[1]].max()
            lines.append(
                f"| {snr:g} | {reg} | {fit.band_hz[0]:.0f}-{fit.band_hz[1]:.0f} | "
                f"{fit.ir.shape[1] / FS:.3f} | {100 * e.max():.2f} % | {100 * e.mean():.2f} % | "
                f"{Hb / Ht:.3g} | {dt:.3f} | {dc:.3f} |"
            )
    return lines


def main(quick: bool = False) -> str:
    """Run the benchmark, print and return its markdown tables."""
    lines = timing_section(quick)
    md = "\n".join(lines) + "\n"
    with tempfile.TemporaryDirectory() as tmp:
        md += "\n" + between_positions(quick, Path(tmp))
    from .bench_bank_family import main as family_main  # issue 24: a family of shells

    md += "\n" + family_main(quick)
    if not quick:  # about 8 min: the full run only
        from .between_ratio import spread_section

        md += "\n" + spread_section()
    print(md)
    return md


# ------------------------------------------------------ the bank between hammer positions
IR_LENGTH_S = {"damped": 0.25, "light": 0.5}


def _band(x: np.ndarray, band_hz, fs: float) -> np.ndarray:
    sos = scipy.signal.butter(
        6, [max(band_hz[0], 20.0), min(band_hz[1], 0.45 * fs)], "bandpass", fs=fs, output="sos"
    )
    return scipy.signal.sosfiltfilt(sos, x, axis=-1)


def _envelope(p: np.ndarray, frame_s: float = 0.05) -> np.ndarray:
    """Mean power A^2 in frames of ``frame_s`` (what the comparison analyses)."""
    n = int(frame_s * FS)
    m = p.size // n
    return np.mean(p[: m * n].reshape(m, n) ** 2, axis=1)


def _write(path, ir, phi, band, model=None, **attrs):
    q = {k: np.zeros(len(phi)) for k in schema.QUALITY_FIELDS}
    schema.write_bank(path, ir, phi, band, FS, quality=q, force=True, model=model, attrs=attrs)
    return path


def _pressure(sim, bank, tmp, interp):
    from millacoustic.synthesis.stage import synth

    out = tmp / "signal.h5"
    t0 = time.perf_counter()
    synth(sim, bank, out, pulse="hertz", quasi_static="remove", force=True, interp=interp)
    wall = time.perf_counter() - t0
    return schema.read_signal(out).pressure_pa[0].astype(np.float64), wall


#: angular step of the reference bank, degrees: the true response on this grid, linear
#: between (the synthesis takes the load at its exact angles, so the reference is evaluated
#: between its angles too; its own error against a grid twice as fine: waveform 0.1 %,
#: envelope 0.2-0.4 %, where a 2.5 deg grid had 1.3-2.2 % and 3.3-8.1 %)
REF_STEP_DEG = 0.3125


def between_positions(
    quick: bool, tmp: Path, steps=None, dur: float | None = None, ref_step: float = REF_STEP_DEG
) -> str:
    from millacoustic.dem.stage import simulate

    dur = dur or (4.0 if quick else 8.0)
    cfg = load_config(
        ROOT / "configs" / "hosseini2011.yaml",
        [
            "output.snapshot_rate_hz=0",
            "simulation.dimensions=3",
            "simulation.dt_s=1e-4",
            "simulation.settle_s=2",
            f"simulation.duration_s={dur}",
        ],
    )
    sim = tmp / "sim.h5"
    simulate(cfg, sim, progress=False)
    steps = steps or ((30.0, 15.0) if quick else (30.0, 15.0, 10.0, 5.0))
    rows = []
    summary = {}
    for shell, model in EXAMPLE_SHELLS.items():
        n_ref = int(IR_LENGTH_S[shell] * FS)
        phi_ref = np.arange(0.0, 360.0, ref_step)
        ref_bank = _write(
            tmp / f"true_{shell}.h5",
            model.impulse_response(phi_ref, FS, n_ref),
            phi_ref,
            [20.0, model.lowpass_hz],
        )
        ref, _ = _pressure(sim, ref_bank, tmp, "linear")
        rng = np.random.default_rng(11)
        for step in steps:
            phis = np.arange(0.0, 180.0 + 1e-9, step)
            data = simulate_hammer_test(model, phis, 5, tip=EXAMPLE_TIPS[shell], rng=rng)
            t0 = time.perf_counter()
            fit = fit_bank(data)
            t_fit = time.perf_counter() - t0
            bank = _write(tmp / "bank.h5", fit.ir, fit.phi_deg, fit.band_hz, modal_data(fit.model))
            b = _band(ref, fit.band_hz, FS)
            eb = _envelope(b)
            loo = overall(fit.quality["loo_angle_error"])
            for interp in ("nearest", "linear", "modal"):
                p, t_syn = _pressure(sim, bank, tmp, interp)
                a = _band(p, fit.band_hz, FS)
                err = np.linalg.norm(a - b) / np.linalg.norm(b)
                ea = _envelope(a)
                env = np.linalg.norm(ea - eb) / np.linalg.norm(eb - eb.mean())
                summary[(shell, step, interp)] = (err, env)
                rows.append(
                    f"| {shell} | {step:g} ({phis.size} + symmetry) | {interp} | "
                    f"{fit.band_hz[0]:.0f}-{fit.band_hz[1]:.0f} | {100 * err:.1f} | "
                    f"{100 * env:.1f} | "
                    + (f"{100 * loo:.1f}" if interp == "modal" else "")
                    + f" | {t_fit:.2f} | {t_syn:.2f} |"
                )
    met = [
        f"{shell}: waveform {100 * summary[(shell, 15.0, 'modal')][0]:.1f} %, envelope "
        f"{100 * summary[(shell, 15.0, 'modal')][1]:.1f} %"
        for shell in EXAMPLE_SHELLS
        if (shell, 15.0, "modal") in summary
    ]
    ok = all(
        summary[(sh, 15.0, "modal")][0] <= 0.10 and summary[(sh, 15.0, "modal")][1] <= 0.05
        for sh in EXAMPLE_SHELLS
        if (sh, 15.0, "modal") in summary
    )
    return "\n".join(
        [
            "### The bank between hammer positions (signal error against the true response)",
            "",
            f"{dur:g} s of the 3D paper mill (Hertz pulses, 72 bins), microphone at 7.5 deg; "
            "hammer tests of the example shells (damped: 10 % modal damping, soft tip; light: "
            "2 %, medium tip) on the half circle at each step, mirrored, 5 hits per position "
            f"at 40 dB SNR; reference: the true response every {ref_step:g} deg (the load at its "
            "exact angles, linear between the reference's). Waveform error: "
            "relative L2 of the pressure inside the bank's band; envelope error: relative L2 "
            "of the 50 ms power envelope A^2 about its mean (what compare analyses); "
            "held-out angle: the bank's leave-one-angle-out error (RMS over angles).",
            "",
            "| shell | grid [deg] (positions) | interp | band [Hz] | waveform error % | "
            "envelope error % | held-out angle error % | fit wall [s] | synth wall [s] |",
            "|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            "Targets at the 15 deg grid (waveform <= 10 %, envelope <= 5 %) with the modal "
            f"bank: {'met' if ok else 'NOT met'} ({'; '.join(met)}).",
            "",
        ]
    )


if __name__ == "__main__":
    if "--timing" in sys.argv[1:]:
        print("\n".join(timing_section(quick="--quick" in sys.argv[1:])))
    else:
        main(quick="--quick" in sys.argv[1:])
