"""``millac calibrate``: the DEM parameters whose simulated sound matches a recording.

The recording's speed (:func:`.observe.observe`) and filling (given, or inferred from a
library: :mod:`.model`) fix the state; the varied config keys (``--vary key=lo:hi``) span a
box. Simulations at points of the box run as tasks on dask.distributed through the
library's own run (:func:`.library.library_run`, :func:`millacoustic.tasks.run_tasks`): the
DEM, the sound through the user's bank, its features. Their features feed the inference
core (:mod:`.emulator`): a space-filling design, Gaussian-process emulators, a Gaussian
synthetic likelihood of the recording's features, a posterior over a grid and a few rounds
of sequential design.

Every run is a file in ``OUTDIR/runs`` named by its round and index, and ``runs/plan.json``
holds the points of every round before they run: a rerun of the same command repeats the
plan and skips the finished runs (an interrupted one is redone), while a plan of another
setup (config, bank, state, ranges) is refused unless ``force``.

Outputs in OUTDIR: ``calibration.json`` (per key: value, credible interval, identifiable;
provenance), ``calibrated.yaml`` (the configuration with the identifiable keys' values),
``posterior_<key>.png`` per key, ``comparison.png`` and ``calibration.md`` (the recording
against the calibrated and the uncalibrated simulation: power against the lab angle, order
spectrum, band levels), and the two check runs in ``OUTDIR/check``. The check runs are also a
posterior predictive test of the emulators (:mod:`.calpredict`): when they sound otherwise
than predicted, the posterior is refitted with them and tempered, and a key it overturns is
reported not determined (``determined: false`` and the reason), never a narrow interval.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from pathlib import Path

import numpy as np

from .. import schema
from ..config import load_config, safe_load_unique
from ..defaults import CALIBRATE_BATCH, CALIBRATE_ROUNDS, CALIBRATE_SEED
from ..errors import ConfigError, ParameterError
from ..tasks import Task, failures_line, run_tasks
from . import calcheck, calpredict, calreport
from .calreport import report_section
from .emulator import (
    LEVEL,
    REPLICATES,
    Space,
    calibrate_core,
    conditional_summary,
    gaussian_log_prior,
)

log = logging.getLogger("millac")

#: keys calibrate sets itself (the state and the run's seed), never varied
RESERVED = (
    "charge.filling",
    "charge.count",
    "charge.positions_m",
    "mill.speed_rpm",
    "mill.speed_fraction_critical",
    "simulation.seed",
)
#: features never used: the speed fixes the state; the inverted distribution's spread
#: falls with the recording's length (docs/infer.md), so a long recording would read as
#: other parameters than the library's short runs; the 10 % and 90 % quantile angles lie
#: next to the quietest angle where the turn is cut, and jump by tens of degrees when the
#: cut moves (on the 2 s runs of docs/benchmarks/infer.md the 10 % angle of two runs of
#: nearly the same parameters differed by 24 times its estimated scatter)
EXCLUDED_FEATURES = ("speed_fraction", "dyn_spread_deg", "power_q10_deg", "power_q90_deg")
PLAN = "plan.json"
RUNS = "runs"
#: an interval that ends within this fraction of the span of its range's end piles against it
EDGE = 0.02
#: the filling, when its uncertainty is carried: a nuisance of the calibration
FILLING = "charge.filling"
#: half-width of the filling's range when it is a nuisance, in its sigmas
FILLING_SIGMAS = 3.0


def parse_filling(text) -> tuple[float, float | None]:
    """``--filling``: ``0.3``, ``0.3±0.02`` (or ``0.3+-0.02``), or infer's ``state.json``
    (its ``filling`` and ``filling_uncertainty``) -> (filling, its sigma or None)."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return float(text), None
    t = str(text).strip()
    if t.endswith(".json"):
        try:
            doc = json.loads(Path(t).read_text())
            value, sigma = doc["filling"], doc.get("filling_uncertainty")
            value = float(value)
            sigma = None if sigma is None else float(sigma)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ParameterError(
                f"--filling {t}: not infer's state.json with a filling ({exc})"
            ) from None
        return value, sigma
    for sep in ("±", "+-"):
        if sep in t:
            a, _, b = t.partition(sep)
            break
    else:
        a, b = t, None
    try:
        value = float(a)
        sigma = None if b is None else float(b)
    except ValueError:
        raise ParameterError(
            f"--filling {t!r}: expected a number (0.3), VALUE±SIGMA (0.3±0.02 or 0.3+-0.02) "
            "or infer's state.json"
        ) from None
    if sigma is not None and not (math.isfinite(sigma) and sigma >= 0):
        raise ParameterError(f"--filling {t!r}: SIGMA={sigma:g} must be >= 0")
    return value, sigma or None


