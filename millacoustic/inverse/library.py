"""``millac library``: simulations of the user's mill over filling x speed (x seeds), heard
through the user's bank, as the training set of :mod:`.model`.

Each run is one task (:func:`millacoustic.tasks.run_tasks`: a dask LocalCluster over this
machine's cores, or a running scheduler) and one stage file, ``run_filling{F}_speed{S}_seed{K}.h5``
(stage ``library``; docs/schema.md): the DEM in a temporary folder
(:func:`millacoustic.dem.stage.simulate`), the sound through the bank with Hertz pulses (or the load field
alone, ``pulse``) and the quasi-static load removed (:func:`millacoustic.synthesis.stage.synth`, as the demo's virtual
experiment), the inversion and features of that sound (:func:`.observe.observe`), and the
simulation's own truth: the revolution-averaged lab load profile, its toe and shoulder
(:mod:`millacoustic.analysis.charge`) and the mean power draw. A run file is written under a
temporary name and renamed when complete, so a rerun skips the finished runs and redoes the
missing, incomplete or unreadable ones. ``library.json`` lists the runs and the failures.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import re
import time
from pathlib import Path

import numpy as np

from .. import bankmodels, schema
from ..config import load_config
from ..defaults import (
    FILLINGS,
    LIBRARY_PROFILE,
    LIBRARY_PULSE,
    LIBRARY_PULSES,
    SEEDS,
    SPEED_FRACTIONS,
)
from ..errors import ParameterError, SchemaError
from ..outfolder import clean_stale_scratch, scratch_dir
from ..tasks import Task, failures_line, run_tasks

log = logging.getLogger("millac")

#: the run settings a library's simulations start from, before the user's ``--set``:
#: ``inverse`` is what docs/infer.md measured sound for the inverse (3D: a 2D slice
#: biases the shoulder by 6 deg and the power by 16 %; 8 s recorded after 3 s settling:
#: toe and shoulder repeat within 0.2 deg and the power within 1 % from seed to seed);
#: ``config`` takes the config's own settings (its 30 s 2D run is for ``simulate``)
LIBRARY_PROFILES: dict[str, tuple[str, ...]] = {
    "inverse": (
        "simulation.dimensions=3",
        "simulation.dt_s=1e-4",
        "simulation.duration_s=8",
        "simulation.settle_s=3",
    ),
    "config": (),
}

#: turns of the mill a run must settle before it records for its sound to be steady: after
#: 1 s of settling (0.4 turn at 24 rpm) the paper's 3D charge's first 3 s read the power's
#: first circular order (modulation_sin) 0.12 and its median angle 6 deg off the steady
#: sound of the same simulation's later seconds (docs/benchmarks/infer.md, "calibrate at
#: full scale"), from 1 turn on closer, from 1.6 turns on alike; the library's inverse
#: profile settles 3 s, 1.2 turns at 24 rpm
SETTLE_TURNS_MIN = 1.1

INDEX = "library.json"


def settle_warning(settle_s: float, speed_rpm: float) -> str | None:
    """A warning when runs settling ``settle_s`` at ``speed_rpm`` record before the sound is
    steady (:data:`SETTLE_TURNS_MIN`), with the fix; None otherwise."""
    turns = float(settle_s) * float(speed_rpm) / 60.0
    if turns >= SETTLE_TURNS_MIN:
        return None
    need = SETTLE_TURNS_MIN * 60.0 / float(speed_rpm)
    return (
        f"the runs settle {settle_s:g} s ({turns:.2f} turns at {speed_rpm:.3g} rpm) before they "
        f"record: the sound's angle features drift for about the first {SETTLE_TURNS_MIN:g} "
        "turns after the charge is dropped (docs/benchmarks/infer.md), while a running "
        "mill's recording is steady; set --set simulation.settle_s="
        f"{math.ceil(need):d} or more"
    )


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


def parse_vary(text: str) -> tuple[str, list[float] | list[str]]:
    """``"key=A:B:N"`` (N values from A to B inclusive) or ``"key=v1,v2,..."`` -> the key and
    its values (a nuisance parameter of the library: ``millac library --vary``). A list of
    words is a categorical nuisance (``contact.model=linear,hertz_mindlin``,
    ``mill.lifters.profile=rectangular,trapezoid``): its values stay text, and the config
    checks them."""
    key, sep, rest = str(text).partition("=")
    key = key.strip()
    if not sep or not key or not rest.strip():
        raise ParameterError(
            f"--vary {text!r}: expected KEY=A:B:N or KEY=V1,V2,... "
            "(e.g. --vary contact.friction=0.3:0.7:3)"
        )
    if "," in rest:
        words = [v.strip() for v in rest.split(",") if v.strip()]
        try:
            values = [float(v) for v in words]
        except ValueError:
            if any(is_number(v) for v in words):
                raise ParameterError(
                    f"--vary {text!r}: the values {rest!r} mix numbers and words; give "
                    "numbers (0.3,0.5,0.7) or the categories of a text key "
                    "(contact.model=linear,hertz_mindlin)"
                ) from None
            values = words
    else:
        values = parse_range(rest, f"--vary {key}")
    if len(set(values)) < 2:
        raise ParameterError(
            f"--vary {text!r}: a nuisance needs at least two values (one value: use --set)"
        )
    return key, values


def is_number(text: str) -> bool:
    """Whether ``text`` reads as a number (a --vary value, not a category)."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def _value(v: float | str) -> str:
    """A config value as the override's text (12.0 -> 12, so integer keys take it; a
    category as it is)."""
    return v if isinstance(v, str) else format(float(v), ".12g")


