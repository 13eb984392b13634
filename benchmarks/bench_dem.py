"""DEM speed and speed against error.

1. Throughput of the 3D paper mill (1475 balls, 12 lifters, dt = 1e-4 s): cold start (a
   fresh process with an empty numba cache: import, compilation and the first 0.2 s
   simulated) and warm (after 1 s of settling, 0.5 s of charge motion). Particle-steps per
   second are given per CPU second of this process (single core) and per wall second.
2. dt against error: auto dt x 0.25, 0.5, 1, 2; restitution error of a head-on ball-ball
   collision (worst over five onset phases, clamped law, paper contact parameters); the
   2D paper mill's mean power (2 s settling, 2 s averaged) relative to the smallest dt;
   wall time of that run.
3. (not with ``quick``) the full 3D paper config at dt = 1e-4 s: 5 s settling + 30 s.

Run: ``python -m benchmarks.bench_dem [--quick]``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "hosseini2011.yaml"

_THROUGHPUT = r"""
import json, sys, time
t_import = time.perf_counter()
import numpy as np
from millacoustic.config import load_config
from millacoustic.dem.engine import Engine
from millacoustic.dem.scene import build
cfg = load_config(sys.argv[1], ["simulation.dimensions=3", "simulation.dt_s=0.0001"])
st = build(cfg, np.random.default_rng(0))
eng = Engine(st.scene, st.pos, st.vel, threads=1)
w0, c0 = time.perf_counter(), time.process_time()
eng.step(2000)
cold_wall, cold_cpu = time.perf_counter() - w0, time.process_time() - c0
eng.step(8000)
w0, c0 = time.perf_counter(), time.process_time()
eng.step(5000)
warm_wall, warm_cpu = time.perf_counter() - w0, time.process_time() - c0
n = eng.scene.n
print(json.dumps({"n": n, "import_s": w0 - t_import, "cold_wall": cold_wall,
                  "cold_cpu": cold_cpu, "cold_ps_cpu": 2000 * n / cold_cpu,
                  "warm_ps_cpu": 5000 * n / warm_cpu, "warm_ps_wall": 5000 * n / warm_wall}))
