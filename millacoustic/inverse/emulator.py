"""The inference core of ``millac calibrate``: parameters from features, through an emulator.

The simulator (a DEM run heard through the bank) is slow and noisy: one run at parameters
theta gives the features y = g(theta) + e, with e the run-to-run scatter of the sound. The
core never calls it directly; :func:`calibrate_core` takes a function that runs a batch of
parameter points and returns their features, and does, in the parameters' unit box:

1. a space-filling initial design (a scrambled Latin hypercube, :mod:`scipy.stats.qmc`;
   10 points per parameter by default, the usual rule for computer experiments);
2. an emulator of each feature (:class:`Emulator`): scikit-learn's
   ``GaussianProcessRegressor``, an anisotropic RBF kernel plus a white-noise term, so the
   fitted noise is the run-to-run scatter and the rest the emulator's own uncertainty;
3. a Gaussian synthetic likelihood of the observed features (Wood 2010; Kennedy and
   O'Hagan 2001 without a discrepancy function): y_obs ~ N(m(theta), S(theta)) with m the
   emulators' means and S = D R D + diag(v(theta)), D the runs' scatter, R the correlation
   of the runs' residuals between features (shrunk toward the identity) and v the
   emulators' variance at theta;
4. the posterior under a uniform prior on the box, over a grid (:func:`posterior`): the
   parameters are few (two to four), so a grid is exact where MCMC would need tuning;
   The run-to-run scatter D is floored by the between-seed scatter of a few design points
   run twice (:data:`REPLICATES`, :func:`replicate_variance`): the residuals of a few
   dozen runs may underestimate a feature's scatter;
5. a few rounds of sequential design (:func:`next_points`): each adds the points where the
   posterior puts its mass and the emulators are least sure (posterior-weighted emulator
   variance, relative to the run scatter, with a distance penalty that spreads a batch).

When no parameter point explains the recording (the smallest Mahalanobis misfit well
above its chi-square expectation: the DEM is not the mill), the likelihood is tempered by
the misfit's ratio to its expectation (the Birge ratio), which widens every interval, and
the features that miss most are named (:attr:`Posterior.misfit_features`).

A parameter is reported **identifiable** only when its marginal posterior's 90 % interval
covers at most :data:`IDENTIFIABLE_WIDTH` of its range: a parameter the features do not
depend on keeps (nearly) the uniform prior, whose 90 % interval covers 90 % of the range.
A configuration that keeps the non-identifiable parameters' values takes the identifiable
ones from their posterior given those values (:func:`conditional_summary`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError

#: central probability of the credible intervals
LEVEL = 0.9
#: a parameter whose interval covers more than this fraction of its range is not identifiable
IDENTIFIABLE_WIDTH = 0.5
#: least weight of the identity in the shrunk residual correlation between features (at
#: least k / n for k features from n runs)
SHRINK = 0.3
#: grid points of the posterior in all (the nodes per axis follow from the dimension)
GRID_POINTS = 40_000
#: most nodes per axis
GRID_MAX_AXIS = 81
#: candidates drawn from the posterior grid for each round of sequential design
CANDIDATES = 2000
#: shortest length scale of the emulators, as a multiple of the design's spacing n^(-1/d)
LENGTH_MIN = 0.7
#: the emulators have a polynomial trend (linear; quadratic from TREND_RUNS runs a term)
TREND = True
TREND_RUNS = 3
#: least run-to-run scatter, as a fraction of the variance the trend leaves: a process
#: without noise interpolates the runs and claims to know the feature at every design point
NOISE_MIN = 0.02
LOGDET = 0.0
#: distance in the unit box within which a chosen point discourages the next, per batch
SPREAD = 0.08
#: design points run a second time with another seed: their between-seed scatter floors
#: each feature's run-to-run scatter (a few dozen runs may fit part of a feature's noise
#: into the emulator's mean, and the likelihood would then trust that feature too much)
REPLICATES = 3


@dataclass(frozen=True)
class Space:
    """The box of the varied parameters: names, lower and upper bounds (physical units)."""

    names: tuple[str, ...]
    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self):
        lo, hi = np.asarray(self.lo, float), np.asarray(self.hi, float)
        if lo.shape != (len(self.names),) or hi.shape != lo.shape:
            raise ParameterError("Space: one lower and one upper bound per name")
        for n, a, b in zip(self.names, lo, hi, strict=True):
            if not (np.isfinite(a) and np.isfinite(b) and b > a):
                raise ParameterError(f"{n}={a:g}:{b:g}: the upper bound must exceed the lower")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @property
    def dim(self) -> int:
        return len(self.names)

    def to_unit(self, theta) -> np.ndarray:
        return (np.asarray(theta, float) - self.lo) / (self.hi - self.lo)

    def from_unit(self, u) -> np.ndarray:
        return self.lo + np.asarray(u, float) * (self.hi - self.lo)


def initial_design(space: Space, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points of a scrambled, optimised Latin hypercube in ``space``, shape (n, d)."""
    from scipy.stats import qmc

    if n < 2:
        raise ParameterError(f"initial design of n={n} points: at least 2")
    u = qmc.LatinHypercube(d=space.dim, optimization="random-cd", seed=seed).random(n)
    return space.from_unit(u)


