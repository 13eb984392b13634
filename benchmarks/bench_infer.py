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
import os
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

    def state(r):
        return (
            round(float(r.attrs["filling"]), 6),
            round(float(r.attrs["speed_fraction_critical"]), 6),
        )

    for r in runs:
        # the whole state held out, every seed of it (a sibling seed would be a near twin)
        others = [o for o in runs if state(o) != state(r)]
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
    return rows, {"n": len(runs), "states": len({state(r) for r in runs})}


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


#: held-out virtual experiments: (filling, speed fraction, seed), between the library's grid
#: points (0.2:0.4:5 x 0.6:0.8:5) and with other seeds than its (0)
HELD_OUT = (
    (0.225, 0.625, 11),
    (0.275, 0.725, 12),
    (0.325, 0.675, 13),
    (0.375, 0.775, 14),
    (0.300, 0.700, 15),
    (0.350, 0.650, 16),
)
#: their recordings: 3D like the library, 10 s after 3 s settling
HELD_OUT_SECONDS = 10.0
KEYS = ("filling", "toe_deg", "shoulder_deg", "power_w")


def _held_out_recording(
    rec, sim, filling, speed_fraction, seed, shell_name, seconds=HELD_OUT_SECONDS
) -> str:
    """One held-out recording (a task): the 3D DEM (kept in ``sim``, reused by the other
    shell), heard through the shell model's true response, 20 dB noise, the buzzer;
    ``seconds`` recorded after 3 s of settling."""
    from millacoustic.config import load_config
    from millacoustic.lab.experiment import VirtualExperiment, make_measured_recording
    from millacoustic.lab.shellmodel import EXAMPLE_SHELLS

    cfg = load_config(ROOT / "configs" / "hosseini2011.yaml")
    rpm = round(speed_fraction * cfg.critical_speed_rpm, 3)
    vx = VirtualExperiment(
        nominal_speed_rpm=round(rpm, 1),
        true_speed_rpm=rpm,
        seed=seed,
        duration_s=seconds,
        settle_s=3.0,
    )
    make_measured_recording(
        rec,
        vx=vx,
        force=True,
        overrides=[f"charge.filling={filling}"],
        shell=EXAMPLE_SHELLS[shell_name],
        keep_sim=sim,
    )
    return str(rec)


def _truth(rec: Path) -> dict[str, float]:
    """A virtual experiment's own values of :data:`KEYS` and its speed (its recording's
    attributes)."""
    from millacoustic import schema

    a = schema.read_signal(rec).attrs
    return {
        "filling": float(a["true_filling"]),
        "toe_deg": float(a["true_toe_deg"]),
        "shoulder_deg": float(a["true_shoulder_deg"]),
        "power_w": float(a["mean_power_w"]),
        "speed_rpm": float(a["true_speed_rpm"]),
    }


def _add_errors(doc: dict, truth: dict, errs: dict, zs: dict) -> None:
    """Append one inference's (``doc``, infer's state) error of each of :data:`KEYS`
    against ``truth`` (relative for the power) to ``errs``, and error / sigma to ``zs``."""
    for key in KEYS:
        e = doc[key] - truth[key]
        errs[key].append(e / truth[key] if key == "power_w" else e)
        u = doc[f"{key}_uncertainty"]
        zs[key].append(e / u if u else float("nan"))


def _light_bank_and_library(work: Path, library: Path) -> tuple[Path, Path]:
    """The lightly damped example shell: its hammer test, bank, and the library's
    simulations heard through that bank (they are reused: only the synthesis runs)."""
    from millacoustic.inverse.library import build_library
    from millacoustic.lab.shellmodel import write_example_hammer
    from millacoustic.tf.stage import fit_tf

    hammer, bank = work / "hammer_light.h5", work / "bank_light.h5"
    if not bank.exists():
        write_example_hammer(hammer, shell="light", force=True)
        fit_tf(hammer, bank, force=True, ir_length_s=0.5)
    index = json.loads((library / "library.json").read_text())
    lib2 = work / "library_light"
    build_library(
        index["config"],
        lib2,
        bank=bank,
        fillings=index["fillings"],
        speed_fractions=index["speed_fractions"],
        seeds=index["seeds"],
        overrides=index["overrides"],
        sims=index.get("sims") or library / "sims",
        progress=False,
        profile=index.get("profile", "config"),
    )
    return bank, lib2


