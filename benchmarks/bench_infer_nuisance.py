"""Benchmark: infer on recordings whose DEM or shell is not the library's (issue 27).

The smallest library that shows the effect (CPU is scarce): the paper's mill scaled to
0.6 m, 2D (a slice of a few tens of disks), 0.3 s settling and 2 s recorded, fillings
0.25/0.30/0.35 x speeds 0.65/0.75 of critical, one seed; once with the paper's friction
0.5 alone (``plain``) and once with ``--vary contact.friction=0.3,0.5,0.7`` (``vary``).
Held-out recordings (another seed, filling and speed between the grid's points) made with
another friction inside and outside the range, Hertz-Mindlin contacts, and heard through
another shell than the library's bank. Each is inferred three ways: the plain library with
the model before 2026-12-20 (no tempering, no floors), the plain library with it, and the
nuisance-aware library with it. Errors against the DEM's own values and |error| / sigma.

With ``--scene 3d``: the paper's mill at full scale (1475 balls, 3D), short runs (1 s
settling + 3 s recorded at dt 1e-4 s, four microphones so that 3 s, 1.2 turns, pass every
lab angle), fillings 0.25/0.30/0.35 at 70 % of critical, friction 0.3/0.5/0.7; held out:
friction 0.4 and 0.6 at fillings 0.28 and 0.32, Hertz-Mindlin contacts, another shell,
friction 0.32 and 0.68 near the range's edges, a second Hertz-Mindlin charge (E 20 MPa, e
0.6). With ``--contact-model`` also a library over the contact model: the same states and
frictions with Hertz-Mindlin contacts (E 15 MPa, e 0.5, neither held-out charge's), the
model a categorical nuisance (``--vary contact.model=linear,hertz_mindlin``). The
scale at which toe and shoulder repeat from seed to seed (a 29-disk slice's toe jumps by 20
degrees); about an hour of this 2-core machine when it is shared.

With ``--scene 3d --lammps``, also two charges of the LAMMPS engine (same contact
parameters and 12 lifters, filling 0.32, and friction 0.4 at filling 0.27; 70 % of critical,
1 + 3 s). Its sim.h5 has no collision
events, so it can be heard only through the load field (``synth --pulse load``), while the
library hears each collision as a Hertz pulse: the library's friction-0.5 states are heard
again through the load field from the same simulations (``library --pulse load --sims``,
kept in ``WORK/lammps/sims``; synthesis only once kept), and the LAMMPS charge is inferred
through both libraries, with the millac recording at friction 0.5 heard through the load
field as the control of the hearing alone. The LAMMPS run alone is about 15 min of CPU.

Run: ``python -m benchmarks.bench_infer_nuisance [--work DIR] [--scene 2d|3d] [--lammps]
[--contact-model]``
(the default, 2d: about 25 short 2D runs; ``make bench`` runs that).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "hosseini2011.yaml"
HERTZ = (
    "contact.model=hertz_mindlin",
    "contact.youngs_modulus_pa=1.0e7",
    "contact.poisson_ratio=0.3",
    "contact.restitution=0.4",
)
#: a second Hertz-Mindlin charge: stiffer, more elastic, less friction (3D scene), at its
#: automatic step
HERTZ_STIFF = (
    "contact.model=hertz_mindlin",
    "contact.youngs_modulus_pa=2.0e7",
    "contact.poisson_ratio=0.3",
    "contact.restitution=0.6",
    "contact.friction=0.4",
    "simulation.dt_s=auto",
)
#: the Hertz-Mindlin runs of the library over the contact model (``--contact-model``): between
#: the held-out Hertz-Mindlin charges (10 and 20 MPa, restitution 0.4 and 0.6), so that
#: neither is one of the library's; at their automatic step
HERTZ_LIBRARY = (
    "contact.model=hertz_mindlin",
    "contact.youngs_modulus_pa=1.5e7",
    "contact.poisson_ratio=0.3",
    "contact.restitution=0.5",
    "simulation.dt_s=auto",
)
#: four microphones, 90 degrees apart: a 3 s run of the full mill (1.2 turns) hears every
#: lab angle with each of them at least once
MICS4 = "microphones.theta_deg=[7.5,97.5,187.5,277.5]"


@dataclass(frozen=True)
class Scene:
    """One scene of the benchmark: the library's grid and the held-out recordings.

    ``cases``: (label, filling, speed fraction, overrides, bank: "lib" or "other"); the
    first is made at the library's own friction 0.5 and the "other" shell's recording hears
    its simulation.
    """

    name: str
    title: str
    base: tuple[str, ...]
    fillings: tuple[float, ...]
    speeds: tuple[float, ...]
    frictions: tuple[float, ...]
    cases: tuple
    seeds: int = 1
    held_out_seed: int = 7


SCENES = {
    "2d": Scene(
        "2d",
        "2D, 0.6 m mill, 2 s runs",
        ("mill.diameter_m=0.6", "simulation.duration_s=2.0", "simulation.settle_s=0.3"),
        (0.25, 0.30, 0.35),
        (0.65, 0.75),
        (0.3, 0.5, 0.7),
        (
            ("friction 0.5 (the library's)", 0.30, 0.70, ["contact.friction=0.5"], "lib"),
            ("friction 0.4", 0.28, 0.70, ["contact.friction=0.4"], "lib"),
            ("friction 0.6", 0.32, 0.70, ["contact.friction=0.6"], "lib"),
            ("friction 0.85 (beyond the range)", 0.30, 0.70, ["contact.friction=0.85"], "lib"),
            ("Hertz-Mindlin contacts", 0.30, 0.70, list(HERTZ), "lib"),
            ("another shell (4 % damping)", 0.30, 0.70, ["contact.friction=0.5"], "other"),
        ),
    ),
    "3d": Scene(
        "3d",
        "3D paper mill, 1 + 3 s runs",
        (
            "simulation.dimensions=3",
            "simulation.dt_s=1e-4",
            "simulation.settle_s=1",
            "simulation.duration_s=3",
            MICS4,
        ),
        (0.25, 0.30, 0.35),
        (0.70,),
        (0.3, 0.5, 0.7),
        (
            ("friction 0.5 (the library's)", 0.30, 0.70, ["contact.friction=0.5"], "lib"),
            ("friction 0.4", 0.28, 0.70, ["contact.friction=0.4"], "lib"),
            ("friction 0.6", 0.32, 0.70, ["contact.friction=0.6"], "lib"),
            # the automatic step of the Hertz-Mindlin contact (1.6e-5 s here)
            ("Hertz-Mindlin contacts", 0.30, 0.70, [*HERTZ, "simulation.dt_s=auto"], "lib"),
            ("another shell (4 % damping)", 0.30, 0.70, ["contact.friction=0.5"], "other"),
            # near the friction range's edges, where the uniform prior over the friction
            # does not already centre the marginalised toe, shoulder and power on the truth
            ("friction 0.32", 0.27, 0.70, ["contact.friction=0.32"], "lib"),
            ("friction 0.68", 0.33, 0.70, ["contact.friction=0.68"], "lib"),
            ("Hertz-Mindlin, e 0.6, E 20 MPa", 0.28, 0.70, list(HERTZ_STIFF), "lib"),
        ),
    ),
}
#: the LAMMPS charges of ``--lammps`` (3D scene): label, filling, speed fraction, overrides;
#: the first at the library's friction, the second at another (kept in lammps.sim.h5 and
#: lammps1.sim.h5)
LAMMPS_CASES = (
    ("LAMMPS engine", 0.32, 0.70, ("contact.friction=0.5",)),
    ("LAMMPS engine, friction 0.4", 0.27, 0.70, ("contact.friction=0.4",)),
)
#: seeds of the library heard through the load field (its DEM runs are the hertz library's
#: friction-0.5 runs of these seeds, simulated again and kept: 1-3 min of CPU each)
LAMMPS_LIBRARY_SEEDS = 2
#: the default scene (``make bench``, ``bench_infer``'s full run)
SCENE = "2d"
KEYS = ("filling", "toe_deg", "shoulder_deg", "power_w")
#: the targets of issue 27 (the power relative)
TARGETS = {"filling": 0.03, "toe_deg": 5.0, "shoulder_deg": 5.0, "power_w": 0.07}


def _bank(path: Path, damping: float) -> Path:
    """The thin-ring shell's true response (tests/io_helpers.true_bank_file), 8 kHz,
    5-degree steps; kept when it exists."""
    if path.exists():
        return path
    sys.path.insert(0, str(ROOT / "tests"))
    from io_helpers import true_bank_file

    return true_bank_file(path, damping, fs=8000.0)


def _held_out(work: Path, bank: Path, other: Path, scene: Scene) -> list:
    """The held-out recordings as library-run files (their truth and features), made as
    tasks; the other shell's recording reuses the library shell's simulation."""
    from millacoustic import schema
    from millacoustic.inverse.library import library_run, run_is_complete
    from millacoustic.tasks import Task, run_tasks

    d = work / "heldout"
    d.mkdir(parents=True, exist_ok=True)
    tasks, paths = [], []
    for i, (label, f, s, over, which) in enumerate(scene.cases):
        sub = d / ("other" if which == "other" else "lib")
        sub.mkdir(exist_ok=True)
        p = sub / f"case{i if which == 'lib' else 0}.h5"
        paths.append(p)
        if run_is_complete(p):
            continue
        b = other if which == "other" else bank
        keys = {o.split("=", 1)[0] for o in over}  # a case's own setting wins
        over = [*(o for o in scene.base if o.split("=", 1)[0] not in keys), *over]
        args = (str(PAPER), over, str(b), str(p), f, s, scene.held_out_seed, str(d / "sims"))
        tasks.append(Task(f"case{i}", library_run, args, {"case": label}))
    lib = [t for t in tasks if "/other/" not in t.args[3]]
    run_tasks(lib, progress=scene.name != "2d", desc="held out")
    # then the other shell's, which hears the simulation of case 0 (kept in sims)
    run_tasks([t for t in tasks if t not in lib], workers=0, progress=False, desc="held out")
    return [schema.read_lab(p) for p in paths]


def _library(
    work: Path, bank: Path, scene: Scene, name: str = "library_vary", over=()
) -> tuple[Path, float]:
    """The scene's library over the frictions in ``work/name`` (its runs' settings the
    scene's, then ``over``, which replace those of the same keys): folder, wall time (s)."""
    from millacoustic.inverse.library import build_library

    t0 = time.perf_counter()
    keys = {o.split("=", 1)[0] for o in over}
    out = work / name
    build_library(
        PAPER,
        out,
        bank=bank,
        fillings=list(scene.fillings),
        speed_fractions=list(scene.speeds),
        seeds=scene.seeds,
        progress=scene.name != "2d",
        profile="config",
        overrides=[*(o for o in scene.base if o.split("=", 1)[0] not in keys), *over],
        vary={"contact.friction": list(scene.frictions)},
    )
    return out, time.perf_counter() - t0