def parse_vary(items) -> Space:
    """``["contact.friction=0.2:0.8", ...]`` -> the :class:`.emulator.Space` of the keys."""
    names, lo, hi = [], [], []
    for item in items:
        key, sep, rng = str(item).partition("=")
        parts = rng.split(":")
        try:
            if not sep or len(parts) != 2:
                raise ValueError
            a, b = float(parts[0]), float(parts[1])
        except ValueError:
            raise ParameterError(
                f"--vary {item!r}: expected section.key=LO:HI, e.g. contact.friction=0.2:0.8"
                + (
                    " (a list of categories is calibrated one category at a time: "
                    "millacoustic.inverse.calchoice.calibrate_categories, which millac "
                    "calibrate uses)"
                    if "," in rng
                    else ""
                )
            ) from None
        key = key.strip()
        if key in RESERVED:
            raise ParameterError(
                f"--vary {item!r}: {key} is set by calibrate itself (the recording's state "
                "or the run's seed); give the filling with --filling"
            )
        if key in names:
            raise ParameterError(f"--vary {item!r}: {key} is varied twice")
        if not (math.isfinite(a) and math.isfinite(b) and b > a):
            raise ParameterError(f"--vary {item!r}: LO={a:g} must be below HI={b:g}")
        names.append(key)
        lo.append(a)
        hi.append(b)
    if not names:
        raise ParameterError("no --vary key=LO:HI given: nothing to calibrate")
    return Space(tuple(names), np.array(lo), np.array(hi))


def _check_keys(mill: Path, overrides: list[str], space: Space) -> dict[str, float | None]:
    """Every varied key is a numeric key of the configuration, valid at both ends of its
    range; returns the configuration's own value of each (None where it has none)."""
    for i, k in enumerate(space.names):
        for v in (space.lo[i], space.hi[i]):
            try:
                load_config(mill, [*overrides, f"{k}={float(v)!r}"])
            except ConfigError as exc:
                raise ConfigError(f"--vary {k}={space.lo[i]:g}:{space.hi[i]:g}: {exc}") from None
    data = safe_load_unique(load_config(mill, overrides).text, str(mill)) or {}
    out = {}
    for k in space.names:
        node = data
        for p in k.split("."):
            node = node.get(p) if isinstance(node, dict) else None
        if node is not None and (isinstance(node, bool) or not isinstance(node, (int, float))):
            raise ConfigError(
                f"{mill}: {k} = {node!r} is not a number; --vary takes numeric keys only"
            )
        out[k] = None if node is None else float(node)
    return out


def _with_filling(mill: Path, overrides, space: Space, filling: float, sigma: float | None):
    """The space of the calibration and its prior: ``space`` itself and no prior, or, with
    the filling's ``sigma``, ``space`` and the filling over ``filling`` ± 3 sigma (within
    the configuration's bounds) with a Gaussian prior."""
    if not sigma:
        return space, None
    lo = max(filling - FILLING_SIGMAS * sigma, 0.5 * filling)
    hi = min(filling + FILLING_SIGMAS * sigma, 0.5 * (1.0 + filling))
    for v in (lo, hi):
        try:
            load_config(mill, [*overrides, f"{FILLING}={float(v)!r}"])
        except ConfigError as exc:
            raise ConfigError(
                f"--filling {filling:g}±{sigma:g}: the range {lo:.3g}..{hi:.3g} of the "
                f"filling (± {FILLING_SIGMAS:g} sigma): {exc}"
            ) from None
    full = Space((*space.names, FILLING), np.append(space.lo, lo), np.append(space.hi, hi))
    return full, {FILLING: (float(filling), float(sigma))}


