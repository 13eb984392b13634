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
5. Exact angles: Eq. 17 through circumferential orders N against binned loads (72, 144,
   360 bins), both against the per-contact sum at exact angles, through the example
   shell's true response; synthesis time of 30 s exact against binned; DEM throughput with
   and without the exact-angle recording (same process, best of 3).
6. The pulse models against each other on one DEM scene (2D paper mill).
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

from millacoustic import bankmodels, schema
from millacoustic.bankmodels.base import BankModel
from millacoustic.lab.shellmodel import ShellModel
from millacoustic.synthesis.blocks import (
    bank_kernels,
    run_to_array,
    synthesize,
    synthesize_exact,
)
from millacoustic.synthesis.orders import bank_orders, order_vectors, order_weights
from millacoustic.synthesis.project import bank_weights, projector
from millacoustic.synthesis.pulses import (
    Collisions,
    PulseSource,
    effective_modulus_pa,
    hertz_contact_time_s,
    nearest_bin,
)
from millacoustic.synthesis.stage import synth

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


class TrueShell(BankModel):
    """The example shell's true response at any angle (:class:`ShellModel`)."""

    def __init__(self, fs: float = FS, n_taps: int = int(IR_S * FS), **kw):
        self.shell = ShellModel(**kw)
        self.sample_rate_hz, self.n_taps = fs, n_taps
        self.band_hz = np.array([20.0, self.shell.lowpass_hz])

    @classmethod
    def from_bank(cls, bank):  # pragma: no cover
        raise NotImplementedError

    def response(self, phi_deg):
        return self.shell.impulse_response(phi_deg, self.sample_rate_hz, self.n_taps)


def true_bank_file(path: Path) -> Path:
    """A bank file of the example shell's true response (50 ms) at 24 angles, 15 degrees
    apart, 20 Hz - 7 kHz, at :data:`FS`."""
    phi = np.arange(24) * 15.0
    q = {k: np.zeros(phi.size) for k in schema.QUALITY_FIELDS}
    ir = TrueShell(n_taps=int(0.05 * FS)).response(phi)
    schema.write_bank(path, ir, phi, (20.0, 7000.0), FS, quality=q, force=True)
    return path


def bench_exact_angles(rng, quick: bool) -> list[str]:
    """Orders and bins against the per-contact sum, for impulses and for 6 ms pulses."""
    dur = 1.0 if quick else 2.0
    n = int(dur * FS)
    n_ev = int(400 * dur)
    t = np.sort(rng.uniform(0.0, dur - IR_S, n_ev))
    theta = rng.uniform(0.0, 360.0, n_ev)
    J = rng.uniform(0.01, 0.1, n_ev)
    model = TrueShell()
    mic = 7.5
    kernels0 = model.response(theta - mic)  # each contact's own response: the reference
    rows = ["| angles | impulses: relative RMS error | 6 ms pulses (DEM-like) | wall (s) |"]
    rows.append("|---|---|---|---|")
    res = {}
    for pulse_s in (None, 6e-3):
        contact = None if pulse_s is None else np.full(n_ev, pulse_s)
        col = Collisions(t, np.arange(n_ev), J, contact)
        # reference: each contact's pulse through its own response, at its exact angle
        ref = np.zeros(n + kernels0.shape[1] + 1024)
        half = 0 if pulse_s is None else int(np.ceil(pulse_s * FS)) + 2
        for i in range(n_ev):
            one = Collisions(
                t[i : i + 1],
                np.zeros(1, np.int64),
                J[i : i + 1],
                None if contact is None else contact[i : i + 1],
            )
            k0 = max(0, int(t[i] * FS) - half)
            f_i = PulseSource(one, 1, FS, 0.0, n).block(k0, min(n, k0 + 2 * half + 2))[:, 0]
            y = np.convolve(f_i, kernels0[i] / FS)
            ref[k0 : k0 + y.size] += y
        ref = ref[:n]
        for nb in (72, 144, 360):
            bins = (np.arange(nb) + 0.5) * 360.0 / nb
            t0 = time.perf_counter()
            c = Collisions(t, nearest_bin(theta, bins), J, contact)
            s2 = PulseSource(c, nb, FS, 0.0, n)
            kb = model.response(bins - mic) / FS  # the true response at each bin centre
            out = run_to_array(lambda a, b, s=s2: s.block(a, b).T, n, 1, kb, 0)[0]
            res[(f"{nb} bins ({360 / nb:g} deg)", pulse_s)] = (
                _rel(out, ref),
                time.perf_counter() - t0,
            )
        for n_max in (12, 24, 36, 48, 72):
            t0 = time.perf_counter()
            ir, left = bank_orders(model, n_max)
            s3 = PulseSource(col, 2 * (n_max + 1), FS, 0.0, n, weights=order_vectors(theta, n_max))
            proj = projector(order_weights(n_max, mic))
            out = run_to_array(lambda a, b, p=proj, s=s3: p(s.block(a, b)), n, 1, ir / FS, 0)[0]
            res[(f"orders N = {n_max} (left out of h: {left:.1e})", pulse_s)] = (
                _rel(out, ref),
                time.perf_counter() - t0,
            )
    names = list(dict.fromkeys(k for k, _ in res))
    for name in names:
        e0, w0 = res[(name, None)]
        e1, _ = res[(name, 6e-3)]
        rows.append(f"| {name} | {e0:.2e} | {e1:.2e} | {w0:.2f} |")
    return rows


