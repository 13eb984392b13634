"""How well the bank knows the response between hammer positions.

Three numbers, all in bank.h5 (docs/fit_tf.md, "An honest quality"):

- **How sure the order assignment is** (:mod:`.aliases`): the second-best dispersion law's
  extra misfit (``alias_margin``, in poles that fit no alias), the law's own residual,
  and the poles in doubt (a next alias that fits about as well). With poles in doubt, a
  warning names their frequencies and orders and what to measure: hits at the angles
  where the orders in doubt differ most (:func:`suggest_angles`), or a finer grid.
  ``alias_spread`` is how far the response between positions moves when the poles in
  doubt take their other orders.
- **The error between positions measured on hits off the grid** (``off_grid_error``):
  the model's prediction at each off-grid angle against the response measured there,
  which took no part in the fit (beyond choosing between the orders in doubt).
- **The reported between-position error** ``between_error``: the off-grid error where
  there are off-grid hits (less their own noise); otherwise an estimate from the grid
  alone, the leave-one-angle-out error (less the noise of the angle left out) over
  :data:`LOO_TO_BETWEEN` (a held-out angle
  leaves a gap of two steps, the response between positions of the full grid one), and
  never less than the alias spread.
"""

from __future__ import annotations

import logging

import numpy as np

from .bank import interpolate_bank
from .quality import band_error

log = logging.getLogger("millac")

#: the leave-one-angle-out error of a modal bank (a gap of two grid steps) over its error
#: halfway between the positions of the full grid: 1.2-3.7 on the shell family of
#: benchmarks/bench_bank_family.py at 15 deg (docs/fit_tf.md), 2.5 in the middle
LOO_TO_BETWEEN = 2.5
#: an off-grid angle this close to a grid point (in steps) is not "between" positions
MIN_OFF_STEPS = 0.2


def _rms(x) -> float:
    x = np.asarray(x, np.float64)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def suggest_angles(doubt: list[dict], step_deg: float, n: int = 3) -> list[float]:
    """Angles in (0, 180) deg, off the grid, where the orders in doubt differ most.

    Score of an angle: the sum over the poles in doubt of ``(cos n psi - cos n' psi)^2``;
    the ``n`` best angles at least one grid step apart.
    """
    psi = np.arange(0.5, 180.0, 0.5)
    frac = np.mod(psi / step_deg, 1.0)
    ok = (frac > MIN_OFF_STEPS) & (frac < 1 - MIN_OFF_STEPS)
    score = np.zeros(psi.size)
    for d in doubt:
        a, b = np.deg2rad(psi) * d["order"], np.deg2rad(psi) * d["alternative"]
        score += (np.cos(a) - np.cos(b)) ** 2
    score = np.where(ok, score, -1.0)
    out: list[float] = []
    for i in np.argsort(score)[::-1]:
        if score[i] <= 0 or len(out) == n:
            break
        if all(abs(psi[i] - p) >= step_deg for p in out):
            out.append(float(psi[i]))
    return sorted(out)


