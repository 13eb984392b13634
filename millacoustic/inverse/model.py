"""The library's statistical model: the state of the charge from the features of its sound.

Two stages, both scikit-learn ``GaussianProcessRegressor`` (an anisotropic RBF kernel on
standardised inputs plus a white-noise term, which takes up the seed-to-seed scatter of the
simulations):

1. **filling** from the features of the sound (:data:`FILLING_FEATURES`: the speed and the
   shape of the heard power against the lab angle; the level too when calibrated);
2. **toe, shoulder and power** from the state itself: emulators of the simulations' own
   values on (filling, speed fraction), evaluated over the filling's predictive
   distribution (Gauss-Hermite nodes), so that their uncertainty carries the filling's. The
   speed comes from the buzzer or the periodicity, the best-measured part of the state.

Every predictive standard deviation is then calibrated on the library itself: a k-fold
cross-validation of the whole chain over the library's states gives the root-mean-square of
``error / sigma`` per target, and every sigma is multiplied by it (so that on the library's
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
#: the features of the filling's model (those the library has; ``level_db`` only when the
#: recording is calibrated). Chosen by leave-one-out on the demo's 3D library (25 states):
#: with the speed, the first circular order of the heard power (its sine: the power's
#: balance between the rising and the falling side) is the best single feature (0.038 RMS
#: in filling); the angle by which a quarter of the turn's power is heard and the spread of
#: the inverted distribution bring it to 0.023 (0.020 on the interior states). More
#: features (the band ratios, the other quantiles, the level) did not lower it on 25 states.
FILLING_FEATURES = (
    "speed_fraction",
    "modulation_sin",
    "power_q25_deg",
    "dyn_spread_deg",
    "level_db",
)
#: folds of the calibration's cross-validation (at most the number of states)
FOLDS = 5
#: margin of the coverage check, as a fraction of each feature's range in the library
MARGIN = 0.25
#: Gauss-Hermite nodes over the filling's distribution for the emulators
NODES = 15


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


class _Chain:
    """Filling from features, then toe/shoulder/power from (filling, speed): uncalibrated."""

    def __init__(self, X, S, Y):
        self.mu = X.mean(axis=0)
        self.sd = np.where(X.std(axis=0) > 0, X.std(axis=0), 1.0)
        self.filling = _fit((X - self.mu) / self.sd, Y["filling"])
        st = np.column_stack([Y["filling"], S])
        self.s_mu = st.mean(axis=0)
        self.s_sd = np.where(st.std(axis=0) > 0, st.std(axis=0), 1.0)
        Z = (st - self.s_mu) / self.s_sd
        self.emulators = {t: _fit(Z, Y[t]) for t in TARGETS[1:]}

    def predict(self, x, speed_fraction: float) -> dict[str, tuple[float, float]]:
        z = ((np.asarray(x, dtype=np.float64) - self.mu) / self.sd)[None, :]
        fm, fs = self.filling.predict(z, return_std=True)
        out = {"filling": (float(fm[0]), float(fs[0]))}
        nodes, weights = np.polynomial.hermite_e.hermegauss(NODES)
        weights = weights / weights.sum()
        f = fm[0] + fs[0] * nodes
        zs = (np.column_stack([f, np.full(f.size, speed_fraction)]) - self.s_mu) / self.s_sd
        for t, gp in self.emulators.items():
            m, s = gp.predict(zs, return_std=True)
            mean = float(weights @ m)
            var = float(weights @ (s**2 + m**2)) - mean**2
            out[t] = (mean, math.sqrt(max(var, 0.0)))
        return out


def _fit(Z, y):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the optimiser's convergence chatter
        return _gp(Z.shape[1]).fit(Z, y)


class LibraryModel:
    """The two-stage model (module docstring) of :data:`TARGETS` on a library's runs."""

    def __init__(self, runs: list[LabData], *, calibrated_levels: bool = False):
        common = set.intersection(*(set(r.features) for r in runs))
        names = [n for n in FILLING_FEATURES if n in common]
        if not calibrated_levels:
            names = [n for n in names if n != "level_db"]
        if "speed_fraction" not in names:
            raise ParameterError(
                "the library's runs lack the feature speed_fraction; rebuild it with this "
                "millac (millac library ... --force)"
            )
        X = np.array([[r.features[n] for n in names] for r in runs], dtype=np.float64)
        ok = np.all(np.isfinite(X), axis=0)
        self.names = [n for n, k in zip(names, ok, strict=True) if k]
        self.X = X[:, ok]
        self.runs = runs
        self.S = np.array([float(r.attrs["speed_fraction_critical"]) for r in runs])
        self.Y = {t: np.array([float(r.attrs[t]) for r in runs]) for t in TARGETS}
        good = np.all([np.isfinite(self.Y[t]) for t in TARGETS], axis=0)
        self._good = good
        self.chain = _Chain(self.X[good], self.S[good], {t: v[good] for t, v in self.Y.items()})
        self.scale = self._calibration()

    def _calibration(self) -> dict[str, float]:
        """RMS of error / sigma per target over a k-fold cross-validation of the chain
        (1 if too few states)."""
        X, S = self.X[self._good], self.S[self._good]
        Y = {t: v[self._good] for t, v in self.Y.items()}
        n = S.size
        if n < 6:
            return {t: 1.0 for t in TARGETS}
        k = min(FOLDS, n)
        idx = np.random.default_rng(0).permutation(n)
        z = {t: [] for t in TARGETS}
        si = self.names.index("speed_fraction")
        for i in range(k):
            test = idx[i::k]
            train = np.setdiff1d(idx, test)
            c = _Chain(X[train], S[train], {t: v[train] for t, v in Y.items()})
            for j in test:
                p = c.predict(X[j], float(X[j, si]))
                for t in TARGETS:
                    z[t].append((Y[t][j] - p[t][0]) / max(p[t][1], 1e-12))
        return {t: float(np.clip(np.sqrt(np.mean(np.square(z[t]))), 0.5, 10.0)) for t in TARGETS}

    def vector(self, feats: dict) -> np.ndarray:
        missing = [n for n in self.names if n not in feats or not np.isfinite(feats[n])]
        if missing:
            raise ParameterError(
                f"the recording lacks the feature(s) {missing} of the library (a bank with "
                "another band than the library's?); rebuild the library with this bank"
            )
        return np.array([feats[n] for n in self.names], dtype=np.float64)

    def predict(self, feats: dict) -> dict[str, Prediction]:
        x = self.vector(feats)
        p = self.chain.predict(x, float(feats["speed_fraction"]))
        return {t: Prediction(p[t][0], p[t][1] * self.scale[t]) for t in TARGETS}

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