def _infer_one(rec: str, bank: str, library: str, outdir: str) -> dict:
    """``millac infer`` of one held-out recording (a task)."""
    from millacoustic.inverse.infer import infer

    cfg = ROOT / "configs" / "hosseini2011.yaml"
    return infer(rec, bank=bank, mill=cfg, outdir=outdir, library=library, force=True)


def virtual_experiment_rows(
    library: Path,
    work: Path,
    long_work: Path,
    shells_wanted: tuple[str, ...] = ("damped", "light"),
) -> tuple[list[str], list[str]]:
    """Held-out virtual experiments through both example shells, inferred with the library
    heard through each shell's fitted bank; per-experiment rows and a summary. The
    recordings are the first :data:`HELD_OUT_SECONDS` of those of
    :func:`recording_length_rows` (made in ``long_work`` if missing)."""
    from millacoustic.tasks import Task, run_tasks

    work.mkdir(parents=True, exist_ok=True)
    (work / "sims").mkdir(exist_ok=True)
    shells = {"damped": (ROOT / "out" / "bank.h5", library)}
    t0 = time.perf_counter()
    if "light" in shells_wanted:
        shells["light"] = _light_bank_and_library(work, library)
    light_wall = time.perf_counter() - t0
    # the first HELD_OUT_SECONDS of the long recordings of recording_length_rows (one DEM
    # run a state, shared by the shells and by both tables)
    rec_wall = 0.0
    for name in shells:
        longs, wall = _long_recordings(long_work, name)
        rec_wall += wall
        for (f, s, k), full in longs.items():
            rec = work / f"vx_f{f:.3f}_s{s:.3f}_seed{k}_{name}.h5"
            if not rec.exists():
                _crop_recording(full, rec, HELD_OUT_SECONDS)
    rows, summary = [], []
    jobs = []
    for name, (bank, lib) in shells.items():
        for f, s, k in HELD_OUT:
            stem = f"vx_f{f:.3f}_s{s:.3f}_seed{k}"
            rec = work / f"{stem}_{name}.h5"
            args = (str(rec), str(bank), str(lib), str(work / f"infer_{stem}_{name}"))
            jobs.append(Task(f"infer_{stem}_{name}", _infer_one, args, {"shell": name}))
    docs = {r.key: r.value for r in run_tasks(jobs, progress=False) if r.ok}
    for name in shells:
        errs = {k: [] for k in KEYS}
        zs = {k: [] for k in KEYS}
        inside = 0
        for f, s, k in HELD_OUT:
            stem = f"vx_f{f:.3f}_s{s:.3f}_seed{k}"
            rec = work / f"{stem}_{name}.h5"
            doc = docs[f"infer_{stem}_{name}"]
            truth = _truth(rec)
            inside += bool(doc["in_library"])
            _add_errors(doc, truth, errs, zs)
            cells = []
            for key in KEYS:
                v, u = doc[key], doc[f"{key}_uncertainty"]
                cells.append(
                    f"{v:.3f} ± {u:.3f} ({truth[key]:.3f})"
                    if key == "filling"
                    else f"{v:.1f} ± {u:.1f} ({truth[key]:.1f})"
                )
            rows.append(
                f"| {name} | {f:.3f} | {s:.3f} | {k} | "
                + " | ".join(cells)
                + f" | {doc['speed_rpm']:.3f} ({truth['speed_rpm']:.3f}) | "
                f"{doc['in_library']} |"
            )
        for key, tol in TARGETS.items():
            e = np.abs(errs[key])
            z = np.asarray(zs[key])
            unit = " (relative)" if key == "power_w" else ""
            summary.append(
                f"| {name} | {key}{unit} | {np.mean(e):.3g} | {np.max(e):.3g} | ±{tol:g} | "
                f"{100 * np.mean(e <= tol):.0f} % | {np.sqrt(np.nanmean(z**2)):.2f} |"
            )
        summary.append(f"| {name} | in_library | {inside} of {len(HELD_OUT)} | | | | |")
    summary.append(
        f"\nRecordings made in {rec_wall:.0f} s; the light shell's bank and library "
        f"(synthesis only, the simulations reused) in {light_wall:.0f} s."
    )
    return rows, summary