def _hertz_library(work: Path, bank: Path, scene: Scene) -> Path:
    """The library's states and frictions again with Hertz-Mindlin contacts
    (:data:`HERTZ_LIBRARY`), in ``work/library_hertz``."""
    return _library(work, bank, scene, "library_hertz", HERTZ_LIBRARY)[0]


def _with_contact_model(runs, model: str) -> list:
    """The runs with ``contact.model`` among their nuisances (as ``millac library --vary
    contact.model=linear,hertz_mindlin`` records it), for a library over both models built
    as two, each model at its own step."""
    import dataclasses

    from millacoustic.inverse.model import run_nuisance

    return [
        dataclasses.replace(
            r,
            attrs={**r.attrs, "nuisance": json.dumps({**run_nuisance(r), "contact.model": model})},
        )
        for r in runs
    ]


def _models(vary: Path, hertz: Path | None = None):
    """The plain library (the friction-0.5 runs of the varied one, without their nuisance)
    under the old and the new model, and the nuisance-aware one; with ``hertz`` (the
    Hertz-Mindlin library of :func:`_hertz_library`) also the library over the contact
    model."""
    import dataclasses

    from millacoustic.inverse.library import load_runs
    from millacoustic.inverse.model import LibraryModel, run_nuisance

    runs = load_runs(vary)
    plain = []
    for r in runs:
        if abs(run_nuisance(r)["contact.friction"] - 0.5) < 1e-9:
            attrs = {k: v for k, v in r.attrs.items() if k != "nuisance"}
            plain.append(dataclasses.replace(r, attrs=attrs))
    models = {
        "plain, model before": LibraryModel(plain, robust=False),
        "plain": LibraryModel(plain),
        "vary friction": LibraryModel(runs),
    }
    if hertz is not None:
        both = _with_contact_model(runs, "linear")
        both += _with_contact_model(load_runs(hertz), "hertz_mindlin")
        models["vary friction and contact model"] = LibraryModel(both)
    return models