def between_quality(
    model,
    ir: np.ndarray,
    phi_deg: np.ndarray,
    fs: float,
    band_hz,
    off_phi,
    off_ir,
    loo_modal,
    loo_linear,
    where: str,
    off_noise=None,
    bank_noise=None,
) -> tuple[dict, dict]:
    """The bank's between-position quality: root attributes and quality datasets.

    Parameters
    ----------
    model : ModalFit or None
    ir, phi_deg : the bank (on the grid)
    off_phi, off_ir : ndarray or None
        Angles and responses measured off the grid.
    loo_modal, loo_linear : ndarray or None
        Leave-one-angle-out errors per bank angle.
    where : str
        The input's name, for the warning.
    off_noise, bank_noise : ndarray, optional
        Relative noise of each off-grid response and of each bank angle's (subtracted in
        quadrature from the off-grid and the leave-one-angle-out errors).

    Returns
    -------
    attrs : dict
        ``between_error``, ``between_error_source``, ``alias_*`` and
        ``between_summary_alias`` (for the summary line).
    quality : dict
        ``off_grid_phi_deg``, ``off_grid_error``, ``off_grid_error_linear``,
        ``alias_doubt_hz``, ``alias_doubt_order``, ``alias_doubt_alternative``,
        ``alias_doubt_misfit``, ``alias_doubt_alternative_misfit``.
    """
    attrs: dict = {}
    q: dict = {}
    if model is None:
        attrs["between_error"] = _rms(loo_linear) if loo_linear is not None else float("nan")
        attrs["between_error_source"] = "leave-one-angle-out (linear)"
        attrs["alias_method"] = "none"
        return attrs, q
    mq = model.quality
    step = 360.0 / model.grid_steps
    doubt = list(mq.get("alias_doubt", []))
    for name, key, dtype in (
        ("hz", "alias_doubt_hz", np.float64),
        ("order", "alias_doubt_order", np.int64),
        ("alternative", "alias_doubt_alternative", np.int64),
        ("misfit", "alias_doubt_misfit", np.float64),
        ("alternative_misfit", "alias_doubt_alternative_misfit", np.float64),
    ):
        q[key] = np.array([d[name] for d in doubt], dtype)
    spread = float(mq.get("alias_spread", 0.0))
    attrs.update(
        alias_method=str(mq.get("alias_method", "")),
        alias_margin=float(mq.get("alias_margin", np.inf)),
        alias_law_residual=float(mq.get("alias_law_residual", np.nan)),
        alias_decided_by=str(mq.get("alias_decided_by", "dispersion")),
        alias_doubt_count=len(doubt),
        alias_spread=spread,
    )
    if off_phi is not None and len(off_phi):
        e = band_error(model.response(off_phi), off_ir, fs, band_hz)
        e_lin = band_error(interpolate_bank(ir, phi_deg, off_phi), off_ir, fs, band_hz)
        q["off_grid_phi_deg"] = np.asarray(off_phi, np.float64)
        q["off_grid_error"] = e
        q["off_grid_error_linear"] = e_lin
        noise = np.zeros(e.size) if off_noise is None else np.nan_to_num(off_noise)
        between = _rms(np.sqrt(np.maximum(e**2 - noise**2, 0.0)))
        source = f"{np.unique(np.round(off_phi, 6)).size} off-grid angles"
    else:
        loo = np.asarray(loo_modal, np.float64)
        nb = np.zeros(loo.size) if bank_noise is None else np.nan_to_num(bank_noise)
        between = _rms(np.sqrt(np.maximum(loo**2 - nb**2, 0.0))) / LOO_TO_BETWEEN
        source = f"estimate (leave-one-angle-out / {LOO_TO_BETWEEN:g})"
    resolved = bool(mq.get("alias_resolved", False))
    if doubt and not resolved and spread > between:
        between, source = spread, "the spread over the orders in doubt"
    attrs["between_error"] = float(between)
    attrs["between_error_source"] = source
    attrs["alias_ambiguous"] = bool(doubt) and not resolved
    if doubt and not resolved:
        angles = suggest_angles(doubt, step)
        attrs["alias_suggested_angles_deg"] = np.asarray(angles)
        names = ", ".join(
            f"{d['hz']:.0f} Hz (order {d['order']} or {d['alternative']})" for d in doubt[:6]
        ) + (f" and {len(doubt) - 6} more" if len(doubt) > 6 else "")
        log.warning(
            "%s: the order of %d pole(s) is in doubt on this %g deg grid: %s; the "
            "response between positions may be off by %.0f %%. Add hits at phi = %s deg "
            "(where those orders differ most) or measure a finer grid (%g deg)",
            where,
            len(doubt),
            step,
            names,
            100 * spread,
            ", ".join(f"{a:g}" for a in angles),
            step / 2,
        )
        alias = f"orders in doubt: {names} (add hits at {', '.join(f'{a:g}' for a in angles)} deg)"
    elif doubt:
        alias = f"{len(doubt)} pole(s) in doubt decided by the off-grid hits"
    else:
        margin = attrs["alias_margin"]
        alias = (
            "orders sure ("
            + (
                "no rival law"
                if not np.isfinite(margin)
                else f"the next-best law misfits {margin:.1f} poles more"
            )
            + ")"
        )
    attrs["between_summary_alias"] = (
        f"{alias}; between-position error {100 * between:.3g} % ({source})"
    )
    return attrs, q
