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

A recording whose DEM or shell is not the library's (:meth:`LibraryModel.assess`, docs/infer.md):
the likelihood is tempered by the misfit's Birge ratio against the misfit of the library's
own held-out runs (a model-discrepancy term in the covariance that grows with the misfit),
a misfit that no state explains puts the recording outside the library with the features
outside named by their z-scores, every sigma outside is at least the library's own
cross-validated error (times the tempering's root), and a filling at the library's edge is
flagged and widened to the prior's spread. Toe, shoulder and power are never surer than the scatter of the
library's own runs about their least-squares surface (:meth:`LibraryModel._run_spread`),
inside the library too.

Nuisance parameters (a library built with ``--vary``): the response surfaces and the
emulators gain their dimensions, the filling's posterior is integrated over them (a grid of
:data:`NUISANCE_GRID` nodes each; a categorical one, such as ``contact.model``, takes its
categories, coded 0, 1, ..., in their sorted order, as its only nodes, each with the same
prior weight), and a feature that follows a nuisance more than the filling
(:meth:`LibraryModel.sensitivity` above 1) is down-weighted.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field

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
#: the angular targets, and the largest sigma they are given (that of an angle uniform
#: over the circle, degrees: the sound does not tell where it is)
ANGLES = ("toe_deg", "shoulder_deg")
ANGLE_SIGMA_MAX = 360.0 / math.sqrt(12.0)
#: nodes of each nuisance's posterior grid (uniform over the library's values)
NUISANCE_GRID = 21
#: features whose standardised residual at the best state exceeds this are named outside
Z_WARN = 3.0
#: a feature that follows a nuisance more than the filling gets a discrepancy variance of
#: (this fraction of its change across the nuisance's range)^2: the true nuisance may lie
#: beyond the library's range
NUISANCE_BEYOND = 0.5


def _var_names(k: int) -> list[str]:
    """Names of the response surface's variables: filling, speed, then the nuisances."""
    return ["f", "s", *[f"n{i}" for i in range(k)]]


def _terms(Z: np.ndarray) -> tuple[tuple[str, ...], tuple[tuple[int, ...], ...]]:
    """The response surface's terms that the library's design supports.

    ``Z`` (n_runs, d): the standardised variables (filling, speed, nuisances). A constant,
    the linear term of every variable that varies, and from :data:`QUADRATIC_MIN_RUNS` runs
    (and twice as many runs as terms) the products of two varying variables and the squares
    of those with more than two values. Returns the terms' names (``"1"``, ``"f"``,
    ``"fs"``, ``"ff"``, ...) and their variables' indices.
    """
    names = _var_names(Z.shape[1] - 2)
    nu = [np.unique(np.round(Z[:, i], 9)).size for i in range(Z.shape[1])]
    var = [i for i in range(Z.shape[1]) if nu[i] > 1]
    idx: list[tuple[int, ...]] = [()] + [(i,) for i in var]
    quad = [(i, j) for a, i in enumerate(var) for j in var[a + 1 :]]
    quad += [(i, i) for i in var if nu[i] > 2]
    if Z.shape[0] >= max(QUADRATIC_MIN_RUNS, 2 * (len(idx) + len(quad))):
        idx += quad
    terms = tuple("1" if not t else "".join(names[i] for i in t) for t in idx)
    return terms, tuple(idx)