def bench_exact_speed(rng, quick: bool) -> list[str]:
    """30 s of load at 2560 Hz: binned (72 bins, 24 angles) against exact (N = 36)."""
    dur = 30.0
    rep = 1 if quick else 3
    ir, phi = shell_bank(rng)
    model = bankmodels.LinearModel(ir, phi, FS, BAND)
    bins = np.arange(N_BINS) * 5.0 + 2.5
    n = int(dur * FS_DEM)
    load = rng.standard_normal((n, N_BINS)).astype(np.float32)
    orders = rng.standard_normal((n, 2, 37)).astype(np.float32)
    rows = ["| 30 s, load at 2560 Hz, 1 mic, 25.6 kHz out | wall (s) | CPU (s) |", "|---|---|---|"]
    for name, f in (
        (
            "binned: 72 bins -> 24 bank angles",
            lambda: synthesize(load, bins, FS_DEM, ir, phi, FS, 7.5),
        ),
        ("exact: orders N = 36 (73 kernels)", lambda: synthesize_exact(orders, FS_DEM, model, 7.5)),
        (
            f"exact, with the quasi-static high-pass at {2 * 4.8:g} Hz",
            lambda: synthesize_exact(orders, FS_DEM, model, 7.5, highpass_hz=9.6),
        ),
    ):
        w, c = _best(f, rep)
        rows.append(f"| {name} | {w:.2f} | {c:.2f} |")
    return rows


def bench_dem_recording(quick: bool) -> list[str]:
    """Throughput of the DEM's recording with and without the exact-angle channels."""
    from millacoustic.config import load_config
    from millacoustic.dem.engine import Engine
    from millacoustic.dem.scene import build

    paper = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
    engines = {}
    for name, orders in (
        ("binned load only (shell_orders 0)", 0),
        ("with exact angles (N = 36)", "auto"),
    ):
        cfg = load_config(
            paper,
            ["simulation.dimensions=3", "simulation.dt_s=0.0001", f"output.shell_orders={orders}"],
        )
        st = build(cfg, np.random.default_rng(0))
        eng = Engine(st.scene, st.pos, st.vel, threads=1)
        eng.step(2000 if quick else 10000)
        engines[name] = eng
    n = 500 if quick else 2500
    rows_ = np.floor(np.arange(1, n + 1) * 1e-4 * 2560 + 1e-7).astype(np.int64)
    rows_ -= rows_[0]
    best = {k: np.inf for k in engines}
    for _ in range(3):  # alternate, so that both see the same load of the machine
        for name, eng in engines.items():
            c0 = time.process_time()
            eng.record(rows_, int(rows_[-1]) + 1, {})
            best[name] = min(best[name], time.process_time() - c0)
    n_b = next(iter(engines.values())).scene.n
    base = n * n_b / best[next(iter(engines))]
    rows = ["| 3D paper mill, recording | particle-steps per CPU s | change |", "|---|---|---|"]
    for name, b in best.items():
        ps = n * n_b / b
        rows.append(f"| {name} | {ps:.3g} | {100 * (ps / base - 1):+.1f} % |")
    return rows