def _row_and_record(case: str, name: str, a, truth: dict, cells: list[str], **extra):
    """One recording inferred by one model: its table row (the cells, in-library with the
    edge flag, the tempering) and its record for results.json."""
    edge = f", edge {a.at_edge}" if a.at_edge else ""
    row = (
        f"| {case} | {name} | {' | '.join(cells)} | "
        f"{str(not a.reasons).lower()}{edge} | {a.posterior.tau:.1f} |"
    )
    record = {
        "case": case,
        "model": name,
        "truth": truth,
        "predicted": {k: [a.predictions[k].value, a.predictions[k].sigma] for k in KEYS},
        "tau": a.posterior.tau,
        "reasons": a.reasons,
        **extra,
    }
    return row, record


def nuisance_rows(
    work: Path, scene: Scene | None = None, contact_model: bool = False
) -> tuple[list[str], dict]:
    """The tables of this benchmark (markdown lines) and a summary; with ``contact_model``
    also the library over the contact model (:func:`_hertz_library`)."""
    from millacoustic.inverse.library import run_features

    scene = scene or SCENES[SCENE]
    work.mkdir(parents=True, exist_ok=True)
    bank = _bank(work / "bank.h5", 0.10)
    other = _bank(work / "bank_other.h5", 0.04)
    t0 = time.perf_counter()
    vary, lib_wall = _library(work, bank, scene)
    hertz = _hertz_library(work, bank, scene) if contact_model else None
    held = _held_out(work, bank, other, scene)
    wall = time.perf_counter() - t0
    models = _models(vary, hertz)
    rows, z = [], {m: {k: [] for k in KEYS} for m in models}
    err = {m: {k: [] for k in KEYS} for m in models}
    raw = []
    for (label, *_), rec in zip(scene.cases, held, strict=True):
        feats = run_features(rec)
        truth = {k: float(rec.attrs[k]) for k in KEYS}
        for name, model in models.items():
            a = model.assess(feats)
            cells = []
            for k in KEYS:
                p = a.predictions[k]
                e = p.value - truth[k]
                e_rel = e / truth[k] if k == "power_w" else e
                err[name][k].append(e_rel)
                z[name][k].append(e / p.sigma)
                fmt = ".3f" if k == "filling" else ".1f"
                cells.append(
                    f"{e_rel:+{fmt}}"
                    + (" rel" if k == "power_w" else "")
                    + f" ({abs(e) / p.sigma:.1f})"
                )
            row, record = _row_and_record(label, name, a, truth, cells, nuisance=a.nuisance)
            rows.append(row)
            raw.append(record)
    summary = []
    for name in models:
        cells = []
        for k in KEYS:
            e, zz = np.array(err[name][k]), np.array(z[name][k])
            within = int(np.sum(np.abs(e) <= TARGETS[k]))
            cells.append(
                f"{np.sqrt(np.mean(e**2)):.3g} / {np.sqrt(np.mean(zz**2)):.2f} "
                f"({within} of {e.size})"
            )
        summary.append(f"| {name} | {' | '.join(cells)} |")
    from scipy.stats import chi2

    n = len(scene.cases)
    lo, hi = np.sqrt(chi2.ppf([0.05, 0.95], n) / n)
    p_hm = [  # the contact model's posterior, on the library over both
        (x["case"], x["nuisance"]["contact.model"]["hertz_mindlin"])
        for x in raw
        if x["model"] == "vary friction and contact model"
    ]
    sens = models["vary friction"].sensitivity()
    fr = f"{min(scene.frictions):g}-{max(scene.frictions):g}"
    info = {
        "wall_s": wall,
        "library_wall_s": lib_wall,
        "load": os.getloadavg()[0],
        "library_runs": len(models["vary friction"].runs),
        "cv_rms_error": {m: v.rmse for m, v in models.items()},
        "cases": raw,
    }
    (work / "results.json").write_text(json.dumps(info, indent=1, default=str))
    return rows + [""] + [
        "RMS over the recordings, error / (|error| / σ) (the power's error relative; in "
        "brackets the recordings within the target: filling ±0.03, toe and shoulder 5°, "
        "power 7 %):",
        "",
        "| library, model | filling | toe [°] | shoulder [°] | power |",
        "|---|---|---|---|---|",
        *summary,
        "",
        f"With honest σ (|error|/σ standard normal), the RMS |error|/σ of {n} recordings "
        f"falls within {lo:.2f}..{hi:.2f} nine times in ten (χ² of {n} degrees of freedom): "
        "the band against which to read the 0.7-1.4 target on so few recordings.",
        "",
        f"Sensitivity of the filling's features to the friction (change across {fr} over "
        "the change across the fillings): "
        + ", ".join(f"`{k}` {v:.2f}" for k, v in sens.items())
        + ".",
        *(
            [
                "",
                "The contact model's posterior probability of Hertz-Mindlin (the library over "
                "both, prior 0.5): " + ", ".join(f"{lab} {pr:.2f}" for lab, pr in p_hm) + ".",
            ]
            if p_hm
            else []
        ),
    ], info