"""


def _subprocess(code: str, *args: str, cache_dir: str | None = None) -> dict:
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run(
        [sys.executable, "-c", code, *args],
        env=env,
        check=True,
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def throughput() -> str:
    with tempfile.TemporaryDirectory() as cache:
        t0 = time.perf_counter()
        cold = _subprocess(_THROUGHPUT, str(PAPER), cache_dir=cache)
        cold_total = time.perf_counter() - t0
        warm = _subprocess(_THROUGHPUT, str(PAPER), cache_dir=cache)  # cache now filled
    rows = [
        f"| cold (empty numba cache) | {cold_total:.1f} | {cold['cold_wall']:.2f} | "
        f"{cold['cold_ps_cpu']:.3g} |",
        f"| cached compile, first 0.2 s | - | {warm['cold_wall']:.2f} | "
        f"{warm['cold_ps_cpu']:.3g} |",
        f"| warm (charge in motion), per CPU s | - | - | {warm['warm_ps_cpu']:.3g} |",
        f"| warm, per wall s | - | - | {warm['warm_ps_wall']:.3g} |",
    ]
    return "\n".join(
        [
            "### DEM throughput: 3D paper mill",
            "",
            f"{warm['n']} balls, 12 lifters, dt = 1e-4 s, one core. Target 1e7 particle-steps/s "
            "(at least 3.5e6).",
            "",
            "| case | process wall [s] | first 2000 steps wall [s] | particle-steps/s |",
            "|---|---|---|---|",
            *rows,
            "",
        ]
    )


def dt_table(quick: bool) -> str:
    from millacoustic.config import load_config
    from millacoustic.dem.analytic import restitution

    sys.path.insert(0, str(ROOT / "tests"))  # the collision harness of the tests
    from dem_probe import M_BALL, head_on_collision

    from millacoustic.dem.stage import run_in_memory
    from millacoustic.dem.timestep import choose_dt, contact_scales

    dt_auto = choose_dt(contact_scales(1e4, 2e4, 0.3, 0.4, M_BALL), "auto", 0.01)
    e0 = restitution(0.3, True)
    settle, dur = (1.0, 1.0) if quick else (2.0, 2.0)
    res = {}
    for f in (0.25, 0.5, 1.0, 2.0):
        dt = f * dt_auto
        err = max(
            abs(head_on_collision("pair", dt=dt, zeta=0.3, clamp=True, phase=p)[0] / e0 - 1)
            for p in (0.1, 0.3, 0.5, 0.7, 0.9)
        )
        cfg = load_config(
            PAPER,
            [
                f"simulation.dt_s={dt!r}",
                f"simulation.settle_s={settle}",
                f"simulation.duration_s={dur}",
                "output.snapshot_rate_hz=0",
            ],
        )
        t0 = time.perf_counter()
        s, _ = run_in_memory(cfg, threads=1)
        res[f] = (dt, err, s["mean_power_w"], time.perf_counter() - t0)
    p_ref = res[0.25][2]
    rows = [
        f"| auto x {f:g} | {dt:.3g} | {100 * err:.2f} | {p:.1f} | "
        f"{100 * (p - p_ref) / p_ref:+.2f} | {wall:.1f} |"
        for f, (dt, err, p, wall) in res.items()
    ]
    return "\n".join(
        [
            "### DEM time step against error",
            "",
            f"Restitution: worst of five onset phases, ball-ball, clamped, zeta = 0.3 (closed form "
            f"e = {e0:.4f}). Power: 2D paper mill, {settle:g} s settling + {dur:g} s averaged, "
            "relative to auto x 0.25.",
            "",
            "| dt | dt [s] | restitution error % | power [W] | power change % | wall [s] |",
            "|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )


def full_paper_3d() -> str:
    from millacoustic.config import load_config
    from millacoustic.dem.stage import run_in_memory

    cfg = load_config(
        PAPER, ["simulation.dimensions=3", "simulation.dt_s=0.0001", "output.snapshot_rate_hz=0"]
    )
    t0 = time.perf_counter()
    c0 = time.process_time()
    s, arr = run_in_memory(cfg, threads=1)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return "\n".join(
        [
            "### Full 3D paper config (5 s settling + 30 s, dt = 1e-4 s)",
            "",
            "| balls | steps | wall [s] | CPU [s] | particle-steps/s (wall) | power [W] | "
            "power, torque arm [W] |",
            "|---|---|---|---|---|---|---|",
            f"| {s['balls']} | {s['n_steps']} | {wall:.1f} | {cpu:.1f} | "
            f"{s['particle_steps_per_s']:.3g} | {s['mean_power_w']:.1f} | "
            f"{s['mean_power_arm_w']:.1f} |",
            "",
        ]
    )


def main(quick: bool = False) -> str:
    """Run the DEM benchmarks, print and return the markdown section."""
    parts = [
        "## DEM",
        "",
        throughput(),
        dt_table(quick),
        scaling(quick),
        threads_paper(),
        hertz_vs_linear(quick),
        hertz_sound(quick),
        lammps_vs_millac(quick),
    ]
    if not quick:
        parts.append(full_paper_3d())
    md = "\n".join(parts)
    print(md)
    return md


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])


# ---------------------------------------------------------------- scaling with ball count
INDUSTRIAL = ROOT / "configs" / "industrial_ball_mill.yaml"

_SCALING = r"""
import json, math, os, resource, sys, time
import numpy as np
from millacoustic.config import load_config
from millacoustic.dem.engine import Engine
from millacoustic.dem.scene import build
from millacoustic.dem import step as K
n, steps = int(sys.argv[2]), int(sys.argv[3])
extra = sys.argv[4:]
# a geometrically similar mill (L = 1.2 D, 30 % filling at porosity 0.4) that holds n balls
cfg0 = load_config(sys.argv[1], extra)
d = cfg0.charge.ball_diameter_m
D = (n * math.pi / 6 * d**3 / (0.3 * 0.6 * math.pi / 4 * 1.2)) ** (1 / 3)
cfg = load_config(sys.argv[1], [f"mill.diameter_m={D!r}", f"mill.length_m={1.2 * D!r}",
                  f"charge.count={n}", "mill.lifters.count=0", *extra])