def _trend_design(u: np.ndarray, quadratic: bool) -> np.ndarray:
    """Columns of the emulators' polynomial trend at ``u`` (m, d): 1, u_i (and u_i u_j)."""
    cols = [np.ones(u.shape[0]), *u.T]
    if quadratic:
        d = u.shape[1]
        cols += [u[:, i] * u[:, j] for i in range(d) for j in range(i, d)]
    return np.column_stack(cols)


def _loo_z(gp, u: np.ndarray, X: np.ndarray, y: np.ndarray, noise: float) -> np.ndarray:
    """Leave-one-out z-scores of one feature's emulator (trend refitted, the process's
    hyperparameters kept): (y_i - prediction from the others) / its predictive sd."""
    n = y.size
    amp = float(np.ravel(gp._y_train_std)[0]) ** 2
    K = gp.kernel_(u) * amp  # with the white noise on the diagonal
    z = np.empty(n)
    for i in range(n):
        o = np.arange(n) != i
        Xo = X[o]
        G = np.linalg.pinv(Xo.T @ Xo)
        beta = G @ Xo.T @ y[o]
        r = y[o] - Xo @ beta
        mu = r.mean()
        L = np.linalg.cholesky(K[np.ix_(o, o)])
        ki = K[i, o]
        w = np.linalg.solve(L, ki)
        a = np.linalg.solve(L.T, np.linalg.solve(L, r - mu))
        pred = X[i] @ beta + mu + ki @ a
        var = K[i, i] - w @ w + noise * float(X[i] @ G @ X[i])
        z[i] = (y[i] - pred) / np.sqrt(max(var, 1e-300))
    return z