def _setup_id(
    mill,
    overrides,
    bank_id,
    filling,
    speed,
    space,
    seed,
    n_initial,
    batch,
    replicates,
    filling_sigma=None,
) -> str:
    from .library import _config_body

    body = _config_body(load_config(mill, overrides).text)
    doc = {
        "config": hashlib.sha256(body.encode()).hexdigest(),
        "bank_id": bank_id,
        "filling": round(float(filling), 6),
        "speed_fraction": round(float(speed), 6),
        "vary": {
            k: [float(a), float(b)] for k, a, b in zip(space.names, space.lo, space.hi, strict=True)
        },
        "seed": int(seed),
        "n_initial": n_initial,
        "batch": batch,
        "replicates": int(replicates),
    }
    if filling_sigma:  # absent otherwise, so that earlier calibrations keep their setup
        doc["filling_sigma"] = round(float(filling_sigma), 6)
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _observed(recording, bank, cfg, *, interp, mill_speed_rpm, lifter_count, buzzer_hz):
    from .observe import features, observe

    obs = observe(
        recording,
        schema.read_bank(bank),
        interp=interp,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        buzzer_hz=buzzer_hz,
    )
    return obs, features(obs, cfg.critical_speed_rpm)


def calibrate(
    recording: str | Path,
    *,
    bank: str | Path,
    mill: str | Path,
    outdir: str | Path,
    vary: list[str],
    filling: float | str | None = None,
    library: str | Path | None = None,
    overrides: list[str] | None = None,
    n_initial: int | None = None,
    rounds: int = CALIBRATE_ROUNDS,
    batch: int = CALIBRATE_BATCH,
    seed: int = CALIBRATE_SEED,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    force: bool = False,
    mill_speed_rpm: float | None = None,
    lifter_count: int | None = None,
    buzzer_hz: float | None = None,
    interp: str | None = None,
    replicates: int = REPLICATES,
) -> dict:
    """Calibrate the varied config keys to ``recording``; write OUTDIR (module docstring).

    Parameters
    ----------
    recording : path
        signal.h5, a recording in the signal layout, or a WAV (with ``mill_speed_rpm`` and
        ``lifter_count``), as for ``infer``.
    bank : path
        bank.h5 of the shell: the simulations are heard through it.
    mill : path
        The mill's configuration (YAML); ``overrides`` (``section.key=value``) apply to it.
    outdir : path
        Output folder (created).
    vary : list of str
        ``section.key=LO:HI`` per varied key (numeric keys; the range is the uniform prior).
    filling : float or str, optional
        The charge's filling, or :func:`parse_filling`'s text (``0.3±0.02``, infer's
        state.json); without it, ``library`` (``millac library``) infers it with its sigma.
        A filling with a sigma is a nuisance of the calibration: its range the filling
        ± 3 sigma, its prior Gaussian, marginalised in every key's posterior; every run has
        its own filling, the check runs the filling's value.
    n_initial : int, optional
        Simulations of the space-filling design [10 per varied key].
    rounds, batch : int
        Rounds of sequential design, and simulations per round.
    seed : int
        Seed of the design (the runs' DEM seeds follow from it).
    scheduler, workers, progress
        Where the simulations run (:func:`millacoustic.tasks.run_tasks`).
    force : bool
        Overwrite the outputs and redo every run.
    replicates : int
        Design points run a second time with another seed: their between-seed scatter
        floors each feature's scatter (:func:`.emulator.calibrate_core`).

    Returns
    -------
    dict
        A summary: per key value, interval, identifiable; simulations run and skipped.
    """
    from .library import bank_identity, load_runs, run_is_complete, settle_warning
    from .observe import quiet_angle_deg

    t0 = time.perf_counter()
    overrides = list(overrides or [])
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    outputs = {n: out / n for n in ("calibration.json", "calibrated.yaml", "calibration.md")}
    space = parse_vary(vary)
    if replicates < 0:
        raise ParameterError(f"replicates={replicates} must be >= 0")
    if rounds < 0 or batch < 1 or (n_initial is not None and n_initial < 3):
        raise ParameterError(
            f"rounds={rounds} (>= 0), batch={batch} (>= 1), initial={n_initial} (>= 3)"
        )
    cfg = load_config(mill, overrides)
    original = _check_keys(Path(mill), overrides, space)
    # the filling's text is read before any file is (a bad one is refused at once)
    filling, filling_sigma = (None, None) if filling is None else parse_filling(filling)
    if filling is not None and not 0.0 < filling < 1.0:
        raise ParameterError(f"--filling {filling:g} must lie in (0, 1)")
    if filling is None and library is None:
        raise ParameterError(
            "give the charge's filling (--filling 0.3) or a library to infer it from "
            "(--library LIBDIR, built by millac library)"
        )
    bank_sha = schema.sha256_file(bank)
    bank_id = bank_identity(schema.read_bank(bank))
    obs, feats = _observed(
        recording,
        bank,
        cfg,
        interp=interp,
        mill_speed_rpm=mill_speed_rpm,
        lifter_count=lifter_count,
        buzzer_hz=buzzer_hz,
    )
    speed = obs.speed_rpm / cfg.critical_speed_rpm
    warnings_: list[str] = list(obs.notes)
    msg = settle_warning(cfg.simulation.settle_s, obs.speed_rpm)
    if msg:
        log.warning("%s", msg)
        warnings_.append(msg)
    if filling is None:
        from .model import LibraryModel

        model = LibraryModel(load_runs(library), calibrated_levels=obs.calibrated)
        pf = model.predict(feats)["filling"]
        filling, filling_source = float(pf.value), f"inferred from {library} (± {pf.sigma:.3f})"
        filling_sigma = float(pf.sigma) if np.isfinite(pf.sigma) and pf.sigma > 0 else None
        why = model.coverage(feats, filling)
        if why:
            msg = f"{recording}: the filling is inferred outside the library: {'; '.join(why)}"
            log.warning("%s", msg)
            warnings_.append(msg)
    else:
        filling_source = "given" + ("" if filling_sigma is None else f" (± {filling_sigma:.3f})")
    if not 0.0 < filling < 1.0:
        raise ParameterError(f"filling={filling:g} must lie in (0, 1)")
    space_all, prior = _with_filling(Path(mill), overrides, space, filling, filling_sigma)
    names = [
        n
        for n in sorted(feats)
        if n not in EXCLUDED_FEATURES
        and (n != "level_db" or obs.calibrated)
        and np.isfinite(feats[n])
    ]
    y_obs = np.array([feats[n] for n in names])
    # every run's quantile angles are cut where the recording's are (calcheck)
    cut_deg = quiet_angle_deg(obs.inversion.lab_deg, obs.inversion.observed_pa2)

    runs_dir = out / RUNS
    setup = _setup_id(
        mill,
        overrides,
        bank_id,
        filling,
        speed,
        space,
        seed,
        n_initial,
        batch,
        replicates,
        filling_sigma if prior else None,
    )
    # the outputs of this same calibration are brought up to date (as library.json is);
    # those of another are replaced only with force
    rewrite = calcheck.outputs_rewritable(outputs, setup, force)
    runs_dir.mkdir(exist_ok=True)
    plan_p = runs_dir / PLAN
    plan = {"setup": setup, "rounds": {}}
    if plan_p.exists():
        old = json.loads(plan_p.read_text())
        if old.get("setup") == setup and not force:
            plan = old
        elif not force:
            raise ParameterError(
                f"{runs_dir} holds the runs of another calibration (another configuration, "
                "bank, state, ranges or seed); give another -o or --force to redo them"
            )
    done_now: set[str] = set()
    counts = {"built": 0, "skipped": 0, "failed": 0}
    failures: list[str] = []

    def save_plan():
        with schema.atomic_path(plan_p, force=True, suffix=".json") as tmp:
            tmp.write_text(json.dumps(plan, indent=2) + "\n")

    def planned(r: int):
        pts = plan["rounds"].get(str(r))
        return None if pts is None else np.array([p["values"] for p in pts], dtype=float)

    def simulate_batch(theta: np.ndarray, r: int) -> np.ndarray:
        base = sum(len(v) for k, v in plan["rounds"].items() if int(k) < r)
        pts = [
            {"file": f"run_r{r}_{i:03d}.h5", "values": [float(v) for v in th], "seed": base + i}
            for i, th in enumerate(theta)
        ]
        plan["rounds"][str(r)] = pts
        save_plan()
        tasks = []
        for p in pts:
            path = runs_dir / p["file"]
            if p["file"] not in done_now and not force and run_is_complete(path, bank_sha, bank_id):
                counts["skipped"] += 1
                continue
            params = dict(zip(space_all.names, p["values"], strict=True))
            f_run = params.pop(FILLING, filling)
            tasks.append(
                Task(
                    path.stem,
                    _run,
                    (
                        str(mill),
                        overrides,
                        str(bank),
                        str(path),
                        f_run,
                        speed,
                        int(seed) * 100_000 + p["seed"],
                        bank_sha,
                        params,
                    ),
                    {**params, "round": r},
                )
            )
        res = run_tasks(
            tasks,
            scheduler=scheduler,
            workers=workers,
            progress=progress,
            desc=f"calibrate round {r}",
        )
        counts["built"] += sum(x.ok for x in res)
        counts["failed"] += sum(not x.ok for x in res)
        if any(not x.ok for x in res):
            failures.append(failures_line(res))
        done_now.update(x.key + ".h5" for x in res if x.ok)
        Y = np.full((len(pts), len(names)), math.nan)
        for i, p in enumerate(pts):
            path = runs_dir / p["file"]
            try:
                run = schema.read_lab(path, stage=schema.STAGE_LIBRARY)
            except (schema.SchemaError, OSError):
                continue
            Y[i] = calcheck.run_feature_vector(run, names, y_obs, cut_deg)
        return Y

    result = calibrate_core(
        simulate_batch,
        y_obs,
        space_all,
        n_initial=n_initial,
        rounds=rounds,
        batch=batch,
        seed=seed,
        feature_names=names,
        planned=planned,
        replicates=replicates,
        prior=prior,
    )
    post = result.posterior
    if post.temper > 1.5:
        worst = ", ".join(f"{n} ({z:+.1f} sigma)" for n, z in post.misfit_features[:5])
        msg = (
            f"{recording}: no point of the varied range makes a sound like the recording "
            f"(misfit {post.misfit:.1f} against {post.expected_misfit:.0f} expected); the "
            f"intervals are widened by {math.sqrt(post.temper):.2f}. Features that miss most: "
            f"{worst or 'none beyond 3 sigma'}. Another key, a wider range or another bank "
            "may be needed"
        )
        log.warning("%s", msg)
        warnings_.append(msg)
    keys = {}
    for k in space.names:
        s = dict(result.summary[k])
        s["configuration_value"] = original[k]
        s["calibrated_value"] = s["value"] if s["identifiable"] else original[k]
        if not s["identifiable"]:
            msg = (
                f"{k}: not identifiable from the sound (its {LEVEL:.0%} interval "
                f"{s['interval'][0]:.3g}..{s['interval'][1]:.3g} covers "
                f"{s['interval_fraction_of_range']:.0%} of the range); calibrated.yaml keeps "
                f"the configuration's value {_effective(cfg, k)}"
            )
            log.warning("%s", msg)
            warnings_.append(msg)
        s["at_range_edge"] = _range_edge(s)
        if s["identifiable"] and s["at_range_edge"]:
            lo, hi = s["range"]
            msg = (
                f"{k}: the posterior piles against the {s['at_range_edge']} end of the range "
                f"{lo:g}..{hi:g} (interval {s['interval'][0]:.3g}..{s['interval'][1]:.3g}): the "
                "value may lie beyond it, or the emulators extrapolate there; a wider range "
                "(--vary) or more runs would tell"
            )
            log.warning("%s", msg)
            warnings_.append(msg)
        keys[k] = s
    _condition_on_kept(keys, post, space_all, cfg, warnings_)
    # the files: calibrated.yaml, the check runs, the figures, the report section, the json
    cal_values = {k: v["calibrated_value"] for k, v in keys.items() if v["identifiable"]}
    checks = calcheck.run_checks(
        out,
        mill,
        overrides,
        cal_values,
        bank,
        (bank_sha, bank_id),
        filling,
        speed,
        seed,
        scheduler=scheduler,
        workers=workers,
        progress=progress,
        force=force,
    )
    comparison = calcheck.compare_checks(
        out, recording, obs, checks, result, names, y_obs, cfg, bank, cut_deg=cut_deg
    )
    # with no key identifiable both check runs are the configuration's: nothing to compare
    check_improved = calcheck.improved(comparison["numbers"]) if cal_values else None
    # the check runs as a test of the emulators' prediction (calpredict): a failed one
    # refits with them, tempers, and reports the keys it overturns as not determined
    pcheck, shown = _predictive(
        result, space_all, space, keys, cfg, cal_values, filling, comparison, y_obs, names, prior
    )
    for m in _revise_keys(keys, shown, pcheck, cfg):
        log.warning("%s", m)
        warnings_.append(m)
    figures = calreport.posterior_figures(out, shown, space, keys)
    overturned = [
        k for k in cal_values if keys[k].get("before_check") and not keys[k]["identifiable"]
    ]
    doubt = (
        f"the emulators failed the check ({pcheck.reason}) and {', '.join(overturned)} "
        "is no longer determined"
        if overturned and check_improved is not False
        else None
    )
    choice = _choose(
        result,
        space_all,
        plan,
        rounds,
        names,
        y_obs,
        comparison,
        cal_values,
        check_improved,
        doubt,
    )
    msg = calcheck.choice_warning(recording, choice, comparison["features"])
    if msg:
        warnings_.append(msg)
    for k, v in keys.items():
        if choice.source == calcheck.FROM_POSTERIOR:
            continue
        v["calibrated_value"] = choice.candidate.values.get(k, original[k])
    yaml_text = calreport.calibrated_yaml(mill, overrides, keys, choice, recording, filling, speed)
    wall = time.perf_counter() - t0
    doc = {
        **calcheck.provenance(setup),
        "inputs": {
            "recording": {"path": str(recording), "sha256": schema.sha256_file(recording)},
            "bank": {"path": str(bank), "sha256": bank_sha},
            "config": {"path": str(mill), "sha256": schema.sha256_file(mill)},
        },
        "overrides": overrides,
        "state": {
            "filling": filling,
            "filling_source": filling_source,
            "speed_rpm": obs.speed_rpm,
            "speed_fraction_critical": speed,
            "speed_reference": obs.speed_reference,
            "filling_sigma": filling_sigma,
            "filling_carried": bool(prior),
            "filling_posterior": result.summary.get(FILLING) if prior else None,
        },
        "method": {
            "design": "scrambled Latin hypercube (scipy.stats.qmc), then sequential design",
            "emulator": "per feature: polynomial trend + GaussianProcessRegressor (RBF + white)",
            "likelihood": "Gaussian synthetic likelihood, uniform prior, grid posterior",
            "n_initial": int(np.sum(result.rounds == 0)),
            "rounds": rounds,
            "batch": batch,
            "replicates": replicates,
            "seed": seed,
            "credible_level": LEVEL,
        },
        "keys": keys,
        "features": names,
        "feature_scatter": dict(zip(names, np.sqrt(result.emulator.noise).tolist(), strict=True)),
        "misfit": post.misfit,
        "expected_misfit": post.expected_misfit,
        "tempering": post.temper,
        "misfit_features": [{"feature": n, "z": z} for n, z in post.misfit_features],
        "simulations": {
            "total": int(result.theta.shape[0]),
            **counts,
            "failures": failures,
            "points": [
                {**dict(zip(space_all.names, th.tolist(), strict=True)), "round": int(r)}
                for th, r in zip(result.theta, result.rounds, strict=True)
            ],
        },
        "comparison": comparison["numbers"],
        "check_improved": check_improved,
        "predictive_check": None
        if pcheck is None
        else pcheck.as_dict()
        | {
            "refitted": shown is not result,
            "tempering": shown.posterior.temper,
            "design_tempering": post.temper,
        },
        "check_features": comparison["features"],
        "calibrated_from": choice.source,
        "calibrated_run": choice.candidate.label if choice.source == calcheck.FROM_RUN else None,
        "calibrated_candidates": [{"label": a, "misfit": q} for a, q in choice.considered],
        "quantile_cut_deg": cut_deg,
        "replicate_runs": int(len(result.theta) - len(np.unique(result.theta, axis=0))),
        "feature_scatter_between_seeds": dict(
            zip(names, np.sqrt(result.emulator.noise_floor).tolist(), strict=True)
        ),
        "figures": {"posterior": figures, "comparison": comparison["figure"]},
        "report": outputs["calibration.md"].name,
        "calibrated_config": outputs["calibrated.yaml"].name,
        "warnings": warnings_,
        "wall_time_s": wall,
    }
    doc = _clean(doc)
    with schema.atomic_path(outputs["calibration.json"], force=rewrite, suffix=".json") as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n")
    # after calibration.json, whose setup lets a rerun bring the outputs up to date
    with schema.atomic_path(outputs["calibrated.yaml"], force=rewrite, suffix=".yaml") as tmp:
        tmp.write_text(yaml_text)
        load_config(tmp)  # it must load: never hand on a broken config
    md = report_section(out)
    with schema.atomic_path(outputs["calibration.md"], force=rewrite, suffix=".md") as tmp:
        tmp.write_text("\n".join(md) + "\n")
    summary = {
        k: (
            f"{v['value']:.4g} [{v['interval'][0]:.4g}, {v['interval'][1]:.4g}]"
            + ("" if v["identifiable"] else " (not identifiable)")
        )
        for k, v in keys.items()
    }
    summary |= {
        "simulations": int(result.theta.shape[0]),
        "built": counts["built"],
        "skipped": counts["skipped"],
        "failed": counts["failed"],
        "wall_time_s": wall,
        "output": str(out),
    }
    if failures:
        summary["failures"] = "; ".join(failures)
    return summary