def _recording_config(scene: Scene, filling: float, speed: float, over, seed: int):
    """The config of a held-out recording (as :func:`_held_out` makes it)."""
    from millacoustic.config import load_config

    keys = {o.split("=", 1)[0] for o in over}
    base = [o for o in scene.base if o.split("=", 1)[0] not in keys]
    return load_config(
        PAPER,
        [
            *base,
            *over,
            f"charge.filling={filling}",
            f"mill.speed_fraction_critical={speed}",
            f"simulation.seed={int(seed)}",
            "output.snapshot_rate_hz=0",
        ],
    )


def _lammps_sim(work: Path, scene: Scene, i: int = 0) -> tuple[Path, float | None]:
    """The sim.h5 of LAMMPS charge ``i`` of :data:`LAMMPS_CASES` (kept; simulated when
    missing): path, wall time (s) of its run here or None when it was kept."""
    from millacoustic.engines.lammps.reader import simulate_lammps
    from millacoustic.inverse.library import reusable_sim

    _, f, s, over = LAMMPS_CASES[i]
    cfg = _recording_config(scene, f, s, over, scene.held_out_seed)
    sim = work / "lammps" / f"lammps{i or ''}.sim.h5"
    if reusable_sim(sim, cfg.text) is not None:
        return sim, None
    sim.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    simulate_lammps(cfg, sim, force=True)
    return sim, time.perf_counter() - t0