class Emulator:
    """One emulator per feature over the unit box (module docstring, 2 and 3).

    Each feature is a least-squares polynomial trend (quadratic when there are at least
    three runs per term, else linear) plus a Gaussian process of the residuals (anisotropic
    RBF plus white noise), so that the process models only what the trend misses and its
    noise is the run-to-run scatter. The predictive variance adds the trend's own
    uncertainty (its leverage) and is calibrated by the closed-form leave-one-out z-scores
    of the runs (:attr:`scale`), whose correlation between features is the scatter's.

    Parameters
    ----------
    u : ndarray, shape (n, d)
        Design points in the unit box.
    Y : ndarray, shape (n, k)
        Their features.
    noise_floor : ndarray, shape (k,), optional
        Least run-to-run scatter (variance) of each feature, e.g. the between-seed scatter
        of replicate runs (:func:`replicate_variance`).
    """

    def __init__(self, u: np.ndarray, Y: np.ndarray, noise_floor: np.ndarray | None = None):
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        u, Y = np.atleast_2d(np.asarray(u, float)), np.asarray(Y, float)
        if Y.ndim == 1:
            Y = Y[:, None]
        n, self.d = u.shape
        self.k = Y.shape[1]
        n_quad = 1 + self.d + self.d * (self.d + 1) // 2
        self.quadratic = n >= TREND_RUNS * n_quad if TREND else None
        X = _trend_design(u, bool(self.quadratic))
        if not TREND or n <= TREND_RUNS * X.shape[1]:  # too few runs for a trend: a constant
            X = X[:, :1]
            self.quadratic = None
        self.XtX_inv = np.linalg.pinv(X.T @ X)
        self.beta = self.XtX_inv @ X.T @ Y  # (terms, k)
        R = Y - X @ self.beta
        self.gps = []
        noise = np.empty(self.k)
        Z = np.empty_like(Y)
        # no length scale much below the design's spacing: shorter ones fit the noise
        ell_min = max(0.05, LENGTH_MIN * n ** (-1.0 / self.d))
        for j in range(self.k):
            kernel = ConstantKernel(1.0, (1e-3, 1e3)) * RBF(
                np.full(self.d, 0.5), (ell_min, 20.0)
            ) + WhiteKernel(0.5, (NOISE_MIN, 2.0))
            gp = GaussianProcessRegressor(
                kernel, normalize_y=True, n_restarts_optimizer=1, random_state=j
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the optimiser's convergence chatter
                gp.fit(u, R[:, j])
            self.gps.append(gp)
            noise[j] = gp.kernel_.k2.noise_level * float(np.ravel(gp._y_train_std)[0]) ** 2
            noise[j] *= n / max(n - X.shape[1], 1)  # the trend's degrees of freedom
            Z[:, j] = _loo_z(gp, u, X, Y[:, j], noise[j])
        self._raw_noise = np.maximum(noise, 1e-12 * (np.var(Y, axis=0) + 1e-30))
        #: per feature: the factor (>= 1) on the predictive variance, the mean square of the
        #: leave-one-out z-scores (the marginal likelihood's noise is biased low on a few
        #: dozen runs, and a process may fit some of the noise)
        self.scale = np.clip(np.mean(Z**2, axis=0), 1.0, 10.0) if n > 3 else np.ones(self.k)
        #: the run-to-run scatter of each feature (variance), calibrated
        self.noise = self._raw_noise * self.scale
        #: the between-seed floor of :attr:`noise` (variance; zeros without replicates)
        self.noise_floor = (
            np.zeros(self.k) if noise_floor is None else np.asarray(noise_floor, float).ravel()
        )
        if self.noise_floor.shape != (self.k,):
            raise ParameterError(f"noise_floor: {self.k} variances, one per feature")
        self.noise = np.maximum(self.noise, np.nan_to_num(self.noise_floor, nan=0.0))
        C = np.corrcoef(Z, rowvar=False) if self.k > 1 and n > 2 else np.eye(self.k)
        C = np.nan_to_num(np.atleast_2d(C), nan=0.0)
        np.fill_diagonal(C, 1.0)
        # shrunk toward the identity, the more so the fewer runs per feature (a correlation
        # of k features from n < k runs is singular: spurious directions of small scatter
        # would make any honest residual look unlikely)
        lam = float(np.clip(max(SHRINK, self.k / n), 0.0, 1.0))
        #: correlation of the features' scatter, shrunk toward the identity
        self.corr = (1.0 - lam) * C + lam * np.eye(self.k)

    def predict(self, u: np.ndarray, chunk: int = 20_000) -> tuple[np.ndarray, np.ndarray]:
        """Means and emulator variances (the run scatter excluded), each (m, k)."""
        u = np.atleast_2d(np.asarray(u, float))
        X = _trend_design(u, bool(self.quadratic))
        if self.quadratic is None:
            X = X[:, :1]
        m = X @ self.beta
        lev = np.einsum("ij,jk,ik->i", X, self.XtX_inv, X)  # the trend's leverage
        v = np.empty((u.shape[0], self.k))
        for j, gp in enumerate(self.gps):
            for a in range(0, u.shape[0], chunk):
                mu, sd = gp.predict(u[a : a + chunk], return_std=True)
                m[a : a + chunk, j] += mu
                v[a : a + chunk, j] = np.maximum(sd**2 - self._raw_noise[j], 0.0)
            v[:, j] = self.scale[j] * (v[:, j] + self._raw_noise[j] * lev)
        return m, v

    def cov(self, v: np.ndarray) -> np.ndarray:
        """The features' covariance at points of emulator variance ``v`` (m, k): (m, k, k)."""
        s = np.sqrt(self.noise)
        base = self.corr * s[:, None] * s[None, :]
        C = np.broadcast_to(base, (v.shape[0], self.k, self.k)).copy()
        C[:, np.arange(self.k), np.arange(self.k)] += v
        return C


def replicate_variance(u: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, int]:
    """The pooled between-seed variance of the features of repeated design points.

    Parameters
    ----------
    u : ndarray, shape (n, d)
        Design points; rows that are equal are runs of one point with different seeds.
    Y : ndarray, shape (n, k)
        Their features.

    Returns
    -------
    var : ndarray, shape (k,)
        Sum over the repeated points of the squared deviations from their means, over the
        degrees of freedom (zeros when no point is repeated).
    dof : int
        The degrees of freedom (runs minus distinct repeated points).
    """
    u, Y = np.atleast_2d(np.asarray(u, float)), np.asarray(Y, float)
    if Y.ndim == 1:
        Y = Y[:, None]
    _, inv, cnt = np.unique(u, axis=0, return_inverse=True, return_counts=True)
    inv = np.ravel(inv)
    ss, dof = np.zeros(Y.shape[1]), 0
    for g in np.flatnonzero(cnt > 1):
        y = Y[inv == g]
        ss += np.sum((y - y.mean(axis=0)) ** 2, axis=0)
        dof += y.shape[0] - 1
    return (ss / dof if dof else ss), dof


@dataclass
class Posterior:
    """The posterior over a grid of the unit box."""

    axes: list[np.ndarray]  #: nodes of each axis, unit box
    weights: np.ndarray  #: (n_1, ..., n_d), sums to 1
    misfit: float  #: the smallest Mahalanobis misfit over the grid
    expected_misfit: float  #: its expectation when the model holds (features - parameters)
    temper: float  #: the likelihood's tempering (the Birge ratio squared; 1: none)
    #: (name, z) of the features that miss most at the best point (|z| > 3), worst first
    misfit_features: list[tuple[str, float]] = field(default_factory=list)
    best_unit: np.ndarray | None = None  #: the joint maximum, unit box

    def marginal(self, i: int) -> np.ndarray:
        other = tuple(j for j in range(self.weights.ndim) if j != i)
        return self.weights.sum(axis=other)


def _grid(d: int) -> list[np.ndarray]:
    n = int(min(GRID_MAX_AXIS, max(5, math.floor(GRID_POINTS ** (1.0 / d)))))
    return [np.linspace(0.0, 1.0, n) for _ in range(d)]


def _loglik(em: Emulator, u: np.ndarray, y: np.ndarray, chunk: int = 8192):
    """Mahalanobis misfit q and log-determinant of the features' covariance at ``u``."""
    q, logdet = np.empty(u.shape[0]), np.empty(u.shape[0])
    for a in range(0, u.shape[0], chunk):
        m, v = em.predict(u[a : a + chunk])
        C = em.cov(v)
        r = y[None, :] - m
        L = np.linalg.cholesky(C)
        z = np.linalg.solve(L, r[..., None])[..., 0]
        q[a : a + chunk] = np.sum(z**2, axis=1)
        logdet[a : a + chunk] = 2.0 * np.sum(np.log(np.diagonal(L, axis1=1, axis2=2)), axis=1)
    return q, logdet


def posterior(
    em: Emulator,
    y_obs: np.ndarray,
    feature_names: Sequence[str] | None = None,
    log_prior: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Posterior:
    """The posterior of the parameters given the observed features ``y_obs`` (k,).

    A uniform prior on the unit box, or ``log_prior(u)`` (points (m, d) of the unit box ->
    (m,) log densities up to a constant); the Gaussian synthetic likelihood of the module
    docstring (3), tempered by the Birge ratio when the best misfit exceeds its expectation.
    """
    y = np.asarray(y_obs, float)
    axes = _grid(em.d)
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, em.d)
    q, logdet = _loglik(em, mesh, y)
    i_best = int(np.argmin(q + logdet))
    q_min = float(q[i_best])
    dof = max(em.k - em.d, 1)
    temper = max(1.0, q_min / dof)
    ll = -0.5 * q / temper - 0.5 * LOGDET * logdet
    if log_prior is not None:
        ll = ll + np.asarray(log_prior(mesh), float)
    w = np.exp(ll - ll.max())
    w /= w.sum()
    names = list(feature_names) if feature_names is not None else [f"f{j}" for j in range(em.k)]
    m, v = em.predict(mesh[i_best : i_best + 1])
    z = (y - m[0]) / np.sqrt(em.noise + v[0])
    worst = [(names[j], float(z[j])) for j in np.argsort(-np.abs(z)) if abs(z[j]) > 3.0]
    return Posterior(
        axes=axes,
        weights=w.reshape([a.size for a in axes]),
        misfit=q_min,
        expected_misfit=float(dof),
        temper=temper,
        misfit_features=worst,
        best_unit=mesh[int(np.argmax(w))],
    )


def _axis_stats(x: np.ndarray, p: np.ndarray, level: float) -> tuple[float, ...]:
    """Median, mean, sd, interval ends of the density ``p`` on the nodes ``x`` (unit box)."""
    a = 0.5 * (1.0 - level)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]))])
    cdf /= cdf[-1] if cdf[-1] > 0 else 1.0
    lo_u, med_u, hi_u = (float(np.interp(t, cdf, x)) for t in (a, 0.5, 1.0 - a))
    pn = p / max(float(p.sum()), 1e-300)
    mean_u = float(pn @ x)
    sd_u = math.sqrt(max(float(pn @ (x - mean_u) ** 2), 0.0))
    return med_u, mean_u, sd_u, lo_u, hi_u