def run_name(filling: float, speed_fraction: float, seed: int, nuisance: dict | None = None) -> str:
    """File name of a run: its parameters (and its nuisance values, when the library varies
    some)."""
    nu = "".join(f"_{k}{_value(v)}" for k, v in sorted((nuisance or {}).items()))
    return f"run_filling{filling:.4f}_speed{speed_fraction:.4f}{nu}_seed{int(seed)}.h5"


def bank_identity(bank: schema.BankData) -> str:
    """The identity of a bank's content: SHA-256 of its responses, angles, band, sample rate
    and modal model (with the bank model that synthesis and infer use on it).

    Unlike the file's hash it does not change with the file's creation time or path: a bank
    fitted again from the same hammer test is the same bank.
    """
    import hashlib

    h = hashlib.sha256()

    def add(name, a):
        a = np.ascontiguousarray(np.asarray(a))
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())

    add("ir", np.asarray(bank.ir, np.float64))
    add("phi_deg", np.asarray(bank.phi_deg, np.float64))
    add("band_hz", np.asarray(bank.band_hz, np.float64))
    add("sample_rate_hz", np.float64(bank.sample_rate_hz))
    h.update(f"method:{bankmodels.best(bank)}".encode())
    m = bank.model
    if m is not None:
        for name in ("order", "kind", "order_ir", "pole_hz", "pole_damping", "pole_order"):
            if getattr(m, name) is not None:
                add(name, getattr(m, name))
        attrs = {
            k: (v.tolist() if hasattr(v, "tolist") else v)
            for k, v in sorted((m.attrs or {}).items())
            if not any(w in k for w in ("created", "date", "time", "version", "host"))
        }
        h.update(json.dumps(attrs, sort_keys=True, default=str).encode())
    return h.hexdigest()


