"""The modal model's data and shapes, and the grid's order classes and aliases.

The pieces of :mod:`.modal_fit` that the order assignment (:mod:`.modal_orders`) and the
leave-one-angle-out check (:mod:`.modal_loo`) also use, apart so that neither imports the
fit that calls them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: kinds of circumferential shapes
COS, SIN = 0, 1
#: an order 0 or 1 is chosen when no alias lies within this frequency ratio
NON_FLEXURAL_RATIO = 2.5
#: an alternative order is taken when it fits the off-grid hits this much better
OFF_GRID_GAIN = 0.05
#: a grid with off-grid hits: at least this fraction of the distinct angles on it
MIN_ON_GRID = 0.6
#: ... and at least this many (a grid of fewer angles keeps them all)
MIN_GRID_ANGLES = 6
#: largest grid (steps per circle) considered regular
MAX_GRID = 720


@dataclass(frozen=True)
class ModalFit:
    """The modal model: impulse responses per circumferential order.

    Attributes
    ----------
    order : ndarray of int, (n_terms,)
        Circumferential order ``n`` of each term.
    kind : ndarray of uint8, (n_terms,)
        0: ``cos n phi``, 1: ``sin n phi``.
    order_ir : ndarray, (n_terms, n_taps)
        Pa per N s: ``h(phi, t) = sum_i order_ir[i, t] shape_i(phi)``.
    pole_hz, pole_damping : ndarray, (n_poles,)
        Frequency (Hz) and damping ratio of each identified pole.
    pole_order, pole_class : ndarray of int, (n_poles,)
        The order it was given and the class it was found in.
    grid_steps : int
        ``M``: steps of the hammer grid round the circle.
    delay_s : float
        Common delay removed before the pole fit.
    dispersion : (float, float)
        ``alpha, beta`` of the dispersion law.
    quality : dict
        How sure the order assignment is (:mod:`.aliases`): ``alias_method``,
        ``alias_margin`` (the second-best law's extra cost, in poles that fit no alias),
        ``alias_law_residual`` (RMS misfit of the law, a frequency ratio - 1),
        ``alias_doubt`` (the poles in doubt: ``hz``, ``class``, ``order``,
        ``alternative``, both misfits), ``alias_decided_by``.
    """

    order: np.ndarray
    kind: np.ndarray
    order_ir: np.ndarray
    pole_hz: np.ndarray
    pole_damping: np.ndarray
    pole_order: np.ndarray
    pole_class: np.ndarray
    grid_steps: int
    delay_s: float
    dispersion: tuple
    quality: dict = field(default_factory=dict)

    def response(self, phi_deg) -> np.ndarray:
        """``h(phi, t)`` at any angles: (n_phi, n_taps), Pa per N s."""
        return shapes(self.order, self.kind, phi_deg) @ self.order_ir


def shapes(order: np.ndarray, kind: np.ndarray, phi_deg) -> np.ndarray:
    """``cos n phi`` or ``sin n phi`` of each term at each angle: (n_phi, n_terms)."""
    ph = np.deg2rad(np.mod(np.atleast_1d(np.asarray(phi_deg, np.float64)), 360.0))
    arg = np.outer(ph, np.asarray(order, np.float64))
    return np.where(np.asarray(kind)[None, :] == SIN, np.sin(arg), np.cos(arg))


def grid_steps(phi_deg: np.ndarray, tol_deg: float = 1e-6) -> int | None:
    """``M`` such that every angle is a multiple of ``360 / M`` (smallest), or None.

    None also when the grid is much finer than the angles fill (fewer than half its points
    are bank angles): the angles are then not a regular grid with gaps.
    """
    phi = np.asarray(phi_deg, np.float64)
    for m in range(max(phi.size, 1), MAX_GRID + 1):
        x = phi * m / 360.0
        if np.all(np.abs(x - np.round(x)) * 360.0 / m < tol_deg):
            return m if phi.size >= m / 2 else None
    return None


def split_grid(phi_deg: np.ndarray, tol_deg: float = 1e-6) -> np.ndarray | None:
    """Which angles lie on the hammer grid; the others are off-grid (validation) hits.

    The grid is the coarsest regular one (``M`` steps, at most :data:`MAX_GRID`) that holds
    at least :data:`MIN_ON_GRID` of the distinct angles, at least :data:`MIN_GRID_ANGLES`
    of them, and whose points they fill at least half; any other angle is off the grid.
    Without one, all angles are on a grid when :func:`grid_steps` finds one.

    Returns
    -------
    ndarray of bool, (n,), or None
        None when no such grid exists (irregular positions).
    """
    phi = np.asarray(phi_deg, np.float64)
    if phi.size < 3:
        return None
    complete = _complete_grid(phi, tol_deg)
    if complete is not None:
        return complete
    for m in range(3, MAX_GRID + 1):
        x = phi * m / 360.0
        on = np.abs(x - np.round(x)) * 360.0 / m < tol_deg
        k = int(on.sum())
        if k >= MIN_ON_GRID * phi.size and k >= m / 2 and k >= MIN_GRID_ANGLES:
            return on
    return np.ones(phi.size, bool) if grid_steps(phi, tol_deg) is not None else None


def _complete_grid(phi: np.ndarray, tol_deg: float) -> np.ndarray | None:
    """The finest regular grid whose every point over the measured span is measured.

    The span is the half circle 0-180 deg when no angle lies beyond 180 deg, else the
    whole circle. A hammer grid is complete; off-grid (validation) hits complete no finer
    grid unless they fill all of its points, so they cannot be taken for the grid however
    many there are (on a 30 deg grid, 9 hits between its 12 positions are 43 % of the
    angles, which the fraction rule below would read as a 15 deg grid with holes). The
    grid must hold at least :data:`MIN_GRID_ANGLES` angles and at least half of them.

    Returns
    -------
    ndarray of bool, (n,), or None
    """
    p = np.mod(phi, 360.0)
    half = bool(np.all(p <= 180.0 + tol_deg))
    n_distinct = np.unique(np.round(p, 6)).size
    for m in range(MAX_GRID, 2, -1):
        x = p * m / 360.0
        on = np.abs(x - np.round(x)) * 360.0 / m < tol_deg
        need = m // 2 + 1 if half else m
        if on.sum() < MIN_GRID_ANGLES or need < MIN_GRID_ANGLES:
            continue
        held = np.unique(np.mod(np.round(x[on]).astype(np.int64), m)).size
        if held == need and held * 2 >= n_distinct:
            return on
    return None


def mirror_fold(phi_deg) -> np.ndarray:
    """``min(phi, 360 - phi)``: the angle that the symmetry identifies with ``phi``."""
    p = np.mod(np.asarray(phi_deg, np.float64), 360.0)
    return np.minimum(p, 360.0 - p)


def _classes(m: int, symmetric: bool) -> list[tuple[int, int]]:
    """(c, kind) of every order class the grid resolves."""
    out = [(c, COS) for c in range(m // 2 + 1)]
    if not symmetric:
        out += [(c, SIN) for c in range(1, (m + 1) // 2) if 2 * c != m]
    return out


def _aliases(c: int, kind: int, m: int, n_max: int) -> list[tuple[int, float]]:
    """(n, sign) of the orders equal to class ``c`` on the grid: ``shape_n = sign shape_c``."""
    out = []
    for k in range(0, n_max // m + 2):
        for n, sign in ((k * m + c, 1.0), (k * m - c, -1.0 if kind == SIN else 1.0)):
            if 0 <= n <= n_max and (kind == COS or n > 0):
                out.append((n, sign))
    return sorted(set(out))


def _ring_shape(n: np.ndarray) -> np.ndarray:
    n = np.asarray(n, np.float64)
    return n * (n * n - 1) / np.sqrt(n * n + 1)


def _fit_dispersion(anchors: list[tuple[int, float]]) -> tuple[float, float]:
    """``alpha, beta`` of ``log f = alpha + beta log ring(n)`` through the anchors."""
    if not anchors:
        return 0.0, 1.0
    n = np.array([a[0] for a in anchors], float)
    lf = np.log([a[1] for a in anchors])
    lg = np.log(_ring_shape(n))
    alpha, beta = float(np.median(lf - lg)), 1.0
    # start from the anchors near the ring's law through their median (not from all of
    # them: a few stray anchors would tilt the first straight line and keep themselves)
    keep = np.abs(lf - alpha - lg) < np.log(1.5)
    if keep.sum() < min(3, n.size):
        keep = np.ones(n.size, bool)
    for _ in range(3):
        if keep.sum() >= 3:
            beta, alpha = np.polyfit(lg[keep], lf[keep], 1)
            beta = float(np.clip(beta, 0.5, 1.5))
            alpha = float(np.median(lf[keep] - beta * lg[keep]))
        elif keep.any():
            alpha, beta = float(np.median(lf[keep] - lg[keep])), 1.0
        r = np.abs(lf - alpha - beta * lg)
        new = r < np.log(1.5)
        if not new.any() or np.array_equal(new, keep):
            break
        keep = new
    return float(alpha), float(beta)


def _assign(f_hz: float, cands: list[tuple[int, float]], disp: tuple[float, float]):
    """The alias whose predicted frequency is nearest to ``f_hz`` (orders 0, 1 apart).

    A pole that no flexural alias predicts within :data:`NON_FLEXURAL_RATIO` is no mode of
    any of them (noise, or the tail of a mode outside the band): it keeps the class's lowest
    order, the smoothest shape that takes its values on the grid, instead of the least far
    alias (on a 5 deg grid, a class-2 pole at 841 Hz would otherwise go to order 70).
    """
    alpha, beta = disp
    flex = [(n, s) for n, s in cands if n >= 2]
    if flex and f_hz > 0:
        cost = [abs(np.log(f_hz) - alpha - beta * np.log(_ring_shape(n))) for n, _ in flex]
        best = int(np.argmin(cost))
        if cost[best] < np.log(NON_FLEXURAL_RATIO):
            return flex[best]
    return min(cands, key=lambda a: a[0])


def _smooth(x: np.ndarray, k: int) -> np.ndarray:
    k = max(1, int(k))
    return np.convolve(x, np.ones(k) / k, mode="same")
