"""``millac library``: simulations of the user's mill over filling x speed (x seeds), heard
through the user's bank, as the training set of :mod:`.model`.

Each run is one task (:func:`millacoustic.tasks.run_tasks`: a dask LocalCluster over this
machine's cores, or a running scheduler) and one stage file, ``run_filling{F}_speed{S}_seed{K}.h5``
(stage ``library``; docs/schema.md): the DEM in a temporary folder
(:func:`millacoustic.simulate.simulate`), the sound through the bank with Hertz pulses and the
quasi-static load removed (:func:`millacoustic.synth.synth`, as the demo's virtual
experiment), the inversion and features of that sound (:func:`.observe.observe`), and the
simulation's own truth: the revolution-averaged lab load profile, its toe and shoulder
(:mod:`millacoustic.analysis.charge`) and the mean power draw. A run file is written under a
temporary name and renamed when complete, so a rerun skips the finished runs and redoes the
missing, incomplete or unreadable ones. ``library.json`` lists the runs and the failures.
"""

from __future__ import annotations

import json
import logging
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import schema
from ..config import load_config
from ..errors import ParameterError, SchemaError
from ..tasks import Task, failures_line, run_tasks

log = logging.getLogger("millac")

INDEX = "library.json"


def parse_range(text: str, name: str) -> list[float]:
    """``"A:B:N"`` -> N values from A to B inclusive (``"A"`` alone: one value)."""
    parts = str(text).split(":")
    try:
        if len(parts) == 1:
            return [float(parts[0])]
        if len(parts) == 3:
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1:
                raise ValueError
            return [float(x) for x in np.linspace(a, b, n)] if n > 1 else [a]
    except ValueError:
        pass
    raise ParameterError(
        f"{name}={text!r}: expected A:B:N (N values from A to B inclusive, e.g. 0.2:0.4:5) "
        "or one value"
    )


def run_name(filling: float, speed_fraction: float, seed: int) -> str:
    """File name of a run: its parameters."""
    return f"run_filling{filling:.4f}_speed{speed_fraction:.4f}_seed{int(seed)}.h5"


def run_is_complete(path: Path) -> bool:
    """A readable, complete run file."""
    try:
        schema.read_lab(path, stage=schema.STAGE_LIBRARY)
    except SchemaError:
        return False
    return True


def library_run(
    config: str,
    overrides: list[str],
    bank: str,
    out: str,
    filling: float,
    speed_fraction: float,
    seed: int,
) -> dict:
    """One run of the library (a task): simulate, synthesise, invert, write ``out``.

    Returns
    -------
    dict
        The run's state (filling, speed, seed, power_w, toe_deg, shoulder_deg, wall_s).
    """
    from ..analysis.charge import toe_and_shoulder
    from ..report import lab_load_profile
    from ..simulate import simulate
    from ..synth import synth
    from .observe import features, observe

    t_wall = time.perf_counter()
    cfg = load_config(
        config,
        [
            *overrides,
            f"charge.filling={filling}",
            f"mill.speed_fraction_critical={speed_fraction}",
            f"simulation.seed={int(seed)}",
            "output.snapshot_rate_hz=0",
        ],
    )
    out_p = Path(out)
    bk = schema.read_bank(bank)
    with tempfile.TemporaryDirectory(dir=out_p.parent, prefix=".run-") as tmp:
        sim = Path(tmp) / "sim.h5"
        summary = simulate(cfg, sim, progress=False)
        synth(sim, Path(bank), Path(tmp) / "signal.h5", pulse="hertz", quasi_static="remove")
        obs = observe(Path(tmp) / "signal.h5", bk, known_speed_rpm=cfg.speed_rpm)
        lab, load = lab_load_profile(sim)
    toe, shoulder = toe_and_shoulder(lab, load)
    feats = features(obs, cfg.critical_speed_rpm)
    state = {
        "filling": float(filling),
        "speed_fraction_critical": float(speed_fraction),
        "speed_rpm": float(cfg.speed_rpm),
        "seed": int(seed),
        "power_w": float(summary["mean_power_w"]),
        "toe_deg": float(toe),
        "shoulder_deg": float(shoulder),
        "dimensions": int(cfg.simulation.dimensions),
        "balls": int(summary["balls"]),
    }
    schema.write_lab(
        out_p,
        schema.STAGE_LIBRARY,
        {
            schema.LAB_ANGLE.path: lab,
            schema.LAB_LOAD.path: load,
            schema.LAB_DYNAMIC.path: obs.inversion.dynamic_n2,
            schema.LAB_DYNAMIC_UNC.path: obs.inversion.dynamic_sigma_n2,
        },
        attrs={**state, "features": json.dumps(feats)},
        inputs={"bank": bank},
        config_text=cfg.text,
        force=True,
    )
    state["wall_s"] = time.perf_counter() - t_wall
    return state


