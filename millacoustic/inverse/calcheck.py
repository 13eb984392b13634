"""The check of a calibration: simulated runs against the recording, and what is handed on.

``millac calibrate`` (:mod:`.calibrate`) ends with two check runs at the recording's state,
one at the calibrated values and one at the configuration's (:func:`run_checks`, tasks of
:func:`check_run`), compared with the recording (:func:`compare_checks`: power against the
lab angle, order spectrum, band levels, the features). This module holds those and what is
decided from them and from the calibration's own runs:

- :func:`run_feature_vector`: a run's features as the calibration compares them, the
  quantile angles cut at the recording's quietest angle (one cut for every run:
  each profile's own quietest angle jumps between two dips of nearly equal depth, and every
  quantile angle with it; that jump made the calibrated check run of the friction 0.65 /
  damping 0.20 benchmark sound worse than the configuration's, docs/benchmarks/infer.md);
- :func:`feature_misfit`: a simulated run's Mahalanobis misfit to the recording (the run and
  the recording each scatter by one run's scatter, so twice the run covariance: the
  misfit's expectation is the number of features);
- :func:`check_features`: each feature of the recording against each check run, with its z;
- :func:`choose_calibrated`: what ``calibrated.yaml`` carries. The calibrated values when
  their check run is closer to the recording than the configuration's; otherwise the best
  of what was actually simulated by its measured misfit: the configuration, unless one of
  the calibration's runs beats it by more than the misfits' own scatter (a run chosen for
  a lower misfit by a hair is as likely lucky as better). Never values whose simulation
  was measured worse than the configuration.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import schema
from ..analysis.charge import wrap_deg
from ..errors import ParameterError
from ..tasks import Task, failures_line, run_tasks

log = logging.getLogger("millac")

#: the features ``check_features`` names as having moved: |z| of the calibrated check run
#: above this and above the uncalibrated run's by at least JUMP_GAP
JUMP_Z = 3.0
JUMP_GAP = 2.0
#: a calibration run replaces the configuration only when its misfit is lower by this many
#: standard deviations of the difference of two misfits (each chi-square with k degrees of
#: freedom: the difference's sd is 2 sqrt(k)); two, since the best of a dozen runs is lower
#: than a typical one by about 1.7 sd by chance alone
RUN_MARGIN_SD = 2.0
#: where ``calibrated.yaml``'s values come from
FROM_POSTERIOR = "posterior"
FROM_CONFIGURATION = "configuration"
FROM_RUN = "best simulated run"


def run_feature_vector(run, names: Sequence[str], ref: np.ndarray, cut_deg: float | None):
    """The features ``names`` of a library-layout run, shape (k,), as the calibration
    compares them with the recording's ``ref`` (k,): the quantile angles cut at
    ``cut_deg`` (the recording's quietest angle, :func:`.observe.quiet_angle_deg`), every
    angle wrapped to within 180 degrees of ``ref``."""
    from .library import run_features
    from .observe import profile_features

    feats = run_features(run)
    if cut_deg is not None and run.observed_pa2 is not None:
        q = profile_features(run.angle_deg, run.observed_pa2, run.bands_hz, cut_deg=cut_deg)
        feats.update({k: v for k, v in q.items() if k.startswith("power_q")})
    return wrapped(feats, names, ref)


def wrapped(feats: Mapping[str, float], names: Sequence[str], ref: np.ndarray) -> np.ndarray:
    """The features ``names`` of ``feats``; angles wrapped to within 180 degrees of ``ref``."""
    x = np.array([float(feats.get(n, math.nan)) for n in names])
    for j, n in enumerate(names):
        if n.endswith("_deg") and np.isfinite(x[j]):
            x[j] = ref[j] + wrap_deg(x[j] - ref[j])
    return x


def run_covariance(noise: np.ndarray, corr: np.ndarray) -> np.ndarray:
    """The covariance (k, k) of a simulated run's features less the recording's: each
    scatters by one run's scatter (variances ``noise``, correlation ``corr``)."""
    s = np.sqrt(np.asarray(noise, float))
    return 2.0 * np.asarray(corr, float) * s[:, None] * s[None, :]


def feature_misfit(x: np.ndarray, y_obs: np.ndarray, cov: np.ndarray) -> tuple[float, int]:
    """Mahalanobis misfit of a run's features ``x`` (k,) to the recording's ``y_obs`` (k,)
    under ``cov`` (:func:`run_covariance`), over the finite features; and their count.
    NaN when none is finite."""
    r = np.asarray(x, float) - np.asarray(y_obs, float)
    ok = np.isfinite(r)
    if not ok.any():
        return math.nan, 0
    return float(r[ok] @ np.linalg.solve(cov[np.ix_(ok, ok)], r[ok])), int(ok.sum())


def check_features(
    names: Sequence[str], y_obs: np.ndarray, runs: Mapping[str, np.ndarray], noise: np.ndarray
) -> list[dict]:
    """Each feature of the recording against each check run.

    Parameters
    ----------
    names : sequence of str
        The features (k).
    y_obs : ndarray, shape (k,)
        The recording's.
    runs : mapping
        Check run name ("calibrated", "uncalibrated") -> its features (k,).
    noise : ndarray, shape (k,)
        One run's scatter of each feature (variance).

    Returns
    -------
    list of dict
        Per feature: ``feature``, ``recording``, ``scatter`` (one run's sd), each run's value
        (``<run>``) and z (``z_<run>`` = difference / (sqrt 2 x scatter): the run and the
        recording each scatter), and ``jump`` (true where the calibrated run misses by more
        than :data:`JUMP_Z` and by :data:`JUMP_GAP` more than the uncalibrated one).
    """
    sd = np.sqrt(np.asarray(noise, float))
    out = []
    for j, n in enumerate(names):
        row: dict = {"feature": n, "recording": float(y_obs[j]), "scatter": float(sd[j])}
        for k, x in runs.items():
            row[k] = float(x[j])
            row[f"z_{k}"] = float((x[j] - y_obs[j]) / (math.sqrt(2.0) * max(sd[j], 1e-300)))
        zc, zu = row.get("z_calibrated"), row.get("z_uncalibrated")
        row["jump"] = bool(
            zc is not None
            and zu is not None
            and math.isfinite(zc)
            and abs(zc) > JUMP_Z
            and abs(zc) - (abs(zu) if math.isfinite(zu) else 0.0) >= JUMP_GAP
        )
        out.append(row)
    return out


def jumped(rows: Sequence[dict]) -> list[dict]:
    """The rows of :func:`check_features` marked ``jump``, the largest |z| first."""
    return sorted((r for r in rows if r["jump"]), key=lambda r: -abs(r["z_calibrated"]))


@dataclass(frozen=True)
class Candidate:
    """A point that was simulated at the recording's state, with its measured misfit."""

    label: str  #: "calibrated", "configuration" or the run file's name
    values: dict[str, float]  #: the varied keys' values it ran at (empty: the configuration's)
    misfit: float  #: :func:`feature_misfit` of its features to the recording's


@dataclass(frozen=True)
class Choice:
    """What calibrated.yaml carries (:func:`choose_calibrated`)."""

    source: str  #: FROM_POSTERIOR, FROM_CONFIGURATION or FROM_RUN
    candidate: Candidate
    #: None, or why the calibrated values were not handed on
    warning: str | None = None
    #: the candidates considered, as (label, misfit)
    considered: list[tuple[str, float]] = field(default_factory=list)


def provenance(setup: str) -> dict:
    """The head of a calibration.json: its stage, setup, millac and the software's
    versions, when it was written."""
    import datetime as _dt

    from .._version import __version__

    return {
        "stage": "calibrate",
        "setup": setup,
        "millac_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "versions": schema.software_versions(),
    }


def outputs_rewritable(outputs: dict, setup: str, force: bool) -> bool:
    """Whether calibrate may replace its ``outputs`` (name -> path): with ``force``, or
    when calibration.json there holds the same ``setup`` (the outputs of this calibration
    are brought up to date, as library.json is). Each output that exists is refused
    otherwise (:func:`millacoustic.schema.check_output`)."""
    try:
        prev = json.loads(Path(outputs["calibration.json"]).read_text()).get("setup")
    except (OSError, ValueError):
        prev = None
    rewrite = force or prev == setup
    for p in outputs.values():
        schema.check_output(p, rewrite)
    return rewrite


def misfit_margin(n_features: int) -> float:
    """How much lower one run's feature misfit must be than another's to count as closer to
    the recording: :data:`RUN_MARGIN_SD` times twice the misfits' scatter (``2 sqrt(k)``
    for ``k`` features)."""
    return RUN_MARGIN_SD * 2.0 * math.sqrt(max(int(n_features), 1))


def choose_calibrated(
    calibrated: Candidate,
    configuration: Candidate,
    runs: Sequence[Candidate],
    n_features: int,
    *,
    check_improved: bool | None,
    doubt: str | None = None,
) -> Choice:
    """What calibrated.yaml carries (module docstring).

    Parameters
    ----------
    calibrated, configuration : Candidate
        The check runs at the calibrated values and at the configuration's.
    runs : sequence of Candidate
        The calibration's own runs (design, replicates and rounds), each at its point.
    n_features : int
        Features in the misfits (k): a misfit's sd is sqrt(2 k).
    check_improved : bool or None
        Whether the calibrated check run's misfit is below the configuration's (None: not
        decided, e.g. no key identifiable, and the calibrated values are handed on as they
        are, which are then the configuration's).
    doubt : str, optional
        Why the calibrated values are not handed on although their check run was closer:
        the check runs' predictive test failed and overturned a key handed on
        (:mod:`.calpredict`). The choice is then made as when not improved, among the runs
        (the calibrated check run among them, as the caller gives it).
    """
    if check_improved is not False and doubt is None:
        # nothing identifiable: the calibrated values are the configuration's own
        return Choice(FROM_POSTERIOR if calibrated.values else FROM_CONFIGURATION, calibrated)
    margin = misfit_margin(n_features)
    finite = [c for c in runs if math.isfinite(c.misfit)]
    best_run = min(finite, key=lambda c: c.misfit, default=None)
    considered = [(c.label, c.misfit) for c in (calibrated, configuration, *finite)]
    head = doubt or (
        f"the check run at the calibrated values is not closer to the recording than the "
        f"one at the configuration's values (feature misfit {calibrated.misfit:.1f} against "
        f"{configuration.misfit:.1f})"
    )
    if best_run is not None and (
        not math.isfinite(configuration.misfit) or best_run.misfit < configuration.misfit - margin
    ):
        vals = ", ".join(f"{k} = {v:.4g}" for k, v in best_run.values.items())
        return Choice(
            FROM_RUN,
            best_run,
            f"{head}; calibrated.yaml holds instead the best simulated run, {best_run.label} "
            f"({vals}; misfit {best_run.misfit:.1f}, beating the configuration's by more than "
            f"{margin:.1f}, twice the misfits' scatter), every varied key at that run's value "
            "(one run's sound: confirm with more runs, --initial, --rounds)",
            considered,
        )
    best = (
        f"; the best of the calibration's runs, {best_run.label} (misfit {best_run.misfit:.1f}), "
        f"does not beat it by more than {margin:.1f}, twice the misfits' scatter"
        if best_run is not None
        else ""
    )
    return Choice(
        FROM_CONFIGURATION,
        configuration,
        f"{head}{best}; calibrated.yaml keeps the configuration's values of the varied keys "
        "(more runs, --initial, --rounds, may calibrate it)",
        considered,
    )


def check_run(
    config, overrides, bank, out, filling, speed_fraction, seed, sims, bank_sha, signal, values
):
    """A check run (a task): :func:`.library.library_run` with its simulation kept in
    ``sims`` and the varied keys at ``values`` (key -> value), then its sound written to
    ``signal`` for the comparison."""
    from ..synthesis.stage import synth
    from .library import library_run

    state = library_run(
        config, overrides, bank, out, filling, speed_fraction, seed, sims, bank_sha, values
    )
    sim = Path(sims) / (Path(out).stem + ".sim.h5")
    synth(sim, Path(bank), Path(signal), pulse="hertz", quasi_static="remove", force=True)
    return state


def run_checks(
    out,
    mill,
    overrides,
    cal_values,
    bank,
    bank_ids,
    filling,
    speed,
    seed,
    *,
    scheduler,
    workers,
    progress,
    force,
) -> dict[str, dict]:
    """The calibrated and the uncalibrated simulation at the recording's state (tasks),
    each with its sound kept for the comparison."""
    from .library import run_is_complete

    d = out / "check"
    d.mkdir(exist_ok=True)
    marker = d / "overrides.json"
    bank_sha, bank_id = bank_ids
    want = {"calibrated": cal_values, "uncalibrated": {}}
    old = json.loads(marker.read_text()) if marker.exists() else {}
    tasks, paths = [], {}
    for kind, extra in want.items():
        run = d / f"{kind}.h5"
        sig = d / f"{kind}.signal.h5"
        paths[kind] = {"run": run, "signal": sig}
        if (
            not force
            and old.get(kind) == extra
            and run_is_complete(run, bank_sha, bank_id)
            and sig.exists()
        ):
            continue
        tasks.append(
            Task(
                f"check_{kind}",
                check_run,
                (
                    str(mill),
                    overrides,
                    str(bank),
                    str(run),
                    filling,
                    speed,
                    int(seed) * 100_000 + 99_999,
                    str((d / "sims").resolve()),
                    bank_sha,
                    str(sig),
                    extra,
                ),
                {"run": kind},
            )
        )
    res = run_tasks(tasks, scheduler=scheduler, workers=workers, progress=progress, desc="check")
    bad = [r for r in res if not r.ok]
    if bad:
        raise ParameterError(f"the check runs failed: {failures_line(res)}")
    with schema.atomic_path(marker, force=True, suffix=".json") as tmp:
        tmp.write_text(json.dumps(want) + "\n")
    return paths


def choice_warning(recording, choice, rows: list[dict]) -> str | None:
    """Log and return the warning of a choice that did not hand on the calibrated values,
    naming the features that moved most between the check runs (:func:`.jumped`)."""
    if not choice.warning:
        return None
    moved = jumped(rows)
    if moved:
        why = "; the features that moved most: " + ", ".join(
            f"{r['feature']} (z {r['z_calibrated']:+.1f} against {r['z_uncalibrated']:+.1f})"
            for r in moved[:4]
        )
    else:
        why = f"; no single feature moved by more than {JUMP_Z:g} sigma"
    msg = f"{recording}: {choice.warning}{why} (check_features in calibration.json)"
    log.warning("%s", msg)
    return msg


def improved(numbers: dict) -> bool | None:
    """Whether the calibrated check run's feature misfit is below the uncalibrated one's
    (None when either is not a number)."""
    try:
        qc = float(numbers["calibrated"]["feature_misfit"])
        qu = float(numbers["uncalibrated"]["feature_misfit"])
    except (KeyError, TypeError, ValueError):
        return None
    if not (math.isfinite(qc) and math.isfinite(qu)):
        return None
    return bool(qc <= qu)


def compare_checks(
    out, recording, obs, checks, result, names, y_obs, cfg, bank, *, cut_deg=None
) -> dict:
    """Power against the lab angle, order spectrum and band levels of the recording, the
    calibrated and the uncalibrated simulation; the figure, the numbers and each feature of
    the check runs against the recording's (:func:`.check_features`)."""
    from ..analysis.inputs import load_record
    from ..analysis.stage import analyse_record
    from ..plotting import calibration_comparison_figure

    em = result.emulator
    # a check run and the recording each scatter by one run's scatter: their difference
    # by twice its variance (so the misfit's expectation is the number of features)
    C = run_covariance(em.noise, em.corr)

    def orders(path, **kw):
        try:
            a = analyse_record(load_record(path, **kw))
            return a.order_axis, a.order_amplitude
        except (ParameterError, schema.SchemaError, ValueError) as exc:
            log.info("%s: no order spectrum (%s)", path, exc)
            return None, None

    inv = obs.inversion
    bands_lo = np.asarray(inv.bands_hz)[:, 0]

    def band_db(P):  # (n_mics, n_bands, n_lab) -> each band's share of the power, dB
        m = np.asarray(P, float).mean(axis=(0, 2))
        return 10.0 * np.log10(np.maximum(m, 1e-300) / max(float(m.sum()), 1e-300))

    o_rec, a_rec = orders(recording)
    series = [
        {
            "label": "recording",
            "lab_deg": inv.lab_deg,
            "power": np.asarray(inv.observed_pa2).sum(axis=1).mean(axis=0),
            "order": o_rec,
            "order_amplitude": a_rec,
            "band_hz": bands_lo,
            "band_db": band_db(inv.observed_pa2),
        }
    ]
    numbers, xs = {}, {}
    p_rec = series[0]["power"] / max(float(series[0]["power"].mean()), 1e-300)
    for kind in ("calibrated", "uncalibrated"):
        run = schema.read_lab(checks[kind]["run"], stage=schema.STAGE_LIBRARY)
        o, a = orders(checks[kind]["signal"])
        P = run.observed_pa2
        power = np.asarray(P).sum(axis=1).mean(axis=0)
        series.append(
            {
                "label": f"{kind} simulation",
                "lab_deg": run.angle_deg,
                "power": power,
                "order": o,
                "order_amplitude": a,
                "band_hz": bands_lo,
                "band_db": band_db(P),
            }
        )
        x = run_feature_vector(run, names, y_obs, cut_deg)
        xs[kind] = x
        q, n_ok = feature_misfit(x, y_obs, C)
        pn = power / max(float(power.mean()), 1e-300)
        numbers[kind] = {
            "feature_misfit": q,
            "features": n_ok,
            "power_angle_rms_difference": float(np.sqrt(np.mean((pn - p_rec) ** 2))),
            "band_level_rms_difference_db": float(
                np.sqrt(np.mean((series[-1]["band_db"] - series[0]["band_db"]) ** 2))
            ),
            "power_w": float(run.attrs.get("power_w", math.nan)),
            "toe_deg": float(run.attrs.get("toe_deg", math.nan)),
            "shoulder_deg": float(run.attrs.get("shoulder_deg", math.nan)),
        }
    fig = calibration_comparison_figure(
        series, lifter_count=int(cfg.mill.lifters.count), path=out / "comparison.png"
    )
    return {
        "figure": Path(fig).name,
        "numbers": numbers,
        "features": check_features(names, y_obs, xs, em.noise),
        "vectors": xs,
    }


__all__ = [
    "Candidate",
    "Choice",
    "check_features",
    "check_run",
    "choice_warning",
    "compare_checks",
    "improved",
    "run_checks",
    "choose_calibrated",
    "feature_misfit",
    "jumped",
    "run_covariance",
    "run_feature_vector",
    "wrapped",
]
