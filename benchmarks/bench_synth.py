"""Speed, memory and error of ``millac synth`` (run: ``python -m benchmarks.bench_synth``).

1. Speed: 30 s at 25.6 kHz, 72 bins, 24 bank angles, one microphone; the load field at
   25.6 kHz and at the DEM's 2560 Hz (resampled); with the quasi-static high-pass; against
   the direct double sum of ``tests/naive_synth.py`` (timed on a short piece and scaled
   linearly in the number of samples, as its cost is).
2. Memory: ``synth`` on sim.h5 files of 30 s and 10 minutes (1 minute with ``quick``):
   peak traced memory (``tracemalloc``: numpy and Python allocations) stays flat.
3. Error against the angular resolution of the load field (18, 36, 72, 144 bins) for
   collisions at random angles, against Eq. 17 at their exact angles.
4. Error of the pulse models (impulse, 6 ms soft DEM contacts) against Hertz pulses of
   the same impulses, in the bank's band.
"""

from __future__ import annotations

import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import h5py
import numpy as np
import scipy.signal

from millacoustic import schema
from millacoustic.synth import synth
from millacoustic.synthesis.engine import bank_kernels, run_to_array, synthesize
from millacoustic.synthesis.project import bank_weights, projector
from millacoustic.synthesis.pulses import (
    Collisions,
    PulseSource,
    effective_modulus_pa,
    hertz_contact_time_s,
    nearest_bin,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from naive_synth import naive_synth  # noqa: E402

FS = 25600.0
FS_DEM = 2560.0
N_BINS = 72
N_ANGLES = 24
IR_S = 0.1  # impulse-response length, s
BAND = (20.0, 10000.0)


def shell_bank(rng: np.random.Generator, n_angles: int = N_ANGLES, fs: float = FS) -> tuple:
    """A bank that varies smoothly with phi: shell modes, a travel delay and attenuation.

    Returns ``(ir (n_angles, n_taps), phi_deg)``.
    """
    phi = np.arange(n_angles) * 360.0 / n_angles
    t = np.arange(int(IR_S * fs)) / fs
    dist = np.minimum(phi, 360.0 - phi) / 180.0  # 0 at the microphone, 1 opposite
    freqs = np.array([450.0, 1300.0, 2700.0, 5200.0])
    amps = rng.uniform(0.5, 1.0, freqs.size)
    ir = np.zeros((n_angles, t.size))
    for a in range(n_angles):
        d = 2.4e-3 * dist[a]  # flexural waves around the shell
        tt = np.clip(t - d, 0.0, None)
        modes = amps * np.sin(2 * np.pi * freqs * tt[:, None] + dist[a] * np.arange(4))
        ir[a] = (t >= d) * np.exp(-tt / 0.02) * modes.sum(axis=1) / (1.0 + 2.0 * dist[a])
    return ir, phi


def _best(f, repeat: int = 2) -> tuple[float, float]:
    """Best wall and CPU (all threads of this process) times of ``repeat`` calls, s."""
    wall = cpu = np.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        f()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def bench_speed(rng, quick: bool) -> list[str]:
    dur = 30.0
    rep = 1 if quick else 2
    ir, phi = shell_bank(rng)
    bins = np.arange(N_BINS) * 5.0 + 2.5
    load_hi = rng.standard_normal((int(dur * FS), N_BINS)).astype(np.float32)
    load_dem = rng.standard_normal((int(dur * FS_DEM), N_BINS)).astype(np.float32)
    rows = ["| case | wall (s) | CPU (s) |", "|---|---|---|"]
    cases = [
        (
            "30 s, load at 25.6 kHz, 72 bins, 24 angles, 1 mic",
            lambda: synthesize(load_hi, bins, FS, ir, phi, FS, 7.5),
        ),
        (
            "same, load at 2560 Hz resampled x10",
            lambda: synthesize(load_dem, bins, FS_DEM, ir, phi, FS, 7.5),
        ),
        (
            f"same, with the quasi-static high-pass at {BAND[0]:g} Hz",
            lambda: synthesize(load_dem, bins, FS_DEM, ir, phi, FS, 7.5, highpass_hz=BAND[0]),
        ),
        (
            "same, 4 microphones",
            lambda: synthesize(load_dem, bins, FS_DEM, ir, phi, FS, [0.0, 90.0, 180.0, 270.0]),
        ),
    ]
    times = []
    for name, f in cases:
        times.append(_best(f, rep))
        rows.append(f"| {name} | {times[-1][0]:.2f} | {times[-1][1]:.2f} |")
    short = 0.05 if quick else 0.2
    n_short = int(short * FS)
    w, c = _best(
        lambda: naive_synth(load_hi[:n_short].astype(np.float64), bins, ir, phi, FS, [7.5]), 1
    )
    w, c = w * dur / short, c * dur / short
    rows.append(
        f"| direct double sum (tests/naive_synth.py), {short:g} s timed, scaled to "
        f"30 s | {w:.0f} | {c:.0f} |"
    )
    rows.append(
        f"| **speed-up of the block-wise synthesis (first case)** | "
        f"**{w / times[0][0]:.0f}x** | **{c / times[0][1]:.0f}x** |"
    )
    return rows


def _write_sim(path: Path, dur: float, rng, chunk_s: float = 10.0) -> None:
    """A sparse (compressible) 2560 Hz load field of ``dur`` seconds, written in chunks."""
    n = int(dur * FS_DEM)
    with h5py.File(path, "w") as f:
        f.attrs.update(
            stage="simulate",
            schema=1,
            millac_version="0",
            mill_speed_rpm=24.0,
            lifter_count=12,
            complete=True,
        )
        ds = f.create_dataset(
            "shell/load",
            (n, N_BINS),
            np.float32,
            chunks=(4096, N_BINS),
            compression="gzip",
            shuffle=True,
        )
        ds.attrs.update(sample_rate_hz=FS_DEM, t0_s=5.0)
        f["shell/bin_deg"] = np.arange(N_BINS) * 5.0 + 2.5
        step = int(chunk_s * FS_DEM)
        for a in range(0, n, step):
            b = min(n, a + step)
            x = np.zeros((b - a, N_BINS), np.float32)
            hit = rng.random(x.shape) < 0.01
            x[hit] = rng.uniform(1.0, 20.0, int(hit.sum()))
            ds[a:b] = x


def bench_memory(rng, quick: bool, tmp: Path) -> list[str]:
    ir, phi = shell_bank(rng)
    q = {k: np.zeros(N_ANGLES) for k in schema.QUALITY_FIELDS}
    bank = tmp / "bank.h5"
    schema.write_bank(bank, ir, phi, BAND, FS, quality=q)
    rows = [
        "| signal | wall time (s) | peak traced memory (MiB) | output as one float64 array (MiB) |",
        "|---|---|---|---|",
    ]
    for dur in (30.0, 60.0 if quick else 600.0):
        sim = tmp / f"sim_{dur:g}.h5"
        _write_sim(sim, dur, rng)
        tracemalloc.start()
        t0 = time.perf_counter()
        synth(sim, bank, tmp / f"signal_{dur:g}.h5", force=True)
        wall = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        rows.append(
            f"| {dur:g} s (sim.h5 at 2560 Hz, 72 bins; quasi-static removed) | "
            f"{wall:.1f} | {peak / 2**20:.0f} | {dur * FS * 8 / 2**20:.0f} |"
        )
    return rows


def _exact_and_binned(rng, n_bins_list, dur: float, n_events: int):
    """Signals of collisions at random angles: exact phi, and binned at each resolution."""
    ir, phi = shell_bank(rng)
    n = int(dur * FS)
    t = np.sort(rng.uniform(0.0, dur, n_events))
    theta = rng.uniform(0.0, 360.0, n_events)
    J = rng.uniform(0.01, 0.1, n_events)
    kernels, delay = bank_kernels(ir, FS, BAND[0])
    mic = 7.5

    def run(col: Collisions, n_cols: int, weights: np.ndarray) -> np.ndarray:
        src, project = PulseSource(col, n_cols, FS, 0.0, n), projector(weights)
        return run_to_array(lambda a, b: project(src.block(a, b)), n, 1, kernels, delay)[0]

    # exact: each collision's own weights on the bank angles (one column per collision)
    w_exact = bank_weights(theta, phi, mic)
    exact = run(Collisions(t, np.arange(n_events), J), n_events, w_exact)
    binned = {}
    for nb in n_bins_list:
        bins = (np.arange(nb) + 0.5) * 360.0 / nb
        col = Collisions(t, nearest_bin(theta, bins), J)
        binned[nb] = run(col, nb, bank_weights(bins, phi, mic))
    return exact, binned


def _rel(a: np.ndarray, ref: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - ref) ** 2) / np.mean(ref**2)))