#: the recording lengths of :func:`recording_length_rows`, s (the longest is simulated, the
#: shorter ones are its beginning; ``BENCH_INFER_LENGTHS``, e.g. "10,20,30,60" for the 60 s
#: row of docs/benchmarks/infer.md, about 12 more minutes; 10 s is always among them)
LENGTHS_S = tuple(
    sorted(
        {10.0}
        | {
            float(x)
            for x in os.environ.get("BENCH_INFER_LENGTHS", "10,20,30").split(",")
            if x.strip()
        }
    )
)
_WRITER_ATTRS = (
    "stage",
    "schema",
    "millac_version",
    "creator",
    "created",
    "versions",
    "complete",
    "sample_rate_hz",
    "mill_speed_rpm",
    "lifter_count",
)


def _crop_recording(src: Path, dst: Path, seconds: float, offset_s: float = 0.0) -> None:
    """``seconds`` of a recording from ``offset_s`` on, every attribute kept (its
    provenance names the longer recording as its input)."""
    from millacoustic import schema

    sig = schema.read_signal(src)
    n = int(round(seconds * sig.sample_rate_hz))
    i0 = int(round(offset_s * sig.sample_rate_hz))
    attrs = {k: v for k, v in sig.attrs.items() if k not in _WRITER_ATTRS}
    attrs["cropped_to_s"] = float(seconds)
    attrs["cropped_from_s"] = float(offset_s)
    schema.write_signal(
        dst,
        sig.pressure_pa[:, i0 : i0 + n],
        sig.mic_theta_deg,
        sig.sample_rate_hz,
        t0_s=sig.t0_s + i0 / sig.sample_rate_hz,
        mill_speed_rpm=sig.mill_speed_rpm,
        lifter_count=sig.lifter_count,
        stage=sig.attrs.get("stage", "recording"),
        force=True,
        attrs=attrs,
    )


def _long_recordings(
    work: Path, shell: str, seconds: float = max(LENGTHS_S)
) -> tuple[dict[tuple, Path], float]:
    """The held-out experiments (:data:`HELD_OUT`) heard through ``shell``, recorded for
    ``seconds``, made where missing (the simulations kept in ``work/sims``, shared by the
    shells): their paths by (filling, speed fraction, seed), and the wall time spent."""
    from millacoustic.tasks import Task, run_tasks

    work.mkdir(parents=True, exist_ok=True)
    (work / "sims").mkdir(exist_ok=True)
    tag = "" if shell == "damped" else f"_{shell}"
    paths, tasks = {}, []
    for f, s, k in HELD_OUT:
        sim_stem = f"vx_f{f:.3f}_s{s:.3f}_seed{k}_{seconds:g}s"
        rec = paths[(f, s, k)] = work / f"{sim_stem}{tag}.h5"
        if not rec.exists():
            args = (str(rec), str(work / "sims" / f"{sim_stem}.sim.h5"), f, s, k, shell, seconds)
            tasks.append(Task(rec.stem, _held_out_recording, args, {"filling": f, "seed": k}))
    t0 = time.perf_counter()
    bad = [r for r in run_tasks(tasks, progress=False) if not r.ok]
    if bad:
        raise RuntimeError("; ".join(f"{r.key}: {r.error}" for r in bad))
    return paths, time.perf_counter() - t0


def _windows(longest: float, sec: float) -> list[float]:
    """Offsets (s) of the consecutive, non-overlapping ``sec`` windows of a recording of
    ``longest`` s."""
    return [float(o) for o in np.arange(0.0, longest - sec + 1e-9, sec)]


