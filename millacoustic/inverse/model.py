"""The library's statistical model: the state of the charge from the features of its sound.

Two stages:

1. **filling** by a Gaussian synthetic likelihood (classical calibration): every feature of
   :data:`FILLING_FEATURES` but the speed gets a response surface in (filling, speed
   fraction) fitted by least squares over all the library's runs (a quadratic when there are
   enough states, else a plane: :func:`_design`), and a covariance of the runs' residuals
   about it (shrunk toward its diagonal). A recording's filling is then the posterior mean
   over a grid of fillings, the speed being the measured one, under a uniform prior over the
   library's fillings widened by :data:`MARGIN`. The covariance of a recording's features is
   that of one library run plus the response surface's own uncertainty at that state. A
   longer recording is not credited with less scatter: its features differ a little from
   those of the library's shorter runs (the spread of the inverted distribution falls with
   the recording's length), and crediting it put the demo's 30 s recording 3.3 sigma off
   (docs/benchmarks.md).
   Inverse regression (a Gaussian process from the features to the filling, the model
   before 2026-12-20) pulls every estimate toward the library's mean when the features are
   noisy (slope 0.6-0.7 of estimate against truth); the forward model pools all the runs
   into each feature's surface and has no such pull.
2. **toe, shoulder and power** from the state itself: scikit-learn
   ``GaussianProcessRegressor`` emulators (an anisotropic RBF kernel on standardised
   inputs plus a white-noise term, which takes up the seed-to-seed scatter of the
   simulations) of the simulations' own values on (filling, speed fraction), evaluated over
   the filling's predictive distribution (Gauss-Hermite nodes), so that their uncertainty
   carries the filling's. The speed comes from the buzzer or the periodicity, the
   best-measured part of the state.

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
#: recording is calibrated). With the speed: the first circular order of the heard power
#: (its sine: the power's balance between the rising and the falling side), the angle by
#: which a quarter of the turn's power is heard, and the lab angle of the compressed
#: envelope's first order in the two highest bands (:func:`.observe.envelope_features`:
#: where the band power is decided by a few hard impacts, the compressed envelope counts
#: every impact nearly alike). On the demo's library (25 states) the envelope's angles lower
#: the filling's leave-one-out error from 0.027 to 0.018 (RMS) and its worst case from 0.069
#: to 0.035. The inverted distribution's spread (``dyn_spread_deg``) is left out: it falls
#: with the recording's length (31.8 degrees over 8 s, 25.5 over 60 s of the same sounds),
#: so long recordings read fuller than a library of short runs. More features (the band
#: ratios, the other quantiles) did not lower the error (docs/benchmarks.md).
FILLING_FEATURES = (
    "speed_fraction",
    "modulation_sin",
    "power_q25_deg",
    "envelope_phase_top_deg",
    "envelope_phase_second_deg",
    "level_db",
)
#: folds of the calibration's cross-validation (at most the number of states)
FOLDS = 5
#: margin of the coverage check and of the filling's prior, as a fraction of each range in
#: the library
MARGIN = 0.25
#: Gauss-Hermite nodes over the filling's distribution for the emulators
NODES = 15
#: states (runs) from which the response surfaces are quadratic rather than planes
QUADRATIC_MIN_RUNS = 12
#: weight of the diagonal in the shrunk residual covariance of the features
SHRINK = 0.3
#: nodes of the filling's posterior grid
GRID = 401


def _design(f, s, terms: tuple[str, ...]) -> np.ndarray:
    """Columns of the response surface at standardised filling ``f`` and speed ``s``."""
    f = np.atleast_1d(np.asarray(f, dtype=np.float64))
    s = np.atleast_1d(np.asarray(s, dtype=np.float64))
    col = {"1": np.ones_like(f), "f": f, "s": s, "fs": f * s, "ff": f * f, "ss": s * s}
    return np.column_stack([col[t] for t in terms])


def _terms(f: np.ndarray, s: np.ndarray) -> tuple[str, ...]:
    """The response surface's terms that the library's design supports."""
    nf, ns = np.unique(np.round(f, 9)).size, np.unique(np.round(s, 9)).size
    terms = ["1"] + (["f"] if nf > 1 else []) + (["s"] if ns > 1 else [])
    if f.size >= QUADRATIC_MIN_RUNS:
        terms += (["fs"] if nf > 1 and ns > 1 else []) + (["ff"] if nf > 2 else [])
        terms += ["ss"] if ns > 2 else []
    return tuple(terms)


class _FillingLikelihood:
    """The filling from features by a Gaussian synthetic likelihood (module docstring, 1).

    Parameters
    ----------
    X : ndarray, shape (n_runs, n_features)
        The runs' features (the speed not among them; with none, the filling's posterior
        is its prior).
    filling, speed : ndarray, shape (n_runs,)
        The runs' filling and speed fraction of critical.
    """

    def __init__(self, X, filling, speed):
        X = np.asarray(X, dtype=np.float64)
        f, s = np.asarray(filling, dtype=np.float64), np.asarray(speed, dtype=np.float64)
        self.f_mu, self.f_sd = float(f.mean()), float(f.std()) or 1.0
        self.s_mu, self.s_sd = float(s.mean()), float(s.std()) or 1.0
        self.terms = _terms(f, s)
        D = _design((f - self.f_mu) / self.f_sd, (s - self.s_mu) / self.s_sd, self.terms)
        self.B = np.linalg.lstsq(D, X, rcond=None)[0]
        R = X - D @ self.B
        dof = f.size - np.linalg.matrix_rank(D)
        spread = np.var(X, axis=0)
        if dof >= 2:
            C = R.T @ R / dof
            C = (1.0 - SHRINK) * C + SHRINK * np.diag(np.diag(C))
        else:  # no residual to learn from: the features' own scatter
            C = np.diag(spread)
        C[np.diag_indices_from(C)] = np.maximum(np.diag(C), 1e-9 * spread + 1e-30)
        self.C_inv = np.linalg.inv(C)
        self.DtD_inv = np.linalg.pinv(D.T @ D)
        span = float(np.ptp(f)) or 0.1
        lo = max(float(f.min()) - MARGIN * span, 1e-3)
        self.grid = np.linspace(lo, float(f.max()) + MARGIN * span, GRID)

    def predict(self, x, speed_fraction: float) -> tuple[float, float]:
        """Posterior mean and standard deviation of the filling (uncalibrated).

        The features' covariance is that of one library run plus the response surface's
        own uncertainty at each filling of the grid (its leverage).
        """
        g = (self.grid - self.f_mu) / self.f_sd
        D = _design(g, np.full(g.size, (speed_fraction - self.s_mu) / self.s_sd), self.terms)
        r = np.asarray(x, dtype=np.float64)[None, :] - D @ self.B
        c = 1.0 + np.einsum("ij,jk,ik->i", D, self.DtD_inv, D)  # (grid,)
        q = np.einsum("ij,jk,ik->i", r, self.C_inv, r) / c
        ll = -0.5 * q - 0.5 * r.shape[1] * np.log(c)
        w = np.exp(ll - ll.max())
        w /= w.sum()
        mean = float(w @ self.grid)
        sd = math.sqrt(max(float(w @ (self.grid - mean) ** 2), 0.0))
        return mean, max(sd, float(self.grid[1] - self.grid[0]))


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
    """Filling from features, then toe/shoulder/power from (filling, speed): uncalibrated.

    ``X`` holds the speed fraction in column ``speed_col`` (the design variable of the
    filling's likelihood, not one of its features).
    """

    def __init__(self, X, S, Y, speed_col: int):
        self.speed_col = speed_col
        keep = [j for j in range(X.shape[1]) if j != speed_col]
        self.filling = _FillingLikelihood(X[:, keep], Y["filling"], X[:, speed_col])
        st = np.column_stack([Y["filling"], S])
        self.s_mu = st.mean(axis=0)
        self.s_sd = np.where(st.std(axis=0) > 0, st.std(axis=0), 1.0)
        Z = (st - self.s_mu) / self.s_sd
        self.emulators = {t: _fit(Z, Y[t]) for t in TARGETS[1:]}

    def predict(self, x):
        """The state from the feature vector ``x`` (its speed fraction in ``speed_col``)."""
        x = np.asarray(x, dtype=np.float64)
        speed_fraction = float(x[self.speed_col])
        keep = [j for j in range(x.size) if j != self.speed_col]
        fm, fs = self.filling.predict(x[keep], speed_fraction)
        out = {"filling": (fm, fs)}
        nodes, weights = np.polynomial.hermite_e.hermegauss(NODES)
        weights = weights / weights.sum()
        f = fm + fs * nodes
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


def _folds(filling, speed, k: int) -> list[np.ndarray]:
    """Run indices of the calibration's ``k`` folds (fewer when there are fewer states):
    the states (filling, speed), shuffled, dealt into folds, each fold holding every seed
    of its states (a seed's twin in training would vouch for it)."""
    st = np.round(np.column_stack([filling, speed]), 9)
    states, which = np.unique(st, axis=0, return_inverse=True)
    which = np.ravel(which)
    k = min(k, states.shape[0])
    order = np.random.default_rng(0).permutation(states.shape[0])
    return [np.flatnonzero(np.isin(which, order[i::k])) for i in range(k)]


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
        self._speed_col = self.names.index("speed_fraction")
        self.chain = _Chain(
            self.X[good],
            self.S[good],
            {t: v[good] for t, v in self.Y.items()},
            self._speed_col,
        )
        self.scale = self._calibration()

    def _calibration(self) -> dict[str, float]:
        """RMS of error / sigma per target over a k-fold cross-validation of the chain,
        grouped by state (:func:`_folds`; 1 if too few runs)."""
        X, S = self.X[self._good], self.S[self._good]
        Y = {t: v[self._good] for t, v in self.Y.items()}
        n = S.size
        folds = _folds(Y["filling"], S, FOLDS)
        if n < 6 or len(folds) < 2:
            return {t: 1.0 for t in TARGETS}
        z = {t: [] for t in TARGETS}
        si = self._speed_col
        for test in folds:
            train = np.setdiff1d(np.arange(n), test)
            c = _Chain(X[train], S[train], {t: v[train] for t, v in Y.items()}, si)
            for j in test:
                p = c.predict(X[j])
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
        """The state (calibrated) from a recording's features."""
        x = self.vector(feats)
        p = self.chain.predict(x)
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