def summarize(post: Posterior, space: Space, level: float = LEVEL) -> dict[str, dict]:
    """Per parameter: median, mean, sd, central ``level`` interval, identifiable (physical)."""
    out = {}
    for i, name in enumerate(space.names):
        med_u, mean_u, sd_u, lo_u, hi_u = _axis_stats(post.axes[i], post.marginal(i), level)
        span = float(space.hi[i] - space.lo[i])
        width = hi_u - lo_u
        out[name] = {
            "value": float(space.lo[i] + med_u * span),
            "mean": float(space.lo[i] + mean_u * span),
            "sd": sd_u * span,
            "interval": [float(space.lo[i] + lo_u * span), float(space.lo[i] + hi_u * span)],
            "level": level,
            "range": [float(space.lo[i]), float(space.hi[i])],
            "interval_fraction_of_range": width,
            # the uniform prior's sd is 1/sqrt(12) of the range
            "contraction": float(1.0 - (sd_u * math.sqrt(12.0)) ** 2),
            "identifiable": bool(width <= IDENTIFIABLE_WIDTH),
            "joint_best": float(space.lo[i] + post.best_unit[i] * span),
        }
    return out


def conditional_summary(
    post: Posterior, space: Space, fixed: dict[str, float], level: float = LEVEL
) -> dict[str, dict]:
    """The other parameters' posterior with the parameters ``fixed`` (name -> physical
    value inside its range) held at those values.

    This is what a configuration that keeps those parameters' values should take for the
    others: where two parameters trade off along a ridge, the marginal median of one is an
    average over values of the other that the configuration does not have (the friction
    0.65 / damping 0.20 benchmark: the damping's marginal median 0.162 is taken where the
    friction is low; at the configuration's friction of 0.5 the posterior puts the damping
    at 0.11). The grid's weights are interpolated linearly between the nodes on each side
    of a fixed value.

    Returns
    -------
    dict
        Per parameter not fixed: ``value`` (median), ``mean``, ``sd``, ``interval``
        (physical), ``given`` (the fixed values).
    """
    W = post.weights
    for name in sorted(fixed, key=space.names.index, reverse=True):
        i = space.names.index(name)
        u = float(space.to_unit(np.full(space.dim, fixed[name]))[i])
        ax = post.axes[i]
        if not 0.0 <= u <= 1.0:
            raise ParameterError(f"{name}={fixed[name]:g} lies outside its range")
        j = int(np.clip(np.searchsorted(ax, u), 1, ax.size - 1))
        w = (u - ax[j - 1]) / (ax[j] - ax[j - 1])
        W = (1.0 - w) * np.take(W, j - 1, axis=i) + w * np.take(W, j, axis=i)
    free = [i for i, n in enumerate(space.names) if n not in fixed]
    out = {}
    for a, i in enumerate(free):
        other = tuple(b for b in range(len(free)) if b != a)
        p = W.sum(axis=other) if other else W
        med_u, mean_u, sd_u, lo_u, hi_u = _axis_stats(post.axes[i], p, level)
        span = float(space.hi[i] - space.lo[i])
        out[space.names[i]] = {
            "value": float(space.lo[i] + med_u * span),
            "mean": float(space.lo[i] + mean_u * span),
            "sd": sd_u * span,
            "interval": [float(space.lo[i] + lo_u * span), float(space.lo[i] + hi_u * span)],
            "given": {k: float(v) for k, v in fixed.items()},
        }
    return out


