"""How well the bank knows the response between hammer positions.

Three numbers, all in bank.h5 (docs/fit_tf.md, "An honest quality"):

- **How sure the order assignment is** (:mod:`.aliases`): the second-best dispersion law's
  extra misfit (``alias_margin``, in poles that fit no alias), the law's own residual,
  and the poles in doubt (a next alias that fits about as well). With poles in doubt, a
  warning names their frequencies and orders and what to measure: hits at the angles
  where the orders in doubt differ most (:func:`suggest_angles`), or a finer grid.
  ``alias_spread`` is how far the response between positions moves when the poles in
  doubt take their other orders.
- **The error between positions measured on hits off the grid** (``off_grid_error``
  per angle, ``between_error_off_grid`` their RMS): the model's prediction at each
  off-grid angle against the response measured there, which took no part in the fit
  (beyond choosing between the orders in doubt). A fact, but at those angles only: the
  error round the circle is far from uniform (largest half a step from the microphone,
  where the response changes fastest with the angle, and rough on the scale of the
  highest orders' period), so three angles are not its RMS.
- **The reported between-position error** ``between_error`` (the RMS round the circle
  at 1/4, 1/2 and 3/4 of each step) and the range ``between_error_range`` it lies in.
  With off-grid hits (:func:`off_grid_estimate`): the hits calibrate, the grid's
  leave-one-angle-out profile extrapolates round the circle; the range is that
  estimate over the extreme ratios the shell family showed (:data:`OFF_GRID_RATIO`:
  no estimator from three angles held within 1.5x on every member). Without off-grid
  hits the grid cannot tell (the leave-one-angle-out error is 0.3-7 times the truth
  over the family's grids): ``between_error`` is NaN ("not measured"), the range is
  the leave-one-angle-out error over :data:`LOO_RATIO`, and a warning names three
  angles to hit (:func:`default_angles`, or the angles where the orders in doubt
  differ most). While poles are in doubt, neither is less than the alias spread.
"""

from __future__ import annotations

import logging

import numpy as np

from .bank import interpolate_bank
from .modal_base import mirror_fold
from .quality import band_error

log = logging.getLogger("millac")

#: the leave-one-angle-out error of a modal bank (a gap of two grid steps) over the true
#: error between the positions of the full grid, lowest and highest on the shell family of
#: benchmarks/bench_bank_family.py at 30, 15, 10 and 5 deg (docs/benchmarks/fit_tf.md,
#: "The reported between-position error, 2026-12-20"): the range without off-grid hits
LOO_RATIO = (0.3, 7.5)
#: the off-grid estimate (:func:`off_grid_estimate`) over the true error round the circle,
#: lowest and highest on the family (42 fits at 30, 15 and 10 deg: 0.39-2.12; 16 fits with
#: other seeds and angles, held out: 0.55-1.59), a little widened: the range with hits
OFF_GRID_RATIO = (0.37, 2.2)
#: off-grid hits spread round the half circle that measure the error round the circle
#: (:func:`default_angles`): with hits in at least 2/3 of these sectors the range is
#: :data:`OFF_GRID_RATIO_SPREAD`
SPREAD_HITS = 9
#: the off-grid estimate over the true error with hits spread so (9 angles), lowest and
#: highest on the family (26 fits at 15 and 10 deg: 0.96-1.46; held out, another seed at
#: 15 deg and the 30 deg grid: docs/benchmarks/fit_tf.md, "Nine hits spread round the
#: circle"), a little widened
OFF_GRID_RATIO_SPREAD = (0.85, 1.6)
#: a measured between-position error above this warns (the model misses the hits)
BETWEEN_WARN = 0.3
#: the shape of the error round the circle: the leave-one-angle-out profile, clipped at
#: this many times its median (it exaggerates the peak next to the microphone: 5-10 times
#: the median there, where the true error is 2-3 times its RMS)
LOO_SHAPE_CLIP = 2.0
#: an off-grid angle this close to a grid point (in steps) is not "between" positions
MIN_OFF_STEPS = 0.2


def _rms(x) -> float:
    x = np.asarray(x, np.float64)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def default_angles(step_deg: float, n: int | None = None) -> list[float]:
    """Angles to hit to measure the error between positions (deg, in (0, 180), off the grid).

    One angle in each of ``n`` (:data:`SPREAD_HITS`) equal sectors of the half circle, at
    1/4, 1/2 and 3/4 of a grid step in turn (where the error round the circle is defined):
    3.75, 22.5, 41.25, 63.75, 82.5, 101.25, 123.75, 142.5 and 161.25 deg on a 15 deg grid.
    Spread so, their error is the error round the circle to within the range
    :data:`OFF_GRID_RATIO_SPREAD` on the shell family; three angles are not
    (:data:`OFF_GRID_RATIO`).
    """
    s = float(step_deg)
    n = SPREAD_HITS if n is None else int(n)
    frac = (0.25, 0.5, 0.75)
    out = {
        float(round(s * (np.floor(k * 180.0 / n / s + 1e-9) + frac[k % 3]), 2)) for k in range(n)
    }
    return sorted(a for a in out if 0.0 < a < 180.0)


