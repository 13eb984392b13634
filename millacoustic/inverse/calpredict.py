"""The check runs of ``millac calibrate`` as a posterior predictive test of its emulators.

Before the check runs are simulated, the emulators (:mod:`.emulator`) predict what each will
give: a run at theta has features x ~ N(m(theta), D R D + diag v(theta)) (the runs' scatter
and the emulators' own variance), and so a misfit q = (x - y)' C^-1 (x - y) to the
recording's y, with C = 2 D R D (:func:`.calcheck.run_covariance`), of mean and variance
(a Gaussian quadratic form; r = m - y, A = C^-1, S the covariance of x)

    E q = r' A r + tr(A S),    Var q = 2 tr(A S A S) + 4 r' A S A r.

:func:`predicted_misfit` gives both. The check **fails** (:func:`predictive_check`) when the
calibrated check run's measured misfit exceeds its prediction by more than :data:`Z` of
its sd (it sounds worse than the emulators said), or when its advantage over the
configuration's check run falls short of the predicted advantage by more than :data:`Z`
sd of the difference (the emulators put the configuration's values in the posterior's
tail, and the sound says they are about as good or better). Either way the emulators are
wrong near the posterior: the friction 0.65 / damping 0.20 benchmark reported the friction
at 0.224 (0.202..0.291) while its check run sounded worse than the configuration's (18.6
against 15.5).

When it fails, :func:`revise` adds both check runs to the design (they exist: nothing is
simulated again), refits the emulators and tempers the new likelihood by
tau = max(its own Birge ratio, observed / predicted misfit of the calibrated check run)
(as ``infer`` tempers its likelihood), so the intervals widen where the emulators were
shown wrong. :func:`undetermined` then names each key the result cannot be trusted for: an
interval that still excludes the configuration's value although the configuration's check
run sounded better, or one that piles against an end of its range while the check failed.
Such a key is reported ``identifiable: false`` with ``determined: false`` and the reason,
never as a narrow interval. When the check passes nothing changes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .emulator import CoreResult, Emulator, Space, fit_posterior, summarize

#: the check fails beyond this many predicted sds (one-sided; about 3-5 % of honest checks
#: for the chi-square-like misfits of 10-20 features)
Z = 2.0


def predicted_misfit(
    em: Emulator, u: np.ndarray, y_obs: np.ndarray, cov: np.ndarray, ok: np.ndarray | None = None
) -> tuple[float, float]:
    """The emulators' prediction of a new run's misfit to the recording (module docstring).

    Parameters
    ----------
    em : Emulator
    u : ndarray, shape (d,)
        The run's point in the unit box.
    y_obs : ndarray, shape (k,)
        The recording's features.
    cov : ndarray, shape (k, k)
        The misfit's covariance (:func:`.calcheck.run_covariance`).
    ok : ndarray of bool, shape (k,), optional
        The features the measured misfit counts (those finite in the run).

    Returns
    -------
    mean, sd : float
        Of the misfit (dimensionless; a chi-square-like count).
    """
    m, v = em.predict(np.atleast_2d(u))
    S = em.cov(v)[0]
    r = m[0] - np.asarray(y_obs, float)
    ok = np.isfinite(r) if ok is None else np.asarray(ok, bool) & np.isfinite(r)
    r, S, C = r[ok], S[np.ix_(ok, ok)], np.asarray(cov, float)[np.ix_(ok, ok)]
    A = np.linalg.inv(C)
    AS = A @ S
    mean = float(r @ A @ r + np.trace(AS))
    var = float(2.0 * np.trace(AS @ AS) + 4.0 * r @ AS @ A @ r)
    return mean, math.sqrt(max(var, 0.0))


@dataclass(frozen=True)
class PredictiveCheck:
    """The check runs' measured misfits against the emulators' predictions."""

    misfit: dict[str, float]  #: measured, per check run ("calibrated", "uncalibrated")
    expected: dict[str, float]  #: predicted mean
    sd: dict[str, float]  #: predicted sd
    passed: bool
    reason: str | None  #: why it failed
    tau: float  #: observed / predicted misfit of the calibrated check run (at least 1)

    def as_dict(self) -> dict:
        return {
            "passed": self.passed,
            "reason": self.reason,
            "z_threshold": Z,
            "tau": self.tau,
            "runs": {
                k: {
                    "misfit": self.misfit[k],
                    "expected": self.expected[k],
                    "sd": self.sd[k],
                    "z": (self.misfit[k] - self.expected[k]) / max(self.sd[k], 1e-300),
                }
                for k in self.misfit
            },
        }


def predictive_check(
    em: Emulator,
    space: Space,
    y_obs: np.ndarray,
    cov: np.ndarray,
    runs: Mapping[str, tuple[np.ndarray, np.ndarray]],
) -> PredictiveCheck | None:
    """The posterior predictive test of the check runs (module docstring).

    Parameters
    ----------
    em, space
        The calibration's emulators and space.
    y_obs : ndarray, shape (k,)
    cov : ndarray, shape (k, k)
        The misfit's covariance.
    runs : mapping
        ``"calibrated"`` (and ``"uncalibrated"``, optional) -> (its point, physical (d,);
        its measured features (k,)).

    Returns
    -------
    PredictiveCheck or None
        None without a finite calibrated check run.
    """
    q, mu, sd = {}, {}, {}
    for k, (theta, x) in runs.items():
        x = np.asarray(x, float)
        r = x - y_obs
        ok = np.isfinite(r)
        if not ok.any() or not np.all(np.isfinite(theta)):
            continue
        q[k] = float(r[ok] @ np.linalg.solve(cov[np.ix_(ok, ok)], r[ok]))
        mu[k], sd[k] = predicted_misfit(em, space.to_unit(theta), y_obs, cov, ok)
    if "calibrated" not in q:
        return None
    reasons = []
    if q["calibrated"] > mu["calibrated"] + Z * sd["calibrated"]:
        reasons.append(
            f"the calibrated check run's misfit {q['calibrated']:.1f} exceeds the emulators' "
            f"prediction {mu['calibrated']:.1f} ± {sd['calibrated']:.1f} by more than {Z:g} sd"
        )
    if "uncalibrated" in q:
        got = q["calibrated"] - q["uncalibrated"]
        want = mu["calibrated"] - mu["uncalibrated"]
        s = math.hypot(sd["calibrated"], sd["uncalibrated"])
        if got > want + Z * s:
            reasons.append(
                f"the calibrated check run's misfit less the configuration's is {got:+.1f} "
                f"where the emulators predicted {want:+.1f} ± {s:.1f}"
            )
    tau = max(1.0, q["calibrated"] / max(mu["calibrated"], 1e-300))
    return PredictiveCheck(q, mu, sd, not reasons, "; ".join(reasons) or None, tau)


def revise(
    result: CoreResult,
    space: Space,
    extra_theta: np.ndarray,
    extra_Y: np.ndarray,
    y_obs: np.ndarray,
    tau: float,
    *,
    feature_names: Sequence[str] | None = None,
    log_prior=None,
) -> CoreResult:
    """The calibration refitted with the check runs ``extra_theta`` (m, d) and their
    features ``extra_Y`` (m, k) added to the design (round -1) and its likelihood tempered
    by at least ``tau``; points outside the box are left out."""
    extra_theta = np.atleast_2d(np.asarray(extra_theta, float))
    extra_Y = np.atleast_2d(np.asarray(extra_Y, float))
    u = space.to_unit(extra_theta)
    inside = np.all((u >= 0.0) & (u <= 1.0), axis=1)
    theta = np.vstack([result.theta, extra_theta[inside]])
    Y = np.vstack([result.Y, extra_Y[inside]])
    rounds = np.concatenate([result.rounds, np.full(int(inside.sum()), -1)])
    em, post = fit_posterior(
        theta, Y, space, y_obs, feature_names, log_prior, temper_min=float(tau)
    )
    return CoreResult(theta, Y, rounds, post, summarize(post, space), em)


def undetermined(
    summary: Mapping[str, float | list | None],
    configuration_value: float | None,
    check: PredictiveCheck,
    at_range_edge: str | None,
) -> str | None:
    """Why a key's (revised) result is not to be trusted after a failed check, or None.

    ``summary`` is the key's :func:`.emulator.summarize` entry (its ``interval``)."""
    if check.passed:
        return None
    a, b = summary["interval"]
    q = check.misfit
    if (
        configuration_value is not None
        and "uncalibrated" in q
        and q["uncalibrated"] <= q["calibrated"]
        and not a <= configuration_value <= b
    ):
        return (
            f"its interval {a:.3g}..{b:.3g} excludes the configuration's value "
            f"{configuration_value:g}, whose check run sounded better (misfit "
            f"{q['uncalibrated']:.1f} against {q['calibrated']:.1f}); {check.reason}"
        )
    if at_range_edge:
        return (
            f"its interval {a:.3g}..{b:.3g} piles against the {at_range_edge} end of its range "
            f"while the check failed: {check.reason}"
        )
    return None


__all__ = ["PredictiveCheck", "Z", "predicted_misfit", "predictive_check", "revise", "undetermined"]