def next_points(
    em: Emulator, post: Posterior, n: int, rng: np.random.Generator, exclude: np.ndarray
) -> np.ndarray:
    """``n`` new points (unit box) for the next round of sequential design.

    Candidates are drawn from the posterior grid (jittered within a cell); each scores its
    emulators' variance relative to the run scatter, weighted by the posterior there; the
    best is taken, and the candidates near it (and near every design point in ``exclude``)
    are discounted, so that a batch spreads over the posterior's mass.
    """
    d = em.d
    w = post.weights.ravel()
    idx = rng.choice(w.size, size=CANDIDATES, p=w)
    cell = np.array([a[1] - a[0] for a in post.axes])
    mesh = np.stack(np.meshgrid(*post.axes, indexing="ij"), axis=-1).reshape(-1, d)
    cand = np.clip(mesh[idx] + (rng.random((CANDIDATES, d)) - 0.5) * cell, 0.0, 1.0)
    _, v = em.predict(cand)
    score = np.sum(v / em.noise, axis=1) * np.sqrt(w[idx])
    chosen: list[np.ndarray] = []
    taken = np.atleast_2d(exclude) if np.size(exclude) else np.empty((0, d))
    for _ in range(n):
        pts = np.vstack([taken, *chosen]) if chosen else taken
        if pts.shape[0]:
            dist2 = np.min(np.sum((cand[:, None, :] - pts[None, :, :]) ** 2, axis=2), axis=1)
            s = score * (1.0 - np.exp(-0.5 * dist2 / SPREAD**2))
        else:
            s = score
        chosen.append(cand[int(np.argmax(s))])
    return np.array(chosen)