def hear_sim(sim: Path, bank: Path, speed_rpm: float, critical_rpm: float, pulse: str) -> dict:
    """A kept simulation heard through ``bank`` as the library hears its runs (quasi-static
    load removed; ``pulse``), observed as infer observes a recording: its features and its
    own truth (toe and shoulder of its lab load profile, its mean power)."""
    import tempfile

    import h5py

    from millacoustic import schema
    from millacoustic.analysis.charge import lab_load_profile, toe_and_shoulder
    from millacoustic.inverse.observe import features, observe
    from millacoustic.synthesis.stage import synth

    with tempfile.TemporaryDirectory() as tmp:
        sig = Path(tmp) / "signal.h5"
        synth(sim, bank, sig, pulse=pulse, quasi_static="remove", force=True)
        obs = observe(sig, schema.read_bank(bank), known_speed_rpm=speed_rpm)
    toe, shoulder = toe_and_shoulder(*lab_load_profile(sim))
    with h5py.File(sim, "r") as fh:
        power = float(fh.attrs["mean_power_w"])
        engine = str(fh.attrs.get("engine", "millac"))
    truth = {"toe_deg": float(toe), "shoulder_deg": float(shoulder), "power_w": power}
    return {"features": features(obs, critical_rpm), "truth": truth, "engine": engine}


