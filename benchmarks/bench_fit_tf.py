"""Benchmark of ``fit-tf``: wall time of a full hammer test, and error against wall time
for the regularisation choices at 50, 30 and 20 dB SNR.

The hammer tests come from the shell model (:mod:`millacoustic.shellmodel`): 24 angles
x 5 hits x 0.5 s at 25.6 kHz, soft tip. Error: relative L2 error of the frequency
response inside the valid band (:func:`millacoustic.tf.quality.band_error`), max and
mean over the angles; "above 2 x band" is the largest ``|H|`` above twice the band's
upper edge relative to the largest true ``|H|`` (a bank that blows up shows it here).

Run: ``python -m benchmarks.bench_fit_tf [--quick]``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from millacoustic.fit_tf import fit_bank
from millacoustic.shellmodel import ShellModel, simulate_hammer_test
from millacoustic.tf.quality import band_error

FS = 25600.0
N = 12800
TARGET_S = 2.0


def _case(snr_db: float, seed: int):
    model = ShellModel()
    phi = np.arange(0.0, 360.0, 15.0)
    data = simulate_hammer_test(model, phi, 5, snr_db=snr_db, rng=np.random.default_rng(seed))
    return data, model.impulse_response(phi, FS, N)


def _timed(data, **kw):
    t = time.perf_counter()
    fit = fit_bank(data, **kw)
    return fit, time.perf_counter() - t


def main(quick: bool = False) -> str:
    """Run the benchmark, print and return its markdown tables."""
    repeats = 1 if quick else 3
    data, h = _case(40.0, 0)
    fit_bank(data)  # warm the FFT plans
    times = [_timed(data)[1] for _ in range(repeats)]
    lines = [
        "## fit-tf",
        "",
        "24 angles x 5 hits x 0.5 s at 25.6 kHz (shell model, soft tip, 40 dB), "
        f"regularisation auto; target < {TARGET_S:g} s.",
        "",
        f"| case | wall time (s, best of {repeats}) | target met |",
        "|---|---|---|",
        f"| 24 x 5 x 0.5 s | {min(times):.3f} | {'yes' if min(times) < TARGET_S else 'NO'} |",
        "",
        "Error inside the valid band against wall time:",
        "",
        "| SNR (dB) | regularisation | band (Hz) | IR length (s) | max error | mean error "
        "| max abs H above 2 x band / max abs H_true | wall time (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    snrs = (50.0, 20.0) if quick else (50.0, 30.0, 20.0)
    for snr in snrs:
        data, h = _case(snr, 1)
        Ht = np.abs(np.fft.rfft(h, 2 * N, axis=1)).max()
        f = np.fft.rfftfreq(2 * N, 1 / FS)
        for reg in ("none", "fixed", "auto"):
            fit, dt = _timed(data, regularisation=reg)
            e = band_error(fit.ir, h, FS, fit.band_hz, n_fft=2 * N)
            Hb = np.abs(np.fft.rfft(fit.ir, 2 * N, axis=1))[:, f > 2 * fit.band_hz[1]].max()
            lines.append(
                f"| {snr:g} | {reg} | {fit.band_hz[0]:.0f}-{fit.band_hz[1]:.0f} | "
                f"{fit.ir.shape[1] / FS:.3f} | {100 * e.max():.2f} % | {100 * e.mean():.2f} % | "
                f"{Hb / Ht:.3g} | {dt:.3f} |"
            )
    md = "\n".join(lines) + "\n"
    print(md)
    return md


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