st = build(cfg, np.random.default_rng(0))
sc = st.scene
# a dense bed: a cubic lattice in the bottom of the drum, lowest points first, of pitch
# d - 0.1 um and at rest: every lattice neighbour in contact with a force of about 0.6 N,
# so that the lattice falls as one block and keeps its contacts through the measured
# window (at a pitch of 0.99 d it burst apart: 16 m/s within 300 steps, and the small
# beds became a gas of few contacts, cheap per ball)
r = float(sc.radius.max()); p = 2 * r - 1e-7
R, L = sc.R, sc.length
g = np.arange(-R + r, R - r, p); zs = np.arange(r, L - r, p)
x, y, z = np.meshgrid(g, g, zs, indexing="ij")
x, y, z = x.ravel(), y.ravel(), z.ravel()
keep = np.hypot(x, y) < R - 1.01 * r
x, y, z = x[keep], y[keep], z[keep]
o = np.argsort(y, kind="stable")[:n]
pos = np.stack([x[o], y[o], z[o]], 1)
from dataclasses import replace
sc = replace(sc, radius=np.full(n, r), mass=np.full(n, sc.mass.max()))
if os.environ.get("BENCH_SHUFFLE", "1") == "1":  # a mixed charge: neighbours far apart in memory
    pos = pos[np.random.default_rng(2).permutation(n)]
threads = int(os.environ.get("BENCH_THREADS", "1"))
sort = {"auto": None, "0": False, "1": True}[os.environ.get("BENCH_SORT", "auto")]
vel = np.zeros((n, 3))
# the same window of every bed (steps 20 .. 20 + steps from its start, the lattice falling
# as a block, its contacts kept), repeated from the start at least BENCH_REPEATS (5) times
# and until the windows add up to BENCH_SPAN (5) s of CPU: the fastest window is kept, and
# the mean over all of them, which every size takes over the same span of the machine's
# noise (a small bed's best 15 ms window is luckier than a large bed's best 5 s one)
best = None
cpu_all = wall_all = 0.0
reps = 0
span = float(os.environ.get("BENCH_SPAN", "5"))
while reps < int(os.environ.get("BENCH_REPEATS", "5")) or cpu_all < span:
    eng = Engine(sc, pos, vel, threads=threads, sort=sort)
    eng.step(20)
    c0, w0 = time.process_time(), time.perf_counter()
    eng.step(steps)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    cpu_all += cpu
    wall_all += wall
    reps += 1
    if best is None or cpu < best[0]:
        best = (cpu, wall)