def _standardise(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column means and scales of the variables ``V`` (n, d) for standardising them. A
    column that is constant up to rounding (one speed in the library: 0.7 and
    0.7000000000000001) gets the scale 1, not its standard deviation of 1e-16, which
    would put a recording at the same speed 1 ulp away, i.e. one unit of the inputs off
    every run (an emulator's sigma of toe then came back 6 times too large)."""
    mu = V.mean(axis=0)
    sd = V.std(axis=0)
    tol = 1e-9 * np.maximum(np.abs(mu), 1.0)
    return mu, np.where(sd > tol, sd, 1.0)


def _design(Z: np.ndarray, idx) -> np.ndarray:
    """Columns of the response surface at the standardised variables ``Z`` (n, d)."""
    Z = np.atleast_2d(np.asarray(Z, dtype=np.float64))
    cols = [np.prod(Z[:, list(t)], axis=1) if t else np.ones(Z.shape[0]) for t in idx]
    return np.column_stack(cols)


@dataclass
class FillingPosterior:
    """The filling's posterior at one recording (uncalibrated), with its diagnostics."""

    mean: float
    sd: float
    interval: tuple[float, float]  #: central 90 % credible interval
    misfit: float  #: smallest Mahalanobis misfit q over the grid (chi-square like)
    dof: int  #: its degrees of freedom: features less fitted variables
    tau: float  #: tempering of the likelihood (>= 1: the misfit's Birge ratio)
    z: dict  #: feature -> standardised residual at the best state
    nuisance: dict  #: nuisance key -> (posterior mean, sd)
    #: per nuisance node: (weight, filling mean, filling sd, nuisance values)
    nodes: list = field(default_factory=list)


class _FillingLikelihood:
    """The filling from features by a Gaussian synthetic likelihood (module docstring, 1).

    Parameters
    ----------
    X : ndarray, shape (n_runs, n_features)
        The runs' features (the speed not among them; with none, the filling's posterior
        is its prior).
    filling, speed : ndarray, shape (n_runs,)
        The runs' filling and speed fraction of critical.
    nuisance : ndarray, shape (n_runs, k), optional
        The runs' nuisance parameters (the library's ``--vary`` keys): the surfaces gain
        their dimensions and the posterior is integrated over them.
    names : list of str, optional
        The features' names (for the diagnostics).
    categorical : sequence of bool, optional
        Per nuisance: its values are category codes (its posterior's nodes are those values
        alone, not a grid between them).
    """

    def __init__(self, X, filling, speed, nuisance=None, names=None, categorical=None):
        X = np.asarray(X, dtype=np.float64)
        f, s = np.asarray(filling, dtype=np.float64), np.asarray(speed, dtype=np.float64)
        N = np.zeros((f.size, 0)) if nuisance is None else np.asarray(nuisance, np.float64)
        self.names = list(names) if names is not None else [f"x{j}" for j in range(X.shape[1])]
        V = np.column_stack([f, s, N])
        self.mu, self.sd = _standardise(V)
        self.f_mu, self.f_sd = float(self.mu[0]), float(self.sd[0])
        Z = (V - self.mu) / self.sd
        self.terms, self._idx = _terms(Z)
        D = _design(Z, self._idx)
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
        self.k = N.shape[1]
        #: the misfit an honest recording shows, per degree of freedom (set by the
        #: calibration: :meth:`LibraryModel._calibration`)
        self.misfit_ref = 1.0
        #: temper the likelihood by the misfit (False: the model before 2026-12-20)
        self.temper = True
        self.sensitivity = self._sensitivity(Z)
        if self.k:
            # a feature that follows a nuisance more than the filling is down-weighted: the
            # nuisance may lie beyond the library's range (NUISANCE_BEYOND of it)
            eff = self._effects(Z)
            disc = np.where(self.sensitivity > 1.0, NUISANCE_BEYOND * eff[:, 2:].max(axis=1), 0)
            C[np.diag_indices_from(C)] += disc**2
        self.C = C
        self.C_inv = np.linalg.inv(C)
        self.DtD_inv = np.linalg.pinv(D.T @ D)
        span = float(np.ptp(f)) or 0.1
        self.f_range = (float(f.min()), float(f.max()))
        lo = max(float(f.min()) - MARGIN * span, 1e-3)
        self.grid = np.linspace(lo, float(f.max()) + MARGIN * span, GRID if not self.k else 201)
        cat = list(categorical or [False] * self.k)
        axes = [
            np.unique(N[:, i])
            if cat[i]
            else np.linspace(N[:, i].min(), N[:, i].max(), NUISANCE_GRID)
            for i in range(self.k)
        ]
        self.nu_nodes = (
            np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, self.k)
            if self.k
            else np.zeros((1, 0))
        )

    def _effects(self, Z: np.ndarray) -> np.ndarray:
        """(n_features, d): mean |d feature / d variable| over the runs times the variable's
        range (the change of each feature across the library along each variable)."""
        h = 1e-3
        out = np.zeros((self.B.shape[1], Z.shape[1]))
        for i in range(Z.shape[1]):
            e = np.zeros(Z.shape[1])
            e[i] = h
            g = (_design(Z + e, self._idx) - _design(Z - e, self._idx)) @ self.B / (2 * h)
            out[:, i] = np.mean(np.abs(g), axis=0) * np.ptp(Z[:, i])
        return out

    def _sensitivity(self, Z: np.ndarray) -> np.ndarray:
        """(n_features,): each feature's change across the nuisances' range over its change
        across the fillings' (0 without nuisances; above 1: the nuisance decides it)."""
        if Z.shape[1] <= 2:
            return np.zeros(self.B.shape[1])
        eff = self._effects(Z)
        return eff[:, 2:].max(axis=1) / np.maximum(eff[:, 0], 1e-300)

    def posterior(self, x, speed_fraction: float) -> FillingPosterior:
        """The filling's posterior (uncalibrated), over the grid and the nuisances' nodes.

        The features' covariance is that of one library run plus the response surface's
        own uncertainty at each state of the grid (its leverage). When no state explains
        the features (the smallest misfit ``q`` above its degrees of freedom ``nu``), the
        likelihood is tempered by the Birge ratio ``tau = q / (nu r)`` (the covariance
        inflated by a model-discrepancy term proportional to it; ``r`` the misfit of the
        library's own held-out runs, :attr:`misfit_ref`), so that the uncertainty grows
        with how far outside the library the recording lies.
        """
        m, L = self.grid.size, self.nu_nodes.shape[0]
        V = np.empty((m * L, 2 + self.k))
        V[:, 0] = np.repeat(self.grid, L)
        V[:, 1] = speed_fraction
        V[:, 2:] = np.tile(self.nu_nodes, (m, 1))
        D = _design((V - self.mu) / self.sd, self._idx)
        x = np.asarray(x, dtype=np.float64)
        r = x[None, :] - D @ self.B
        c = 1.0 + np.einsum("ij,jk,ik->i", D, self.DtD_inv, D)
        q = np.einsum("ij,jk,ik->i", r, self.C_inv, r) / c
        ll = -0.5 * q - 0.5 * r.shape[1] * np.log(c)
        best = int(np.argmax(ll))
        q_min = float(q[best]) if r.shape[1] else 0.0
        dof = max(r.shape[1] - 1 - self.k, 1)
        tau = max(1.0, q_min / (dof * self.misfit_ref)) if self.temper else 1.0
        w = np.exp((ll - ll.max()) / tau).reshape(m, L)
        w /= w.sum()
        wf = w.sum(axis=1)
        mean = float(wf @ self.grid)
        step = float(self.grid[1] - self.grid[0])
        sd = max(math.sqrt(max(float(wf @ (self.grid - mean) ** 2), 0.0)), step)
        cum = np.cumsum(wf)
        lo_q = float(np.interp(0.05, cum, self.grid))
        hi_q = float(np.interp(0.95, cum, self.grid))
        zr = r[best] / np.sqrt(np.diag(self.C) * c[best]) if r.shape[1] else np.zeros(0)
        nodes, nuis = [], {}
        wn = w.sum(axis=0)
        for j in range(L):
            if wn[j] < 1e-4 * wn.max():
                continue
            wc = w[:, j] / wn[j]
            fm = float(wc @ self.grid)
            fs = math.sqrt(max(float(wc @ (self.grid - fm) ** 2), 0.0))
            nodes.append((float(wn[j]), fm, max(fs, step), self.nu_nodes[j]))
        tot = sum(n[0] for n in nodes)
        nodes = [(n[0] / tot, *n[1:]) for n in nodes]
        for i in range(self.k):
            v = self.nu_nodes[:, i]
            nm = float(wn @ v)
            nuis[i] = (nm, math.sqrt(max(float(wn @ (v - nm) ** 2), 0.0)))
        return FillingPosterior(
            mean,
            sd,
            (lo_q, hi_q),
            q_min,
            dof,
            tau,
            {n: float(v) for n, v in zip(self.names, zr, strict=True)},
            nuis,
            nodes,
        )

    def predict(self, x, speed_fraction: float) -> tuple[float, float]:
        """Posterior mean and standard deviation of the filling (uncalibrated)."""
        p = self.posterior(x, speed_fraction)
        return p.mean, p.sd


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
    """Filling from features, then toe/shoulder/power from (filling, speed, nuisances):
    uncalibrated.

    ``X`` holds the speed fraction in column ``speed_col`` (the design variable of the
    filling's likelihood, not one of its features); ``N`` (n_runs, k) the nuisances.
    """

    def __init__(self, X, S, Y, speed_col: int, N=None, names=None, categorical=None):
        self.speed_col = speed_col
        N = np.zeros((S.size, 0)) if N is None else np.asarray(N, dtype=np.float64)
        keep = [j for j in range(X.shape[1]) if j != speed_col]
        fnames = None if names is None else [names[j] for j in keep]
        self.filling = _FillingLikelihood(
            X[:, keep],
            Y["filling"],
            X[:, speed_col],
            N if N.shape[1] else None,
            fnames,
            categorical,
        )
        st = np.column_stack([Y["filling"], S, N])
        self.s_mu, self.s_sd = _standardise(st)
        Z = (st - self.s_mu) / self.s_sd
        self.emulators = {t: _fit(Z, Y[t]) for t in TARGETS[1:]}

    def predict(self, x, *, filling_sd: float | None = None):
        """The state from the feature vector ``x`` (its speed fraction in ``speed_col``).

        Returns the predictions ``{target: (mean, sd)}`` and the filling's posterior.
        ``filling_sd``: the filling's standard deviation the emulators average over, when
        it has been widened beyond the posterior's (the conditional spreads at each
        nuisance node are widened alike). With the likelihood tempered (``tau`` > 1), the
        emulators' standard deviations are inflated by ``sqrt(tau)`` too: the same
        discrepancy between the recording's DEM and the library's acts on them.
        """
        x = np.asarray(x, dtype=np.float64)
        speed_fraction = float(x[self.speed_col])
        keep = [j for j in range(x.size) if j != self.speed_col]
        post = self.filling.posterior(x[keep], speed_fraction)
        out = {"filling": (post.mean, post.sd)}
        factor = 1.0 if filling_sd is None else max(filling_sd / post.sd, 1.0)
        gh, gw = np.polynomial.hermite_e.hermegauss(NODES)
        gw = gw / gw.sum()
        pts, wts = [], []
        for wn, fm, fs, nu in post.nodes:
            fm = post.mean + factor * (fm - post.mean)
            for zf, wf in zip(fm + factor * fs * gh, gw, strict=True):
                pts.append([zf, speed_fraction, *nu])
                wts.append(wn * wf)
        zs = (np.asarray(pts) - self.s_mu) / self.s_sd
        wts = np.asarray(wts) / np.sum(wts)
        for t, gp in self.emulators.items():
            m, s = gp.predict(zs, return_std=True)
            mean = float(wts @ m)
            var = float(wts @ (s**2 + m**2)) - mean**2
            out[t] = (mean, math.sqrt(max(var, 0.0) * post.tau))
        return out, post


def _fit(Z, y):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the optimiser's convergence chatter
        return _gp(Z.shape[1]).fit(Z, y)


def _folds(filling, speed, k: int, nuisance=None) -> list[np.ndarray]:
    """Run indices of the calibration's ``k`` folds (fewer when there are fewer states):
    the states (filling, speed, nuisances), shuffled, dealt into folds, each fold holding
    every seed of its states (a seed's twin in training would vouch for it)."""
    cols = [filling, speed] + ([] if nuisance is None else list(np.asarray(nuisance).T))
    st = np.round(np.column_stack(cols), 9)
    states, which = np.unique(st, axis=0, return_inverse=True)
    which = np.ravel(which)
    k = min(k, states.shape[0])
    order = np.random.default_rng(0).permutation(states.shape[0])
    return [np.flatnonzero(np.isin(which, order[i::k])) for i in range(k)]


def run_nuisance(run: LabData) -> dict[str, float | str]:
    """A library run's nuisance parameters (its ``--vary`` keys and values; {} if none): a
    number, or the text of a categorical one (``contact.model``: ``"hertz_mindlin"``)."""
    v = run.attrs.get("nuisance")
    if v is None:
        return {}
    d = json.loads(v) if isinstance(v, (str, bytes)) else dict(v)
    return {str(k): x if isinstance(x, str) else float(x) for k, x in d.items()}


def _nuisance_columns(nus: list[dict], keys: list[str]) -> tuple[np.ndarray, dict]:
    """(n_runs, k) values of the nuisances ``keys``, a categorical one coded by its
    categories' sorted order, and ``{key: categories}`` of the categorical ones."""
    cols, cats = [], {}
    for k in keys:
        vals = [d[k] for d in nus]
        if any(isinstance(v, str) for v in vals):
            cats[k] = sorted({str(v) for v in vals})
            cols.append([float(cats[k].index(str(v))) for v in vals])
        else:
            cols.append([float(v) for v in vals])
    return np.array(cols, dtype=np.float64).T.reshape(len(nus), len(keys)), cats


@dataclass
class Assessment:
    """A recording's state and how far outside the library it lies."""

    predictions: dict  #: target -> :class:`Prediction` (calibrated, widened when outside)
    posterior: FillingPosterior  #: the filling's posterior (uncalibrated)
    reasons: list  #: why the recording lies outside the library (empty: inside)
    misfit_threshold: float  #: the misfit above which no state explains the features
    at_edge: str | None  #: "low" / "high": the filling pinned at the library's edge
    filling_interval: tuple  #: 90 % interval of the filling (to the prior's edge if pinned)
    #: key -> (mean, sd) of the nuisances' posterior (uncalibrated); a categorical key ->
    #: {category: posterior probability}
    nuisance: dict
    outside_features: dict  #: feature -> z-score, for those beyond :data:`Z_WARN`


class LibraryModel:
    """The two-stage model (module docstring) of :data:`TARGETS` on a library's runs."""

    def __init__(
        self, runs: list[LabData], *, calibrated_levels: bool = False, robust: bool = True
    ):
        #: False: no tempering, no floors, no edge flag (the model before 2026-12-20, kept
        #: for the benchmark's comparison)
        self.robust = robust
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
        nus = [run_nuisance(r) for r in runs]
        keys = sorted(set().union(*nus))
        for r, d in zip(runs, nus, strict=True):
            if set(d) != set(keys):
                raise ParameterError(
                    f"the library's runs vary {keys}, but {getattr(r, 'path', 'a run')} has "
                    f"{sorted(d)}; rebuild it with one --vary set (millac library ... --force)"
                )
        N, cats = _nuisance_columns(nus, keys)
        varied = [j for j in range(N.shape[1]) if np.ptp(N[:, j]) > 0]
        self.nuisance_names = [keys[j] for j in varied]
        #: the categorical nuisances' categories (their codes 0, 1, ... index them)
        self.nuisance_categories = {k: v for k, v in cats.items() if k in self.nuisance_names}
        self.N = N[:, varied]
        good = np.all([np.isfinite(self.Y[t]) for t in TARGETS], axis=0)
        self._good = good
        self._speed_col = self.names.index("speed_fraction")
        self.chain = self._chain(good)
        self.scale, self.rmse, self.misfit_ref = self._calibration()
        self.chain.filling.misfit_ref = self.misfit_ref
        self.spread = self._run_spread(good)

    def _chain(self, rows) -> _Chain:
        c = _Chain(
            self.X[rows],
            self.S[rows],
            {t: v[rows] for t, v in self.Y.items()},
            self._speed_col,
            self.N[rows] if self.N.shape[1] else None,
            self.names,
            [n in self.nuisance_categories for n in self.nuisance_names],
        )
        c.filling.temper = self.robust
        return c

    def _calibration(self) -> tuple[dict[str, float], dict[str, float], float]:
        """RMS of error / sigma per target over a k-fold cross-validation of the chain,
        grouped by state (:func:`_folds`; 1 if too few runs), the RMS error per target, and
        the held-out runs' median misfit over a chi-square's median (>= 1: the misfit that an
        honest recording of the library's own DEM shows, the reference of the tempering)."""
        from scipy.stats import chi2

        idx = np.flatnonzero(self._good)
        S = self.S[idx]
        Yf = self.Y["filling"][idx]
        folds = _folds(Yf, S, FOLDS, self.N[idx] if self.N.shape[1] else None)
        if idx.size < 6 or len(folds) < 2:
            return {t: 1.0 for t in TARGETS}, {t: 0.0 for t in TARGETS}, 1.0
        chains = [self._chain(idx[np.setdiff1d(np.arange(idx.size), test)]) for test in folds]
        held = [(c, j) for c, test in zip(chains, folds, strict=True) for j in idx[test]]
        q, dof = [], 1
        for c, j in held:  # the misfit of honest recordings: the tempering's reference
            post = c.predict(self.X[j])[1]
            q.append(post.misfit)
            dof = post.dof
        ref = max(float(np.median(q) / chi2.median(dof)), 1.0)
        z = {t: [] for t in TARGETS}
        e = {t: [] for t in TARGETS}
        for c, j in held:
            c.filling.misfit_ref = ref
            p = c.predict(self.X[j])[0]
            for t in TARGETS:
                e[t].append(self.Y[t][j] - p[t][0])
                z[t].append(e[t][-1] / max(p[t][1], 1e-12))
        scale = {t: float(np.clip(np.sqrt(np.mean(np.square(z[t]))), 0.5, 10.0)) for t in TARGETS}
        rmse = {t: float(np.sqrt(np.mean(np.square(e[t])))) for t in TARGETS}
        return scale, rmse, ref

    def _run_spread(self, rows) -> dict[str, float]:
        """Per target (toe, shoulder, power): the scatter of the library's own runs about a
        least-squares surface in (filling, speed, nuisances), the terms that the features'
        surfaces have (:func:`_terms`); 0 with no residual degree of freedom. A recording is
        one more run of its state: its toe, shoulder and power scatter about the state's
        mean by at least this much, whatever an emulator says (a Gaussian process through
        a few runs may put its white noise at its bound and pass through them)."""
        st = np.column_stack([self.Y["filling"][rows], self.S[rows], self.N[rows]])
        mu, sd = _standardise(st)
        Z = (st - mu) / sd
        D = _design(Z, _terms(Z)[1])
        dof = Z.shape[0] - np.linalg.matrix_rank(D)
        out = {"filling": 0.0}
        for t in TARGETS[1:]:
            y = self.Y[t][rows]
            r = y - D @ np.linalg.lstsq(D, y, rcond=None)[0]
            out[t] = float(np.sqrt(r @ r / dof)) if dof >= 1 else 0.0
        return out

    def vector(self, feats: dict) -> np.ndarray:
        missing = [n for n in self.names if n not in feats or not np.isfinite(feats[n])]
        if missing:
            raise ParameterError(
                f"the recording lacks the feature(s) {missing} of the library (a bank with "
                "another band than the library's?); rebuild the library with this bank"
            )
        return np.array([feats[n] for n in self.names], dtype=np.float64)

    def predict(self, feats: dict) -> dict[str, Prediction]:
        """The state (calibrated) from a recording's features (:meth:`assess`)."""
        return self.assess(feats).predictions

    def sensitivity(self) -> dict[str, float]:
        """Each filling feature's change across the nuisances' range over its change across
        the fillings' (features above 1 follow a nuisance more than the state and are
        down-weighted); empty without nuisances."""
        if not self.nuisance_names:
            return {}
        f = self.chain.filling
        return {n: float(v) for n, v in zip(f.names, f.sensitivity, strict=True)}

    def assess(self, feats: dict) -> Assessment:
        """The state (calibrated) from a recording's features, and how far outside the
        library the recording lies.

        Outside the library (a feature or the speed beyond its range, the estimated
        filling beyond the library's, or a misfit that no state of the library explains)
        every sigma is at least ``sqrt(tau)`` times the library's own cross-validated RMS
        error of that target (never smaller than the spread of the library's own runs), and
        a filling within a sigma of the library's edge is flagged (``at_edge``), its sigma
        widened to the prior's standard deviation and its interval reaching the prior's
        edge: where the sound lies outside the library, the edge is where the model ran
        out, not where the charge is.
        """
        from scipy.stats import chi2

        x = self.vector(feats)
        p, post = self.chain.predict(x)
        thr = float(self.misfit_ref * chi2.ppf(0.99, post.dof))
        bad = {n: z for n, z in post.z.items() if abs(z) > Z_WARN}
        reasons = self.coverage(feats, post.mean, z=post.z)
        if post.misfit > thr and self.robust:
            named = ", ".join(f"{n} (z = {z:+.1f})" for n, z in sorted(bad.items()))
            reasons.append(
                f"no state of the library explains the features (misfit {post.misfit:.1f} "
                f"against {thr:.1f} for {post.dof} degree(s) of freedom)"
                + (f"; the features outside: {named}" if named else "")
                + f"; the uncertainties are widened by sqrt({post.tau:.1f})"
            )
        sig = {t: p[t][1] * self.scale[t] for t in TARGETS}
        outside = bool(reasons)
        grid = self.chain.filling.grid
        interval = post.interval
        at_edge = None
        if outside and self.robust:
            root = math.sqrt(post.tau)
            sig = {t: max(sig[t], root * self.rmse[t]) for t in TARGETS}
            lo, hi = self.chain.filling.f_range
            if post.mean - sig["filling"] <= lo:
                at_edge, interval = "low", (float(grid[0]), interval[1])
            elif post.mean + sig["filling"] >= hi:
                at_edge, interval = "high", (interval[0], float(grid[-1]))
            if at_edge:
                sig["filling"] = max(sig["filling"], float(np.ptp(grid)) / math.sqrt(12.0))
            if sig["filling"] > p["filling"][1] * self.scale["filling"] * 1.0001:
                p2, _ = self.chain.predict(x, filling_sd=sig["filling"] / self.scale["filling"])
                for t in TARGETS[1:]:
                    sig[t] = max(sig[t], p2[t][1] * self.scale[t])
                    p[t] = (p2[t][0], p[t][1])
        if self.robust:  # never below the scatter of the library's own runs
            sig = {t: max(sig[t], self.spread[t]) for t in TARGETS}
        for t in ANGLES:  # an angle's sigma beyond the circle's says nothing more
            sig[t] = min(sig[t], ANGLE_SIGMA_MAX)
        preds = {t: Prediction(p[t][0], sig[t]) for t in TARGETS}
        nuis = {self.nuisance_names[i]: ms for i, ms in post.nuisance.items()}
        for k, cats in self.nuisance_categories.items():  # each category's probability
            i = self.nuisance_names.index(k)
            prob = dict.fromkeys(cats, 0.0)
            for w, *_, nu in post.nodes:
                prob[cats[int(round(nu[i]))]] += float(w)
            nuis[k] = prob
        return Assessment(preds, post, reasons, thr, at_edge, interval, nuis, bad)

    def coverage(self, feats: dict, filling: float, *, z: dict | None = None) -> list[str]:
        """Reasons why the recording lies outside the library's ranges (empty: inside).

        ``z``: the features' standardised residuals at the best state, quoted with them.
        """
        why = []
        x = self.vector(feats)
        lo, hi = self.X.min(axis=0), self.X.max(axis=0)
        for n, v, a, b in zip(self.names, x, lo, hi, strict=True):
            span = b - a
            tol = MARGIN * span if n != "speed_fraction" else 0.02 * max(span, a)
            if v < a - tol or v > b + tol:
                zs = f" (z = {z[n]:+.1f} at the best state)" if z and n in z else ""
                why.append(f"{n} = {v:.4g} lies outside the library's {a:.4g}..{b:.4g}{zs}")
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