def _choose(
    result, space, plan, rounds, names, y_obs, comparison, cal_values, check_improved, doubt=None
):
    """What calibrated.yaml carries (:func:`.choose_calibrated`): the candidates
    are the two check runs and the calibration's own runs, each by its measured misfit (a
    run's varied keys only: a carried filling is the recording's state, not handed on);
    with ``doubt`` (a failed predictive test that overturned a key handed on) the
    calibrated check run counts as one of the runs."""
    em = result.emulator
    C = calcheck.run_covariance(em.noise, em.corr)
    files = [p["file"] for r in range(rounds + 1) for p in plan["rounds"].get(str(r), [])]
    if len(files) != result.theta.shape[0]:  # not expected: the plan is what was run
        files = [f"run {i}" for i in range(result.theta.shape[0])]
    runs = [
        calcheck.Candidate(
            f"{RUNS}/{f}",
            {k: float(v) for k, v in zip(space.names, th, strict=True) if k != FILLING},
            calcheck.feature_misfit(y, y_obs, C)[0],
        )
        for f, th, y in zip(files, result.theta, result.Y, strict=True)
    ]
    num = comparison["numbers"]
    cal = calcheck.Candidate("calibrated", dict(cal_values), num["calibrated"]["feature_misfit"])
    if doubt:
        runs.append(calcheck.Candidate("check/calibrated.h5", cal.values, cal.misfit))
    return calcheck.choose_calibrated(
        cal,
        calcheck.Candidate("configuration", {}, num["uncalibrated"]["feature_misfit"]),
        runs,
        len(names),
        check_improved=check_improved,
        doubt=doubt,
    )