def _spread_enough(phi_deg, step_deg: float) -> bool:
    """Off-grid angles between positions in at least 2/3 of the :data:`SPREAD_HITS`
    sectors of the half circle (folded)."""
    p = mirror_fold(np.asarray(phi_deg, np.float64))
    p = p[_between(p, step_deg)]
    sectors = np.unique(np.minimum((p / (180.0 / SPREAD_HITS)).astype(int), SPREAD_HITS - 1))
    return sectors.size * 3 >= 2 * SPREAD_HITS


def _between(phi_deg, step_deg: float) -> np.ndarray:
    """Angles at least :data:`MIN_OFF_STEPS` of a step from every grid point."""
    u = np.mod(np.asarray(phi_deg, np.float64) / step_deg, 1.0)
    return (u >= MIN_OFF_STEPS) & (u <= 1 - MIN_OFF_STEPS)


def _periodic(values, phi_deg, at_deg) -> np.ndarray:
    """Linear interpolation in the angle, periodic over 360 deg (NaN values left out)."""
    v = np.asarray(values, np.float64)
    p = np.mod(np.asarray(phi_deg, np.float64), 360.0)
    ok = np.isfinite(v)
    p, v = p[ok], v[ok]
    o = np.argsort(p)
    p, v = p[o], v[o]
    return np.interp(np.mod(at_deg, 360.0), np.r_[p - 360, p, p + 360], np.r_[v, v, v])