def lammps_rows(work: Path, scene: Scene) -> tuple[list[str], dict]:
    """The LAMMPS charge inferred through the library heard with Hertz pulses and through the
    same runs heard through the load field (markdown lines and a summary)."""
    import dataclasses

    from millacoustic.inverse.library import build_library, load_runs, run_name
    from millacoustic.inverse.model import LibraryModel, run_nuisance

    bank = _bank(work / "bank.h5", 0.10)
    lam = work / "lammps"
    t0 = time.perf_counter()
    nu = {"contact.friction": 0.5}
    build_library(
        PAPER,
        lam / "library_load",
        bank=bank,
        fillings=list(scene.fillings),
        speed_fractions=list(scene.speeds),
        seeds=LAMMPS_LIBRARY_SEEDS,
        overrides=list(scene.base),
        vary={k: [v] for k, v in nu.items()},  # the names and settings of the hertz runs
        progress=True,
        profile="config",
        sims=lam / "sims",
        pulse="load",
    )
    lib_wall = time.perf_counter() - t0
    sims = [_lammps_sim(work, scene, i) for i in range(len(LAMMPS_CASES))]
    lammps_wall = sum(w for _, w in sims if w is not None) or None

    def plain(runs):
        keep = [
            r
            for r in runs
            if abs(run_nuisance(r).get("contact.friction", 0.5) - 0.5) < 1e-9
            and int(r.attrs["seed"]) < LAMMPS_LIBRARY_SEEDS
        ]
        return [
            dataclasses.replace(r, attrs={k: v for k, v in r.attrs.items() if k != "nuisance"})
            for r in keep
        ]

    hertz_runs, load_runs_ = (
        plain(load_runs(work / "library_vary")),
        plain(load_runs(lam / "library_load")),
    )
    # the same DEM runs: each load-heard run's power is the hertz run's of the same name
    by_name = {run_name(r.attrs["filling"], r.attrs["speed_fraction_critical"],
                        r.attrs["seed"], nu): r for r in hertz_runs}  # fmt: skip
    same = [
        abs(float(r.attrs["power_w"]) - float(by_name[k].attrs["power_w"]))
        for r in load_runs_
        if (
            k := run_name(
                r.attrs["filling"], r.attrs["speed_fraction_critical"], r.attrs["seed"], nu
            )
        )
        in by_name  # fmt: skip
    ]
    models = {"heard with Hertz pulses": LibraryModel(hertz_runs),
              "heard through the load field": LibraryModel(load_runs_)}  # fmt: skip
    recs = []
    for (label, f, s, over), (sim, _) in zip(LAMMPS_CASES, sims, strict=True):
        cfg = _recording_config(scene, f, s, over, scene.held_out_seed)
        heard = hear_sim(sim, bank, cfg.speed_rpm, cfg.critical_speed_rpm, "load")
        recs.append((f"{label}, filling {f:g}, load field", f, heard))
    control = scene.cases[0]
    recs.append(
        (
            f"millac, {control[0]}, filling {control[1]:g}, load field",
            control[1],
            hear_sim(work / "heldout" / "sims" / "case0.sim.h5", bank, cfg.speed_rpm,
                     cfg.critical_speed_rpm, "load"),
        )
    )  # fmt: skip
    rows, raw = [], []
    for name_rec, filling, rec in recs:
        truth = {"filling": filling, **rec["truth"]}
        for name, model in models.items():
            a = model.assess(rec["features"])
            cells = []
            for k in KEYS:
                p = a.predictions[k]
                e = p.value - truth[k]
                fmt = ".3f" if k == "filling" else ".1f"
                # value ± sigma, then error (|error| / sigma); the power's error in %
                err = f"{100 * e / truth[k]:+.1f} %" if k == "power_w" else f"{e:+{fmt}}"
                cells.append(f"{p.value:{fmt}} ± {p.sigma:{fmt}}: {err} ({abs(e) / p.sigma:.1f})")
            row, record = _row_and_record(name_rec, name, a, truth, cells)
            rows.append(row)
            raw.append(record)
    info = {
        "library_load_wall_s": lib_wall,
        "lammps_wall_s": lammps_wall,
        "load": os.getloadavg()[0],
        "same_runs_max_power_diff_w": max(same) if same else None,
        "library_runs": len(load_runs_),
        "lammps_truth": [r[2]["truth"] for r in recs[: len(LAMMPS_CASES)]],
        "cases": raw,
    }
    (lam / "results.json").write_text(json.dumps(info, indent=1, default=str))
    truths = "; ".join(
        f"{lab} at {f:g} ({r[2]['engine']}): toe {r[2]['truth']['toe_deg']:.1f}°, shoulder "
        f"{r[2]['truth']['shoulder_deg']:.1f}°, power {r[2]['truth']['power_w']:.1f} W"
        for (lab, f, *_), r in zip(LAMMPS_CASES, recs, strict=False)
    )
    return [
        f"The LAMMPS charges ({truths}), the library's {len(load_runs_)} friction-0.5 runs "
        "heard both ways (the same DEM runs: their powers differ by at most "
        f"{info['same_runs_max_power_diff_w']:.3g} W)"
        + (f"; the LAMMPS runs took {lammps_wall:.0f} s here" if lammps_wall else "")
        + ".",
        "",
        "Cells: inferred ± σ: error (|error| / σ).",
        "",
        "| recording | library | filling | toe [°] | shoulder [°] | power [W] | in_library | τ |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
    ], info