def run_is_complete(
    path: Path,
    bank_sha256: str | None = None,
    bank_id: str | None = None,
    pulse: str | None = None,
) -> bool:
    """A readable, complete run file (heard through the bank of ``bank_id``, its content's
    identity, :func:`bank_identity`; or for a run without one, of the file ``bank_sha256``;
    and, with ``pulse``, with that pulse model: :func:`run_pulse`).

    A run heard through another bank or another pulse model is not finished: its features
    belong to another shell or another hearing.
    """
    try:
        run = schema.read_lab(path, stage=schema.STAGE_LIBRARY)
    except SchemaError:
        return False
    if bank_id is not None and "bank_id" in run.attrs:
        same = run.attrs["bank_id"] == bank_id
    else:
        same = bank_sha256 is None or run.attrs.get("bank_sha256", bank_sha256) == bank_sha256
    if not same:
        log.info("%s was heard through another bank; it is rebuilt", path)
        return False
    if pulse is not None and run_pulse(run) != pulse:
        log.info("%s was heard with pulse=%s, not %s; it is rebuilt", path, run_pulse(run), pulse)
        return False
    if run.envelope is None:
        log.info("%s lacks the compressed envelope (an earlier millac's run); it is rebuilt", path)
        return False
    return True


def run_pulse(run: schema.LabData) -> str:
    """The pulse model a library run was heard with (a run of a millac before its ``pulse``
    attribute: ``hertz``, the only one then)."""
    return str(run.attrs.get("pulse", "hertz"))


def _config_body(text: str) -> str:
    """A configuration's text without its comment lines (which name the file it came from)."""
    return "\n".join(ln for ln in str(text).splitlines() if not ln.lstrip().startswith("#"))