def off_grid_estimate(e_off, phi_off, loo, phi_bank, step_deg: float) -> tuple[float, int]:
    """The between-position error round the circle, from off-grid hits and the grid.

    A ratio estimator: the shape of the error round the circle is the grid's
    leave-one-angle-out profile ``L``, clipped at :data:`LOO_SHAPE_CLIP` times its median,
    interpolated periodically between the bank angles (folded onto 0-180 deg for a
    half-circle bank); its scale comes from the off-grid angles that lie between positions
    (at least :data:`MIN_OFF_STEPS` of a step from a grid point: a hit next to a grid point
    measures the grid's error, not the error between): ``rms(e_off) / rms(L at them) x
    rms(L)``.

    Parameters
    ----------
    e_off, phi_off : ndarray, (n_off,)
        The measured error at each off-grid angle (relative, in band; noise removed) and
        the angle (deg).
    loo, phi_bank : ndarray, (n_angles,)
        The leave-one-angle-out error of each bank angle and the angle (deg).
    step_deg : float
        The grid's step.

    Returns
    -------
    estimate : float
        NaN when no off-grid angle lies between positions.
    n_used : int
        The off-grid angles (mirrors included) that lie between positions.
    """
    e = np.asarray(e_off, np.float64)
    phi = np.asarray(phi_off, np.float64)
    pb = np.asarray(phi_bank, np.float64)
    if pb.max() <= 180.0 + 1e-6:  # a half-circle bank: its error is the mirror's
        phi = mirror_fold(phi)
    use = _between(phi, step_deg) & np.isfinite(e)
    if not use.any():
        return float("nan"), 0
    shape = np.asarray(loo, np.float64)
    shape = np.minimum(shape, LOO_SHAPE_CLIP * np.nanmedian(shape))
    at = _periodic(shape, pb, phi[use])
    scale = _rms(at)
    if not np.isfinite(scale) or scale <= 0:  # no profile: the hits alone
        return _rms(e[use]), int(use.sum())
    return _rms(e[use]) / scale * _rms(shape), int(use.sum())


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
    hits_per_angle: int | None = None,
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
    hits_per_angle : int, optional
        Hits per grid position (for the warning's advice).

    Returns
    -------
    attrs : dict
        ``between_error`` (NaN: not measured), ``between_error_range`` (low, high),
        ``between_error_source``, ``between_error_off_grid`` (with off-grid hits),
        ``between_suggested_angles_deg`` (without), ``alias_*`` and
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
    loo = np.asarray(loo_modal, np.float64)
    nb = np.zeros(loo.size) if bank_noise is None else np.nan_to_num(bank_noise)
    loo = np.sqrt(np.maximum(loo**2 - nb**2, 0.0))  # less the held-out angle's own noise
    between, n_used, measured = float("nan"), 0, None
    if off_phi is not None and len(off_phi):
        e = band_error(model.response(off_phi), off_ir, fs, band_hz)
        e_lin = band_error(interpolate_bank(ir, phi_deg, off_phi), off_ir, fs, band_hz)
        q["off_grid_phi_deg"] = np.asarray(off_phi, np.float64)
        q["off_grid_error"] = e
        q["off_grid_error_linear"] = e_lin
        noise = np.zeros(e.size) if off_noise is None else np.nan_to_num(off_noise)
        e_clean = np.sqrt(np.maximum(e**2 - noise**2, 0.0))
        measured = _rms(e_clean)
        attrs["between_error_off_grid"] = measured
        between, n_used = off_grid_estimate(e_clean, off_phi, loo, phi_deg, step)
    spread_out = n_used and _spread_enough(off_phi, step)
    if n_used:
        ratio = OFF_GRID_RATIO_SPREAD if spread_out else OFF_GRID_RATIO
        lo, hi = between / ratio[1], between / ratio[0]
        source = (
            f"{n_used} off-grid angles"
            + (" spread round the circle" if spread_out else "")
            + ", round the circle by the grid's leave-one-angle-out profile"
        )
    else:
        lo, hi = _rms(loo) / LOO_RATIO[1], _rms(loo) / LOO_RATIO[0]
        source = (
            "not measured (no off-grid hits)"
            if measured is None
            else f"not measured (the off-grid hits lie within {MIN_OFF_STEPS:g} step of the grid)"
        )
    resolved = bool(mq.get("alias_resolved", False))
    if doubt and not resolved:
        hi = max(hi, spread)
        if spread > between:  # NaN > spread is False: an unmeasured error stays NaN
            between, source = spread, "the spread over the orders in doubt"
    attrs["between_error"] = float(between)
    attrs["between_error_range"] = np.array([lo, hi], np.float64)
    attrs["between_error_source"] = source
    attrs["alias_ambiguous"] = bool(doubt) and not resolved
    how = (
        "with the same hammer and tip, "
        + (f"{hits_per_angle} hits each" if hits_per_angle else "as many hits each")
        + " as on the grid, and fit again"
    )
    if doubt and not resolved:
        angles = suggest_angles(doubt, step)
        attrs["alias_suggested_angles_deg"] = np.asarray(angles)
        names = ", ".join(
            f"{d['hz']:.0f} Hz (order {d['order']} or {d['alternative']})" for d in doubt[:6]
        ) + (f" and {len(doubt) - 6} more" if len(doubt) > 6 else "")
        log.warning(
            "%s: the order of %d pole(s) is in doubt on this %g deg grid: %s; the "
            "response between positions may be off by %.0f %%. Add hits at phi = %s deg "
            "(where those orders differ most), %s; or measure a finer grid (%g deg)",
            where,
            len(doubt),
            step,
            names,
            100 * spread,
            ", ".join(f"{a:g}" for a in angles),
            how,
            step / 2,
        )
        alias = f"orders in doubt: {names} (add hits at {', '.join(f'{a:g}' for a in angles)} deg)"
    else:
        if doubt:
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
        if n_used and between > BETWEEN_WARN:
            worst = int(np.nanargmax(q["off_grid_error"]))
            log.warning(
                "%s: the model misses the off-grid hits: the error between positions is "
                "%.0f %% (%.0f %% at phi = %g deg); compare `synth --interp linear`, or "
                "measure a finer grid (%g deg)",
                where,
                100 * between,
                100 * q["off_grid_error"][worst],
                q["off_grid_phi_deg"][worst],
                step / 2,
            )
        if n_used and not spread_out:
            log.info(
                "%s: the off-grid hits put the error between positions at %.2g-%.2g %%; "
                "%d angles spread round the half circle narrow it to within a factor "
                "%.2g: phi = %s deg",
                where,
                100 * lo,
                100 * hi,
                SPREAD_HITS,
                OFF_GRID_RATIO_SPREAD[1] / OFF_GRID_RATIO_SPREAD[0],
                ", ".join(f"{a:g}" for a in default_angles(step)),
            )
        if not n_used:
            angles = default_angles(step)
            attrs["between_suggested_angles_deg"] = np.asarray(angles)
            log.warning(
                "%s: the error between hammer positions is %s: from the grid alone it lies "
                "anywhere in %.2g-%.2g %% (the leave-one-angle-out error %.2g %% over "
                "%g-%g). To measure it, hit at phi = %s deg (one angle in each %g deg of "
                "the half circle, at 1/4, 1/2 and 3/4 of a step in turn), %s",
                where,
                source,
                100 * lo,
                100 * hi,
                100 * _rms(loo),
                LOO_RATIO[0],
                LOO_RATIO[1],
                ", ".join(f"{a:g}" for a in angles),
                180.0 / SPREAD_HITS,
                how,
            )
    attrs["between_summary_alias"] = f"{alias}; between-position error " + describe_between(
        between, (lo, hi), source, measured
    )
    return attrs, q


def describe_between(between: float, rng, source: str, measured=None) -> str:
    """The between-position error in words: the estimate and its range, or "not measured"."""
    span = f"{100 * rng[0]:.2g}-{100 * rng[1]:.2g} %"
    if not np.isfinite(between):
        return f"not measured (no off-grid hits between positions; {span} from the grid alone)"
    text = f"{100 * between:.3g} % (within {span}; {source}"
    if measured is not None and np.isfinite(measured):
        text += f"; {100 * measured:.3g} % at the off-grid angles"
    return text + ")"