def gaussian_log_prior(
    space: Space, prior: dict[str, tuple[float, float]]
) -> Callable[[np.ndarray], np.ndarray]:
    """The log density (up to a constant) on the unit box of independent Gaussian priors
    ``name -> (mean, sd)`` (physical units; truncated to the box), uniform in the others."""
    terms = []
    for name, (mean, sd) in prior.items():
        if name not in space.names:
            raise ParameterError(f"prior on {name!r}: not one of {list(space.names)}")
        if not (math.isfinite(mean) and math.isfinite(sd) and sd > 0):
            raise ParameterError(f"prior on {name}: mean {mean!r}, sd {sd!r} (sd > 0)")
        i = space.names.index(name)
        span = float(space.hi[i] - space.lo[i])
        terms.append((i, (float(mean) - space.lo[i]) / span, float(sd) / span))

    def log_prior(u: np.ndarray) -> np.ndarray:
        u = np.atleast_2d(u)
        return -0.5 * sum(((u[:, i] - m) / s) ** 2 for i, m, s in terms) + np.zeros(u.shape[0])

    return log_prior


@dataclass
class CoreResult:
    """What :func:`calibrate_core` found."""

    theta: np.ndarray  #: (n, d) every point run, physical units
    Y: np.ndarray  #: (n, k) their features
    rounds: np.ndarray  #: (n,) the round of each point (0: the initial design)
    posterior: Posterior
    summary: dict[str, dict]
    emulator: Emulator


