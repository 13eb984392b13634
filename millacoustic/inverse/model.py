"""The library's statistical model: the state of the charge from the features of its sound.

One Gaussian-process regression per target (scikit-learn's ``GaussianProcessRegressor``:
an anisotropic RBF kernel on the standardised features plus a white-noise term, which takes
up the seed-to-seed scatter of the simulations) for ``filling``, ``toe_deg``,
``shoulder_deg`` and ``power_w``. The predictive standard deviations are then calibrated:
a k-fold cross-validation over the library's states gives the root-mean-square of
``error / sigma``, and every sigma is multiplied by it (so that on the library's own,
held-out states ``|error| / sigma`` is about 1).

The load profile against the lab angle is the library's profiles averaged with Gaussian
weights in (filling, speed) around the estimate (widths: the estimate's uncertainty and half
the grid's spacing); its uncertainty is their weighted scatter.

Outside the library, nothing is extrapolated silently: :meth:`LibraryModel.coverage` says
whether the recording's speed, features and estimated filling lie within what the library
spans (with a margin of a quarter of each range), and why not.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..schema import LabData

TARGETS = ("filling", "toe_deg", "shoulder_deg", "power_w")
#: folds of the calibration's cross-validation (at most the number of states)
FOLDS = 5
#: margin of the coverage check, as a fraction of each feature's range in the library
MARGIN = 0.25


def _gp(n_features: int):
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    kernel = ConstantKernel(1.0, (1e-3, 1e3)) * RBF(np.ones(n_features), (1e-1, 1e3)) + WhiteKernel(
        1e-2, (1e-6, 1e1)
    )
    return GaussianProcessRegressor(
        kernel, normalize_y=True, n_restarts_optimizer=1, random_state=0
    )


@dataclass
class Prediction:
    value: float
    sigma: float


class LibraryModel:
    """Gaussian-process models of :data:`TARGETS` on a library's runs."""

    def __init__(self, runs: list[LabData], *, calibrated_levels: bool = False):
        names = sorted(set.intersection(*(set(r.features) for r in runs)))
        if not calibrated_levels:
            names = [n for n in names if n != "level_db"]
        X = np.array([[r.features[n] for n in names] for r in runs], dtype=np.float64)
        ok = np.all(np.isfinite(X), axis=0)
        self.names = [n for n, k in zip(names, ok, strict=True) if k]
        self.X = X[:, ok]
        self.runs = runs
        self.mu = self.X.mean(axis=0)
        self.sd = np.where(self.X.std(axis=0) > 0, self.X.std(axis=0), 1.0)
        self.Y = {t: np.array([float(r.attrs[t]) for r in runs]) for t in TARGETS}
        self.models = {}
        self.scale = {}
        Z = (self.X - self.mu) / self.sd
        for t in TARGETS:
            y = self.Y[t]
            good = np.isfinite(y)
            self.models[t] = self._fit(Z[good], y[good])
            self.scale[t] = self._calibration(Z[good], y[good])

    def _fit(self, Z, y):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the optimiser's convergence chatter
            return _gp(Z.shape[1]).fit(Z, y)

    def _calibration(self, Z, y) -> float:
        """RMS of error / sigma over a k-fold cross-validation (1 if too few states)."""
        n = y.size
        if n < 6:
            return 1.0
        k = min(FOLDS, n)
        idx = np.random.default_rng(0).permutation(n)
        z = []
        for i in range(k):
            test = idx[i::k]
            train = np.setdiff1d(idx, test)
            m = self._fit(Z[train], y[train])
            mu, sd = m.predict(Z[test], return_std=True)
            z.extend((y[test] - mu) / np.maximum(sd, 1e-12))
        return float(np.clip(np.sqrt(np.mean(np.square(z))), 0.5, 10.0))

    def vector(self, feats: dict) -> np.ndarray:
        missing = [n for n in self.names if n not in feats or not np.isfinite(feats[n])]
        if missing:
            raise ParameterError(
                f"the recording lacks the feature(s) {missing} of the library (a bank with "
                "another band than the library's?); rebuild the library with this bank"
            )
        return np.array([feats[n] for n in self.names], dtype=np.float64)

    def predict(self, feats: dict) -> dict[str, Prediction]:
        z = ((self.vector(feats) - self.mu) / self.sd)[None, :]
        out = {}
        for t in TARGETS:
            mu, sd = self.models[t].predict(z, return_std=True)
            out[t] = Prediction(float(mu[0]), float(sd[0]) * self.scale[t])
        return out

    def coverage(self, feats: dict, filling: float) -> list[str]:
        """Reasons why the recording lies outside the library (empty: inside)."""
        why = []
        x = self.vector(feats)
        lo, hi = self.X.min(axis=0), self.X.max(axis=0)
        for n, v, a, b in zip(self.names, x, lo, hi, strict=True):
            span = b - a
            tol = MARGIN * span if n != "speed_fraction" else 0.02 * max(span, a)
            if v < a - tol or v > b + tol:
                why.append(f"{n} = {v:.4g} lies outside the library's {a:.4g}..{b:.4g}")
        f = self.Y["filling"]
        step = np.min(np.diff(np.unique(f))) if np.unique(f).size > 1 else 0.0
        if not (f.min() - 0.5 * step <= filling <= f.max() + 0.5 * step):
            why.append(
                f"the estimated filling {filling:.3f} lies outside the library's "
                f"{f.min():.3f}..{f.max():.3f}"
            )
        return why

    def load_profile(
        self, filling: Prediction, speed_fraction: float, speed_sigma: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lab angle, load profile and its uncertainty (N) at the estimated state."""
        f = self.Y["filling"]
        s = np.array([float(r.attrs["speed_fraction_critical"]) for r in self.runs])

        def half_step(v):
            u = np.unique(np.round(v, 9))
            return 0.5 * float(np.min(np.diff(u))) if u.size > 1 else 0.05

        wf = math.hypot(filling.sigma if np.isfinite(filling.sigma) else 0.0, half_step(f))
        ws = math.hypot(speed_sigma if np.isfinite(speed_sigma) else 0.0, half_step(s))
        w = np.exp(-0.5 * (((f - filling.value) / wf) ** 2 + ((s - speed_fraction) / ws) ** 2))
        if w.sum() <= 1e-300:
            w = np.ones_like(w)
        w /= w.sum()
        L = np.stack([r.load_n for r in self.runs])
        mean = w @ L
        sd = np.sqrt(np.maximum(w @ (L - mean) ** 2, 0.0))
        return self.runs[0].angle_deg, mean, sd
