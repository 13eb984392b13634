"""Parameter series on one mill: power draw against speed, filling, dimension.

A series file (``configs/series.yaml``) names a base configuration, overrides applied to
every run, and series that each vary one key over a list of values. Every run is a DEM
simulation in memory (no sim.h5), run as a task of :func:`millacoustic.tasks.run_tasks`
(a dask LocalCluster over this machine's cores by default, or a running scheduler); a run
that fails is reported with its parameters and left out of the table; the table of mean power (both estimates), ball count,
wall time and throughput is written as ``series.md`` and ``series.json`` and drawn as
``series.png`` (power against the varied value, one panel per series).

Each finished run also keeps its row in ``OUTDIR/series-runs/`` (with a digest of its
configuration): Ctrl-C stops the series within seconds, and the same command then
continues, running only what was not finished (``--force``: all again).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import yaml

from .config import load_config
from .errors import ConfigError
from .outfolder import check_folder, staged_folder
from .tasks import Task, failures_line, run_tasks

#: the files ``series`` writes in its output folder
OWN_FILES = ("series.md", "series.png", "series.json")

log = logging.getLogger("millac")


def load_series(path: str | Path) -> tuple[Path, list[str], dict[str, tuple[str, list]]]:
    """Read a series file: (base config path, overrides, {name: (key, values)})."""
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the series file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(doc, dict) or "base" not in doc or "series" not in doc:
        raise ConfigError(f"{p}: expected keys 'base', 'series' (and optionally 'overrides')")
    unknown = set(doc) - {"base", "overrides", "series"}
    if unknown:
        raise ConfigError(
            f"{p}: unknown key '{sorted(unknown)[0]}'; known: base, overrides, series"
        )
    base = (p.parent / str(doc["base"])).resolve()
    overrides = [str(o) for o in doc.get("overrides") or []]
    series = {}
    for name, s in (doc["series"] or {}).items():
        if not isinstance(s, dict) or set(s) != {"key", "values"} or not s["values"]:
            raise ConfigError(f"{p}: series '{name}' needs 'key' and a non-empty list 'values'")
        series[str(name)] = (str(s["key"]), list(s["values"]))
    if not series:
        raise ConfigError(f"{p}: 'series' is empty")
    return base, overrides, series


#: folder of OUTDIR that keeps each finished run's row, so that a rerun continues
RUNS_DIR = "series-runs"


def _run_digest(cfg_text: str, key: str, value) -> str:
    """What a kept row was computed from: the run's configuration (its text) and value."""
    import hashlib

    return hashlib.sha256(json.dumps([cfg_text, key, value]).encode()).hexdigest()


def _kept_row(path: Path, digest: str) -> dict | None:
    """The row kept at ``path`` when it was computed from ``digest``; else None."""
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("digest") != digest:
        return None
    return doc.get("row") if isinstance(doc.get("row"), dict) else None


def _series_run(
    base: str,
    overrides: list[str],
    name: str,
    key: str,
    value,
    keep: str | None = None,
    digest: str = "",
) -> dict:
    """One run of a series (a task): the row of the table; kept as JSON at ``keep``."""
    from .dem.stage import run_in_memory

    cfg = load_config(base, [*overrides, f"{key}={json.dumps(value)}"])
    log.info(
        "series %s: %s = %s (%d balls, %dD)",
        name,
        key,
        value,
        cfg.ball_count,
        cfg.simulation.dimensions,
    )
    s, _ = run_in_memory(cfg, threads=1)  # one thread a run: the runs share the cores
    row = {
        "series": name,
        "key": key,
        "value": value,
        "balls": s["balls"],
        "dimensions": s["dimensions"],
        "fraction_critical": cfg.fraction_critical,
        "speed_rpm": cfg.speed_rpm,
        "mean_power_w": s["mean_power_w"],
        "mean_power_arm_w": s["mean_power_arm_w"],
        "wall_time_s": s["wall_time_s"],
        "particle_steps_per_s": s["particle_steps_per_s"],
    }
    if keep is not None:
        from . import schema

        with schema.atomic_path(keep, force=True, suffix=".json") as tmp:
            tmp.write_text(json.dumps({"digest": digest, "row": row}) + "\n")
    return row