def bench_angular(rng, quick: bool) -> list[str]:
    dur = 2.0 if quick else 10.0
    res = [18, 36, 72, 144]
    t0 = time.perf_counter()
    exact, binned = _exact_and_binned(rng, res, dur, int(400 * dur))
    rows = ["| bins | bin width (deg) | relative RMS error |", "|---|---|---|"]
    for nb in res:
        rows.append(f"| {nb} | {360 / nb:g} | {_rel(binned[nb], exact):.3f} |")
    rows.append(f"| (timing) | | {time.perf_counter() - t0:.1f} s for all |")
    return rows


def bench_pulses(rng, quick: bool) -> list[str]:
    dur = 2.0 if quick else 10.0
    ir, phi = shell_bank(rng)
    n = int(dur * FS)
    n_ev = int(400 * dur)
    t = np.sort(rng.uniform(0.05, dur - 0.05, n_ev))
    b = rng.integers(0, N_BINS, n_ev)
    J = rng.uniform(0.01, 0.1, n_ev)
    v = rng.uniform(0.2, 3.0, n_ev)
    r = 0.0253
    m = 490.0 * 4 / 3 * np.pi * r**3
    tc = hertz_contact_time_s(m, r, v, effective_modulus_pa(12e9, 0.3, 200e9, 0.29))
    bins = np.arange(N_BINS) * 5.0 + 2.5
    project = projector(bank_weights(bins, phi, 7.5))
    kernels, delay = bank_kernels(ir, FS, BAND[0])
    sos = scipy.signal.butter(4, BAND, "bandpass", fs=FS, output="sos")

    def run(contact):
        src = PulseSource(Collisions(t, b, J, contact), N_BINS, FS, 0.0, n)
        out = run_to_array(lambda k0, k1: project(src.block(k0, k1)), n, 1, kernels, delay)[0]
        return scipy.signal.sosfiltfilt(sos, out)

    hertz = run(tc)
    rows = [
        f"| model | relative RMS error vs Hertz pulses ({BAND[0]:g}-{BAND[1]:g} Hz) |",
        "|---|---|",
        f"| hertz (contact {tc.min() * 1e3:.3f}-{tc.max() * 1e3:.3f} ms) | 0 |",
    ]
    rows.append(f"| impulse (Eq. 6) | {_rel(run(None), hertz):.3f} |")
    rows.append(
        f"| soft 6 ms contacts (the DEM's k_n) | {_rel(run(np.full(n_ev, 6e-3)), hertz):.3f} |"
    )
    return rows


def main(quick: bool = False) -> str:
    """Run the synth benchmarks; print and return them as markdown."""
    rng = np.random.default_rng(2011)
    parts = ["## synth", "", "### Speed (CPU: all threads of the process)", ""]
    parts += bench_speed(rng, quick)
    with tempfile.TemporaryDirectory() as tmp:
        parts += ["", "### Bounded memory", ""] + bench_memory(rng, quick, Path(tmp))
    parts += ["", "### Error against the angular resolution of the load field", ""]
    parts += bench_angular(rng, quick)
    parts += ["", "### Error of the pulse models", ""] + bench_pulses(rng, quick)
    md = "\n".join(parts) + "\n"
    print(md)
    return md


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