def main(
    work: Path | None = None,
    scene: str = SCENE,
    seeds: int | None = None,
    lammps: bool = False,
    contact_model: bool = False,
) -> str:
    import dataclasses

    sc = SCENES[scene] if seeds is None else dataclasses.replace(SCENES[scene], seeds=seeds)
    default = "bench_infer_nuisance" + ("" if scene == SCENE else f"_{scene}")
    work = work or ROOT / "out" / default
    rows, info = nuisance_rows(work, sc, contact_model)
    L = [
        f"### A DEM or shell that is not the library's ({sc.title})",
        "",
        f"`benchmarks.bench_infer_nuisance --scene {sc.name} --seeds {sc.seeds}"
        + (" --contact-model" if contact_model else "")
        + "` "
        f"({info['library_runs']} "
        f"library runs and {len(sc.cases)} held-out recordings in {info['wall_s']:.0f} s, "
        f"load average {info['load']:.1f} on 2 cores). Cells: error (|error| / σ); "
        "`in_library`; the likelihood's tempering τ.",
        "",
        "| recording | library, model | filling | toe [°] | shoulder [°] | power | "
        "in_library | τ |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
    ]
    if lammps:
        lrows, _ = lammps_rows(work, sc)
        L += ["", *lrows]
    md = "\n".join(L) + "\n"
    print(md)
    return md


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument(
        "--scene",
        choices=sorted(SCENES),
        default=SCENE,
        help="2d: the 0.6 m slice (default, make bench); 3d: the paper's mill at full scale",
    )
    ap.add_argument(
        "--seeds",
        type=int,
        default=None,
        help="DEM runs per library state (default: the scene's, 1); the finished runs are kept",
    )
    ap.add_argument(
        "--lammps",
        action="store_true",
        help="3d only: also a charge of the LAMMPS engine, heard through the load field and "
        "inferred through the library heard both ways (the LAMMPS run: about 15 min of CPU)",
    )
    ap.add_argument(
        "--contact-model",
        action="store_true",
        help="also a library over the contact model: the states and frictions again with "
        "Hertz-Mindlin contacts (E 15 MPa, e 0.5, at their automatic step), marginalised "
        "with the friction (3d: 9 runs a seed, about 100 s of CPU each)",
    )
    a = ap.parse_args()
    if a.lammps and a.scene != "3d":
        ap.error("--lammps needs --scene 3d (the LAMMPS engine writes only the 3D mill)")
    out = main(a.work, a.scene, a.seeds, a.lammps, a.contact_model)
    name = "bench_infer_nuisance" + ("" if a.scene == SCENE else f"_{a.scene}")
    (ROOT / "out").mkdir(exist_ok=True)
    (ROOT / "out" / f"{name}.md").write_text(out)
    print(json.dumps({"written": f"out/{name}.md"}))