def calibrate_core(
    simulate_batch: Callable[[np.ndarray, int], np.ndarray],
    y_obs: np.ndarray,
    space: Space,
    *,
    n_initial: int | None = None,
    rounds: int = 2,
    batch: int = 4,
    seed: int = 0,
    feature_names: Sequence[str] | None = None,
    planned: Callable[[int], np.ndarray | None] | None = None,
    replicates: int = REPLICATES,
    prior: dict[str, tuple[float, float]] | None = None,
) -> CoreResult:
    """Calibrate ``space``'s parameters to the features ``y_obs`` (module docstring).

    Parameters
    ----------
    simulate_batch : callable
        ``simulate_batch(theta, round)`` -> features, shape (m, k), of the points ``theta``
        (m, d) in physical units (a row of NaN: a failed run, left out).
    y_obs : ndarray, shape (k,)
        The recording's features.
    space : Space
    n_initial : int, optional
        Points of the initial design [10 per parameter].
    rounds, batch : int
        Rounds of sequential design and points per round.
    seed : int
        Seed of the design and of the sequential design's candidates.
    planned : callable, optional
        ``planned(round)`` -> the points (physical) an earlier run of the same calibration
        chose for that round, or None; those are run again (and found finished) instead of
        choosing anew, so that a rerun repeats its plan.
    replicates : int
        Points of the initial design run a second time (another seed, as every run has its
        own) in round 0: their between-seed scatter floors each feature's run-to-run
        scatter (:func:`replicate_variance`; the emulator's residuals alone may miss it).
    prior : dict, optional
        ``name -> (mean, sd)``: a Gaussian prior (physical units, truncated to the box) for
        those parameters instead of the uniform one: a nuisance known to within its sd
        (``calibrate``'s filling from ``infer``), marginalised in every other parameter's
        posterior.
    """
    n0 = int(n_initial) if n_initial is not None else 10 * space.dim
    rng = np.random.default_rng(seed)
    log_prior = gaussian_log_prior(space, prior) if prior else None
    theta = planned(0) if planned is not None else None
    if theta is None:
        theta = initial_design(space, n0, seed)
        if replicates > 0:
            theta = np.vstack([theta, theta[: min(int(replicates), n0)]])
    Y = np.asarray(simulate_batch(theta, 0), float)
    rnd = np.zeros(theta.shape[0], int)
    y = np.asarray(y_obs, float)

    def fit():
        ok = np.all(np.isfinite(Y), axis=1)
        if ok.sum() < 3:
            raise ParameterError(
                f"{int(ok.sum())} of {Y.shape[0]} simulations gave features; the emulator "
                "needs at least 3 (see the failed runs above)"
            )
        u = space.to_unit(theta[ok])
        floor, _ = replicate_variance(u, Y[ok])
        em = Emulator(u, Y[ok], noise_floor=floor)
        return em, posterior(em, y, feature_names, log_prior)

    em, post = fit()
    for r in range(1, rounds + 1):
        new = planned(r) if planned is not None else None
        if new is None:
            new = space.from_unit(next_points(em, post, batch, rng, space.to_unit(theta)))
        Ynew = np.asarray(simulate_batch(new, r), float)
        theta, Y = np.vstack([theta, new]), np.vstack([Y, Ynew])
        rnd = np.concatenate([rnd, np.full(new.shape[0], r)])
        em, post = fit()
    return CoreResult(theta, Y, rnd, post, summarize(post, space), em)