cpu, wall = best
pairs = int(eng.nbr_start[n])
contacts = int(eng.hp_n.sum())  # pair contacts with tangential history
print(json.dumps({"n": n, "D": D, "steps": steps, "dt": sc.dt, "cpu": cpu, "wall": wall,
                  "ps_cpu": n * steps / cpu, "ps_wall": n * steps / wall,
                  "threads": eng.threads, "sorted": eng.sort, "ns_per_ps": 1e9 * cpu / (n * steps),
                  "ns_mean": 1e9 * cpu_all / (n * steps * reps), "windows": reps,
                  "ps_wall_mean": n * steps * reps / wall_all,
                  "nbr_per_ball": pairs / n, "contacts_per_ball": contacts / n,
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def _scaling_run(n: int, steps: int, threads: int, sort: str) -> dict:
    env = {"BENCH_THREADS": str(threads), "BENCH_SORT": sort}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        return _subprocess(_SCALING, str(INDUSTRIAL), str(n), str(steps))
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _ns(run: dict) -> float:
    return run["ns_per_ps"]


def host_steal_s() -> float:
    """CPU time (s) this virtual machine's host has taken from it since boot (the steal
    column of /proc/stat; 0 where there is none): a timing taken while it grows is slowed
    by other guests, not by the code."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def scaling(quick: bool) -> str:
    """Cost per particle-step and peak memory against the ball count: the balls in a mixed
    (shuffled) order as the engine got them, renumbered by cell (the default from
    4096 balls), and on two threads."""
    from millacoustic.dem.threads import available

    sizes = (1000, 10000, 50000, 200000)
    two = min(2, available())
    steps = 100  # the same 0.5 ms of every bed (its contacts kept)
    procs = int(os.environ.get("BENCH_PROCS", "3"))
    steal0, wall0 = host_steal_s(), time.perf_counter()
    # the sorted serial cost: rounds of one process per size, the sizes alternating, so that
    # each round's sizes meet the same state of the machine; its ratio to the 1e3 bed is
    # taken within each round (one process's cost of the 1e3 bed has been seen 30 % above
    # another's, as if it depended on where the arrays were placed)
    rounds = [{n: _scaling_run(n, steps, 1, "1") for n in sizes} for _ in range(procs)]
    rows = []
    for n in sizes:
        raw = _scaling_run(n, steps, 1, "0")
        runs = sorted((rd[n] for rd in rounds), key=lambda r: r["ns_mean"])
        r = runs[len(runs) // 2]
        ratio = np.median([rd[sizes[0]]["ns_mean"] / rd[n]["ns_mean"] for rd in rounds])
        best = min(_ns(rd[n]) for rd in rounds)
        p = _scaling_run(n, steps, two, "1")
        rows.append(
            f"| {n} | {r['D']:.2f} | {r['steps']} | {r['nbr_per_ball']:.1f} | "
            f"{r['contacts_per_ball']:.2f} | "
            f"{raw['ns_mean']:.0f} | {r['ns_mean']:.0f} "
            f"({runs[0]['ns_mean']:.0f}-{runs[-1]['ns_mean']:.0f}) | {best:.0f} | "
            f"{1e9 / r['ns_mean']:.3g} | {100 * ratio:.0f} | {p['ps_wall_mean']:.3g} | "
            f"{p['ps_wall_mean'] / r['ps_wall_mean']:.2f} | {r['rss_mb']:.0f} | "
            f"{p['rss_mb']:.0f} |"
        )
    return "\n".join(
        [
            "### DEM cost against ball count",
            "",
            "Geometrically similar mills of the industrial config (`configs/industrial_ball_mill.yaml`: "
            "60 mm steel balls, Hertz-Mindlin, L = 1.2 D, no lifters) holding n balls in a dense "
            "bed (a cubic lattice of pitch d - 0.1 um at rest, every lattice neighbour in "
            "contact), the balls numbered in a random order (a mixed charge), time loop only, "
            "the same 100-step window of every bed, repeated at least "
            f"{os.environ.get('BENCH_REPEATS', '5')} times and over at least "
            f"{os.environ.get('BENCH_SPAN', '5')} s of CPU in every process; ns a particle-step "
            "per CPU second, the mean over those windows (every size over the same span of "
            "the machine's noise). Unsorted: the balls kept in that order; sorted: renumbered "
            "by cell (`dem/reorder.py`, the default from 4096 balls), the median of "
            f"{procs} rounds of one process per size, the sizes alternating (their range in "
            "brackets; best window: the fastest single window of all rounds); % of 1e3: the "
            "median over the rounds of the 1e3 bed's cost over this size's, in the same round; "
            f"{two} threads: sorted, per wall second, the mean over its windows (speedup: "
            "against the serial run of the same size's median round, both in wall time). "
            "Target: 2e5 balls within 8 GB at >= 80 % "
            "of the small scene's throughput per particle.",
            "",
            "| balls | D [m] | steps | neighbours/ball | pair contacts/ball | "
            "ns/particle-step unsorted | ns/particle-step sorted | best window [ns] | "
            "particle-steps per CPU s | % of 1e3 | "
            f"{two} threads, particle-steps per wall s | speedup (wall) | peak RSS [MB] | "
            f"peak RSS {two} threads [MB] |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            f"While measured, the host took {host_steal_s() - steal0:.1f} s of CPU from this "
            f"machine's {os.cpu_count()} cores over {time.perf_counter() - wall0:.0f} s "
            "(steal time, /proc/stat): above a few seconds, other guests slowed the runs.",
            "",
        ]
    )


_THREADS = r"""
import json, sys, time
import numpy as np
from millacoustic.config import load_config
from millacoustic.dem.engine import Engine
from millacoustic.dem.scene import build
from millacoustic.dem.threads import layer
cfg = load_config(sys.argv[1], ["simulation.dimensions=3", "simulation.dt_s=0.0001"])
st = build(cfg, np.random.default_rng(0))
warm = Engine(st.scene, st.pos, st.vel, threads=1)
warm.step(5000)
out = {}
for rep in range(3):
    for threads in (1, int(sys.argv[2])):
        eng = Engine(st.scene, warm.pos, warm.vel, warm.angvel, threads=threads)
        eng.step(200)
        w, c = time.perf_counter(), time.process_time()
        eng.step(2000)
        w, c = time.perf_counter() - w, time.process_time() - c
        best = out.get(threads, (1e9, 1e9))
        out[threads] = (min(best[0], w / 2000), min(best[1], c / 2000))
print(json.dumps({"best": {str(k): v for k, v in out.items()}, "layer": layer()}))
"""


def threads_paper() -> str:
    """The 3D paper mill on 1 and on all (up to 2) threads: wall and CPU per step, best of
    3, runs interleaved."""
    from millacoustic.dem.threads import available

    two = min(2, available())
    r = _subprocess(_THREADS, str(PAPER), str(two))
    (w1, c1), (w2, c2) = r["best"]["1"], r["best"][str(two)]
    return "\n".join(
        [
            f"### Threads: the 3D paper mill, 1 against {two} threads",
            "",
            "1475 balls, 12 lifters, dt = 1e-4 s, warm (after 0.5 s), 2000 steps a run, best "
            f"of 3, interleaved; threading layer {r['layer']}. Target: >= 1.8x from 2 threads.",
            "",
            "| threads | wall per step [us] | CPU per step [us] | speedup (wall) |",
            "|---|---|---|---|",
            f"| 1 | {1e6 * w1:.0f} | {1e6 * c1:.0f} | 1.00 |",
            f"| {two} | {1e6 * w2:.0f} | {1e6 * c2:.0f} | {w1 / w2:.2f} |",
            "",
        ]
    )


# ---------------------------------------------------------------- Hertz-Mindlin against linear
HERTZ_SET = [
    "contact.model=hertz_mindlin",
    "contact.youngs_modulus_pa=12e9",  # birch (the paper's balls)
    "contact.poisson_ratio=0.3",
    "contact.restitution=0.5",
    "contact.wall_youngs_modulus_pa=200e9",  # steel shell
    "contact.wall_poisson_ratio=0.29",
]


def hertz_vs_linear(quick: bool) -> str:
    """The 2D paper mill with the paper's linear springs and with Hertz-Mindlin contacts of
    birch on birch and birch on steel (restitution 0.5): power, toe, shoulder, dt, wall."""
    from millacoustic.analysis.charge import lab_load_profile, toe_and_shoulder
    from millacoustic.config import load_config
    from millacoustic.dem.stage import simulate

    settle, dur = (0.3, 0.3) if quick else (2.0, 2.0)
    base = [
        f"simulation.settle_s={settle}",
        f"simulation.duration_s={dur}",
        "output.load_rate_hz=2560",
        "output.snapshot_rate_hz=0",
    ]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, extra in (("linear (Table 1)", []), ("Hertz-Mindlin", HERTZ_SET)):
            cfg = load_config(PAPER, [*base, *extra])
            out = Path(tmp) / "sim.h5"
            c0 = time.process_time()
            s = simulate(cfg, out, force=True, progress=False, threads=1)
            cpu = time.process_time() - c0
            toe, sh = toe_and_shoulder(*lab_load_profile(out))
            rows.append(
                f"| {name} | {s['dt_s']:.3g} | {s['n_steps']} | {cpu:.1f} | "
                f"{s['mean_power_w']:.1f} | {s['mean_power_arm_w']:.1f} | {toe:.0f} | {sh:.0f} |"
            )
    return "\n".join(
        [
            "### Hertz-Mindlin against linear contacts: 2D paper mill",
            "",
            f"{settle:g} s settling + {dur:g} s recorded, auto dt. Hertz-Mindlin: birch balls "
            "(E = 12 GPa, nu = 0.3) on a steel shell (200 GPa, 0.29), restitution 0.5, friction "
            "0.5 as the paper's. Toe and shoulder: lab angles of the ends of the loaded arc of the "
            "shell (as in the report).",
            "",
            "| contacts | dt [s] | steps | CPU [s] | power [W] | power, torque arm [W] | "
            "toe [deg] | shoulder [deg] |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )


def _order_peaks_db(p: np.ndarray, fs: float, f_mill: float, orders=(1, 12, 24)) -> list[float]:
    """Peaks of the power envelope's spectrum at ``orders`` above its median over orders
    3-30, dB (the power A^2 in 5 ms frames, high-passed at 100 Hz before squaring)."""
    import scipy.signal

    sos = scipy.signal.butter(4, 100.0, "highpass", fs=fs, output="sos")
    a = scipy.signal.sosfiltfilt(sos, p)
    m = int(0.005 * fs)
    env = np.mean(a[: a.size // m * m].reshape(-1, m) ** 2, axis=1)
    spec = np.abs(np.fft.rfft((env - env.mean()) * np.hanning(env.size)))
    order = np.fft.rfftfreq(env.size, m / fs) / f_mill
    floor = np.median(spec[(order >= 3) & (order <= 30)])
    return [
        float(20 * np.log10(spec[np.abs(order - k) <= max(0.3, order[1])].max() / floor))
        for k in orders
    ]


def hertz_sound(quick: bool) -> str:
    """What Hertz-Mindlin contacts change in the sound: the 2D paper mill with the paper's
    linear springs and with Hertz-Mindlin contacts (birch on birch, birch on steel), each
    synthesised from the DEM's own force (``--pulse load``) and with Hertz pulses rebuilt
    from its collisions (``--pulse hertz``), through the example shell's true response."""
    import scipy.signal

    from millacoustic import schema
    from millacoustic.analysis.charge import lab_load_profile, toe_and_shoulder
    from millacoustic.config import load_config
    from millacoustic.dem.stage import simulate
    from millacoustic.synthesis.stage import synth

    from .bench_synth import FS, true_bank_file

    settle, dur = (0.3, 0.4) if quick else (1.5, 5.0)
    base = [
        f"simulation.settle_s={settle}",
        f"simulation.duration_s={dur}",
        f"output.load_rate_hz={FS:g}",
        "output.snapshot_rate_hz=0",
    ]
    bands = {"20-200 Hz": (20.0, 200.0), "0.2-2 kHz": (200.0, 2000.0), "2-7 kHz": (2000.0, 7000.0)}
    filt = {k: scipy.signal.butter(4, b, "bandpass", fs=FS, output="sos") for k, b in bands.items()}
    dem_rows, snd_rows = [], []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bank = true_bank_file(tmp / "true_bank.h5")
        for name, extra in (("linear (Table 1)", []), ("Hertz-Mindlin", HERTZ_SET)):
            cfg = load_config(PAPER, [*base, *extra])
            sim = tmp / f"{len(dem_rows)}.h5"
            c0 = time.process_time()
            s = simulate(cfg, sim, progress=False, threads=1)
            cpu = time.process_time() - c0
            toe, sh = toe_and_shoulder(*lab_load_profile(sim))
            ev = schema.read_sim_events(sim).fields
            # impacts on the shell: approach faster than 0.2 m/s
            hit = (ev["kind"] == 1) & (ev["normal_speed_m_s"] > 0.2)
            tc = ev.get("collision_duration_s", ev["duration_s"])[hit]
            dem_rows.append(
                f"| {name} | {s['dt_s']:.3g} | {s['n_steps']} | {cpu:.0f} | "
                f"{s['mean_power_w']:.0f} | {toe:.0f} | {sh:.0f} | {1e3 * np.median(tc):.2f} |"
            )
            for pulse in ("load", "hertz"):
                out = tmp / f"{name[:3]}_{pulse}.h5"
                c0 = time.process_time()
                synth(sim, bank, out, pulse=pulse, quasi_static="remove")
                cpu_s = time.process_time() - c0
                x = schema.read_signal(out).pressure_pa[0].astype(np.float64)
                lv = [
                    20 * np.log10(np.sqrt(np.mean(scipy.signal.sosfiltfilt(f, x) ** 2)) / 2e-5)
                    for f in filt.values()
                ]
                pk = _order_peaks_db(x, FS, cfg.omega_rad_s / (2 * np.pi))
                snd_rows.append(
                    f"| {name} | `{pulse}` | {lv[0]:.1f} | {lv[1]:.1f} | {lv[2]:.1f} | "
                    f"{pk[0]:.1f} | {pk[1]:.1f} | {pk[2]:.1f} | {cpu_s:.1f} |"
                )
    return "\n".join(
        [
            "### Hertz-Mindlin against linear contacts: the sound",
            "",
            f"2D paper mill, {settle:g} s settling + {dur:g} s recorded, auto dt, the load "
            f"field at {FS / 1000:g} kHz; Hertz-Mindlin as in the section above. Synthesised "
            "through the example shell's true response at 24 angles (20 Hz-7 kHz, "
            "`--quasi-static remove`), from the DEM's own force (`load`) and with each "
            "collision rebuilt as a Hertz pulse of birch on steel (`hertz`, what the demo "
            "uses). Band levels: dB re 20 uPa of the band-passed pressure (uncalibrated "
            "slice, comparable between rows). Order peaks: the power envelope's spectrum "
            "(above 100 Hz) at that order above its median over orders 3-30, dB.",
            "",
            "| contacts | dt [s] | steps | DEM CPU [s] | power [W] | toe [deg] | "
            "shoulder [deg] | shell impacts (> 0.2 m/s), median contact [ms] |",
            "|---|---|---|---|---|---|---|---|",
            *dem_rows,
            "",
            "| contacts | synthesis | 20-200 Hz [dB] | 0.2-2 kHz [dB] | 2-7 kHz [dB] | "
            "order 1 [dB] | order 12 [dB] | order 24 [dB] | synth CPU [s] |",
            "|---|---|---|---|---|---|---|---|---|",
            *snd_rows,
            "",
        ]
    )


# ---------------------------------------------------------------- against LAMMPS
def _lammps_plain_runs(cfg, steps: int) -> dict:
    """CPU seconds of ``steps`` LAMMPS steps of the scene of ``cfg`` as a plain run in this
    process: millac's input (region walls) and the fast path (:mod:`.lammps_fast_path`)."""
    from millacoustic.dem.scene import build
    from millacoustic.engines.lammps.writer import data_text, input_text

    from .lammps_fast_path import cpu_per_run, fast_path_texts

    setup = build(cfg, np.random.default_rng(cfg.simulation.seed))
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        fi, fd = fast_path_texts(setup, cfg)
        out["rows of frozen spheres"] = cpu_per_run(fi, {"fast.data": fd}, steps, tmp)
        out["region walls"] = cpu_per_run(
            input_text(setup, cfg, "balls.data"), {"balls.data": data_text(setup)}, steps, tmp
        )
    return out


def lammps_vs_millac(quick: bool) -> str:
    """millac's time loop against LAMMPS (pair granular, the same scene) on the 3D paper
    mill at dt = 1e-4 s: CPU seconds per particle-step, one process each, and LAMMPS on
    two MPI processes."""
    import resource

    from millacoustic.config import load_config
    from millacoustic.dem.stage import run_in_memory
    from millacoustic.engines.lammps import available, run_lammps

    if not available():
        return "### millac against LAMMPS\n\nLAMMPS is not installed (pip install 'millacoustic[lammps]').\n"
    dur = 0.2 if quick else 0.5
    overrides = [
        "simulation.dimensions=3",
        "simulation.dt_s=0.0001",
        f"simulation.settle_s={dur}",
        f"simulation.duration_s={dur}",
        "output.snapshot_rate_hz=0",
    ]
    cfg = load_config(PAPER, overrides)
    run_in_memory(cfg, threads=1)  # compile
    c0 = time.process_time()
    s, _ = run_in_memory(cfg, threads=1)
    cpu_m = time.process_time() - c0
    rows = [
        f"| millac | 1 | {s['n_steps']} | {s['wall_time_s']:.1f} | {cpu_m:.1f} | "
        f"{s['n_steps'] * s['balls'] / cpu_m:.3g} | {s['mean_power_arm_w']:.0f} |"
    ]
    # the same scene with round bars in millac, against LAMMPS's fast path (each lifter a
    # row of frozen spheres turned by fix move) and its region walls, plain runs
    cfg_round = load_config(PAPER, [*overrides, "mill.lifters.profile=round"])
    run_in_memory(cfg_round, threads=1)  # compile
    c0 = time.process_time()
    s_r, _ = run_in_memory(cfg_round, threads=1)
    cpu_round = time.process_time() - c0
    rows.append(
        f"| millac, round bars | 1 | {s_r['n_steps']} | {s_r['wall_time_s']:.1f} | "
        f"{cpu_round:.1f} | {s_r['n_steps'] * s_r['balls'] / cpu_round:.3g} | "
        f"{s_r['mean_power_arm_w']:.0f} |"
    )
    plain = _lammps_plain_runs(cfg, int(s["n_steps"]))
    for name, cpu in plain.items():
        rows.append(
            f"| LAMMPS, {name}, plain run | 1 | {s['n_steps']} | | {cpu:.1f} | "
            f"{s['n_steps'] * s['balls'] / cpu:.3g} | |"
        )
    cpu_l1 = None
    for procs in (1, 2):
        ch0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        lm = run_lammps(cfg, mpi=procs)
        ch1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (ch1.ru_utime + ch1.ru_stime) - (ch0.ru_utime + ch0.ru_stime)
        cpu_l1 = cpu_l1 or cpu
        n_steps = int(lm["n_steps"])
        rows.append(
            f"| LAMMPS | {procs} | {n_steps} | {float(lm['wall_time_s']):.1f} | {cpu:.1f} | "
            f"{n_steps * s['balls'] / cpu:.3g} | {float(lm['arm'].mean()) * cfg.omega_rad_s:.0f} |"
        )
    return "\n".join(
        [
            "### millac against LAMMPS: 3D paper mill",
            "",
            f"{s['balls']} balls, 12 lifters, dt = 1e-4 s, {dur:g} s settling + {dur:g} s; the same "
            "initial state. LAMMPS: pair granular, the shell, end walls and each lifter bar as a "
            "turning region wall (`fix wall/gran/region`), sampled at the load rate through the "
            "Python package (CPU of the LAMMPS processes, start-up included). "
            f"Per core, millac is {cpu_l1 / cpu_m:.1f}x faster than that input (target 3x). "
            "LAMMPS's fast path for lifters is a row of frozen spheres per lifter turned by "
            "`fix move rotate` (ordinary pair contacts; here spheres of the bar's height, "
            "half a diameter apart, a round bar): as plain `run N` in one process, no "
            "sampling, against millac's run of the same scene with round bars, millac is "
            f"{plain['rows of frozen spheres'] / cpu_round:.1f}x faster per core than the "
            f"fast path and {plain['region walls'] / cpu_m:.1f}x than the region walls "
            "(the headline to quote is the one against the fast path, the peer's best "
            "input).",
            "",
            "| engine | processes | steps | wall [s] | CPU [s] | particle-steps per CPU s | "
            "power, torque arm [W] |",
            "|---|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )
