"""The check of a calibration: simulated runs against the recording, and what is handed on.

``millac calibrate`` ends with two check runs at the recording's state, one at the
calibrated values and one at the configuration's (:mod:`.calibrate`). This module holds
what is decided from them and from the calibration's own runs, apart from the running:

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

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..analysis.charge import wrap_deg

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


def choose_calibrated(
    calibrated: Candidate,
    configuration: Candidate,
    runs: Sequence[Candidate],
    n_features: int,
    *,
    check_improved: bool | None,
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
    """
    if check_improved is not False:
        # nothing identifiable: the calibrated values are the configuration's own
        return Choice(FROM_POSTERIOR if calibrated.values else FROM_CONFIGURATION, calibrated)
    margin = RUN_MARGIN_SD * 2.0 * math.sqrt(max(int(n_features), 1))
    finite = [c for c in runs if math.isfinite(c.misfit)]
    best_run = min(finite, key=lambda c: c.misfit, default=None)
    considered = [(c.label, c.misfit) for c in (calibrated, configuration, *finite)]
    head = (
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


__all__ = [
    "Candidate",
    "Choice",
    "check_features",
    "choose_calibrated",
    "feature_misfit",
    "jumped",
    "run_covariance",
    "run_feature_vector",
    "wrapped",
]
