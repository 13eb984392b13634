"""Which circumferential order each pole of a regular hammer grid belongs to.

On a grid of ``M`` steps the orders ``n = kM +- c`` take the same values as the class
``c`` at every hammer position (aliases), so the order of a pole found in class ``c``
cannot be read from the measured angles; it rests on the dispersion of the shell: the
flexural frequencies rise with the order along a smooth law. This module finds the law
and every pole's order together:

1. **Law.** ``log f = alpha + beta log r(n)``, ``r(n) = n (n^2 - 1) / sqrt(n^2 + 1)`` (the
   thin ring's shape; ``beta`` within :data:`BETA_RANGE` about the ring's 1, ``alpha``
   free). For each law on a grid of ``(alpha, beta)`` every *law pole* (an in-band,
   lightly damped pole of a class holding a mode) takes its nearest alias; the cost is the
   sum over the law poles of the squared log misfit, capped at ``log(CAP_RATIO)^2`` (a pole
   that fits no alias costs the same whatever it is). Every pole counts the same, however
   strong: on a shell whose amplitudes rise with the order the strongest pole of a class
   is often its alias, not the class's own order (issue 24).
2. **Refinement.** The best law is refitted by least squares through the poles it
   assigns, and the poles are assigned again, until nothing changes.
3. **Assignment.** Within each class the poles (sorted by frequency) take its aliases
   (sorted by order) in rising order, one mode per order and kind: a dynamic programme
   minimising the squared misfits, each pole free to take no flexural order at all
   (breathing, rigid body, noise; cost ``log(CAP_RATIO)^2``), two poles within
   :data:`DOUBLET_RATIO` sharing an order (a split pair).
4. **How sure.** The second-best law whose assignment of the law poles differs
   (``second_cost``, the cost in units of one capped pole: ``margin``), and per pole the
   misfit of its next alias against its own: a pole whose next alias fits within
   :data:`AMBIGUOUS_SIGMAS` law residuals (RMS) of its own is *in doubt*, and so are the
   poles that the second-best law assigns differently when its margin is under
   :data:`AMBIGUOUS_MARGIN`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: the law's exponent about the thin ring's (1)
BETA_RANGE = (0.6, 1.4)
BETA_STEP = 0.02
ALPHA_STEP = 0.01
#: a pole misfit by more than this frequency ratio fits no alias (capped cost)
CAP_RATIO = 1.25
#: two poles of one class this close in frequency may share an order (a split pair)
DOUBLET_RATIO = 1.035
#: a pole is in doubt when its next alias fits within this many law residuals of its own
AMBIGUOUS_SIGMAS = 3.0
#: floor of the law residual (log units) in that test: the ring law holds to ~1 %
SIGMA_FLOOR = 0.01
#: the second-best law puts its poles in doubt when it costs less than this many capped
#: poles more than the best
AMBIGUOUS_MARGIN = 1.0
#: at most this many rival laws are refined (the grid's cheapest first)
MAX_RIVAL_REFITS = 40


def ring_shape(n) -> np.ndarray:
    """``n (n^2 - 1) / sqrt(n^2 + 1)``: the thin ring's flexural frequency, up to a factor."""
    n = np.asarray(n, np.float64)
    return n * (n * n - 1) / np.sqrt(n * n + 1)


def law_hz(n, law: tuple[float, float]) -> np.ndarray:
    """The law's frequency of order ``n`` (Hz)."""
    return np.exp(law[0] + law[1] * np.log(ring_shape(np.maximum(np.asarray(n), 2))))


@dataclass
class Assignment:
    """The orders of the poles and how sure they are.

    Attributes
    ----------
    order : ndarray of int, (n_poles,)
        The order of each pole; -1: no flexural order (the caller gives it the class's
        lowest, e.g. 0 for the breathing mode).
    law : (alpha, beta)
    cost, second_cost : float
        The law cost of the best law and of the best law assigning the law poles
        differently (inf when none does), in units of one capped pole.
    sigma : float
        RMS log misfit of the assigned law poles.
    doubt : list of (pole, alternative order, own misfit, alternative misfit)
        The poles in doubt (misfits as frequency ratios - 1).
    """

    order: np.ndarray
    law: tuple[float, float]
    cost: float
    second_cost: float
    sigma: float
    doubt: list = field(default_factory=list)

    @property
    def margin(self) -> float:
        """How much worse the second-best law fits, in capped poles (inf: no rival)."""
        return float(self.second_cost - self.cost)