def run_series(
    path: str | Path,
    outdir: str | Path,
    *,
    force: bool = False,
    only: list[str] | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = False,
) -> dict:
    """Run every series of ``path``; write series.md, series.json and series.png in ``outdir``.

    Every configuration is validated before the first run, so a bad value fails at once.
    The runs are tasks (:func:`millacoustic.tasks.run_tasks`): on a LocalCluster of
    ``workers`` processes (``None``, the default: one per core), in this process
    (``workers = 0``) or on a running ``scheduler``.

    Returns
    -------
    dict
        Summary: runs, total wall time, output folder, and the failed runs if any.
    """
    from .plotting import series_figure

    base, overrides, series = load_series(path)
    if only:
        missing = [n for n in only if n not in series]
        if missing:
            raise ConfigError(f"{path}: no series named '{missing[0]}'; known: {', '.join(series)}")
        series = {n: series[n] for n in only}
    outdir = Path(outdir)
    check_folder(outdir, OWN_FILES, force=force)  # before any run
    tasks, kept = [], {}
    runs_dir = outdir / RUNS_DIR
    for name, (key, values) in series.items():
        for i, v in enumerate(values):
            cfg = load_config(base, [*overrides, f"{key}={json.dumps(v)}"])  # validate first
            task_key = f"series-{name}-{i}"
            digest = _run_digest(cfg.text, key, v)
            row = None if force else _kept_row(runs_dir / f"{task_key}.json", digest)
            if row is not None:
                kept[task_key] = row
                continue
            tasks.append(
                Task(
                    task_key,
                    _series_run,
                    (
                        str(base),
                        overrides,
                        name,
                        key,
                        v,
                        str((runs_dir / f"{task_key}.json").resolve()),
                        digest,
                    ),
                    {"series": name, key: v},
                )  # fmt: skip
            )
    if kept:
        log.info("%s: %d finished run(s) of an earlier, stopped series reused", outdir, len(kept))
    runs_dir.mkdir(parents=True, exist_ok=True)
    try:
        results = run_tasks(
            tasks, scheduler=scheduler, workers=workers, progress=progress, desc="series"
        )
    except KeyboardInterrupt:
        done = len(list(runs_dir.glob("series-*.json")))
        log.warning(
            "%s: %d run(s) are finished and kept in %s; rerun the same command to go on",
            outdir,
            done,
            runs_dir,
        )
        raise
    by_key = {r.key: r for r in results}
    rows = []
    for name, (_key, values) in series.items():  # the order of the series file
        for i in range(len(values)):
            k = f"series-{name}-{i}"
            if k in kept:
                rows.append(kept[k])
            elif k in by_key and by_key[k].ok:
                rows.append(by_key[k].value)
    md = [f"# Series on {base.name}", "", f"Overrides: {', '.join(overrides) or 'none'}.", ""]
    for name in series:
        md += [
            f"## {name} ({series[name][0]})",
            "",
            "| value | balls | speed [rpm] | % critical | power (torque) [W] | "
            "power (torque arm) [W] | wall [s] |",
            "|---|---|---|---|---|---|---|",
        ]
        md += [
            f"| {r['value']} | {r['balls']} | {r['speed_rpm']:.3g} | "
            f"{100 * r['fraction_critical']:.0f} | {r['mean_power_w']:.1f} | "
            f"{r['mean_power_arm_w']:.1f} | {r['wall_time_s']:.1f} |"
            for r in rows
            if r["series"] == name
        ]
        md.append("")
    # the three files commit as a whole (series.json last), never over another run's
    # without --force (millacoustic.outfolder)
    with staged_folder(outdir, OWN_FILES, marker="series.json", force=force) as stage:
        (stage / "series.md").write_text("\n".join(md) + "\n")
        series_figure(rows, stage / "series.png")
        (stage / "series.json").write_text(
            json.dumps({"base": str(base), "overrides": overrides, "runs": rows}, indent=2) + "\n"
        )
    out = {
        "runs": len(rows),
        "wall_time_s": sum(r["wall_time_s"] for r in rows),
        "output": str(outdir),
    }
    if failures_line(results):
        out["failed"] = failures_line(results)
    return out