def build_library(
    config: str | Path,
    outdir: str | Path,
    *,
    bank: str | Path,
    fillings: list[float],
    speed_fractions: list[float],
    seeds: int = 1,
    overrides: list[str] | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    force: bool = False,
    progress: bool = True,
) -> dict:
    """Build (or complete) the library in ``outdir``.

    Every configuration and the bank are checked before the first task. Finished runs are
    kept (``force`` rebuilds them all).

    Returns
    -------
    dict
        Summary: runs planned, built, skipped, failed (with their parameters), wall time.
    """
    overrides = list(overrides or [])
    if seeds < 1:
        raise ParameterError(f"seeds={seeds} must be >= 1")
    schema.read_bank(bank)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    tasks, skipped, plan = [], 0, []
    for f in fillings:
        for s in speed_fractions:
            for k in range(seeds):
                load_config(
                    config,
                    [*overrides, f"charge.filling={f}", f"mill.speed_fraction_critical={s}"],
                )
                p = out / run_name(f, s, k)
                params = {"filling": round(f, 6), "speed_fraction": round(s, 6), "seed": k}
                plan.append({"file": p.name, **params})
                if not force and run_is_complete(p):
                    skipped += 1
                    continue
                tasks.append(
                    Task(
                        p.stem,
                        library_run,
                        (str(config), overrides, str(bank), str(p), f, s, k),
                        params,
                    )
                )
    t0 = time.perf_counter()
    results = run_tasks(
        tasks, scheduler=scheduler, workers=workers, progress=progress, desc="library"
    )
    wall = time.perf_counter() - t0
    failed = [{"run": r.key, **r.params, "error": r.error} for r in results if not r.ok]
    index = {
        "config": str(Path(config).resolve()),
        "overrides": overrides,
        "bank": str(Path(bank).resolve()),
        "bank_sha256": schema.sha256_file(bank),
        "fillings": fillings,
        "speed_fractions": speed_fractions,
        "seeds": seeds,
        "runs": plan,
        "failed": failed,
        "last_build_wall_s": wall,
        "last_build_tasks": len(tasks),
    }
    with schema.atomic_path(out / INDEX, force=True, suffix=".json") as tmp:
        tmp.write_text(json.dumps(index, indent=2) + "\n")
    summary = {
        "runs": len(plan),
        "built": sum(r.ok for r in results),
        "skipped": skipped,
        "failed": len(failed),
        "wall_time_s": wall,
        "output": str(out),
    }
    if failed:
        summary["failures"] = failures_line(results)
    return summary


def load_runs(libdir: str | Path) -> list[schema.LabData]:
    """The complete run files of a library folder (incomplete ones are skipped, said)."""
    d = Path(libdir)
    if not d.is_dir():
        raise SchemaError(f"{d}: no such library folder; build it with millac library")
    runs = []
    for p in sorted(d.glob("run_*.h5")):
        try:
            runs.append(schema.read_lab(p, stage=schema.STAGE_LIBRARY))
        except SchemaError as exc:
            log.warning("%s; left out of the library", exc)
    if len(runs) < 3:
        raise SchemaError(
            f"{d}: {len(runs)} complete run(s); the library's model needs at least 3 "
            "(rerun millac library to finish it)"
        )
    return runs