def _cands(c: int, m: int, n_max: int) -> np.ndarray:
    """Flexural orders (>= 2) of class ``c`` on a grid of ``m`` steps, ascending."""
    out = set()
    for k in range(0, n_max // m + 2):
        for n in (k * m + c, k * m - c):
            if 2 <= n <= n_max:
                out.add(n)
    return np.array(sorted(out), np.int64)


def _nearest(lf: np.ndarray, lg: np.ndarray, law) -> tuple[np.ndarray, np.ndarray]:
    """Per pole: index of the nearest candidate and its misfit. lg: (n, K) padded inf."""
    r = np.abs(lf[:, None] - law[0] - law[1] * lg)
    k = np.argmin(r, axis=1)
    return k, r[np.arange(lf.size), k]


def _scan(lf: np.ndarray, lg: np.ndarray, cap2: float):
    """Cost of every law of the grid: (n_beta, n_alpha) and the grids."""
    betas = np.arange(BETA_RANGE[0], BETA_RANGE[1] + 1e-9, BETA_STEP)
    finite = np.isfinite(lg)
    g = np.broadcast_to(lf[:, None], lg.shape)[finite]
    lo = float(np.min(g - BETA_RANGE[1] * lg[finite])) - 0.5
    hi = float(np.max(g - BETA_RANGE[0] * lg[finite])) + 0.5
    alphas = np.arange(lo, hi, ALPHA_STEP)
    cost = np.empty((betas.size, alphas.size))
    for i, b in enumerate(betas):
        d = lf[:, None] - b * lg  # (J, K): alpha that fits each candidate exactly
        d = np.where(finite, d, np.inf)
        r2 = np.min((d[:, :, None] - alphas[None, None, :]) ** 2, axis=1)  # (J, A)
        cost[i] = np.sum(np.minimum(r2, cap2), axis=0)
    return cost, betas, alphas


def _refine(lf, lg, law, cap: float):
    """Least-squares law through the poles the law assigns (within the cap), iterated."""
    keys = None
    for _ in range(6):
        k, r = _nearest(lf, lg, law)
        ok = r < cap
        key = tuple(np.where(ok, k, -1))
        if key == keys or ok.sum() < 2:
            break
        keys = key
        x = lg[np.arange(lf.size), k][ok]
        y = lf[ok]
        if ok.sum() >= 3 and np.ptp(x) > 0.2:
            b, a = np.polyfit(x, y, 1)
            b = float(np.clip(b, *BETA_RANGE))
        else:
            b = law[1]
        law = (float(np.median(y - b * x)), b)
    return law


def _class_dp(
    f: np.ndarray, lf: np.ndarray, cand: np.ndarray, law, cap2: float, per_order: int = 1
) -> np.ndarray:
    """Orders of one class's poles (ascending ``f``): rising, one per order but doublets.

    Dynamic programme over the last order used; ``per_order`` poles may share an order
    (2 without the symmetry: a split pair's cos and sin modes), and more within
    :data:`DOUBLET_RATIO`. Returns an index into ``cand`` per pole, or -1 (no flexural
    order).
    """
    n_p, n_c = f.size, cand.size
    if n_c == 0:
        return np.full(n_p, -1)
    lp = law[0] + law[1] * np.log(ring_shape(cand))
    r2 = (lf[:, None] - lp[None, :]) ** 2  # (n_p, n_c)
    # state s = index of the last order used + 1 (0: none yet); per state, the cost, the
    # frequency of the last pole on that order and how many poles share it
    best = np.full(n_c + 1, np.inf)
    best[0] = 0.0
    last_f = np.full(n_c + 1, np.nan)
    count = np.zeros(n_c + 1, np.int64)
    back = np.zeros((n_p, n_c + 1), np.int64)
    choice = np.zeros((n_p, n_c + 1), np.int64)
    for j in range(n_p):
        new = np.full(n_c + 1, np.inf)
        new_f = np.full(n_c + 1, np.nan)
        new_n = np.zeros(n_c + 1, np.int64)
        for s in range(n_c + 1):
            if not np.isfinite(best[s]):
                continue
            v = best[s] + cap2  # skip: no flexural order, the state unchanged
            if v < new[s]:
                new[s], back[j, s], choice[j, s] = v, s, -1
                new_f[s], new_n[s] = last_f[s], count[s]
            for q in range(max(s - 1, 0), n_c):
                if r2[j, q] >= cap2:
                    continue
                share = q + 1 == s
                if share and not (count[s] < per_order or f[j] / last_f[s] < DOUBLET_RATIO):
                    continue
                v = best[s] + r2[j, q]
                if v < new[q + 1]:
                    new[q + 1], back[j, q + 1], choice[j, q + 1] = v, s, q
                    new_f[q + 1] = f[j]
                    new_n[q + 1] = count[s] + 1 if share else 1
        best, last_f, count = new, new_f, new_n
    out = np.full(n_p, -1)
    s = int(np.argmin(best))
    for j in range(n_p - 1, -1, -1):
        out[j] = choice[j, s]
        s = back[j, s]
    return out


def resolve(
    f_hz: np.ndarray,
    cls: np.ndarray,
    law_pole: np.ndarray,
    grid_steps: int,
    n_max: int,
    *,
    per_order: int = 1,
    zeta: np.ndarray | None = None,
) -> Assignment:
    """The orders of the poles (see the module docstring).

    Parameters
    ----------
    f_hz : ndarray, (n_poles,)
        Damped frequency of each mode-like pole (Hz).
    cls : ndarray of int, (n_poles,)
        Its order class.
    law_pole : ndarray of bool, (n_poles,)
        Whether it takes part in finding the law (in band, lightly damped, of a class that
        holds a mode).
    grid_steps : int
        ``M``.
    n_max : int
        Highest order considered.
    per_order : int
        Modes an order may hold in one class: 1 with the symmetry (cos only), 2 without
        (a split pair's cos and sin modes, found as two poles of one class).
    zeta : ndarray, (n_poles,), optional
        Damping ratios: two poles of one class on different orders closer in frequency
        than ``zeta_1 + zeta_2`` (log) are in doubt too, each at the other's order.

    Returns
    -------
    Assignment
    """
    f_hz = np.asarray(f_hz, np.float64)
    cls = np.asarray(cls, np.int64)
    law_pole = np.asarray(law_pole, bool) & (f_hz > 0)
    m = int(grid_steps)
    cap = float(np.log(CAP_RATIO))
    cap2 = cap * cap
    cands = {int(c): _cands(int(c), m, n_max) for c in np.unique(cls)}
    lf_all = np.log(np.maximum(f_hz, 1e-300))
    K = max((v.size for v in cands.values()), default=0)
    lg_all = np.full((f_hz.size, max(K, 1)), np.inf)
    for j, c in enumerate(cls):
        v = cands[int(c)]
        lg_all[j, : v.size] = np.log(ring_shape(v))
    idx = np.flatnonzero(law_pole & np.isfinite(lg_all[:, 0]))
    if idx.size == 0:
        return Assignment(np.full(f_hz.size, -1), (0.0, 1.0), 0.0, np.inf, 0.0)
    lf, lg = lf_all[idx], lg_all[idx]
    cost, betas, alphas = _scan(lf, lg, cap2)
    i, a = np.unravel_index(int(np.argmin(cost)), cost.shape)
    law = _refine(lf, lg, (float(alphas[a]), float(betas[i])), cap)
    k_best, r_best = _nearest(lf, lg, law)
    best_key = np.where(r_best < cap, lg[np.arange(idx.size), k_best], np.nan)
    best_cost = float(np.sum(np.minimum(r_best**2, cap2)))

    # the best rival: the cheapest law of the grid assigning an assigned law pole otherwise
    second, rival = np.inf, None
    order_flat = np.argsort(cost, axis=None)
    mine = np.isfinite(best_key) & (r_best < cap / 2)
    refits = 0
    for flat in order_flat[: min(order_flat.size, 4000)]:
        bi, ai = np.unravel_index(int(flat), cost.shape)
        if cost[bi, ai] / cap2 > best_cost / cap2 + 3 * AMBIGUOUS_MARGIN:
            break
        lw = (float(alphas[ai]), float(betas[bi]))
        k, r = _nearest(lf, lg, lw)
        key = np.where(r < cap, lg[np.arange(idx.size), k], np.nan)
        differ = mine & ~np.isclose(key, best_key, equal_nan=False)
        if differ.any():
            refits += 1
            if refits > MAX_RIVAL_REFITS:
                break
            lw = _refine(lf, lg, lw, cap)
            k, r = _nearest(lf, lg, lw)
            key = np.where(r < cap, lg[np.arange(idx.size), k], np.nan)
            differ = mine & np.isfinite(key) & ~np.isclose(key, best_key)
            c2 = float(np.sum(np.minimum(r**2, cap2)))
            if differ.any() and c2 < second:
                second, rival = c2, (lw, differ)
            if differ.any():
                break

    # every pole: its order by the class's dynamic programme under the best law
    order = np.full(f_hz.size, -1, np.int64)
    for c, v in cands.items():
        sel = np.flatnonzero(cls == c)
        sel = sel[np.argsort(f_hz[sel])]
        q = _class_dp(f_hz[sel], lf_all[sel], v, law, cap2, per_order)
        order[sel] = np.where(q >= 0, v[np.maximum(q, 0)], -1)
    ok = (order >= 2) & law_pole
    res = lf_all[ok] - law[0] - law[1] * np.log(ring_shape(order[ok]))
    sigma = float(np.sqrt(np.mean(res**2))) if res.size else 0.0

    # poles in doubt: the next alias (free, or held by a doublet partner) fits about as well
    doubt = []
    tol = AMBIGUOUS_SIGMAS * max(sigma, SIGMA_FLOOR)
    for j in np.flatnonzero(order >= 2):
        v = cands[int(cls[j])]
        own = abs(lf_all[j] - law[0] - law[1] * np.log(ring_shape(order[j])))
        taken = set(order[(cls == cls[j]) & (np.arange(f_hz.size) != j)].tolist())
        for n in v:
            if n == order[j] or n in taken:
                continue
            alt = abs(lf_all[j] - law[0] - law[1] * np.log(ring_shape(n)))
            if alt < own + tol and alt < cap:
                doubt.append((int(j), int(n), float(np.expm1(own)), float(np.expm1(alt))))
    # two poles of one class on neighbouring aliases, closer in frequency than their
    # bandwidths: the grid sees their sum, and which is which rests on the law alone
    if zeta is not None:
        seen = {(d[0], d[1]) for d in doubt}
        for c in cands:
            sel = np.flatnonzero((cls == c) & (order >= 2))
            sel = sel[np.argsort(f_hz[sel])]
            for a, b in zip(sel[:-1], sel[1:], strict=True):
                if order[a] == order[b]:
                    continue
                if abs(lf_all[a] - lf_all[b]) < zeta[a] + zeta[b]:
                    for j, n_alt in ((a, order[b]), (b, order[a])):
                        if (int(j), int(n_alt)) in seen:
                            continue
                        own = abs(lf_all[j] - law[0] - law[1] * np.log(ring_shape(order[j])))
                        alt = abs(lf_all[j] - law[0] - law[1] * np.log(ring_shape(n_alt)))
                        doubt.append(
                            (int(j), int(n_alt), float(np.expm1(own)), float(np.expm1(alt)))
                        )
    if rival is not None and (second - best_cost) / cap2 < AMBIGUOUS_MARGIN:
        lw, differ = rival
        k, _ = _nearest(lf, lg, lw)
        seen = {d[0] for d in doubt}
        for jj in np.flatnonzero(differ):
            j = int(idx[jj])
            n_alt = int(cands[int(cls[j])][k[jj]])
            if j not in seen and n_alt != order[j]:
                own = abs(lf_all[j] - law[0] - law[1] * np.log(ring_shape(max(order[j], 2))))
                alt = abs(lf_all[j] - lw[0] - lw[1] * np.log(ring_shape(n_alt)))
                doubt.append((j, n_alt, float(np.expm1(own)), float(np.expm1(alt))))
    return Assignment(order, law, best_cost / cap2, second / cap2, sigma, doubt)