def bench_pulse_scene(quick: bool, tmp: Path) -> list[str]:
    """The pulse models on one scene: a 2D paper-mill run through the true shell response."""
    from millacoustic.config import load_config
    from millacoustic.dem.stage import simulate

    paper = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
    dur = 1.0 if quick else 3.0
    cfg = load_config(
        paper,
        ["simulation.settle_s=1.5", f"simulation.duration_s={dur}", "output.snapshot_rate_hz=0"],
    )
    sim = tmp / "scene.h5"
    simulate(cfg, sim, progress=False, force=True)
    bank = true_bank_file(tmp / "true_bank.h5")
    sig, wall, summ = {}, {}, {}
    for pulse in ("load", "impulse", "hertz"):
        for angles in ("exact", "binned"):
            out = tmp / f"{pulse}_{angles}.h5"
            t0 = time.perf_counter()
            summ[pulse, angles] = synth(
                sim, bank, out, pulse=pulse, angles=angles, quasi_static="remove", force=True
            )
            wall[pulse, angles] = time.perf_counter() - t0
            sig[pulse, angles] = schema.read_signal(out).pressure_pa[0].astype(np.float64)
    bands = {
        "20-60 Hz": (20.0, 60.0),
        "20-200 Hz": (20.0, 200.0),
        "200 Hz-7 kHz": (200.0, 7000.0),
    }
    filt = {k: scipy.signal.butter(4, b, "bandpass", fs=FS, output="sos") for k, b in bands.items()}
    rows = [
        "| pulse model | angles | RMS 20-200 Hz (Pa) | RMS 200 Hz-7 kHz (Pa) | "
        "difference to exact `load`, 20-60 Hz | same, 20-200 Hz | lag to exact `load`, "
        "5-60 Hz (samples) | wall (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    ref = {k: scipy.signal.sosfiltfilt(f, sig["load", "exact"]) for k, f in filt.items()}
    sos_lo = scipy.signal.butter(4, (5.0, 60.0), "bandpass", fs=FS, output="sos")
    lo_ref = scipy.signal.sosfiltfilt(sos_lo, sig["load", "exact"])
    for (pulse, angles), x in sig.items():
        y = {k: scipy.signal.sosfiltfilt(f, x) for k, f in filt.items()}
        lo = scipy.signal.sosfiltfilt(sos_lo, x)
        xc = scipy.signal.correlate(lo, lo_ref, mode="full")
        lags = scipy.signal.correlation_lags(lo.size, lo_ref.size, mode="full")
        i = int(np.argmax(xc))
        y0, y1, y2 = xc[i - 1 : i + 2]
        lag = lags[i] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
        r = {k: float(np.sqrt(np.mean(v**2))) for k, v in y.items()}
        rows.append(
            f"| {pulse} | {angles} | {r['20-200 Hz']:.3g} | {r['200 Hz-7 kHz']:.3g} | "
            f"{_rel(y['20-60 Hz'], ref['20-60 Hz']):.3f} | "
            f"{_rel(y['20-200 Hz'], ref['20-200 Hz']):.3f} | {lag:+.2f} | "
            f"{wall[pulse, angles]:.2f} |"
        )
    s = summ["impulse", "exact"]
    rows += [
        "",
        f"Scene: 2D paper mill, {dur:g} s after 1.5 s settling; bank: the example shell's "
        "true response at 24 angles (linear); `--quasi-static remove` (cut-off "
        f"{summ['load', 'exact']['quasi_static']}). Collisions carry "
        f"{100 * s['collision_impulse_share']:.0f} % of the events' impulse; left out (no "
        f"bank of their own): lifter faces {100 * s['impulse_share_lifter_face']:.1f} %, end "
        f"walls {100 * s['impulse_share_end_wall']:.1f} % of the impulse on the walls.",
    ]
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
    parts += ["", "### Exact angles against bins (per-contact sum through the true shell)", ""]
    parts += bench_exact_angles(rng, quick)
    parts += ["", "### Synthesis time, exact against binned", ""] + bench_exact_speed(rng, quick)
    parts += ["", "### DEM throughput with the exact-angle recording", ""]
    parts += bench_dem_recording(quick)
    with tempfile.TemporaryDirectory() as tmp:
        parts += ["", "### The pulse models on one scene", ""]
        parts += bench_pulse_scene(quick, Path(tmp))
    md = "\n".join(parts) + "\n"
    print(md)
    return md


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])