def _predictive(
    result, space_all, space, keys, cfg, cal_values, filling, comparison, y_obs, names, prior
):
    """The posterior predictive test of the check runs (:func:`.calpredict.predictive_check`)
    and the result to report: ``result`` itself, or, when the test failed, ``result``
    refitted with the two check runs and tempered (:func:`.calpredict.revise`)."""
    vec = comparison.get("vectors") or {}
    if not cal_values or "calibrated" not in vec:  # both check runs are the configuration's
        return None, result

    def point(values):
        th = []
        for k in space_all.names:
            v = filling if k == FILLING else values.get(k, _effective(cfg, k))
            th.append(math.nan if v is None else float(v))
        return np.array(th)

    runs = {"calibrated": (point(cal_values), vec["calibrated"])}
    if "uncalibrated" in vec:
        runs["uncalibrated"] = (point({}), vec["uncalibrated"])
    em = result.emulator
    C = calcheck.run_covariance(em.noise, em.corr)
    pc = calpredict.predictive_check(em, space_all, y_obs, C, runs)
    if pc is None or pc.passed:
        return pc, result
    ok = [r for r in runs.values() if np.all(np.isfinite(r[0]))]
    shown = calpredict.revise(
        result,
        space_all,
        np.array([r[0] for r in ok]),
        np.array([r[1] for r in ok]),
        y_obs,
        pc.tau,
        feature_names=names,
        log_prior=gaussian_log_prior(space_all, prior) if prior else None,
    )
    return pc, shown