def reusable_sim(path: Path, config_text: str) -> float | None:
    """The mean power (W) of ``path`` if it is a complete sim.h5 of exactly this
    configuration (comments aside: the same file may be named by another path), else None."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            ok = bool(f.attrs.get("complete", False)) and "mean_power_w" in f.attrs
            text = schema._attr_str(f.attrs.get("config", "")) or ""
            same = _config_body(text) == _config_body(config_text)
            return float(f.attrs["mean_power_w"]) if ok and same else None
    except OSError:
        return None


def run_features(run: schema.LabData) -> dict:
    """The features of a run, recomputed from its stored observation where it has one.

    So a library built by an earlier millac is read with today's feature set; the features
    that need the sound itself (speed, the inverted distribution, the level) are taken as
    stored.
    """
    from .observe import STORED_FEATURES, envelope_features, profile_features

    if run.observed_pa2 is None:
        return dict(run.features)
    f = {k: run.features[k] for k in STORED_FEATURES if k in run.features}
    f.update(profile_features(run.angle_deg, run.observed_pa2, run.bands_hz))
    if run.envelope is not None:
        f.update(envelope_features(run.angle_deg, run.envelope))
    return f


def library_run(
    config: str,
    overrides: list[str],
    bank: str,
    out: str,
    filling: float,
    speed_fraction: float,
    seed: int,
    sims: str | None = None,
    bank_sha256: str | None = None,
    nuisance: dict | None = None,
    pulse: str = LIBRARY_PULSE,
) -> dict:
    """One run of the library (a task): simulate, synthesise, invert, write ``out``.

    ``pulse``: synth's pulse model (:data:`~millacoustic.defaults.LIBRARY_PULSES`): ``hertz``
    hears each collision event as a Hertz pulse; ``load`` hears the load field alone, the
    only hearing of a simulation without collision events (the LAMMPS engine's).

    ``nuisance``: config key -> value of the library's varied nuisance parameters (set on
    this run, recorded in its ``nuisance`` attribute).

    With ``sims`` (a folder), the simulation is kept there as ``<run>.sim.h5`` and reused
    when it is complete and of the same configuration: the same library heard through
    another bank then costs only the synthesis. ``bank_sha256``: the bank's hash, if the
    caller has it (else it is computed).

    Returns
    -------
    dict
        The run's state (filling, speed, seed, power_w, toe_deg, shoulder_deg, wall_s).
    """
    from ..analysis.charge import lab_load_profile, toe_and_shoulder
    from ..dem.stage import simulate
    from ..synthesis.stage import synth
    from .observe import features, observe

    t_wall = time.perf_counter()
    cfg = load_config(
        config,
        [
            *overrides,
            *(f"{k}={_value(v)}" for k, v in sorted((nuisance or {}).items())),
            f"charge.filling={filling}",
            f"mill.speed_fraction_critical={speed_fraction}",
            f"simulation.seed={int(seed)}",
            "output.snapshot_rate_hz=0",
        ],
    )
    out_p = Path(out)
    bk = schema.read_bank(bank)
    with scratch_dir(out_p.parent, ".run-") as tmp:
        # one thread a run: the runs of the library share the cores (tasks)
        if sims is None:
            sim = Path(tmp) / "sim.h5"
            power_w = simulate(cfg, sim, progress=False, threads=1, keep_partial=False)[
                "mean_power_w"
            ]
        else:
            sim = Path(sims) / (out_p.stem + ".sim.h5")
            power_w = reusable_sim(sim, cfg.text)
            if power_w is not None:
                log.info("%s: the simulation %s is reused", out_p.name, sim)
            else:
                sim.parent.mkdir(parents=True, exist_ok=True)
                power_w = simulate(
                    cfg, sim, progress=False, force=True, threads=1, keep_partial=False
                )["mean_power_w"]

        def hear():
            synth(
                sim,
                Path(bank),
                Path(tmp) / "signal.h5",
                pulse=pulse,
                quasi_static="remove",
                force=True,  # a second hearing, of a simulation made again, replaces it
            )
            obs = observe(Path(tmp) / "signal.h5", bk, known_speed_rpm=cfg.speed_rpm)
            return (obs, *lab_load_profile(sim))

        try:
            obs, lab, load = hear()
        except SchemaError as exc:
            if sims is None or "damaged" not in str(exc):
                raise
            # a kept simulation damaged on disk: simulated again, not failed on every rerun
            log.warning("%s; it is simulated again", exc)
            power_w = simulate(cfg, sim, progress=False, force=True, threads=1, keep_partial=False)[
                "mean_power_w"
            ]
            obs, lab, load = hear()
    toe, shoulder = toe_and_shoulder(lab, load)
    feats = features(obs, cfg.critical_speed_rpm)
    state = {
        "filling": float(filling),
        "speed_fraction_critical": float(speed_fraction),
        "speed_rpm": float(cfg.speed_rpm),
        "seed": int(seed),
        "power_w": float(power_w),
        "toe_deg": float(toe),
        "shoulder_deg": float(shoulder),
        "dimensions": int(cfg.simulation.dimensions),
        "balls": int(cfg.ball_count),
    }
    schema.write_lab(
        out_p,
        schema.STAGE_LIBRARY,
        {
            schema.LAB_ANGLE.path: lab,
            schema.LAB_LOAD.path: load,
            schema.LAB_DYNAMIC.path: obs.inversion.dynamic_n2,
            schema.LAB_DYNAMIC_UNC.path: obs.inversion.dynamic_sigma_n2,
            schema.OBS_POWER.path: obs.inversion.observed_pa2,
            schema.OBS_BANDS.path: obs.inversion.bands_hz,
            schema.OBS_ENVELOPE.path: obs.envelope,
        },
        attrs={
            **state,
            "features": json.dumps(feats),
            "bank_sha256": bank_sha256 or schema.sha256_file(bank),
            "bank_id": bank_identity(bk),
            "interp": bankmodels.best(bk),
            "pulse": pulse,
            **({"nuisance": json.dumps(nuisance)} if nuisance else {}),
        },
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
    fillings: list[float] | str = FILLINGS,
    speed_fractions: list[float] | str = SPEED_FRACTIONS,
    seeds: int = SEEDS,
    overrides: list[str] | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    force: bool = False,
    progress: bool = True,
    sims: str | Path | None = None,
    profile: str = LIBRARY_PROFILE,
    vary: dict[str, list[float] | list[str]] | None = None,
    pulse: str = LIBRARY_PULSE,
) -> dict:
    """Build (or complete) the library in ``outdir``.

    ``profile`` (:data:`LIBRARY_PROFILES`) sets the runs' simulation settings before
    ``overrides``: by default the inverse's (3D, dt 1e-4 s, 8 s after 3 s of settling), so
    that the example config, whose own run is a 30 s 2D slice, gives a sound library;
    ``"config"`` keeps the config's settings.

    ``vary``: nuisance parameters, config key -> values (:func:`parse_vary`): every state is
    simulated at every combination of them, and :mod:`.model` marginalises them (the
    filling, toe, shoulder and power are inferred whatever their value in that range).

    ``fillings`` (bulk volume fractions) and ``speed_fractions`` (of the critical speed)
    are lists or ``"A:B:N"`` ranges (:func:`parse_range`); ``seeds`` DEM runs per state.
    ``sims``: a folder where the simulations are kept and from which they are reused
    (:func:`library_run`); a run heard through another bank than ``bank`` is rebuilt.
    ``pulse``: how the runs are heard (:func:`library_run`; ``load`` for recordings of a DEM
    without collision events); a run heard with another pulse model is rebuilt, so the same
    library heard the other way costs only the synthesis with ``sims``.

    Every configuration and the bank are checked before the first task. Finished runs are
    kept (``force`` rebuilds them all).

    Returns
    -------
    dict
        Summary: runs planned, built, skipped, failed (with their parameters), wall time.
    """
    if profile not in LIBRARY_PROFILES:
        raise ParameterError(
            f"profile={profile!r} is not one of {list(LIBRARY_PROFILES)} (--profile)"
        )
    user_overrides = list(overrides or [])
    user_keys = {o.split("=", 1)[0].strip() for o in user_overrides}
    from_profile = [o for o in LIBRARY_PROFILES[profile] if o.split("=", 1)[0] not in user_keys]
    overrides = [*from_profile, *user_overrides]
    if from_profile:
        log.info(
            "library runs with the %s profile: %s (--set to change one, --profile config "
            "for the config's own)",
            profile,
            ", ".join(from_profile),
        )
    if isinstance(fillings, str):
        fillings = parse_range(fillings, "fillings")
    if isinstance(speed_fractions, str):
        speed_fractions = parse_range(speed_fractions, "speed_fractions")
    if seeds < 1:
        raise ParameterError(f"seeds={seeds} must be >= 1")
    if pulse not in LIBRARY_PULSES:
        raise ParameterError(f"pulse={pulse!r} is not one of {list(LIBRARY_PULSES)} (--pulse)")
    import itertools

    vary = {
        str(k): [x if isinstance(x, str) else float(x) for x in v] for k, v in (vary or {}).items()
    }
    clash = [k for k in vary if k in ("charge.filling", "mill.speed_fraction_critical")]
    clash += [k for k in vary if k == "simulation.seed"]
    if clash:
        raise ParameterError(
            f"--vary {clash[0]}: the filling, speed and seeds have their own options "
            "(--filling, --speed-fraction, --seeds)"
        )
    bk = schema.read_bank(bank)
    bank_sha = schema.sha256_file(bank)
    bank_id = bank_identity(bk)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    tasks, skipped, plan = [], 0, []
    combos = [dict(zip(vary, c, strict=True)) for c in itertools.product(*vary.values())]
    unsettled = None
    for f in fillings:
        for s in speed_fractions:
            for nu in combos:
                for k in range(seeds):
                    if k == 0:
                        checked = load_config(
                            config,
                            [
                                *overrides,
                                *(f"{a}={_value(b)}" for a, b in nu.items()),
                                f"charge.filling={f}",
                                f"mill.speed_fraction_critical={s}",
                            ],
                        )
                        unsettled = unsettled or settle_warning(
                            checked.simulation.settle_s, checked.speed_rpm
                        )
                    p = out / run_name(f, s, k, nu)
                    params = {"filling": round(f, 6), "speed_fraction": round(s, 6), "seed": k}
                    params |= {a: b if isinstance(b, str) else round(b, 9) for a, b in nu.items()}
                    plan.append({"file": p.name, **params})
                    if not force and run_is_complete(p, bank_sha, bank_id, pulse):
                        skipped += 1
                        continue
                    tasks.append(
                        Task(
                            p.stem,
                            library_run,
                            (
                                str(config),
                                overrides,
                                str(bank),
                                str(p),
                                f,
                                s,
                                k,
                                None if sims is None else str(Path(sims).resolve()),
                                bank_sha,
                                nu or None,
                                pulse,
                            ),
                            params,
                        )
                    )
    if unsettled:
        log.warning("%s: %s", out, unsettled)
    clean_stale_scratch(out, ".run-")
    t0 = time.perf_counter()
    try:
        results = run_tasks(
            tasks, scheduler=scheduler, workers=workers, progress=progress, desc="library"
        )
    except KeyboardInterrupt:
        clean_stale_scratch(out, ".run-")  # the scratch of the runs the interrupt stopped
        for p in plan:  # and the temporary file of a run killed while it was written
            schema.clean_stale_temporaries(out / p["file"])
        done = sum(run_is_complete(out / p["file"], bank_sha, bank_id, pulse) for p in plan)
        log.warning(
            "%s: %d of %d runs are complete and kept; rerun the same command to build the other %d",
            out,
            done,
            len(plan),
            len(plan) - done,
        )
        raise
    wall = time.perf_counter() - t0
    failed = [{"run": r.key, **r.params, "error": r.error} for r in results if not r.ok]
    index = {
        "config": str(Path(config).resolve()),
        "overrides": user_overrides,
        "profile": profile,
        "profile_overrides": from_profile,
        "bank": str(Path(bank).resolve()),
        "bank_sha256": bank_sha,
        "bank_id": bank_id,
        "vary": vary,
        "sims": None if sims is None else str(Path(sims).resolve()),
        "pulse": pulse,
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
            run = schema.read_lab(p, stage=schema.STAGE_LIBRARY)
        except SchemaError as exc:
            log.warning("%s; left out of the library", exc)
            continue
        why = _inconsistent(p, run.attrs)
        if why:
            log.warning("%s: %s; left out of the library", p, why)
            continue
        runs.append(dataclasses.replace(run, features=run_features(run)))
    if len(runs) < 3:
        raise SchemaError(
            f"{d}: {len(runs)} complete run(s); the library's model needs at least 3 "
            "(rerun millac library to finish it)"
        )
    fillings = {round(float(r.attrs["filling"]), 6) for r in runs}
    if len(fillings) < 2:
        raise SchemaError(
            f"{d}: every run has filling = {fillings.pop()}; the library's model needs at "
            "least two fillings (rebuild it with millac library --filling A:B:N)"
        )
    shas = {str(r.attrs.get("bank_sha256", "")) for r in runs}
    if len(shas) > 1:
        log.warning(
            "%s: its runs were heard through %d different banks; rerun millac library with "
            "one bank to make them agree (a run heard through another is rebuilt)",
            d,
            len(shas),
        )
    return runs


_RUN_RE = re.compile(r"^run_filling(?P<f>[0-9.]+)_speed(?P<s>[0-9.]+)_seed(?P<k>\d+)\.h5$")


def _inconsistent(p: Path, attrs) -> str:
    """Why a run file's state disagrees with its name ('' when it agrees)."""
    m = _RUN_RE.match(p.name)
    if m is None:
        return ""
    for key, name in (("filling", "f"), ("speed_fraction_critical", "s")):
        try:
            v = float(np.asarray(attrs.get(key)).item())
        except (TypeError, ValueError):
            return f"its attribute {key} is missing or not a number"
        if not abs(v - float(m.group(name))) <= 5e-5:
            return f"it claims {key} = {v:g} but its name says {float(m.group(name)):g}"
    return ""