def recording_length_rows(
    library: Path,
    work: Path,
    bank: Path | None = None,
    lengths=LENGTHS_S,
    shell: str = "damped",
) -> tuple[list[str], dict]:
    """The held-out experiments (:data:`HELD_OUT`) heard through ``shell`` (an example
    shell: ``bank`` and ``library`` must be that shell's), recorded for the longest of
    ``lengths`` and cut into consecutive windows of each shorter length (six 10 s windows
    of a 60 s recording, three of 20 s, ...), every window inferred as a recording of its
    own: mean and max abs error of each target over the windows, against the recording's
    length (the filling's error comes from the charge's scatter from revolution to
    revolution, which a longer recording averages; the windows of one recording are
    different stretches of it, so they sample that scatter). The truth of every window is
    the whole recording's. The simulations are kept in ``work/sims`` and reused by the
    other shell."""
    from millacoustic.tasks import Task, run_tasks

    bank = bank or ROOT / "out" / "bank.h5"
    longest = max(lengths)
    longs, rec_wall = _long_recordings(work, shell, longest)
    jobs, truth = [], {}
    for full in longs.values():
        stem = full.stem
        truth[stem] = _truth(full)
        for sec in lengths:
            for off in _windows(longest, sec):
                if sec == longest:
                    rec, out = full, work / f"infer_{stem}_{sec:g}s"
                elif off == 0.0:  # the names of the first windows, as before windows
                    rec, out = work / f"{stem}_first{sec:g}s.h5", work / f"infer_{stem}_{sec:g}s"
                else:
                    rec = work / f"{stem}_from{off:g}s_{sec:g}s.h5"
                    out = work / f"infer_{stem}_from{off:g}s_{sec:g}s"
                if rec != full:
                    _crop_recording(full, rec, sec, offset_s=off)
                args = (str(rec), str(bank), str(library), str(out))
                jobs.append(Task(f"{stem}|{sec:g}|{off:g}", _infer_one, args, {"seconds": sec}))
    docs = {r.key: r.value for r in run_tasks(jobs, progress=False) if r.ok}
    rows, per = [], {}
    for sec in lengths:
        errs = {k: [] for k in KEYS}
        zs = {k: [] for k in KEYS}
        inside = n = 0
        for stem, tr in truth.items():
            for off in _windows(longest, sec):
                doc = docs[f"{stem}|{sec:g}|{off:g}"]
                inside += bool(doc["in_library"])
                n += 1
                _add_errors(doc, tr, errs, zs)
        per[sec] = {k: list(map(float, v)) for k, v in errs.items()}
        cells = []
        for key in KEYS:
            e = np.abs(errs[key])
            z = np.sqrt(np.nanmean(np.square(zs[key])))
            fmt = "{:.1%}" if key == "power_w" else ("{:.3f}" if key == "filling" else "{:.1f}")
            cells.append(f"{fmt.format(np.mean(e))} / {fmt.format(np.max(e))} ({z:.2f})")
        within = 100 * np.mean(np.abs(errs["filling"]) <= TARGETS["filling"])
        rows.append(
            f"| {sec:g} | {n} | " + " | ".join(cells) + f" | {within:.0f} % | {inside} of {n} |"
        )
    return rows, {"errors": per, "recordings_wall_s": rec_wall}