def _revise_keys(keys: dict, shown, pc, cfg) -> list[str]:
    """Each key's reported posterior after the check (:mod:`.calpredict`): ``determined``
    (false where not identifiable) with its reason; where the check failed, the refitted
    posterior's value and interval (the design's kept as ``before_check``), and a key the
    check overturns reported not identifiable. Returns the warnings."""
    msgs = []
    for k, v in keys.items():
        v["determined"] = bool(v["identifiable"])
        if not v["identifiable"]:
            v["determined_reason"] = "its interval covers over half of its range"
        if pc is None or pc.passed:
            continue
        was = {f: v[f] for f in ("value", "interval", "identifiable", "at_range_edge")}
        if "conditional" in v:  # taken on the design's posterior: kept with it
            was["conditional"] = v.pop("conditional")
        v["before_check"] = was
        for f in (
            "value",
            "mean",
            "sd",
            "interval",
            "interval_fraction_of_range",
            "contraction",
            "joint_best",
        ):
            v[f] = shown.summary[k][f]
        v["identifiable"] = bool(shown.summary[k]["identifiable"])
        v["at_range_edge"] = _range_edge(v)
        why = None
        if not v["identifiable"]:
            why = "its interval covers over half of its range"
        elif not was["identifiable"]:  # a failed check does not make a key determined
            why = "it was not identifiable from the design's runs, and the check failed"
        else:
            why = calpredict.undetermined(v, _effective(cfg, k), pc, v["at_range_edge"])
        v["determined"] = why is None
        if why is None:
            v.pop("determined_reason", None)
            continue
        v["identifiable"] = False
        v["determined_reason"] = why
        if was["identifiable"]:
            a, b = was["interval"]
            msgs.append(
                f"{k}: not determined by the sound: from the design {was['value']:.3g} "
                f"({a:.3g}..{b:.3g}), but the check runs say the emulators are wrong near the "
                f"posterior, and refitted with them {why} (calibration.json: predictive_check)"
            )
    return msgs