def build_time_rows(quick: bool) -> list[str]:
    """Serial (in this process) against a 2-worker LocalCluster: the same 4 states (2 in
    quick mode), 2D and 3D, wall time per run, the runs' own CPU included."""
    from millacoustic import schema
    from millacoustic.inverse.library import build_library

    sys.path.insert(0, str(ROOT / "tests"))
    from test_infer import FS, _bank

    scenes = {
        "2D, 0.5 + 2 s": ["simulation.duration_s=2", "simulation.settle_s=0.5"],
        "3D, 1 + 2 s, dt 1e-4 s": [
            "simulation.dimensions=3",
            "simulation.dt_s=1e-4",
            "simulation.duration_s=2",
            "simulation.settle_s=1",
        ],
    }
    fills = [0.25, 0.35]
    speeds = [0.65] if quick else [0.6, 0.8]
    rows = [
        "| scene | build | runs | wall [s] | wall per run [s] | speed-up |",
        "|---|---|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        bank = Path(tmp) / "bank.h5"
        b = _bank(0.10)
        n = b.phi_deg.size
        q = {"n_hits_used": np.ones(n, int), "n_hits_rejected": np.zeros(n, int)}
        q |= {"snr_db": np.full(n, 40.0), "validation_error": np.zeros(n)}
        schema.write_bank(bank, b.ir, b.phi_deg, b.band_hz, FS, quality=q)
        for k, (scene, over) in enumerate(scenes.items()):
            serial = None
            for label, workers in (("serial (in process)", 0), ("LocalCluster, 2 workers", 2)):
                t = time.perf_counter()
                s = build_library(
                    ROOT / "configs" / "hosseini2011.yaml",
                    Path(tmp) / f"lib{k}_{workers}",
                    bank=bank,
                    fillings=fills,
                    speed_fractions=speeds,
                    seeds=1,
                    overrides=over,
                    workers=workers,
                    progress=False,
                    profile="config",
                )
                wall = time.perf_counter() - t
                serial = serial or wall
                rows.append(
                    f"| {scene} | {label} | {s['built']} | {wall:.1f} | "
                    f"{wall / max(s['built'], 1):.1f} | {serial / wall:.2f} |"
                )
    return rows


def main(quick: bool = False, library: Path | None = None) -> str:
    """Run the benchmark; print and return a markdown report."""
    L = ["## The inverse (`millac library`, `millac infer`)", ""]
    L += [
        f"Load average when this section started: {os.getloadavg()[0]:.1f} on "
        f"{os.cpu_count()} cores (above the core count, the timings are upper bounds).",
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
            f"### The library's model, each of its {info['states']} states held out "
            f"({info['n']} runs)",
            "",
            "| quantity | median abs error | max abs error | target | within target | "
            "RMS error/σ | median abs error/σ |",
            "|---|---|---|---|---|---|---|",
            *rows,
        ]
    if (lib / "library.json").exists() and not quick:
        rows, summary = virtual_experiment_rows(
            lib, ROOT / "out" / "heldout", ROOT / "out" / "heldout_len"
        )
        L += [
            "",
            f"### Held-out virtual experiments ({len(HELD_OUT)} states, both shells)",
            "",
            "3D DEM, other seeds, states between the library's grid points, the first "
            f"{HELD_OUT_SECONDS:g} s of the {max(LENGTHS_S):g} s recordings of the next table "
            "(the truth: the DEM's values over all of it), heard through each shell model's *true* "
            "response (the library hears its fitted bank), 20 dB background noise, the "
            "buzzer; `millac infer` with the library heard through that shell's bank. "
            "Cells: inferred ± σ (truth).",
            "",
            "| shell | filling | speed | seed | filling | toe [°] | shoulder [°] | "
            "power [W] | speed [rpm] | in_library |",
            "|---|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            "| shell | quantity | mean abs error | max abs error | target | within target | "
            "RMS error/σ |",
            "|---|---|---|---|---|---|---|",
            *summary,
        ]
    if (lib / "library.json").exists() and not quick:
        rows, info = recording_length_rows(lib, ROOT / "out" / "heldout_len")
        L += [
            "",
            "### Held-out virtual experiments against the recording's length",
            "",
            f"The {len(HELD_OUT)} states above on the example shell, each recorded for "
            f"{max(LENGTHS_S):g} s (true response, 20 dB noise, buzzer), cut into consecutive "
            "windows of each shorter length, every window inferred as a recording of its own "
            "(the truth: the whole recording's). Cells: mean / max abs error (RMS error/σ).",
            "",
            "| recorded [s] | windows | filling | toe [°] | shoulder [°] | power (relative) | "
            "filling within ±0.02 | in_library |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            f"Recordings made in {info['recordings_wall_s']:.0f} s.",
        ]
        # the light shell's bank and library of the table above (made once, in out/heldout)
        bank_l, lib_l = _light_bank_and_library(ROOT / "out" / "heldout", lib)
        rows, info = recording_length_rows(
            lib_l, ROOT / "out" / "heldout_len", bank=bank_l, shell="light"
        )
        L += [
            "",
            "The same, heard through the lightly damped shell (its own bank and library):",
            "",
            "| recorded [s] | windows | filling | toe [°] | shoulder [°] | power (relative) | "
            "filling within ±0.02 | in_library |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    if not quick:  # a DEM or a shell that is not the library's (issue 27)
        from benchmarks.bench_infer_nuisance import main as nuisance_main

        L += ["", nuisance_main(ROOT / "out" / "bench_infer_nuisance")]
        from benchmarks.bench_calibrate import section as calibrate_section

        L += ["", calibrate_section(ROOT / "out" / "bench_calibrate")]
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
        "### Library build time: serial against a 2-worker LocalCluster",
        "",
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