def _run(config, overrides, bank, out, filling, speed, seed, bank_sha, values):
    """One run of the calibration (a task): the library's run with the varied keys at
    ``values`` (recorded in the run file as its nuisance values)."""
    from .library import library_run

    return library_run(config, overrides, bank, out, filling, speed, seed, None, bank_sha, values)


def _clean(v):
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, (bool, str)) or v is None:
        return v
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def _range_edge(summary: dict) -> str | None:
    """``"low"`` or ``"high"`` when a key's interval reaches within :data:`EDGE` of its
    range's span of that end (its posterior piles against it), else None."""
    (a, b), (lo, hi) = summary["interval"], summary["range"]
    tol = EDGE * (hi - lo)
    if a - lo <= tol and hi - b > tol:
        return "low"
    if hi - b <= tol and a - lo > tol:
        return "high"
    return None


def _effective(cfg, key: str) -> float | None:
    """The configuration's value of ``key`` (its default where the file has none)."""
    node = cfg
    for part in key.split("."):
        node = getattr(node, part, None)
    return None if node is None or isinstance(node, bool) else float(node)


def _condition_on_kept(keys: dict, post, space: Space, cfg, warnings_: list[str]) -> None:
    """The identifiable keys' ``calibrated_value``: their posterior median given the keys
    calibrated.yaml keeps (the non-identifiable ones) at the configuration's values
    (:func:`.emulator.conditional_summary`; a ridge between the keys makes the marginal
    median a value for other values of the kept keys). Recorded as ``conditional``; where a
    kept key's value lies outside its range, the marginal median stays, with a warning."""
    kept = [k for k, v in keys.items() if not v["identifiable"]]
    if not kept or len(kept) == len(keys):
        return
    fixed, outside = {}, []
    for k in kept:
        v = _effective(cfg, k)
        lo, hi = keys[k]["range"]
        if v is not None and lo <= v <= hi:
            fixed[k] = v
        else:
            outside.append(f"{k} = {v}")
    if outside:
        msg = (
            f"the configuration's {', '.join(outside)} lies outside the varied range: the "
            "identifiable keys are taken at their marginal median, not given that value"
        )
        log.warning("%s", msg)
        warnings_.append(msg)
    if not fixed:
        return
    for k, c in conditional_summary(post, space, fixed).items():
        if k in keys and keys[k]["identifiable"] and np.isfinite(c["value"]):
            keys[k]["conditional"] = c
            keys[k]["calibrated_value"] = c["value"]


__all__ = ["calibrate", "parse_filling", "parse_vary", "report_section"]
